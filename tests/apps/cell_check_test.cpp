// `hcm cell check`: each broken cell of tests/data/cells/bad is rejected with exactly the problems listed
// beside it (<name>.expected: one line per problem, each a part of the "file:line: key: reason" text), and
// every shipped cell passes.
#include "hcm/apps/cell_check.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hcm::apps {
namespace {

namespace fs = std::filesystem;
const std::string kDatasets = HCM_SOURCE_DIR "/datasets";

std::vector<std::string> Lines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') out.push_back(line);
  return out;
}

TEST(CellCheck, EveryBrokenCellIsRejectedWithItsProblems) {
  int cells = 0;
  for (const auto& entry : fs::directory_iterator(HCM_SOURCE_DIR "/tests/data/cells/bad")) {
    if (entry.path().extension() != ".yaml") continue;
    ++cells;
    const CellCheckReport report = CheckCellFile(entry.path().string(), kDatasets);
    std::string all;
    for (const CellProblem& p : report.problems) all += p.ToString() + "\n";
    fs::path expected_file = entry.path();
    expected_file.replace_extension(".expected");
    const std::vector<std::string> expected = Lines(expected_file);
    ASSERT_FALSE(expected.empty()) << expected_file << " is missing";
    ASSERT_EQ(report.problems.size(), expected.size()) << entry.path().filename() << ":\n" << all;
    for (std::size_t i = 0; i < expected.size(); ++i)
      EXPECT_NE(report.problems[i].ToString().find(expected[i]), std::string::npos)
          << entry.path().filename() << " problem " << i << ":\n  got      " << report.problems[i].ToString()
          << "\n  expected " << expected[i];
  }
  EXPECT_GE(cells, 8);
}

TEST(CellCheck, EveryShippedCellPasses) {
  int cells = 0;
  for (const auto& entry : fs::directory_iterator(kDatasets + "/cells")) {
    if (entry.path().extension() != ".yaml") continue;
    ++cells;
    const CellCheckReport report = CheckCellFile(entry.path().string(), kDatasets);
    for (const CellProblem& p : report.problems) ADD_FAILURE() << p.ToString();
  }
  EXPECT_GE(cells, 1);
}

TEST(CellCheck, AMissingFileIsOneProblem) {
  const CellCheckReport report = CheckCellFile("no/such/cell.yaml", kDatasets);
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_EQ(report.problems[0].ToString(), "no/such/cell.yaml: cannot open");
}

}  // namespace
}  // namespace hcm::apps
