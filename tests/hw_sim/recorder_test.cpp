// Recorder: a recorded run reads back with the world's state; malformed files name the line.
#include "hcm/hw_sim/recorder.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hcm::hw_sim {
namespace {

std::string TempPath(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

TEST(Recorder, WritesAndReadsBackTheWorld) {
  const std::string path = TempPath("hcm_hw_sim_recorder_test.jsonl");
  CellConfig cell = LoadDefaultCell();
  cell.settle_with_physics = false;  // faster; the pile does not matter here
  Eigen::VectorXd q_end;
  {
    World world(cell);
    Recorder recorder(world, path, 0.01);
    world.RunFor(3.0);  // passive arm falls (brakes are not modelled for the driven state)
    q_end = world.arm().q();
    EXPECT_EQ(recorder.frames_written(), 300u);
  }
  const Recording rec = ReadRecording(path);
  EXPECT_EQ(rec.cell, "default");
  EXPECT_EQ(rec.dof, 6);
  EXPECT_NEAR(rec.period_s, 0.01, 1e-12);
  ASSERT_EQ(rec.frames.size(), 300u);
  EXPECT_NEAR(rec.frames.front().t, 0.01, 1e-12);
  EXPECT_NEAR(rec.frames.back().t, 3.0, 1e-12);
  const RecordedFrame& last = rec.frames.back();
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(last.q[i], q_end(i));
  EXPECT_EQ(last.parts.size(), 12u);
  ASSERT_EQ(last.people.size(), 1u);
  EXPECT_TRUE(last.people[0].present);  // appears at 2 s
  EXPECT_FALSE(rec.frames.front().people[0].present);
  ASSERT_TRUE(last.surrounding.has_value());
  EXPECT_EQ(last.surrounding->second.intrusions.size(), 3u);
  ASSERT_TRUE(last.ws.has_value());
  EXPECT_GT(last.ws->points, 0);
  EXPECT_EQ(last.ws->presence.size(), 1u);
  std::filesystem::remove(path);
}

TEST(Recorder, MalformedFilesNameTheLine) {
  const std::string path = TempPath("hcm_hw_sim_recorder_bad.jsonl");
  {
    std::ofstream out(path);
    out << R"({"hcm_recording": 1, "cell": "c", "dof": 2, "period": 0.01})" << '\n'
        << R"({"t": 0.0, "q": [1])" << '\n';
  }
  try {
    ReadRecording(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ":2: not JSON", 0), 0u) << e.what();
  }
  std::filesystem::remove(path);
  EXPECT_THROW(ReadRecording(TempPath("hcm_hw_sim_no_such_file.jsonl")), std::runtime_error);
}

}  // namespace
}  // namespace hcm::hw_sim
