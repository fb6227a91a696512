// Executing a planned motion on the arm: the cycle-synchronous 1 kHz loop of the function
//   AwaitNextCycle → Read → ArmController::Tick (speed override by area category, computed torque) →
//   CommandTorque
// until the arm has arrived and settled, the hardware stops, the controller faults, or the caller cancels.
//
// Surrounding recognition results arrive on the subsystem's thread (or inside AwaitNextCycle in the
// simulator); SurroundingLatch keeps the latest one for the loop without locks on the loop's side, and the
// loop hands it to the controller every tick (the controller's liveness watchdog turns silence into danger).
#pragma once

#include <Eigen/Core>
#include <array>
#include <atomic>
#include <functional>
#include <string>

#include "hcm/control/arm_controller.hpp"
#include "hcm/control/joint_trajectory.hpp"
#include "hcm/interface/clock.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/data.hpp"

namespace hcm::manipulation {

// The riskiest intruded category of the latest surrounding message (safe when nothing is intruded), with
// the time it arrived. Liveness is judged on the function's clock at arrival: the sender's stamp is on the
// sender's clock, which may be minutes off (another process, started at another time), so it only orders
// messages. Rules (spec §2.4.2: "every message carries at least one category" to show the subsystem is
// alive):
// - a message without any IntrusionInfo is invalid: it is dropped (counted in rejected()) and does not count
//   as a sign of life;
// - a message whose sender stamp is older than the last accepted one is out of order and dropped, unless the
//   last accepted one arrived more than restart_gap_s ago (the sender restarted with a new clock: its stamps
//   begin again lower).
// OnResult from one thread at a time (the stream's); Latest from the control loop; lock-free.
class SurroundingLatch {
 public:
  explicit SurroundingLatch(double restart_gap_s = 0.5) : restart_gap_s_(restart_gap_s) {}
  // Returns whether the message was accepted.
  bool OnResult(const interface::SurroundingRecognitionResult& result, double sender_stamp_s,
                double arrival_s);
  // The latest accepted message's category and arrival time (function's clock). False before the first.
  bool Latest(interface::AreaCategory* category, double* arrival_s) const;
  std::uint64_t messages() const { return sequence_.load(std::memory_order_acquire); }
  std::uint64_t rejected() const { return rejected_.load(std::memory_order_acquire); }

 private:
  const double restart_gap_s_;
  std::atomic<std::uint64_t> packed_{0};  // category (2 bits) | arrival in µs (62 bits)
  std::atomic<std::uint64_t> sequence_{0};
  std::atomic<std::uint64_t> rejected_{0};
  double last_sender_stamp_ = 0.0;  // of the last accepted message (writer's only)
  double last_arrival_ = 0.0;
};

// Samples a planning trajectory at the control period for the follower (positions, velocities,
// accelerations; the last sample exactly at the end, at rest). Throws std::invalid_argument if dt <= 0 or
// the trajectory is empty.
control::JointTrajectory SampleForControl(const planning::Trajectory& trajectory, double dt);

enum class ExecutionStatus {
  kCompleted,          // the arm arrived at the end of the trajectory and settled within the tolerances
  kHardwareStop,       // e-stop or drive fault (the hardware status says which)
  kControlFault,       // tracking supervision latched a fault; the arm was stopped on its path
  kCancelled,          // the caller's token was cancelled; the arm was stopped on its path
  kTimeout,            // not settled within ExecutionOptions::timeout_s of moving time
  kSafetyHoldTimeout,  // held at a standstill by the area category for longer than safety_wait_timeout_s;
                       // ExecutionOutcome::hold_cause says whether by an intrusion or by silence
  kInvalidTrajectory,  // the controller refused the trajectory (message says why)
};
const char* ToString(ExecutionStatus status);

struct TickSample {
  double t = 0.0;  // s, on the caller's clock
  interface::AreaCategory category = interface::AreaCategory::kDanger;
  double k = 0.0;                      // override
  double tcp_speed = 0.0;              // measured TCP linear speed, m/s (nominal model)
  const Eigen::VectorXd* q = nullptr;  // measured joint positions this tick
};
using TickObserver = std::function<void(const TickSample&)>;

struct ExecutionOptions {
  // On the caller's clock (simulated or wall). timeout_s bounds the time the motion runs, not counting the
  // time the area category holds the arm at a standstill (override 0: a person in the danger area), which
  // safety_wait_timeout_s bounds on its own: a person may stand in the cell for minutes.
  double timeout_s = 60.0;
  double safety_wait_timeout_s = 600.0;
  double settle_position_tol = 2e-3;  // rad, |q − q_end| per joint to count as arrived
  double settle_velocity_tol = 2e-2;  // rad/s
  // false: complete as soon as the reference has reached the end and the arm is within handover_tol of it
  // (per joint), without waiting for it to settle: for a via point that the next motion continues from
  // (the controller's feedback carries the remaining tracking error into it). true: wait until settled
  // (where the gripper acts, or the arm must be still).
  bool settle = true;
  double handover_tol = 2e-2;  // rad
  const interface::CancellationToken* cancel = nullptr;
  // The category the loop reports every tick when there is no surrounding subsystem (surrounding == null):
  // the integrator's choice for a cell without area monitoring (the spec makes that subsystem optional).
  interface::AreaCategory category_without_monitor = interface::AreaCategory::kSafe;
  // The least risky category the loop reports (every tick, with or without a surrounding subsystem): e.g.
  // caution while the surrounding subsystem has not taken the function's monitoring areas.
  interface::AreaCategory category_floor = interface::AreaCategory::kSafe;
  // Stop on the path and report kCancelled as soon as this returns true (checked every tick; e.g. an
  // obstacle reported on the remaining path). May be empty.
  std::function<bool()> stop_request;
  // Finish with kCompleted as soon as this returns true while the arm is at rest (checked every tick; no
  // stop is commanded, so the area arbiter is not tripped). For holding still until an event or a deadline.
  // May be empty.
  std::function<bool()> finish_when;
};

struct ExecutionOutcome {
  ExecutionStatus status = ExecutionStatus::kInvalidTrajectory;
  std::string message;
  double duration_s = 0.0;                    // caller's clock, from start to return
  std::array<double, 4> time_per_category{};  // s spent with each effective category (safe..danger)
  long ticks = 0;
  double max_tcp_speed = 0.0;  // m/s
  // Seconds in the warning category with a measured TCP speed above its cap (beyond the transition).
  double warning_overspeed_s = 0.0;
  interface::HardwareStatus hardware = interface::HardwareStatus::kOk;
  // kSafetyHoldTimeout: what held the arm at the end of the wait.
  enum class HoldCause { kNone, kIntrusion, kSilence, kNoMonitor } hold_cause = HoldCause::kNone;
  bool ok() const { return status == ExecutionStatus::kCompleted; }
};

// Runs `trajectory` to completion. `state` must be sized to arm.dof() (reused; no allocation per tick apart
// from what `observer` does). `surrounding` may be null (no surrounding subsystem): the loop then reports
// options.category_without_monitor every tick. `data` (of the controller's model) is used for the TCP speed.
ExecutionOutcome ExecuteTrajectory(interface::ArmHardware& arm, control::ArmController& controller,
                                   const SurroundingLatch* surrounding, const interface::Clock& clock,
                                   control::JointTrajectory trajectory, interface::JointState& state,
                                   robot::RobotData& data, const ExecutionOptions& options,
                                   const TickObserver& observer = {});

}  // namespace hcm::manipulation
