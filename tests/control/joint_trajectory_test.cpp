// JointTrajectory validation and its quintic Hermite interpolation (exactness, derivatives, C² continuity).
#include "hcm/control/joint_trajectory.hpp"

#include <gtest/gtest.h>

#include <string>

#include "test_trajectories.hpp"

namespace hcm::control {
namespace {

using testing::DefaultPath;

TEST(JointTrajectory, InterpolationIsExactAtSamplesAndAccurateBetween) {
  const auto path = DefaultPath(6);
  const JointTrajectory traj = path.Sampled(1e-3);
  ASSERT_TRUE(traj.IsValid(nullptr, 6));
  TrajectorySampler sampler(&traj);
  Eigen::VectorXd q(6), dq(6), ddq(6), qa, dqa, ddqa;
  double max_q = 0, max_dq = 0, max_ddq = 0;
  for (int i = 0; i < traj.size(); i += 37) {
    sampler.Sample(i * traj.dt, q, dq, ddq);
    EXPECT_LE((q - traj.positions.col(i)).cwiseAbs().maxCoeff(), 1e-13);
    EXPECT_LE((dq - traj.velocities.col(i)).cwiseAbs().maxCoeff(), 1e-10);
    EXPECT_LE((ddq - traj.accelerations.col(i)).cwiseAbs().maxCoeff(), 1e-7);
  }
  for (double s = 0.00037; s < path.duration; s += 0.0131) {
    sampler.Sample(s, q, dq, ddq);
    path.Eval(s, qa, dqa, ddqa);
    max_q = std::max(max_q, (q - qa).cwiseAbs().maxCoeff());
    max_dq = std::max(max_dq, (dq - dqa).cwiseAbs().maxCoeff());
    max_ddq = std::max(max_ddq, (ddq - ddqa).cwiseAbs().maxCoeff());
  }
  EXPECT_LE(max_q, 1e-12);
  EXPECT_LE(max_dq, 1e-9);
  EXPECT_LE(max_ddq, 1e-6);
}

TEST(JointTrajectory, DerivativesMatchFiniteDifferences) {
  const JointTrajectory traj = DefaultPath(7).Sampled(1e-3);
  TrajectorySampler sampler(&traj);
  Eigen::VectorXd q(7), dq(7), ddq(7), dddq(7), qp(7), dqp(7), ddqp(7), qm(7), dqm(7), ddqm(7);
  const double h = 1e-6;
  for (double s = 0.0123; s < traj.duration() - 0.01; s += 0.0771) {
    sampler.Sample(s, q, dq, ddq, dddq);
    sampler.Sample(s + h, qp, dqp, ddqp);
    sampler.Sample(s - h, qm, dqm, ddqm);
    const double scale_q = 1.0 + dq.cwiseAbs().maxCoeff();
    EXPECT_LE(((qp - qm) / (2 * h) - dq).cwiseAbs().maxCoeff(), 1e-6 * scale_q) << s;
    EXPECT_LE(((dqp - dqm) / (2 * h) - ddq).cwiseAbs().maxCoeff(), 1e-5 * (1.0 + ddq.cwiseAbs().maxCoeff()))
        << s;
    EXPECT_LE(((ddqp - ddqm) / (2 * h) - dddq).cwiseAbs().maxCoeff(),
              1e-3 * (1.0 + dddq.cwiseAbs().maxCoeff()))
        << s;
  }
}

TEST(JointTrajectory, C2ContinuousAcrossSamples) {
  const JointTrajectory traj = DefaultPath(3).Sampled(1e-3);
  TrajectorySampler sampler(&traj);
  Eigen::VectorXd ql(3), dql(3), ddql(3), qr(3), dqr(3), ddqr(3);
  const double eps = 1e-10;
  for (int i = 1; i < traj.size() - 1; i += 53) {
    sampler.Sample(i * traj.dt - eps, ql, dql, ddql);
    sampler.Sample(i * traj.dt + eps, qr, dqr, ddqr);
    EXPECT_LE((ql - qr).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LE((dql - dqr).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LE((ddql - ddqr).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(JointTrajectory, ClampsOutsideItsDuration) {
  const JointTrajectory traj = DefaultPath(2).Sampled(1e-3);
  TrajectorySampler sampler(&traj);
  Eigen::VectorXd q(2), dq(2), ddq(2);
  sampler.Sample(-1.0, q, dq, ddq);
  EXPECT_LE((q - traj.positions.col(0)).norm(), 1e-15);
  sampler.Sample(traj.duration() + 5.0, q, dq, ddq);
  EXPECT_LE((q - traj.positions.col(traj.size() - 1)).norm(), 1e-15);
  EXPECT_LE(dq.norm(), 1e-6);
}

TEST(JointTrajectory, ValidationMessages) {
  JointTrajectory traj = DefaultPath(3).Sampled(1e-3);
  std::string why;
  EXPECT_TRUE(traj.IsValid(&why, 3)) << why;
  EXPECT_FALSE(traj.IsValid(&why, 6));
  EXPECT_EQ(why, "trajectory has 3 joints, the robot has 6");

  JointTrajectory bad = traj;
  bad.dt = 0.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("dt must be a positive finite time step"), std::string::npos) << why;

  bad = traj;
  bad.velocities.conservativeResize(3, traj.size() - 1);
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("trajectory matrices differ in size"), std::string::npos) << why;

  bad = traj;
  bad.positions(1, 10) = std::nan("");
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("non-finite"), std::string::npos) << why;

  bad = traj;
  bad.velocities(0, traj.size() - 1) = 0.1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("trajectory must end at rest"), std::string::npos) << why;

  bad = traj;
  bad.positions.resize(3, 1);
  bad.velocities.resize(3, 1);
  bad.accelerations.resize(3, 1);
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("at least 1 joint and 2 samples"), std::string::npos) << why;
}

}  // namespace
}  // namespace hcm::control
