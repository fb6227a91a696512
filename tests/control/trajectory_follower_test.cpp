// Trajectory follower: reference on the path with exact derivatives, stop on the path and resume, stop
// prediction, TCP cap and feasibility profile, continuity checks on new trajectories.
#include "hcm/control/trajectory_follower.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "test_trajectories.hpp"

namespace hcm::control {
namespace {

using testing::DefaultPath;
constexpr double kDt = 1e-3;

struct Log {
  std::vector<Eigen::VectorXd> q, qd, qdd;
  std::vector<double> k, tau;
};

void Record(const JointReference& r, Log& log) {
  log.q.push_back(r.q);
  log.qd.push_back(r.qd);
  log.qdd.push_back(r.qdd);
  log.k.push_back(r.k);
  log.tau.push_back(r.tau);
}

TEST(TrajectoryFollower, ReferenceDerivativesMatchFiniteDifferencesThroughOverrideChanges) {
  const auto path = DefaultPath(6, 3.0);
  TrajectoryFollower f(FollowerConfig{}, 6);
  f.SetTrajectory(path.Sampled());
  Log log;
  for (int i = 0; i < 6000; ++i) {
    AreaCategory c = AreaCategory::kSafe;
    if (i > 700 && i < 1200) c = AreaCategory::kCaution;
    if (i >= 1200 && i < 1500) c = AreaCategory::kDanger;
    if (i >= 1500 && i < 2500) c = AreaCategory::kWarning;
    Record(f.Step(c, kDt), log);
  }
  EXPECT_TRUE(f.reference().finished);
  double max_vel_err = 0, max_acc_err = 0;
  for (size_t i = 1; i + 1 < log.q.size(); ++i) {
    const Eigen::VectorXd v_fd = (log.q[i + 1] - log.q[i - 1]) / (2 * kDt);
    const Eigen::VectorXd a_fd = (log.qd[i + 1] - log.qd[i - 1]) / (2 * kDt);
    max_vel_err = std::max(max_vel_err, (v_fd - log.qd[i]).cwiseAbs().maxCoeff());
    max_acc_err = std::max(max_acc_err, (a_fd - log.qdd[i]).cwiseAbs().maxCoeff());
  }
  // Central differences at 1 ms: O(dt²) errors only (k̈ jumps make q̈_d's FD error O(k̈ dt) at a few ticks).
  EXPECT_LE(max_vel_err, 1e-5);
  EXPECT_LE(max_acc_err, 2e-2);
  // On the path: q_d = q(τ) exactly, whatever k did.
  Eigen::VectorXd qa, dqa, ddqa;
  for (size_t i = 0; i < log.q.size(); i += 97) {
    path.Eval(log.tau[i], qa, dqa, ddqa);
    EXPECT_LE((log.q[i] - qa).cwiseAbs().maxCoeff(), 1e-11);
  }
}

TEST(TrajectoryFollower, StopsOnThePathWithinThePredictionAndResumes) {
  const auto path = DefaultPath(7, 4.0);
  TrajectoryFollower f(FollowerConfig{}, 7);
  f.SetTrajectory(path.Sampled());
  for (int i = 0; i < 1000; ++i) f.Step(AreaCategory::kSafe, kDt);
  ASSERT_NEAR(f.reference().k, 1.0, 1e-12);
  const StopPrediction p = f.PredictStop();
  EXPECT_NEAR(p.time, 0.45, 1e-12);  // TransitionTime(1, 0) with the default limits
  EXPECT_NEAR(p.time, f.WorstCaseStopTime(), 1e-12);
  EXPECT_TRUE(std::isnan(p.tcp_distance));  // no TCP profile given
  const Eigen::VectorXd q_start = f.reference().q;
  const double tau_start = f.reference().tau;
  int ticks = 0;
  while (f.reference().qd.cwiseAbs().maxCoeff() > 0.0 && ticks < 2000) {
    f.Step(AreaCategory::kDanger, kDt);
    ++ticks;
  }
  EXPECT_LE(ticks * kDt, p.time + kDt);
  EXPECT_GE(ticks * kDt, p.time - kDt);
  EXPECT_NEAR(f.reference().tau - tau_start, p.path_time, 1e-9);
  // Distances: the path length travelled agrees with the prediction (chord vs arc at 1 ms: tiny).
  const double travel = (f.reference().q - q_start).cwiseAbs().maxCoeff();
  EXPECT_LE(travel, p.max_joint_travel + 1e-9);
  EXPECT_GE(p.joint_distance, (f.reference().q - q_start).norm() - 1e-9);
  EXPECT_LE(p.joint_distance, (f.reference().q - q_start).norm() * 1.05);
  // Stays still while danger lasts.
  const Eigen::VectorXd q_stop = f.reference().q;
  for (int i = 0; i < 500; ++i) f.Step(AreaCategory::kDanger, kDt);
  EXPECT_EQ((f.reference().q - q_stop).norm(), 0.0);
  EXPECT_EQ(f.reference().qdd.norm(), 0.0);
  // Resumes and completes the path.
  for (int i = 0; i < 5000 && !f.reference().finished; ++i) f.Step(AreaCategory::kSafe, kDt);
  EXPECT_TRUE(f.reference().finished);
  EXPECT_LE((f.reference().q - path.Sampled().positions.rightCols(1)).norm(), 1e-12);
}

TEST(TrajectoryFollower, CategorySpeedsReachedWithinTheTransitionTime) {
  const auto path = DefaultPath(6, 10.0);
  FollowerConfig config;
  TrajectoryFollower f(config, 6);
  f.SetTrajectory(path.Sampled());
  for (int i = 0; i < 600; ++i) f.Step(AreaCategory::kSafe, kDt);
  const std::vector<std::pair<AreaCategory, double>> seq = {
      {AreaCategory::kCaution, 0.5}, {AreaCategory::kWarning, 0.25}, {AreaCategory::kDanger, 0.0}};
  double k_prev = 1.0;
  for (const auto& [cat, k_goal] : seq) {
    const double T = TransitionTime(k_prev, k_goal, config.shaper);
    const int n = static_cast<int>(std::ceil(T / kDt));
    for (int i = 0; i < n; ++i) f.Step(cat, kDt);
    EXPECT_NEAR(f.reference().k, k_goal, 1e-12) << static_cast<int>(cat);
    for (int i = 0; i < 300; ++i) f.Step(cat, kDt);
    k_prev = k_goal;
  }
}

TEST(TrajectoryFollower, MaxOverrideCapsEveryCategoryAndIsValidated) {
  const auto path = DefaultPath(6, 10.0);
  FollowerConfig config;
  TrajectoryFollower f(config, 6);
  f.SetMaxOverride(0.4);
  f.SetTrajectory(path.Sampled());
  double k_max = 0.0;
  for (int i = 0; i < 1500; ++i) k_max = std::max(k_max, f.Step(AreaCategory::kSafe, kDt).k);
  EXPECT_NEAR(k_max, 0.4, 1e-12);  // reached, never exceeded
  for (int i = 0; i < 1500; ++i) f.Step(AreaCategory::kWarning, kDt);
  EXPECT_NEAR(f.reference().k, 0.25, 1e-12);  // a lower category override still wins
  try {
    f.SetMaxOverride(1.5);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "TrajectoryFollower::SetMaxOverride: k_max must be in (0, 1], got 1.500000");
  }
  EXPECT_THROW(f.SetMaxOverride(0.0), std::invalid_argument);
  EXPECT_DOUBLE_EQ(f.max_override(), 0.4);
}

TEST(TrajectoryFollower, TcpCapAndFeasibleOverrideProfileAreLookedAhead) {
  const auto path = DefaultPath(3, 4.0);
  const JointTrajectory traj = path.Sampled();
  // A fake kinematic model: TCP speed = 4 m/rad · ‖q'‖.
  PathSpeedProfile profile;
  profile.tcp_speed_per_k = 4.0 * traj.velocities.colwise().norm().transpose();
  profile.k_max = Eigen::VectorXd::Constant(traj.size(), 1.0);
  profile.k_max.segment(2500, 300).setConstant(0.4);  // a stretch where the path is only feasible at k <= 0.4
  FollowerConfig config;
  TrajectoryFollower f(config, 3);
  f.SetTrajectory(traj, profile);
  double max_tcp_warning = 0.0, max_k_in_stretch = 0.0;
  for (int i = 0; i < 20000 && !f.reference().finished; ++i) {
    const double tau = f.reference().tau;
    const AreaCategory c =
        tau < 1.2 ? AreaCategory::kSafe : (tau < 2.0 ? AreaCategory::kWarning : AreaCategory::kSafe);
    const JointReference& r = f.Step(c, kDt);
    const double tcp = 4.0 * r.qd.norm();
    if (c == AreaCategory::kWarning && r.tau > 1.2 + 0.4) max_tcp_warning = std::max(max_tcp_warning, tcp);
    if (r.tau >= 2.5 && r.tau <= 2.8) max_k_in_stretch = std::max(max_k_in_stretch, r.k);
  }
  EXPECT_TRUE(f.reference().finished);
  EXPECT_GT(max_tcp_warning, 0.2);  // the cap is what limited, not k = 0.25 alone
  EXPECT_LE(max_tcp_warning, 0.25 * config.tcp_cap_margin + 1e-3);
  EXPECT_LE(max_k_in_stretch, 0.4 + 1e-12);
  EXPECT_GT(max_k_in_stretch, 0.39);
  const StopPrediction p = f.PredictStop();
  EXPECT_EQ(p.tcp_distance, 0.0);  // finished: nothing left to travel
}

TEST(TrajectoryFollower, ControlledStopUsesTheStopLimits) {
  FollowerConfig config;
  TrajectoryFollower f(config, 2);
  f.SetTrajectory(DefaultPath(2, 5.0).Sampled());
  for (int i = 0; i < 1000; ++i) f.Step(AreaCategory::kSafe, kDt);
  f.CommandStop();
  const StopPrediction p = f.PredictStop();
  EXPECT_NEAR(p.time, TransitionTime(1.0, 0.0, config.stop_shaper), 1e-12);
  int ticks = 0;
  while (f.reference().k > 0.0) {
    f.Step(AreaCategory::kSafe, kDt);  // the latch wins over a safe category
    ++ticks;
  }
  EXPECT_NEAR(ticks * kDt, p.time, kDt);
  for (int i = 0; i < 100; ++i) f.Step(AreaCategory::kSafe, kDt);
  EXPECT_EQ(f.reference().k, 0.0);
  f.ClearStop();
  for (int i = 0; i < 100; ++i) f.Step(AreaCategory::kSafe, kDt);
  EXPECT_GT(f.reference().k, 0.0);
}

TEST(TrajectoryFollower, HoldsAndRejectsDiscontinuousTrajectories) {
  TrajectoryFollower f(FollowerConfig{}, 3);
  const auto path = DefaultPath(3);
  f.Hold(path.q0 + Eigen::VectorXd::Constant(3, 0.01));
  for (int i = 0; i < 10; ++i) f.Step(AreaCategory::kSafe, kDt);
  EXPECT_FALSE(f.has_trajectory());
  EXPECT_EQ(f.reference().qd.norm(), 0.0);
  try {
    f.SetTrajectory(path.Sampled());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(
        std::string(e.what()).find("away from the current reference, more than start_position_tolerance"),
        std::string::npos)
        << e.what();
  }
  f.Hold(path.q0);
  f.SetTrajectory(path.Sampled());
  for (int i = 0; i < 800; ++i) f.Step(AreaCategory::kSafe, kDt);
  // Moving: a trajectory that starts at rest here does not continue the motion.
  auto other = DefaultPath(3);
  other.q0 = f.reference().q;
  try {
    f.SetTrajectory(other.Sampled());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the reference is moving"), std::string::npos) << e.what();
  }
  EXPECT_THROW(f.SetTrajectory(DefaultPath(4).Sampled()), std::invalid_argument);
  PathSpeedProfile bad;
  bad.k_max = Eigen::VectorXd::Ones(5);
  try {
    f.Hold(path.q0);
    f.SetTrajectory(path.Sampled(), bad);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("k_max has 5 entries, the trajectory 2001 samples"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hcm::control
