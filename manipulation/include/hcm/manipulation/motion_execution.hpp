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

namespace hi = hcm::interface;

// The riskiest intruded category of the latest surrounding message (safe when nothing is intruded), with
// its stamp. Write from any thread, read from the control loop; lock-free.
class SurroundingLatch {
 public:
  void OnResult(const hi::SurroundingRecognitionResult& result, double stamp_s);
  // False before the first message.
  bool Latest(hi::AreaCategory* category, double* stamp_s) const;
  std::uint64_t messages() const { return sequence_.load(std::memory_order_acquire); }

 private:
  std::atomic<std::uint64_t> packed_{0};  // category (2 bits) | stamp in µs (62 bits)
  std::atomic<std::uint64_t> sequence_{0};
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
  kTimeout,            // not settled within ExecutionOptions::timeout_s of moving time, or held at a
                       // standstill by the area category for longer than safety_wait_timeout_s
  kInvalidTrajectory,  // the controller refused the trajectory (message says why)
};
const char* ToString(ExecutionStatus status);

struct TickSample {
  double t = 0.0;  // s, on the caller's clock
  hi::AreaCategory category = hi::AreaCategory::kDanger;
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
  const hi::CancellationToken* cancel = nullptr;
  // The category the loop reports every tick when there is no surrounding subsystem (surrounding == null):
  // the integrator's choice for a cell without area monitoring (the spec makes that subsystem optional).
  hi::AreaCategory category_without_monitor = hi::AreaCategory::kSafe;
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
  hi::HardwareStatus hardware = hi::HardwareStatus::kOk;
  bool ok() const { return status == ExecutionStatus::kCompleted; }
};

// Runs `trajectory` to completion. `state` must be sized to arm.dof() (reused; no allocation per tick apart
// from what `observer` does). `surrounding` may be null (no surrounding subsystem): the loop then reports
// options.category_without_monitor every tick. `data` (of the controller's model) is used for the TCP speed.
ExecutionOutcome ExecuteTrajectory(hi::ArmHardware& arm, control::ArmController& controller,
                                   const SurroundingLatch* surrounding, const hi::Clock& clock,
                                   control::JointTrajectory trajectory, hi::JointState& state,
                                   robot::RobotData& data, const ExecutionOptions& options,
                                   const TickObserver& observer = {});

}  // namespace hcm::manipulation
