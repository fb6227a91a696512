// ResultJournal: what is appended survives reopening, acknowledgements are durable, a torn last line is
// ignored and any other damage is reported naming the line.
#include "hcm/transport/result_journal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "test_util.hpp"

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;

TEST(TransportResultJournal, ReplaysUnacknowledgedResultsInOrder) {
  TempDir dir;
  const std::string path = dir.file("journal");
  std::string id;
  {
    ResultJournal journal;
    std::string why;
    ASSERT_TRUE(journal.Open(path, &why)) << why;
    id = journal.id();
    EXPECT_EQ(id.size(), 16u);
    EXPECT_EQ(journal.Append({1, true, 1.5, {}}), 1u);
    EXPECT_EQ(journal.Append({2, false, 0.5, {{2, "no workpiece found"}}}), 2u);
    EXPECT_EQ(journal.Append({3, true, 2.0, {}}), 3u);
    EXPECT_TRUE(journal.Acknowledge(2));
    EXPECT_FALSE(journal.Acknowledge(2)) << "already acknowledged";
    EXPECT_EQ(journal.Unacknowledged(1).size(), 1u);
  }
  ResultJournal reopened;
  std::string why;
  ASSERT_TRUE(reopened.Open(path, &why)) << why;
  EXPECT_EQ(reopened.id(), id);
  const auto pending = reopened.Unacknowledged();
  ASSERT_EQ(pending.size(), 2u);
  EXPECT_EQ(pending[0].sequence, 1u);
  EXPECT_EQ(pending[0].result, (hi::WorkResult{1, true, 1.5, {}}));
  EXPECT_EQ(pending[1].sequence, 3u);
  EXPECT_EQ(reopened.Append({4, true, 1.0, {}}), 4u) << "sequences continue after a restart";
}

TEST(TransportResultJournal, TornLastLineIsIgnoredAndDamageIsNamed) {
  TempDir dir;
  const std::string path = dir.file("journal");
  {
    ResultJournal journal;
    ASSERT_TRUE(journal.Open(path, nullptr));
    ASSERT_TRUE(journal.Append({1, true, 1.0, {}}));
  }
  {
    std::ofstream out(path, std::ios::app);
    out << "R 2 {\"commandId\":2,\"succ";  // a crash in the middle of a write
  }
  {
    ResultJournal journal;
    std::string why;
    ASSERT_TRUE(journal.Open(path, &why)) << why;
    EXPECT_EQ(journal.Unacknowledged().size(), 1u);
    EXPECT_EQ(journal.Append({3, true, 1.0, {}}), 2u);
  }
  {
    ResultJournal journal;
    std::string why;
    ASSERT_TRUE(journal.Open(path, &why)) << why;
    EXPECT_EQ(journal.Unacknowledged().size(), 2u) << "the record after the torn line starts on its own line";
  }
  {
    std::ofstream out(path, std::ios::app);
    out << "X 9\nA 1\n";
  }
  ResultJournal damaged;
  std::string why;
  EXPECT_FALSE(damaged.Open(path, &why));
  EXPECT_EQ(why, "journal '" + path + "' line 4: unknown record kind 'X'");
}

TEST(TransportResultJournal, UnwritablePathIsReported) {
  ResultJournal journal;
  std::string why;
  EXPECT_FALSE(journal.Open("/nonexistent-dir/journal", &why));
  EXPECT_EQ(why, "cannot open journal '/nonexistent-dir/journal': No such file or directory");
  EXPECT_EQ(journal.Append({1, true, 1.0, {}}), std::nullopt);
  EXPECT_EQ(journal.AppendInMemory({1, true, 1.0, {}}), 1u);
  EXPECT_EQ(journal.Unacknowledged().size(), 1u);
}

}  // namespace
}  // namespace hcm::transport

namespace hcm::transport {
namespace {

TEST(TransportResultJournal, CompactionKeepsTheIdThePendingResultsAndTheSequenceCounter) {
  testing::TempDir dir;
  const std::string path = dir.file("journal");
  std::string id;
  {
    ResultJournal journal;
    ASSERT_TRUE(journal.Open(path, nullptr, 0));
    id = journal.id();
    for (hi::CommandId c = 1; c <= 20; ++c) ASSERT_TRUE(journal.Append({c, true, 1.0, {}}));
    for (hi::CommandId c = 1; c <= 20; ++c) {
      if (c != 7) {
        ASSERT_TRUE(journal.Acknowledge(c));
      }
    }
  }
  {
    ResultJournal journal;
    std::string why;
    ASSERT_TRUE(journal.Open(path, &why, 10)) << why;  // 19 acknowledgements ≥ 10: compacts
    EXPECT_EQ(journal.id(), id);
    ASSERT_EQ(journal.Unacknowledged().size(), 1u);
    EXPECT_EQ(journal.Unacknowledged()[0].sequence, 7u);
    EXPECT_EQ(journal.Append({21, true, 1.0, {}}), 21u) << "sequences are never reused";
  }
  std::ifstream in(path);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4) << text;  // H, R 7, N 20, R 21
  ResultJournal reopened;
  std::string why;
  ASSERT_TRUE(reopened.Open(path, &why)) << why;
  EXPECT_EQ(reopened.Unacknowledged().size(), 2u);
  EXPECT_EQ(reopened.last_sequence(), 21u);
  EXPECT_FALSE(std::filesystem::exists(path + ".compact"));
}

}  // namespace
}  // namespace hcm::transport
