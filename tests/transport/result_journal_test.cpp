// ResultJournal: what is appended survives reopening, acknowledgements are durable, a torn last line is
// ignored and any other damage is reported naming the line; receptions survive a crash; a full disk cuts no
// record and loses nothing; results are bounded.
#include "hcm/transport/result_journal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "hcm/interface/json.hpp"
#include "hcm/interface/subsystem_ids.hpp"
#include "test_util.hpp"

namespace hi = hcm::interface;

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
  EXPECT_EQ(journal.Append({1, true, 1.0, {}}), 1u) << "kept in memory, delivered from there";
  EXPECT_EQ(journal.Unacknowledged().size(), 1u);
  EXPECT_FALSE(journal.health().writable);
  EXPECT_EQ(journal.health().failure, "the journal is not open");
  EXPECT_FALSE(journal.RecordReception(2, &why)) << "no reception without a journal";
  EXPECT_EQ(why, "the journal is not open");
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Issue: a crash after "received" lost the command, since only results were journaled.
TEST(TransportResultJournal, ReceptionsWithoutAResultAreInterruptedAfterReopening) {
  TempDir dir;
  const std::string path = dir.file("journal");
  {
    ResultJournal journal;
    ASSERT_TRUE(journal.Open(path, nullptr));
    ASSERT_TRUE(journal.RecordReception(5));
    ASSERT_TRUE(journal.RecordReception(6));
    journal.Append({5, true, 1.0, {}});
    ASSERT_TRUE(journal.RecordReception(7));
    journal.WithdrawReception(7);             // answered busy after all
    ASSERT_TRUE(journal.RecordReception(5));  // the same ID again, after its result: a new promise
    EXPECT_TRUE(journal.interrupted().empty()) << "only receptions of earlier processes";
  }  // the process ends while 6 and the second 5 run
  ResultJournal journal;
  std::string why;
  ASSERT_TRUE(journal.Open(path, &why)) << why;
  const auto interrupted = journal.interrupted();
  ASSERT_EQ(interrupted.size(), 2u);
  EXPECT_EQ(interrupted[0].command_id, 6u);
  EXPECT_EQ(interrupted[1].command_id, 5u);
  EXPECT_GT(interrupted[0].received_unix_s, 1.6e9);
  journal.Append({6, false, 0.0, {{1, "restarted"}}});
  journal.Append({5, false, 0.0, {{1, "restarted"}}});
  EXPECT_TRUE(journal.interrupted().empty());
  ResultJournal reopened;
  ASSERT_TRUE(reopened.Open(path, &why)) << why;
  EXPECT_TRUE(reopened.interrupted().empty());
  EXPECT_EQ(reopened.Unacknowledged().size(), 3u);
}

TEST(TransportResultJournal, CompactionKeepsOpenReceptions) {
  TempDir dir;
  const std::string path = dir.file("journal");
  {
    ResultJournal journal;
    ASSERT_TRUE(journal.Open(path, nullptr));
    journal.Append({1, true, 1.0, {}});
    ASSERT_TRUE(journal.Acknowledge(1));
    ASSERT_TRUE(journal.RecordReception(2));
  }
  {
    ResultJournal journal;
    ASSERT_TRUE(journal.Open(path, nullptr, 1));  // compacts
    EXPECT_EQ(ReadText(path).find("R 1 "), std::string::npos) << ReadText(path);
    ASSERT_EQ(journal.interrupted().size(), 1u);
  }
  ResultJournal journal;
  ASSERT_TRUE(journal.Open(path, nullptr));
  ASSERT_EQ(journal.interrupted().size(), 1u) << ReadText(path);
  EXPECT_EQ(journal.interrupted()[0].command_id, 2u);
}

// Issue: on a full disk a record was cut at 4,096 bytes, the next one appended onto it, the journal then
// refused at restart ("line 14: not valid JSON"), acknowledgements were lost and nothing was reported.
TEST(TransportResultJournal, AFullDiskCutsNothingLosesNothingAndRefusesReceptionsUntilItHasRoom) {
  TempDir dir;
  const std::string path = dir.file("journal");
  ResultJournal journal;
  ASSERT_TRUE(journal.Open(path, nullptr));
  journal.Append({1, true, 1.0, {}});
  const std::string before = ReadText(path);
  {
    FileSizeLimit full(before.size() + 40);  // room for a part of the next record only
    const std::uint64_t sequence = journal.Append({2, false, 0.5, {{2, std::string(500, 'x')}}});
    EXPECT_EQ(sequence, 2u);
    JournalHealth health = journal.health();
    EXPECT_FALSE(health.writable);
    EXPECT_EQ(health.unwritten, 1u);
    EXPECT_EQ(health.failure, "cannot write journal '" + path + "': File too large");
    EXPECT_EQ(ReadText(path), before) << "the part that fitted was cut off again";
    EXPECT_EQ(journal.Unacknowledged().size(), 2u) << "still delivered, from memory";
    std::string why;
    EXPECT_FALSE(journal.RecordReception(3, &why));
    EXPECT_EQ(why, health.failure);
    EXPECT_TRUE(journal.Acknowledge(1)) << "kept until the disk takes it";
    EXPECT_EQ(journal.Unacknowledged().size(), 1u) << "an acknowledged result is not delivered again";
    EXPECT_FALSE(journal.Flush().writable);
    EXPECT_EQ(ReadText(path), before);
  }  // room again
  EXPECT_TRUE(journal.Flush().writable);
  EXPECT_TRUE(journal.RecordReception(3));
  ResultJournal reopened;
  std::string why;
  ASSERT_TRUE(reopened.Open(path, &why)) << why;
  ASSERT_EQ(reopened.Unacknowledged().size(), 1u);
  EXPECT_EQ(reopened.Unacknowledged()[0].result.command_id, 2u);
  ASSERT_EQ(reopened.interrupted().size(), 1u);
  EXPECT_EQ(reopened.interrupted()[0].command_id, 3u);
}

TEST(TransportResultJournal, OpensOnAFullDiskAndWritesItsHeaderOnceThereIsRoom) {
  TempDir dir;
  const std::string path = dir.file("journal");
  ResultJournal journal;
  {
    FileSizeLimit full(0);
    std::string why;
    ASSERT_TRUE(journal.Open(path, &why)) << why;
    EXPECT_FALSE(journal.health().writable);
    journal.Append({1, true, 1.0, {}});
  }
  EXPECT_TRUE(journal.Flush().writable);
  ResultJournal reopened;
  std::string why;
  ASSERT_TRUE(reopened.Open(path, &why)) << why;
  EXPECT_EQ(reopened.id(), journal.id());
  EXPECT_EQ(reopened.Unacknowledged().size(), 1u);
}

bool ValidUtf8(const std::string& text) {
  std::size_t i = 0;
  while (i < text.size()) {
    const auto c = static_cast<unsigned char>(text[i]);
    const std::size_t n = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    if (n == 0 || i + n > text.size()) return false;
    for (std::size_t k = 1; k < n; ++k) {
      if ((static_cast<unsigned char>(text[i + k]) & 0xC0) != 0x80) return false;
    }
    i += n;
  }
  return true;
}

// Issue: a result listing 199,999 errors (a 25.7 MB record) could not be delivered and blocked every later
// one.
TEST(TransportResultJournal, ResultsAreBoundedSoThatEachCanBeDelivered) {
  hi::WorkResult huge{9, false, 0.1, {}};
  for (int i = 0; i < 199999; ++i)
    huge.errors.push_back({8, "/properties/" + std::to_string(i) + ": duplicate"});
  huge.errors[0].message = std::string(1 << 20, 'm');
  std::string accents;
  for (int i = 0; i < 3000; ++i) accents += "\xC3\xA9";  // é: 2 bytes each
  huge.errors[1].message = accents;
  huge.errors[2].message = "bad byte \xFF here";
  const hi::WorkResult bounded = BoundResult(huge);
  const ResultLimits limits;
  ASSERT_EQ(bounded.errors.size(), limits.max_errors);
  EXPECT_EQ(bounded.errors.back().message, "… and 199950 more errors");
  EXPECT_EQ(bounded.errors.back().subsystem_id, hi::subsystem::kManipulationFunction);
  EXPECT_LE(bounded.errors[0].message.size(), limits.max_message_bytes);
  EXPECT_TRUE(bounded.errors[0].message.ends_with(" more bytes)")) << bounded.errors[0].message.substr(2000);
  EXPECT_LE(bounded.errors[1].message.size(), limits.max_message_bytes);
  EXPECT_TRUE(ValidUtf8(bounded.errors[1].message)) << "cut at a character boundary";
  EXPECT_EQ(bounded.errors[2].message, "bad byte \xEF\xBF\xBD here");
  EXPECT_EQ(bounded.errors[3], huge.errors[3]);
  EXPECT_LT(hi::ToJson(bounded).size(), 200u * 1024u);
  EXPECT_EQ(BoundResult(bounded), bounded) << "bounding twice changes nothing";
  const hi::WorkResult small{1, false, 0.1, {{2, "no workpiece found"}}};
  EXPECT_EQ(BoundResult(small), small);

  // An oversized record already in a journal is bounded when replayed.
  TempDir dir;
  const std::string path = dir.file("journal");
  {
    std::ofstream out(path);
    hi::WorkResult big = huge;
    big.errors.resize(10000);
    big.errors[0].message = "x";
    big.errors[1].message = "y";
    big.errors[2].message = "z";
    out << "H 0123456789abcdef\nR 1 " << hi::ToJson(big) << "\n";
  }
  ResultJournal journal;
  std::string why;
  ASSERT_TRUE(journal.Open(path, &why)) << why;
  ASSERT_EQ(journal.Unacknowledged().size(), 1u);
  EXPECT_EQ(journal.Unacknowledged()[0].result.errors.size(), limits.max_errors);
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
