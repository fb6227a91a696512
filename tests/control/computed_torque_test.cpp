// Computed-torque tracking in closed loop (RK4 plant = robot/'s ABA): exact model, model error + payload;
// the feasibility profile; the gains.
#include "hcm/control/computed_torque.hpp"

#include <gtest/gtest.h>

#include "closed_loop.hpp"
#include "hcm/control/arm_controller.hpp"

namespace hcm::control {
namespace {

using testing::MaxTrackingError;
using testing::Plant;
using testing::RobotPath;
using testing::RunClosedLoop;
using testing::TestPath;

auto AlwaysSafe() {
  return [](double) -> std::optional<AreaCategory> { return AreaCategory::kSafe; };
}

class Tracking : public ::testing::TestWithParam<std::string> {};

TEST_P(Tracking, ExactModelWithinHalfAMilliradian) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath(GetParam()));
  const auto path = TestPath(GetParam());
  ArmController controller(model, ControllerConfig{});
  Plant plant(model, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);  // first tick holds the measured position
  controller.SetTrajectory(path.Sampled());
  // Surrounding reports safe from the start: the start-up danger clears after the hold time (1 s).
  const auto log = RunClosedLoop(controller, plant, 5.0, AlwaysSafe(), 0.01, 0.001);
  EXPECT_TRUE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active()) << controller.fault().message;
  const double err = MaxTrackingError(log);
  RecordProperty("max_error_rad", std::to_string(err));
  EXPECT_LE(err, 0.5e-3);
  EXPECT_EQ(controller.output().saturation_ticks, 0);
  // Ends at the goal.
  EXPECT_LE((plant.q - path.Sampled().positions.rightCols(1)).cwiseAbs().maxCoeff(), 0.5e-3);
}

TEST_P(Tracking, MassErrorAndUnmodelledPayloadWithinTenMilliradians) {
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath(GetParam()));
  // The true arm: 20 % heavier links (masses and inertias) and a 1 kg payload the controller does not know.
  robot::Payload payload;
  payload.mass = 1.0;
  payload.com_in_tcp = Eigen::Vector3d(0.0, 0.0, 0.05);
  payload.inertia_about_com = Eigen::Vector3d(1e-3, 1e-3, 1e-3).asDiagonal();
  const robot::RobotModel truth = nominal.WithScaledInertials(1.2).WithPayload(payload);
  const auto path = TestPath(GetParam());
  ArmController controller(nominal, ControllerConfig{});
  Plant plant(truth, path.q0);
  // Let it settle at the start under the (wrong) gravity model, then move.
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  const auto log = RunClosedLoop(controller, plant, 5.0, AlwaysSafe(), 0.01, 0.001);
  EXPECT_TRUE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active()) << controller.fault().message;
  const double err = MaxTrackingError(log);
  RecordProperty("max_error_rad", std::to_string(err));
  EXPECT_LE(err, 10e-3);
  EXPECT_GT(err, 0.5e-3);  // the model error is visible (the test is not vacuous)
}

INSTANTIATE_TEST_SUITE_P(Robots, Tracking, ::testing::Values("ur5e", "panda"));

TEST(ComputedTorque, FrictionCompensationMatters) {
  // The Panda plant has the Gaz et al. friction; without compensation (and without the integral) the error
  // grows by orders of magnitude.
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  const auto path = TestPath("panda");
  double err[2];
  for (int with = 0; with < 2; ++with) {
    ControllerConfig config;
    config.torque.friction_compensation = with == 1;
    config.torque.integral_ratio = 0.0;
    ArmController controller(model, config);
    Plant plant(model, path.q0);
    controller.Tick(plant.q, plant.qd, 0.0);
    controller.SetTrajectory(path.Sampled());
    err[with] = MaxTrackingError(RunClosedLoop(controller, plant, 5.0, AlwaysSafe(), 0.01, 0.001));
  }
  RecordProperty("max_error_without", std::to_string(err[0]));
  RecordProperty("max_error_with", std::to_string(err[1]));
  EXPECT_LE(err[1], 0.5e-3);
  EXPECT_GT(err[0], 10 * err[1]);
}

TEST(ComputedTorque, GainsFromNaturalFrequencyAndDamping) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("ur5e"));
  ComputedTorqueConfig c;
  c.omega_n = 40.0;
  c.zeta = 0.9;
  ComputedTorqueController ct(model, c);
  EXPECT_DOUBLE_EQ(ct.kp(), 1600.0);
  EXPECT_DOUBLE_EQ(ct.kd(), 72.0);
  EXPECT_DOUBLE_EQ(ct.ki(), 0.3 * 64000.0);
  c.omega_n = -1.0;
  try {
    ComputedTorqueController bad(model, c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("torque.omega_n must be > 0 rad/s"), std::string::npos) << e.what();
  }
}

TEST(ComputedTorque, AtTheReferenceTheCommandIsTheInverseDynamicsOfTheReference) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  ComputedTorqueConfig c;
  c.friction_compensation = false;
  c.integral_ratio = 0.0;
  ComputedTorqueController ct(model, c);
  JointReference ref;
  ref.q = TestPath("panda").q0;
  ref.qd = Eigen::VectorXd::LinSpaced(7, -0.5, 0.5);
  ref.qdd = Eigen::VectorXd::LinSpaced(7, 1.0, -1.0);
  const Eigen::VectorXd tau = ct.Compute(ref, ref.q, ref.qd);
  robot::RobotData d(model);
  robot::Crba(model, d, ref.q);
  const Eigen::MatrixXd M = d.mass_matrix;
  const Eigen::VectorXd h = robot::NonlinearEffects(model, d, ref.q, ref.qd);
  EXPECT_LE((tau - (M * ref.qdd + h)).cwiseAbs().maxCoeff(), 1e-9);
  // Position error e on joint 2 adds M K_p e.
  Eigen::VectorXd q = ref.q;
  q[2] -= 1e-3;
  const Eigen::VectorXd tau2 = ct.Compute(ref, q, ref.qd);
  robot::Crba(model, d, q);
  const Eigen::VectorXd h2 = robot::NonlinearEffects(model, d, q, ref.qd);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(7);
  e[2] = 1e-3;
  EXPECT_LE((tau2 - (d.mass_matrix * (ref.qdd + ct.kp() * e) + h2)).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(PathSpeed, TorqueProfileMatchesTheReferenceTorqueAndCapsInfeasibleStretches) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  robot::RobotData data(model);
  ComputedTorqueConfig c;
  // A path 4x faster than the test path: needs more than the torque/velocity budget somewhere.
  const auto fast = TestPath("panda", 0.75);
  const JointTrajectory traj = fast.Sampled();
  const PathSpeedAnalysis a = AnalyzePathSpeed(model, data, traj, c, 4.0);
  ASSERT_EQ(a.infeasible_sample, -1);
  const double k_min = a.profile.k_max.minCoeff();
  EXPECT_LT(k_min, 1.0);
  EXPECT_GT(k_min, 0.1);
  // At every sample, at k = k_max and |k̇| <= 4, the reference torque is within the budget.
  for (int i = 0; i < traj.size(); i += 11) {
    const double k = std::min(1.0, a.profile.k_max[i]);
    for (double kdot : {-4.0, 0.0, 4.0}) {
      const Eigen::VectorXd qd = traj.velocities.col(i) * k;
      const Eigen::VectorXd qdd = traj.accelerations.col(i) * k * k + traj.velocities.col(i) * kdot;
      const Eigen::VectorXd tau = robot::Rnea(model, data, traj.positions.col(i), qd, qdd);
      for (int j = 0; j < 7; ++j) {
        const double budget =
            c.torque_margin * model.joints()[j].limits.effort - model.joints()[j].friction.phi1;
        EXPECT_LE(std::abs(tau[j]), budget + 1e-9) << "sample " << i << " joint " << j;
        EXPECT_LE(std::abs(qd[j]), model.joints()[j].limits.velocity + 1e-9);
      }
    }
  }
  // TCP speed per unit k = ‖J_v q'‖.
  const int i = traj.size() / 2;
  robot::ForwardKinematics(model, data, traj.positions.col(i));
  const Eigen::Vector3d v =
      robot::TcpJacobian(model, data, robot::JacobianFrame::kWorldAligned).topRows<3>() *
      traj.velocities.col(i);
  EXPECT_NEAR(a.profile.tcp_speed_per_k[i], v.norm(), 1e-12);
}

TEST(PathSpeed, StaticallyInfeasibleTrajectoryIsRejectedWithTheJoint) {
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath("ur5e"));
  robot::Payload heavy;
  heavy.mass = 40.0;  // far beyond the UR5e's 5 kg
  heavy.inertia_about_com = Eigen::Vector3d(0.1, 0.1, 0.1).asDiagonal();
  ArmController controller(nominal, ControllerConfig{});
  controller.AttachPayload(heavy);
  auto path = TestPath("ur5e");
  path.q0 << 0.0, -0.3, 0.3, -1.6, -1.5, 0.0;  // arm stretched out: large gravity torques
  controller.Tick(path.q0, Eigen::VectorXd::Zero(6), 0.0);
  try {
    controller.SetTrajectory(path.Sampled());
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("even when slowed to standstill"), std::string::npos) << what;
    EXPECT_NE(what.find("shoulder_lift_joint"), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace hcm::control
