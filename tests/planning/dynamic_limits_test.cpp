// Torque-feasible timing on the robot's own dynamics: the Panda's shoulder at Franka's acceleration and
// jerk limits needs more torque rate than its drives have; DynamicKinematicLimits and TorqueFeasibleTiming
// bring a motion within the budget, checked here by an independent dense RNEA evaluation.
#include "hcm/planning/dynamic_limits.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "hcm/planning/time_optimal.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/dynamics.hpp"

namespace hcm::planning {
namespace {

robot::RobotModel Panda() {
  return robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) + "/datasets/robots/panda_vacuum.urdf");
}

KinematicLimits ModelLimits(const robot::RobotModel& model) {
  return LimitsFromModel(model, Eigen::VectorXd::Constant(model.dof(), 3.0),
                         Eigen::VectorXd::Constant(model.dof(), 30.0));
}

// Peak |τ_j| / budget_j and |τ̇_j| / rate budget_j over a dense evaluation (0.5 ms), by RNEA.
struct Peaks {
  double torque = 0.0, rate = 0.0;
};
Peaks Evaluate(const robot::RobotModel& model, const Trajectory& t, const robot::Payload& payload,
               const TorqueBudget& budget) {
  robot::RobotData data(model);
  if (payload.mass > 0) data.AttachPayload(model, payload);
  Peaks p;
  Eigen::VectorXd q(model.dof()), qd(model.dof()), qdd(model.dof()), prev;
  const double h = 5e-4;
  for (double s = 0.0; s <= t.duration(); s += h) {
    t.Evaluate(s, &q, &qd, &qdd, nullptr);
    const Eigen::VectorXd tau = robot::Rnea(model, data, q, qd, qdd);
    for (int j = 0; j < model.dof(); ++j) {
      const robot::Joint& joint = model.joints()[j];
      const double effort = budget.effort_fraction * joint.limits.effort - std::abs(joint.friction.phi1) -
                            std::abs(joint.friction.viscous) * joint.limits.velocity;
      p.torque = std::max(p.torque, std::abs(tau[j]) / effort);
      if (prev.size())
        p.rate = std::max(p.rate,
                          std::abs(tau[j] - prev[j]) / h / (budget.rate_fraction * joint.limits.effort_rate));
    }
    prev = tau;
  }
  return p;
}

TEST(DynamicLimits, PandaJerkIsLoweredToWhatTheTorqueRateAllows) {
  const robot::RobotModel model = Panda();
  const KinematicLimits kinematic = ModelLimits(model);
  const KinematicLimits dynamic = DynamicKinematicLimits(model, {}, kinematic);
  for (int j = 0; j < model.dof(); ++j) {
    EXPECT_LE(dynamic.jerk[j], kinematic.jerk[j]);
    EXPECT_LE(dynamic.acceleration[j], kinematic.acceleration[j]);
    EXPECT_EQ(dynamic.velocity[j], kinematic.velocity[j]);
  }
  // The shoulder (joint 1): Franka's 3750 rad/s³ would take several thousand N·m/s; the drives have 1000.
  EXPECT_LT(dynamic.jerk[1], 0.2 * kinematic.jerk[1]);
}

TEST(DynamicLimits, TorqueFeasibleTimingKeepsTheBudgetWithAPayload) {
  const robot::RobotModel model = Panda();
  const KinematicLimits kinematic = ModelLimits(model);
  Eigen::VectorXd a(7), b(7);
  a << 0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785;
  b << 1.5, 0.6, 0.4, -1.2, 0.3, 1.6, 0.0;  // reaching out: the shoulder carries the arm
  auto fast = std::make_shared<TimeOptimalTrajectory>(std::vector<Eigen::VectorXd>{a, b}, kinematic);
  robot::Payload payload;
  payload.mass = 2.0;
  payload.com_in_tcp = Eigen::Vector3d(0, 0, 0.05);
  const TorqueBudget budget;
  const Peaks before = Evaluate(model, *fast, payload, budget);
  ASSERT_GT(std::max(before.torque, before.rate), 1.0) << "the test motion must exceed the budget";
  const TorqueTiming timing = TorqueFeasibleTiming(model, payload, fast, budget);
  EXPECT_EQ(timing.status, TorqueTimingStatus::kStretched);
  EXPECT_GT(timing.stretch, 1.0);
  EXPECT_NEAR(timing.trajectory->duration(), fast->duration() * timing.stretch, 1e-9);
  const Peaks after = Evaluate(model, *timing.trajectory, payload, budget);
  EXPECT_LE(after.torque, 1.0);
  EXPECT_LE(after.rate, 1.02);  // finite differences at 0.5 ms vs the check's 2 ms samples
  // Already slow enough: returned unchanged.
  const TorqueTiming again = TorqueFeasibleTiming(model, payload, timing.trajectory, budget);
  EXPECT_EQ(again.status, TorqueTimingStatus::kWithinBudget);
  EXPECT_EQ(again.trajectory, timing.trajectory);
}

TEST(DynamicLimits, AStretchedTrajectoryScalesItsDerivatives) {
  Eigen::VectorXd a = Eigen::VectorXd::Zero(2), b(2);
  b << 1.0, -0.5;
  KinematicLimits limits{Eigen::Vector2d(1, 1), Eigen::Vector2d(2, 2), Eigen::Vector2d(20, 20)};
  auto base = std::make_shared<TimeOptimalTrajectory>(std::vector<Eigen::VectorXd>{a, b}, limits);
  StretchedTrajectory slow(base, 2.0);
  EXPECT_NEAR(slow.duration(), 2.0 * base->duration(), 1e-12);
  Eigen::VectorXd q(2), qd(2), qdd(2), qddd(2), q0(2), qd0(2), qdd0(2), qddd0(2);
  base->Evaluate(0.3, &q0, &qd0, &qdd0, &qddd0);
  slow.Evaluate(0.6, &q, &qd, &qdd, &qddd);
  EXPECT_TRUE(q.isApprox(q0));
  EXPECT_TRUE(qd.isApprox(qd0 / 2));
  EXPECT_TRUE(qdd.isApprox(qdd0 / 4));
  EXPECT_TRUE(qddd.isApprox(qddd0 / 8));
  EXPECT_THROW(StretchedTrajectory(base, 0.5), std::invalid_argument);
}

TEST(DynamicLimits, HoldingMoreThanTheBudgetIsInfeasibleInWords) {
  const robot::RobotModel model = Panda();
  Eigen::VectorXd a(7);
  a << 0.0, 1.2, 0.0, -0.3, 0.0, 1.5, 0.0;  // stretched out forward
  auto still = std::make_shared<TimeOptimalTrajectory>(std::vector<Eigen::VectorXd>{a}, ModelLimits(model));
  robot::Payload heavy;
  heavy.mass = 40.0;
  const TorqueTiming timing = TorqueFeasibleTiming(model, heavy, still);
  EXPECT_EQ(timing.status, TorqueTimingStatus::kInfeasible);
  EXPECT_NE(timing.message.find("outside what the arm can carry"), std::string::npos) << timing.message;
}

}  // namespace
}  // namespace hcm::planning
