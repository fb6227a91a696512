#include "hcm/manipulation/motion_execution.hpp"

#include <gtest/gtest.h>

#include "hcm/hw_sim/arm_plant.hpp"
#include "hcm/hw_sim/sim_clock.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {
namespace {

const std::string kUr5e = HCM_SOURCE_DIR "/datasets/robots/ur5e_vacuum.urdf";

hi::SurroundingRecognitionResult Report(hi::AreaCategory intruded) {
  hi::SurroundingRecognitionResult r;
  for (auto c : {hi::AreaCategory::kCaution, hi::AreaCategory::kWarning, hi::AreaCategory::kDanger}) {
    r.intrusions.push_back({c, c <= intruded && intruded != hi::AreaCategory::kSafe});
  }
  return r;
}

TEST(SurroundingLatch, KeepsTheRiskiestIntrudedCategoryOfTheLatestMessage) {
  SurroundingLatch latch;
  hi::AreaCategory c;
  double arrival;
  EXPECT_FALSE(latch.Latest(&c, &arrival));
  EXPECT_TRUE(latch.OnResult(Report(hi::AreaCategory::kWarning), 1.25, 1.25));
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_EQ(c, hi::AreaCategory::kWarning);
  EXPECT_DOUBLE_EQ(arrival, 1.25);
  latch.OnResult({{{hi::AreaCategory::kSafe, false}}}, 1.5, 1.5);
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_EQ(c, hi::AreaCategory::kSafe);
  EXPECT_EQ(latch.messages(), 2u);
}

// Spec §2.4.2 SurroundingRecognitionResult: "every message carries at least one category" to show the
// subsystem is alive. An empty message is no sign of life: it is dropped, and the last valid one's arrival
// stays the latest.
TEST(SurroundingLatch, SurroundingRecognitionResult_EmptyMessageIsNotASignOfLife) {
  SurroundingLatch latch;
  hi::AreaCategory c;
  double arrival;
  EXPECT_FALSE(latch.OnResult({}, 1.0, 1.0));
  EXPECT_FALSE(latch.Latest(&c, &arrival));
  EXPECT_TRUE(latch.OnResult(Report(hi::AreaCategory::kSafe), 2.0, 2.0));
  EXPECT_FALSE(latch.OnResult({}, 3.0, 3.0));
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_DOUBLE_EQ(arrival, 2.0);
  EXPECT_EQ(latch.messages(), 1u);
  EXPECT_EQ(latch.rejected(), 2u);
}

// Liveness on the function's clock: the sender's stamps (minutes off: another process) only order the
// messages; an older stamp is dropped unless the stream was silent (the sender restarted).
TEST(SurroundingLatch, SurroundingRecognitionResult_LivenessOnTheFunctionsClockStampsOnlyOrder) {
  SurroundingLatch latch(0.1);
  hi::AreaCategory c;
  double arrival;
  EXPECT_TRUE(latch.OnResult(Report(hi::AreaCategory::kSafe), 500.0, 1.0));
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_DOUBLE_EQ(arrival, 1.0);
  EXPECT_FALSE(latch.OnResult(Report(hi::AreaCategory::kDanger), 499.9, 1.05));  // out of order
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_EQ(c, hi::AreaCategory::kSafe);
  EXPECT_TRUE(latch.OnResult(Report(hi::AreaCategory::kWarning), 3.0, 2.0));  // restarted after silence
  ASSERT_TRUE(latch.Latest(&c, &arrival));
  EXPECT_EQ(c, hi::AreaCategory::kWarning);
  EXPECT_DOUBLE_EQ(arrival, 2.0);
}

planning::KinematicLimits Limits(const robot::RobotModel& model) {
  const int n = model.dof();
  return planning::LimitsFromModel(model, Eigen::VectorXd::Constant(n, 3.0),
                                   Eigen::VectorXd::Constant(n, 30.0));
}

TEST(SampleForControl, SamplesTheTrajectoryOnTheControlGrid) {
  const robot::RobotModel model = robot::RobotModel::FromUrdfFile(kUr5e);
  Eigen::VectorXd a = Eigen::VectorXd::Zero(6), b = Eigen::VectorXd::Constant(6, 0.3);
  const planning::PolylineTrajectory polyline({a, b}, Limits(model));
  const control::JointTrajectory sampled = SampleForControl(polyline, 1e-3);
  std::string why;
  EXPECT_TRUE(sampled.IsValid(&why, 6)) << why;
  EXPECT_NEAR(sampled.duration(), polyline.duration(), 1e-3);
  Eigen::VectorXd q(6);
  polyline.Evaluate(0.2, &q, nullptr, nullptr, nullptr);
  EXPECT_LT((sampled.positions.col(200) - q).norm(), 1e-12);
  EXPECT_LT((sampled.positions.col(sampled.size() - 1) - b).norm(), 1e-12);
  EXPECT_THROW(SampleForControl(polyline, 0.0), std::invalid_argument);
}

struct Rig {
  robot::RobotModel model = robot::RobotModel::FromUrdfFile(kUr5e);
  hw_sim::SimClock clock;
  hw_sim::ArmPlant plant{model, {}};
  control::ArmController controller{model, {}};
  robot::RobotData data{model};
  hi::JointState state;
  Eigen::VectorXd home = (Eigen::VectorXd(6) << 0.0, -1.2, 1.4, -1.8, -1.57, 0.0).finished();

  Rig() {
    plant.SetState(home, Eigen::VectorXd::Zero(6));
    plant.SetCycleDriver([this] {
      clock.Advance(plant.period_s());
      plant.Step(clock.Now());
    });
    state.position.resize(6);
    state.velocity.resize(6);
    state.effort.resize(6);
  }
  control::JointTrajectory Motion() const {
    Eigen::VectorXd goal = home;
    goal[0] += 0.8;
    goal[1] += 0.3;
    return SampleForControl(planning::PolylineTrajectory({home, goal}, Limits(model)), 1e-3);
  }
};

TEST(ExecuteTrajectory, CompletesWithoutASurroundingSubsystem) {
  Rig rig;
  ExecutionOptions options;
  const control::JointTrajectory motion = rig.Motion();
  const double planned = motion.duration();
  const auto outcome =
      ExecuteTrajectory(rig.plant, rig.controller, nullptr, rig.clock, motion, rig.state, rig.data, options);
  ASSERT_TRUE(outcome.ok()) << outcome.message;
  // Plus the override's start from rest and settling, and, on a fresh controller, the arbiter's resume hold
  // (its history starts in danger: before any report the surroundings count as dangerous).
  const double hold = rig.controller.config().arbiter.resume_hold_time;
  EXPECT_GT(outcome.duration_s, planned);
  EXPECT_LT(outcome.duration_s, planned + hold + 0.5);
  EXPECT_NEAR(outcome.time_per_category[0] + outcome.time_per_category[3], outcome.duration_s, 2e-3);
  EXPECT_LE(outcome.time_per_category[3], hold + 2e-3);
  EXPECT_LT((rig.plant.q() - motion.positions.col(motion.size() - 1)).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(ExecuteTrajectory, DangerStopsOnThePathAndSafeResumes) {
  Rig rig;
  SurroundingLatch latch;
  ExecutionOptions options;
  double max_speed_in_danger_after_stop = 0.0;
  const auto outcome = ExecuteTrajectory(
      rig.plant, rig.controller, &latch, rig.clock, rig.Motion(), rig.state, rig.data, options,
      [&](const TickSample& s) {
        // The sensor reports every 33 ms: danger between 0.6 s and 1.6 s, safe otherwise.
        if (static_cast<long>(std::lround(s.t * 1000)) % 33 == 0) {
          latch.OnResult(Report(s.t > 0.6 && s.t < 1.6 ? hi::AreaCategory::kDanger : hi::AreaCategory::kSafe),
                         s.t, s.t);
        }
        if (s.t > 1.3 && s.t < 1.6)
          max_speed_in_danger_after_stop = std::max(max_speed_in_danger_after_stop, s.tcp_speed);
      });
  ASSERT_TRUE(outcome.ok()) << outcome.message;
  EXPECT_GT(outcome.time_per_category[3], 0.9);     // ≈ 1 s of danger
  EXPECT_LT(max_speed_in_danger_after_stop, 1e-3);  // at standstill well within the stop time
}

// A person standing in the danger area for longer than the motion timeout: the wait does not count as
// motion time; it has its own, longer bound, and running out of it says why.
TEST(ExecuteTrajectory, WaitingForAPersonDoesNotCountAsMotionTimeButIsBounded) {
  auto run = [](double danger_until, double safety_wait_timeout) {
    Rig rig;
    SurroundingLatch latch;
    ExecutionOptions options;
    options.timeout_s = 3.0;
    options.safety_wait_timeout_s = safety_wait_timeout;
    return ExecuteTrajectory(
        rig.plant, rig.controller, &latch, rig.clock, rig.Motion(), rig.state, rig.data, options,
        [&](const TickSample& s) {
          if (static_cast<long>(std::lround(s.t * 1000)) % 33 == 0)
            latch.OnResult(
                Report(s.t > 0.6 && s.t < danger_until ? hi::AreaCategory::kDanger : hi::AreaCategory::kSafe),
                s.t, s.t);
        });
  };
  const ExecutionOutcome waited = run(6.0, 600.0);
  ASSERT_TRUE(waited.ok()) << waited.message;
  EXPECT_GT(waited.duration_s, 6.0);  // longer than timeout_s: the standstill did not count
  const ExecutionOutcome gave_up = run(60.0, 2.0);
  EXPECT_EQ(gave_up.status, ExecutionStatus::kSafetyHoldTimeout);
  EXPECT_EQ(gave_up.hold_cause, ExecutionOutcome::HoldCause::kIntrusion);
  EXPECT_EQ(gave_up.message,
            "an intrusion reported by the surrounding recognition subsystem held the arm at a standstill for "
            "more than 2.0 s");
}

TEST(ExecuteTrajectory, StopRequestStopsOnThePath) {
  Rig rig;
  ExecutionOptions options;
  options.stop_request = [&] { return rig.clock.Now() > 0.5; };
  const auto outcome = ExecuteTrajectory(rig.plant, rig.controller, nullptr, rig.clock, rig.Motion(),
                                         rig.state, rig.data, options);
  EXPECT_EQ(outcome.status, ExecutionStatus::kCancelled);
  EXPECT_EQ(outcome.message, "stopped on the path on request");
  EXPECT_LT(rig.plant.qd().cwiseAbs().maxCoeff(), options.settle_velocity_tol);
}

TEST(ExecuteTrajectory, EmergencyStopEndsTheMotion) {
  Rig rig;
  ExecutionOptions options;
  bool triggered = false;
  const auto outcome = ExecuteTrajectory(rig.plant, rig.controller, nullptr, rig.clock, rig.Motion(),
                                         rig.state, rig.data, options, [&](const TickSample& s) {
                                           if (s.t > 0.4 && !triggered) {
                                             rig.plant.TriggerEStop(hw_sim::StopCategory::kCategory0);
                                             triggered = true;
                                           }
                                         });
  EXPECT_EQ(outcome.status, ExecutionStatus::kHardwareStop);
  EXPECT_EQ(outcome.hardware, hi::HardwareStatus::kEmergencyStop);
  EXPECT_EQ(outcome.message, "the arm reported emergency-stop");
}

TEST(ExecuteTrajectory, RefusedTrajectoryIsReported) {
  Rig rig;
  control::JointTrajectory far = rig.Motion();
  far.positions.colwise() += Eigen::VectorXd::Constant(6, 0.5);  // does not start where the arm is
  // The controller holds the measured position only after its first tick; give it one.
  ExecutionOptions options;
  ExecuteTrajectory(rig.plant, rig.controller, nullptr, rig.clock, rig.Motion(), rig.state, rig.data,
                    options);
  const auto outcome =
      ExecuteTrajectory(rig.plant, rig.controller, nullptr, rig.clock, far, rig.state, rig.data, options);
  EXPECT_EQ(outcome.status, ExecutionStatus::kInvalidTrajectory);
  EXPECT_NE(outcome.message.find("the controller refused the trajectory: "), std::string::npos)
      << outcome.message;
}

}  // namespace
}  // namespace hcm::manipulation
