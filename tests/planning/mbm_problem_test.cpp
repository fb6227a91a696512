// The MotionBenchMaker loader on a shipped request/scene pair, and its error messages.
#include "hcm/planning/mbm_problem.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hcm::planning {
namespace {

const std::string kMbm = std::string(HCM_SOURCE_DIR) + "/datasets/benchmarks/mbm";

TEST(MbmProblemTest, LoadsPandaBoxProblemOne) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  ASSERT_EQ(robot.model.dof(), 7);
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot.model);
  EXPECT_EQ(p.id, "box_panda/0001");
  Eigen::VectorXd start(7);
  start << 0, -0.785, 0, -2.356, 0, 1.571, 0.785;
  EXPECT_TRUE(p.start.isApprox(start));
  EXPECT_NEAR(p.goal[0], 0.4534448383669427, 1e-15);
  EXPECT_NEAR(p.goal[6], -0.1898611792470702, 1e-15);
  EXPECT_EQ(p.extra_joints.count("panda_finger_joint1"), 1u);
  ASSERT_GE(p.world.size(), 4);
  // Can1: cylinder [height 0.14, radius 0.03], quaternion [x y z w].
  const Primitive& can = p.world.primitives()[0];
  EXPECT_EQ(can.name, "Can1");
  EXPECT_EQ(can.type, PrimitiveType::kCylinder);
  EXPECT_DOUBLE_EQ(can.length, 0.14);
  EXPECT_DOUBLE_EQ(can.radius, 0.03);
  const Eigen::Quaterniond qc(can.X_WO.linear());
  EXPECT_NEAR(std::abs(qc.w()), 0.9972531602635496, 1e-9);
  EXPECT_NEAR(std::abs(qc.z()), 0.07406844364750122, 1e-9);
  EXPECT_NEAR(can.X_WO.translation().x(), 0.5408380884576693, 1e-15);
  const Primitive& base = p.world.primitives()[1];
  EXPECT_EQ(base.type, PrimitiveType::kBox);
  EXPECT_TRUE(base.size.isApprox(Eigen::Vector3d(0.7, 0.7, 0.04)));
}

TEST(MbmProblemTest, Ur5UsesTheArmJointsAndOffsetRoot) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "ur5");
  ASSERT_EQ(robot.model.dof(), 6);
  EXPECT_EQ(robot.model.root_link(), "offset_link");
  const auto files = ListMbmFamily(kMbm + "/ur5/box_ur5");
  ASSERT_EQ(files.size(), 100u);
  EXPECT_EQ(files.front().id, "box_ur5/0001");
  const MbmProblem p = LoadMbmProblem(files.front().request_path, files.front().scene_path, robot.model);
  EXPECT_NEAR(p.start[0], 1.57, 1e-12);
  EXPECT_NEAR(p.goal[5], 0.1145459363691259, 1e-15);
  EXPECT_EQ(p.extra_joints.size(), 6u);
  EXPECT_EQ(ListMbmFamilies(kMbm, "ur5").size(), 4u);
}

TEST(MbmProblemTest, MissingJointIsNamed) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  const std::string dir = testing::TempDir() + "/mbm_bad";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir + "/request0001.yaml");
    f << "start_state:\n  joint_state:\n    name: [panda_joint1]\n    position: [0]\n"
         "goal_constraints:\n  - joint_constraints:\n      - joint_name: panda_joint1\n        position: 0\n";
  }
  {
    std::ofstream f(dir + "/scene0001.yaml");
    f << "world:\n  collision_objects: []\n";
  }
  try {
    LoadMbmProblem(dir + "/request0001.yaml", dir + "/scene0001.yaml", robot.model);
    FAIL() << "expected MbmError";
  } catch (const MbmError& e) {
    EXPECT_NE(std::string(e.what()).find("start_state has no position for joint 'panda_joint2'"),
              std::string::npos)
        << e.what();
  }
  try {
    LoadMbmScene(dir + "/nope.yaml");
    FAIL() << "expected MbmError";
  } catch (const MbmError& e) {
    EXPECT_NE(std::string(e.what()).find("file not found"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hcm::planning
