#include "hcm/robot/ik.hpp"

#include <gtest/gtest.h>

#include <random>

#include "hcm/robot/kinematics.hpp"
#include "test_robots.hpp"

namespace hcm::robot {
namespace {

using testing::kRobots;
using testing::RandomQ;

struct RoundTrip {
  int poses = 0, solved = 0;
  double worst_position = 0.0, worst_orientation = 0.0;
};

// Checks every returned solution: within limits, and FK reproduces the target.
void Check(const RobotModel& model, RobotData& data, const Eigen::Isometry3d& target, const IkResult& result,
           RoundTrip& stats) {
  ++stats.poses;
  if (!result.ok()) return;
  ++stats.solved;
  for (const Eigen::VectorXd& q : result.solutions) {
    EXPECT_TRUE(model.WithinLimits(q, 1e-12));
    ForwardKinematics(model, data, q);
    const Vector6d e = PoseError(target, data.X_base_tcp);
    stats.worst_position = std::max(stats.worst_position, e.head<3>().norm());
    stats.worst_orientation = std::max(stats.worst_orientation, e.tail<3>().norm());
  }
}

void ExpectGood(const RoundTrip& stats) {
  EXPECT_GE(stats.solved, static_cast<int>(0.999 * stats.poses)) << stats.solved << " / " << stats.poses;
  EXPECT_LE(stats.worst_position, 1e-6);
  EXPECT_LE(stats.worst_orientation, 1e-6);
}

TEST(Ik, UrAnalyticRoundTrip10000PosesAllBranches) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "ur5e_vacuum.urdf");
  const UrAnalyticIk ik(model);
  RobotData data(model);
  std::mt19937 rng(21);
  RoundTrip stats;
  int found_original = 0, eight = 0;
  for (int k = 0; k < 10000; ++k) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    ForwardKinematics(model, data, q);
    const Eigen::Isometry3d target = data.X_base_tcp;
    const IkResult result = ik.Solve(target);
    Check(model, data, target, result, stats);
    Eigen::Matrix<double, 6, 8> all;
    if (ik.SolveAllBranches(target, all) == 8) ++eight;
    for (const Eigen::VectorXd& s : result.solutions) {
      Eigen::VectorXd d = s - q;
      for (int i = 0; i < 6; ++i) d(i) = std::remainder(d(i), 2 * M_PI);
      if (d.cwiseAbs().maxCoeff() < 1e-6) {
        ++found_original;
        break;
      }
    }
  }
  ExpectGood(stats);
  EXPECT_GE(found_original, 9990) << "the generating configuration is one of the branches";
  // Over the sampled joint box about 3/4 of the poses keep all 8 branches inside the workspace.
  EXPECT_GE(eight, 7000);
}

TEST(Ik, ScaraAnalyticRoundTrip10000Poses) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "scara_jaw.urdf");
  const ScaraAnalyticIk ik(model);
  RobotData data(model);
  std::mt19937 rng(22);
  RoundTrip stats;
  for (int k = 0; k < 10000; ++k) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    ForwardKinematics(model, data, q);
    const Eigen::Isometry3d target = data.X_base_tcp;
    Check(model, data, target, ik.Solve(target), stats);
  }
  ExpectGood(stats);
  // A tilted tool is not reachable by a SCARA.
  Eigen::Isometry3d tilted = data.X_base_tcp * Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
  const IkResult bad = ik.Solve(tilted);
  EXPECT_EQ(bad.status, IkStatus::kUnreachable);
  EXPECT_EQ(bad.message,
            "the tool axis is 5.7 deg from the SCARA's vertical; a 4-axis SCARA turns its tool about the "
            "vertical only");
}

TEST(Ik, NumericPandaRoundTrip10000Poses) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda_jaw.urdf");
  NumericIk ik(model);
  RobotData data(model);
  std::mt19937 rng(23);
  RoundTrip stats;
  Eigen::VectorXd seed(7);
  seed << 0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785;  // Franka's "ready" pose
  for (int k = 0; k < 10000; ++k) {
    const Eigen::VectorXd q = RandomQ(model, rng);
    ForwardKinematics(model, data, q);
    const Eigen::Isometry3d target = data.X_base_tcp;
    Check(model, data, target, ik.Solve(target, seed), stats);
  }
  ExpectGood(stats);
}

TEST(Ik, NumericWorksOnUrAndScaraToo) {
  for (const char* file : {"ur5e.urdf", "scara.urdf"}) {
    SCOPED_TRACE(file);
    const RobotModel model = RobotModel::FromUrdfFile(kRobots + file);
    NumericIk ik(model);
    RobotData data(model);
    std::mt19937 rng(24);
    RoundTrip stats;
    for (int k = 0; k < 2000; ++k) {
      const Eigen::VectorXd q = RandomQ(model, rng);
      ForwardKinematics(model, data, q);
      const Eigen::Isometry3d target = data.X_base_tcp;
      Check(model, data, target, ik.Solve(target, Eigen::VectorXd::Zero(model.dof())), stats);
    }
    ExpectGood(stats);
  }
}

TEST(Ik, NumericReturnsDistinctSolutionsAndChooseSolutionPicksClosest) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "ur5e.urdf");
  NumericIkOptions options;
  options.max_solutions = 4;
  options.max_seeds = 200;
  NumericIk ik(model, options);
  RobotData data(model);
  Eigen::VectorXd q(6);
  q << 0.3, -1.2, 1.4, -0.5, 1.1, 0.2;
  ForwardKinematics(model, data, q);
  const IkResult result = ik.Solve(data.X_base_tcp, Eigen::VectorXd::Zero(6));
  ASSERT_TRUE(result.ok()) << result.message;
  EXPECT_EQ(result.solutions.size(), 4u);
  for (size_t i = 0; i < result.solutions.size(); ++i) {
    for (size_t j = i + 1; j < result.solutions.size(); ++j) {
      EXPECT_GT((result.solutions[i] - result.solutions[j]).cwiseAbs().maxCoeff(), 1e-3);
    }
  }
  const UrAnalyticIk analytic(model);
  const IkResult all = analytic.Solve(data.X_base_tcp);
  const std::optional<Eigen::VectorXd> chosen =
      ChooseSolution(model, all.solutions, q + Eigen::VectorXd::Constant(6, 0.01));
  ASSERT_TRUE(chosen.has_value());
  EXPECT_LT((*chosen - q).cwiseAbs().maxCoeff(), 1e-9);
  // 2π shift: a reference near q − 2π on joint 1 gets the shifted copy (UR joint 1 spans ±2π).
  Eigen::VectorXd far = q;
  far(0) -= 2 * M_PI;
  const std::optional<Eigen::VectorXd> shifted = ChooseSolution(model, all.solutions, far);
  ASSERT_TRUE(shifted.has_value());
  EXPECT_NEAR((*shifted)(0), q(0) - 2 * M_PI, 1e-9);
}

TEST(Ik, StatusAndMessagesForBadInput) {
  const RobotModel model = RobotModel::FromUrdfFile(kRobots + "panda.urdf");
  NumericIk ik(model);
  const IkResult bad = ik.Solve(Eigen::Isometry3d::Identity(), Eigen::VectorXd::Zero(3));
  EXPECT_EQ(bad.status, IkStatus::kInvalidInput);
  EXPECT_EQ(bad.message, "seed must have 7 finite values");
  NumericIkOptions few;
  few.max_seeds = 2;
  NumericIk limited(model, few);
  const Eigen::Isometry3d far_away(Eigen::Translation3d(5.0, 0, 0));
  const IkResult unreachable = limited.Solve(far_away, Eigen::VectorXd::Zero(7));
  EXPECT_EQ(unreachable.status, IkStatus::kNoConvergence);
  EXPECT_NE(unreachable.message.find("no seed of 2 converged"), std::string::npos) << unreachable.message;
  NumericIkOptions wrong;
  wrong.max_seeds = 0;
  try {
    NumericIk invalid(model, wrong);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "NumericIkOptions: max_seeds must be >= 1");
  }
  EXPECT_THROW(UrAnalyticIk{model}, std::invalid_argument);
  EXPECT_STREQ(ToString(IkStatus::kUnreachable), "unreachable");
}

}  // namespace
}  // namespace hcm::robot
