// ArmController in closed loop: override sequence safe -> caution -> warning -> danger -> safe (path
// deviation, torque rates, speeds within the transition times, standstill within the predicted stopping
// time), a silent surrounding subsystem, and a tracking fault with a controlled stop.
#include "hcm/control/arm_controller.hpp"

#include <gtest/gtest.h>

#include "closed_loop.hpp"

namespace hcm::control {
namespace {

using testing::MaxTorqueRate;
using testing::Plant;
using testing::RobotPath;
using testing::RunClosedLoop;
using testing::TestPath;
using testing::TickRecord;

class OverrideSequence : public ::testing::TestWithParam<std::string> {};

TEST_P(OverrideSequence, StaysOnThePathWithinLimitsAndTimes) {
  const std::string name = GetParam();
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath(name));
  const auto path = TestPath(name, 6.0);
  const ControllerConfig config;
  ArmController controller(model, config);
  Plant plant(model, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());

  // Reported categories: safe until 2.0 s (motion starts at 1.0 s after the start-up hold), caution 2.0-2.6,
  // warning 2.6-3.4, danger 3.4-4.0, then safe (resumes 1 s after the last danger report).
  const auto schedule = [](double t) -> std::optional<AreaCategory> {
    if (t < 2.0) return AreaCategory::kSafe;
    if (t < 2.6) return AreaCategory::kCaution;
    if (t < 3.4) return AreaCategory::kWarning;
    if (t < 4.0) return AreaCategory::kDanger;
    return AreaCategory::kSafe;
  };
  // Stop prediction just before danger.
  auto log = RunClosedLoop(controller, plant, 3.399, schedule, 0.01, 0.001);
  const StopPrediction stop = controller.PredictStop();
  auto rest = RunClosedLoop(controller, plant, 8.0, schedule, 0.01, 3.4);
  log.insert(log.end(), rest.begin(), rest.end());
  EXPECT_TRUE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active()) << controller.fault().message;
  EXPECT_EQ(controller.output().saturation_ticks, 0);

  // Path deviation <= 1 mrad: the distance from the measured q to the path point q(τ) bounds it.
  double max_dev = 0.0;
  for (const TickRecord& r : log) max_dev = std::max(max_dev, (r.q - r.ref.q).cwiseAbs().maxCoeff());
  RecordProperty("max_path_deviation_rad", std::to_string(max_dev));
  EXPECT_LE(max_dev, 1e-3);

  // Torque rates within the robot's limit.
  const Eigen::VectorXd rate = MaxTorqueRate(log, config.dt);
  RecordProperty("max_torque_rate", std::to_string(rate.maxCoeff()));
  for (int j = 0; j < model.dof(); ++j) {
    EXPECT_LE(rate[j], model.joints()[j].limits.effort_rate) << "joint " << j;
  }

  // Speeds: after each change, within its transition time, the speed is under the category's limit.
  const ShaperLimits& sh = config.follower.shaper;
  auto index_at = [&](double t) { return static_cast<size_t>(std::lround((t - 0.001) / config.dt)); };
  // Caution from 2.0 s: k <= 0.5 after T(1 -> 0.5); actual joint speed <= 0.5 |q'| (+ tracking).
  const double t_caution = 2.0 + TransitionTime(1.0, 0.5, sh);
  for (size_t i = index_at(t_caution) + 1; i < index_at(2.6); ++i) {
    EXPECT_LE(log[i].ref.k, 0.5 + 1e-12) << log[i].t;
    const double limit = 0.5 * log[i].ref.dq_ds.cwiseAbs().maxCoeff();
    EXPECT_LE(log[i].qd.cwiseAbs().maxCoeff(), limit + 2e-3) << log[i].t;
  }
  // Warning from 2.6 s: k <= 0.25 and TCP <= 0.25 m/s after T(0.5 -> 0.25).
  const double t_warning = 2.6 + TransitionTime(0.5, 0.25, sh);
  double max_tcp = 0.0;
  for (size_t i = index_at(t_warning) + 1; i < index_at(3.4); ++i) {
    EXPECT_LE(log[i].ref.k, 0.25 + 1e-12) << log[i].t;
    max_tcp = std::max(max_tcp, log[i].tcp_speed);
  }
  RecordProperty("max_tcp_speed_warning", std::to_string(max_tcp));
  EXPECT_LE(max_tcp, 0.25);
  // Danger from 3.4 s: standstill of the reference within the predicted stopping time, of the arm just after.
  EXPECT_GT(stop.time, 0.0);
  EXPECT_LE(stop.time, TransitionTime(0.25, 0.0, sh) + 1e-9);
  const size_t i_stop = index_at(3.4 + stop.time) + 1;
  for (size_t i = i_stop; i < index_at(4.0); ++i) {
    EXPECT_EQ(log[i].ref.qd.norm(), 0.0) << log[i].t;
  }
  const size_t i_settled = index_at(3.4 + stop.time + 0.05);
  for (size_t i = i_settled; i < index_at(4.0); ++i) {
    EXPECT_LE(log[i].qd.cwiseAbs().maxCoeff(), 1e-3) << log[i].t;
  }
  // Distance travelled after the danger report matches the prediction.
  const double travelled = (log[i_stop].ref.q - log[index_at(3.4)].ref.q).norm();
  EXPECT_LE(travelled, stop.joint_distance + 1e-9);
  EXPECT_GE(travelled, 0.9 * stop.joint_distance);
  EXPECT_GT(stop.tcp_distance, 0.0);
  EXPECT_LE(stop.tcp_distance, 0.25 * stop.time);  // at most the warning speed for the stopping time
  // The arm's own TCP path length from the danger report to standstill matches the predicted TCP distance.
  double tcp_travel = 0.0;
  for (size_t i = index_at(3.4); i < i_settled; ++i) tcp_travel += log[i].tcp_speed * config.dt;
  RecordProperty("tcp_stop_distance_predicted", std::to_string(stop.tcp_distance));
  RecordProperty("tcp_stop_distance_actual", std::to_string(tcp_travel));
  EXPECT_NEAR(tcp_travel, stop.tcp_distance, 0.03 * stop.tcp_distance + 2e-4);
  // Resumes after the hold time (last danger report at 3.99 s -> safe from 4.99 s).
  EXPECT_EQ(log[index_at(4.95)].ref.k, 0.0);
  EXPECT_GT(log[index_at(5.2)].ref.k, 0.0);
}

TEST_P(OverrideSequence, WithModelErrorAndPayloadStaysWithinTenMilliradians) {
  const std::string name = GetParam();
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath(name));
  robot::Payload payload;
  payload.mass = 1.0;
  payload.com_in_tcp = Eigen::Vector3d(0.0, 0.0, 0.05);
  payload.inertia_about_com = Eigen::Vector3d(1e-3, 1e-3, 1e-3).asDiagonal();
  const robot::RobotModel truth = nominal.WithScaledInertials(1.2).WithPayload(payload);
  const auto path = TestPath(name, 6.0);
  const ControllerConfig config;
  ArmController controller(nominal, config);
  Plant plant(truth, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  const auto schedule = [](double t) -> std::optional<AreaCategory> {
    if (t < 2.0) return AreaCategory::kSafe;
    if (t < 2.6) return AreaCategory::kCaution;
    if (t < 3.4) return AreaCategory::kWarning;
    if (t < 4.0) return AreaCategory::kDanger;
    return AreaCategory::kSafe;
  };
  const auto log = RunClosedLoop(controller, plant, 11.0, schedule, 0.01, 0.001);
  EXPECT_TRUE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active()) << controller.fault().message;
  double max_dev = 0.0;
  for (const TickRecord& r : log) max_dev = std::max(max_dev, (r.q - r.ref.q).cwiseAbs().maxCoeff());
  RecordProperty("max_path_deviation_rad", std::to_string(max_dev));
  EXPECT_LE(max_dev, 10e-3);
  const Eigen::VectorXd rate = MaxTorqueRate(log, config.dt);
  for (int j = 0; j < nominal.dof(); ++j) EXPECT_LE(rate[j], nominal.joints()[j].limits.effort_rate) << j;
}

INSTANTIATE_TEST_SUITE_P(Robots, OverrideSequence, ::testing::Values("ur5e", "panda"));

TEST(ArmController, WarningTcpSpeedCapHoldsInClosedLoop) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("ur5e"));
  const auto path = TestPath("ur5e", 3.0);
  ControllerConfig config;
  // Make the TCP cap the binding limit of the warning category (k alone would allow more).
  config.follower.override_map[AreaCategory::kCaution].k = 0.8;
  config.follower.override_map[AreaCategory::kWarning].k = 0.8;
  ArmController controller(model, config);
  Plant plant(model, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  const auto warning = [](double) -> std::optional<AreaCategory> { return AreaCategory::kWarning; };
  const auto log = RunClosedLoop(controller, plant, 12.0, warning, 0.01, 0.001);
  EXPECT_TRUE(controller.reference().finished);
  double max_tcp = 0.0, max_tcp_at_k1 = 0.0;
  for (const TickRecord& r : log) {
    max_tcp = std::max(max_tcp, r.tcp_speed);
    if (r.ref.k > 0.0) max_tcp_at_k1 = std::max(max_tcp_at_k1, r.tcp_speed / r.ref.k);
  }
  RecordProperty("max_tcp_speed", std::to_string(max_tcp));
  EXPECT_GT(max_tcp_at_k1 * 0.8, 0.3);  // without the cap, k = 0.8 would exceed 0.25 m/s
  EXPECT_LE(max_tcp, 0.25);
  EXPECT_GT(max_tcp, 0.2);
}

TEST(ArmController, TooFastTrajectoryIsTimeScaledToStayTorqueFeasible) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  const auto fast = TestPath("panda", 0.75);  // 4x the test speed: beyond the torque and velocity limits
  const ControllerConfig config;
  ArmController controller(model, config);
  Plant plant(model, fast.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(fast.Sampled());
  const auto safe = [](double) -> std::optional<AreaCategory> { return AreaCategory::kSafe; };
  const auto log = RunClosedLoop(controller, plant, 4.0, safe, 0.01, 0.001);
  EXPECT_TRUE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active()) << controller.fault().message;
  EXPECT_EQ(controller.output().saturation_ticks, 0);
  double min_k_moving = 1.0, max_err = 0.0;
  Eigen::VectorXd max_tau = Eigen::VectorXd::Zero(7), max_qd = Eigen::VectorXd::Zero(7);
  for (const TickRecord& r : log) {
    if (r.ref.tau > 0.1 && r.ref.tau < 0.65) min_k_moving = std::min(min_k_moving, r.ref.k);
    max_err = std::max(max_err, (r.q - r.ref.q).cwiseAbs().maxCoeff());
    max_tau = max_tau.cwiseMax(r.tau.cwiseAbs());
    max_qd = max_qd.cwiseMax(r.qd.cwiseAbs());
  }
  EXPECT_LT(min_k_moving, 0.9);  // the follower slowed down along the path
  EXPECT_LE(max_err, 1e-3);      // and the arm stayed on it
  for (int j = 0; j < 7; ++j) {
    EXPECT_LE(max_tau[j], model.joints()[j].limits.effort) << j;
    EXPECT_LE(max_qd[j], model.joints()[j].limits.velocity) << j;
  }
  const Eigen::VectorXd torque_rate = MaxTorqueRate(log, config.dt);
  for (int j = 0; j < 7; ++j) EXPECT_LE(torque_rate[j], model.joints()[j].limits.effort_rate) << j;
}

TEST(ArmController, SilentSurroundingSubsystemStopsTheArm) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  const auto path = TestPath("panda", 6.0);
  const ControllerConfig config;
  ArmController controller(model, config);
  Plant plant(model, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  // Reports until 2.5 s, then nothing.
  const auto schedule = [](double t) -> std::optional<AreaCategory> {
    if (t < 2.5) return AreaCategory::kSafe;
    return std::nullopt;
  };
  auto log = RunClosedLoop(controller, plant, 2.5, schedule, 0.01, 0.001);
  ASSERT_NEAR(controller.reference().k, 1.0, 1e-12);
  const StopPrediction stop = controller.PredictStop();
  auto rest = RunClosedLoop(controller, plant, 3.0, schedule, 0.01, 2.501);
  // Last report at 2.49 s: silent from 2.59 s on (timeout 0.1 s), standstill of the reference within the
  // predicted stopping time after that.
  const double t_silent = 2.49 + config.arbiter.liveness_timeout;
  for (const TickRecord& r : rest) {
    if (r.t > t_silent + 1e-3) {
      EXPECT_EQ(r.category, AreaCategory::kDanger) << r.t;
    }
    if (r.t > t_silent + stop.time + 2e-3) {
      EXPECT_EQ(r.ref.qd.norm(), 0.0) << r.t;
    }
    if (r.t > t_silent + stop.time + 0.05) {
      EXPECT_LE(r.qd.cwiseAbs().maxCoeff(), 1e-3) << r.t;
    }
    EXPECT_LE((r.q - r.ref.q).cwiseAbs().maxCoeff(), 1e-3);
  }
  EXPECT_TRUE(controller.output().surrounding_silent);
  EXPECT_FALSE(controller.reference().finished);
  EXPECT_FALSE(controller.fault().active());  // silence is danger, not a fault
}

TEST(ArmController, TrackingErrorRaisesAFaultAndStopsOnThePath) {
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath("ur5e"));
  const auto path = TestPath("ur5e", 6.0);
  ControllerConfig config;
  config.supervision.position_error_limit = 0.02;
  ArmController controller(nominal, config);
  // The true arm is 3x heavier than the model: gravity error pushes the tracking error over 20 mrad.
  const robot::RobotModel truth = nominal.WithScaledInertials(3.0);
  Plant plant(truth, path.q0);
  controller.Tick(plant.q, plant.qd, 0.0);
  controller.SetTrajectory(path.Sampled());
  const auto safe = [](double) -> std::optional<AreaCategory> { return AreaCategory::kSafe; };
  const auto log = RunClosedLoop(controller, plant, 4.0, safe, 0.01, 0.001);
  const Fault& f = controller.fault();
  ASSERT_TRUE(f.active());
  EXPECT_EQ(f.code, FaultCode::kPositionTracking);
  EXPECT_EQ(ToString(f.code), "position_tracking");
  EXPECT_GE(f.joint, 0);
  EXPECT_GT(f.value, 0.02);
  EXPECT_EQ(f.limit, 0.02);
  EXPECT_NE(f.message.find("position tracking error on joint " + std::to_string(f.joint)), std::string::npos)
      << f.message;
  EXPECT_NE(f.message.find("exceeds the limit 0.02 rad"), std::string::npos) << f.message;
  EXPECT_NE(f.message.find("controlled stop on the path"), std::string::npos) << f.message;
  // Controlled stop at the stop limits, within TransitionTime(k, 0) of the fault.
  EXPECT_TRUE(controller.follower().stop_commanded());
  EXPECT_EQ(controller.reference().k, 0.0);
  EXPECT_FALSE(controller.reference().finished);
  for (const TickRecord& r : log) {
    if (r.t > f.time + TransitionTime(1.0, 0.0, config.follower.stop_shaper) + 2e-3) {
      EXPECT_EQ(r.ref.k, 0.0) << r.t;
    }
  }
  // ClearFault works at standstill and motion resumes.
  EXPECT_TRUE(controller.ClearFault());
  EXPECT_FALSE(controller.fault().active());
}

TEST(ArmController, PersistentTorqueSaturationIsAFault) {
  const robot::RobotModel nominal = robot::RobotModel::FromUrdfFile(RobotPath("ur5e"));
  robot::Payload heavy;  // 25 kg the controller does not know about: more than the shoulder can hold
  heavy.mass = 25.0;
  heavy.inertia_about_com = Eigen::Vector3d(0.05, 0.05, 0.05).asDiagonal();
  const robot::RobotModel truth = nominal.WithPayload(heavy);
  ControllerConfig config;
  config.supervision.position_error_limit = 3.0;  // let saturation, not tracking, trip first
  config.supervision.velocity_error_limit = 30.0;
  ArmController controller(nominal, config);
  auto path = TestPath("ur5e");
  path.q0 << 0.0, -0.3, 0.3, -1.6, -1.5, 0.0;  // stretched out
  Plant plant(truth, path.q0);
  const auto safe = [](double) -> std::optional<AreaCategory> { return AreaCategory::kSafe; };
  const auto log = RunClosedLoop(controller, plant, 0.5, safe, 0.01, 0.0);
  const Fault& f = controller.fault();
  ASSERT_EQ(f.code, FaultCode::kTorqueSaturation) << f.message;
  EXPECT_EQ(ToString(f.code), "torque_saturation");
  EXPECT_NE(f.message.find("beyond its effort limit 150 N*m"), std::string::npos) << f.message;
  EXPECT_GT(controller.output().saturation_ticks, 20);
  for (const TickRecord& r : log) {
    for (int j = 0; j < 6; ++j) EXPECT_LE(std::abs(r.tau[j]), nominal.joints()[j].limits.effort);
  }
}

TEST(ArmController, NonFiniteMeasurementIsABadMeasurementFault) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  ArmController controller(model, ControllerConfig{});
  Eigen::VectorXd q = TestPath("panda").q0, qd = Eigen::VectorXd::Zero(7);
  controller.Tick(q, qd, 0.0);
  qd[3] = std::numeric_limits<double>::quiet_NaN();
  const TickOutput& out = controller.Tick(q, qd, 0.001);
  EXPECT_EQ(controller.fault().code, FaultCode::kBadMeasurement);
  EXPECT_NE(controller.fault().message.find("bad joint measurement (joint 3"), std::string::npos)
      << controller.fault().message;
  EXPECT_TRUE(out.tau.allFinite());
}

TEST(ArmController, InvalidConfigIsRejectedWithTheReason) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(RobotPath("panda"));
  ControllerConfig config;
  config.arbiter.liveness_timeout = 0.0;
  try {
    ArmController c(model, config);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(
        std::string(e.what()).find("ArmController: invalid config: arbiter liveness_timeout must be > 0 s"),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hcm::control

namespace hcm::control {
namespace {

// Fault thresholds from each robot's own limits and inertias: the UR5e keeps the defaults it was tuned for,
// the Panda's slower joints get tighter velocity limits, the SCARA's prismatic quill a limit in metres and
// its light tool-yaw joint room for its unmodelled friction (and an integral that can hold it).
TEST(ControllerConfigForRobot, ThresholdsFollowTheRobotsLimits) {
  const ControllerConfig ur =
      ControllerConfigForRobot(robot::RobotModel::FromUrdfFile(testing::RobotPath("ur5e")));
  ASSERT_EQ(ur.supervision.velocity_error_limits.size(), 6);
  for (int j = 0; j < 6; ++j) {
    EXPECT_NEAR(ur.supervision.velocity_error_limits[j], 0.5, 1e-3);
    EXPECT_NEAR(ur.supervision.position_error_limits[j], 0.05, 1e-12);
  }
  EXPECT_NEAR(ur.torque.integral_accel_limit, 25.5, 0.5);  // its 55 g m² wrist against 0.7 N*m
  const ControllerConfig panda =
      ControllerConfigForRobot(robot::RobotModel::FromUrdfFile(testing::RobotPath("panda")));
  EXPECT_NEAR(panda.supervision.velocity_error_limits[1], 0.5 * 2.175 / M_PI, 1e-9);
  const ControllerConfig scara =
      ControllerConfigForRobot(robot::RobotModel::FromUrdfFile(testing::RobotPath("scara_vacuum")));
  EXPECT_NEAR(scara.supervision.position_error_limits[2], 0.0135, 1e-3);  // m, the quill (7.5 N unmodelled)
  EXPECT_GT(scara.supervision.position_error_limits[3], 0.1);             // the 5 g m² tool-yaw joint
  EXPECT_GT(scara.torque.integral_accel_limit, 100.0);
  std::string why;
  EXPECT_TRUE(scara.IsValid(&why)) << why;
}

}  // namespace
}  // namespace hcm::control
