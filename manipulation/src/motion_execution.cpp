#include "hcm/manipulation/motion_execution.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "hcm/robot/kinematics.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {
namespace {
std::string FormatSeconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}
}  // namespace

bool SurroundingLatch::OnResult(const hi::SurroundingRecognitionResult& result, double sender_stamp_s,
                                double arrival_s) {
  const bool any = sequence_.load(std::memory_order_acquire) != 0;
  const bool out_of_order =
      any && sender_stamp_s < last_sender_stamp_ && arrival_s - last_arrival_ <= restart_gap_s_;
  if (result.intrusions.empty() || out_of_order || !std::isfinite(arrival_s)) {
    rejected_.fetch_add(1, std::memory_order_acq_rel);
    return false;
  }
  hi::AreaCategory worst = hi::AreaCategory::kSafe;
  for (const auto& info : result.intrusions) {
    if (info.intruded && info.category > worst) worst = info.category;
  }
  last_sender_stamp_ = sender_stamp_s;
  last_arrival_ = arrival_s;
  const auto micros = static_cast<std::uint64_t>(std::max(0.0, arrival_s) * 1e6 + 0.5) & ((1ull << 62) - 1);
  packed_.store((micros << 2) | static_cast<std::uint64_t>(worst), std::memory_order_release);
  sequence_.fetch_add(1, std::memory_order_acq_rel);
  return true;
}

bool SurroundingLatch::Latest(hi::AreaCategory* category, double* arrival_s) const {
  if (sequence_.load(std::memory_order_acquire) == 0) return false;
  const std::uint64_t packed = packed_.load(std::memory_order_acquire);
  *category = static_cast<hi::AreaCategory>(packed & 3u);
  *arrival_s = static_cast<double>(packed >> 2) * 1e-6;
  return true;
}

control::JointTrajectory SampleForControl(const planning::Trajectory& trajectory, double dt) {
  if (!(dt > 0)) throw std::invalid_argument("SampleForControl: dt must be > 0");
  const int dof = trajectory.dof();
  if (dof < 1) throw std::invalid_argument("SampleForControl: empty trajectory");
  const double duration = trajectory.duration();
  const int n = std::max(2, static_cast<int>(std::ceil(duration / dt - 1e-9)) + 1);
  control::JointTrajectory out;
  out.dt = dt;
  out.positions.resize(dof, n);
  out.velocities.resize(dof, n);
  out.accelerations.resize(dof, n);
  Eigen::VectorXd q(dof), qd(dof), qdd(dof);
  for (int i = 0; i < n; ++i) {
    const double t = std::min(i * dt, duration);
    trajectory.Evaluate(t, &q, &qd, &qdd, nullptr);
    out.positions.col(i) = q;
    out.velocities.col(i) = qd;
    out.accelerations.col(i) = qdd;
  }
  // The trajectory ends at rest; the last sample (duration rounded up to the grid) holds the end state.
  out.velocities.col(n - 1).setZero();
  out.accelerations.col(n - 1).setZero();
  return out;
}

const char* ToString(ExecutionStatus status) {
  switch (status) {
    case ExecutionStatus::kCompleted:
      return "completed";
    case ExecutionStatus::kHardwareStop:
      return "hardware-stop";
    case ExecutionStatus::kControlFault:
      return "control-fault";
    case ExecutionStatus::kCancelled:
      return "cancelled";
    case ExecutionStatus::kTimeout:
      return "timeout";
    case ExecutionStatus::kSafetyHoldTimeout:
      return "safety-hold-timeout";
    case ExecutionStatus::kInvalidTrajectory:
      return "invalid-trajectory";
  }
  return "?";
}

ExecutionOutcome ExecuteTrajectory(hi::ArmHardware& arm, control::ArmController& controller,
                                   const SurroundingLatch* surrounding, const hi::Clock& clock,
                                   control::JointTrajectory trajectory, hi::JointState& state,
                                   robot::RobotData& data, const ExecutionOptions& options,
                                   const TickObserver& observer) {
  ExecutionOutcome outcome;
  const double start = clock.Now();
  const Eigen::VectorXd q_end = trajectory.positions.col(trajectory.size() - 1);
  try {
    controller.SetTrajectory(std::move(trajectory));
  } catch (const std::invalid_argument& e) {
    outcome.message = std::string("the controller refused the trajectory: ") + e.what();
    return outcome;
  }
  const robot::RobotModel& model = controller.model();
  const double warning_cap =
      controller.config().follower.override_map[hi::AreaCategory::kWarning].tcp_speed_cap;
  std::uint64_t seen = 0;
  bool stopping = false;  // a cancel or stop request: stop on the path, then report
  ExecutionStatus stop_status = ExecutionStatus::kCancelled;
  std::string stop_message;
  double warning_since = -1.0;
  double safety_wait_s = 0.0;  // time held at a standstill by the area category
  while (true) {
    hi::HardwareStatus status = arm.AwaitNextCycle();
    if (status == hi::HardwareStatus::kOk) status = arm.Read(state);
    const double now = clock.Now();
    if (status != hi::HardwareStatus::kOk) {
      outcome.status = ExecutionStatus::kHardwareStop;
      outcome.hardware = status;
      outcome.message = std::string("the arm reported ") + std::string(hi::ToString(status));
      break;
    }
    if (stopping) {
      // A stop on the path: the same controlled stop as a person in the danger area.
      controller.OnSurroundingReport(hi::AreaCategory::kDanger, now);
    } else if (!surrounding) {
      controller.OnSurroundingReport(std::max(options.category_without_monitor, options.category_floor), now);
    } else if (surrounding->messages() != seen) {
      hi::AreaCategory category;
      double arrival;
      // A message that arrived after the arbiter's last look (but was latched after it) is reported at the
      // arbiter's time: the arbiter's time never goes backwards.
      if (surrounding->Latest(&category, &arrival))
        controller.OnSurroundingReport(std::max(category, options.category_floor),
                                       std::min(now, std::max(arrival, controller.arbiter().last_time())));
      seen = surrounding->messages();
    }
    const control::TickOutput& out = controller.Tick(state.position, state.velocity, now);
    status = arm.CommandTorque(out.tau);
    ++outcome.ticks;
    outcome.time_per_category[static_cast<int>(out.category)] += arm.period_s();

    robot::ForwardKinematics(model, data, state.position);
    const robot::Matrix6Xd& J = robot::TcpJacobian(model, data, robot::JacobianFrame::kWorldAligned);
    const double tcp_speed = (J.topRows<3>() * state.velocity).norm();
    outcome.max_tcp_speed = std::max(outcome.max_tcp_speed, tcp_speed);
    if (out.category == hi::AreaCategory::kWarning) {
      if (warning_since < 0) warning_since = now;
      // Overspeed counts only after the override's transition into warning has had time to act.
      if (now - warning_since > 0.5 && tcp_speed > warning_cap * 1.05)
        outcome.warning_overspeed_s += arm.period_s();
    } else {
      warning_since = -1.0;
    }
    if (observer) observer({now, out.category, controller.reference().k, tcp_speed, &state.position});

    if (controller.fault().active()) {
      outcome.status = ExecutionStatus::kControlFault;
      outcome.message = "tracking fault: " + controller.fault().message;
      break;
    }
    const bool requested =
        (options.cancel && options.cancel->cancelled()) || (options.stop_request && options.stop_request());
    if (requested && !stopping) {
      stopping = true;
      stop_status = ExecutionStatus::kCancelled;
      stop_message = options.cancel && options.cancel->cancelled() ? "cancelled by the caller"
                                                                   : "stopped on the path on request";
    }
    const bool at_rest = state.velocity.cwiseAbs().maxCoeff() < options.settle_velocity_tol;
    if (stopping && at_rest && std::abs(controller.reference().k) < 1e-9) {
      outcome.status = stop_status;
      outcome.message = stop_message;
      break;
    }
    if (!stopping && at_rest && options.finish_when && options.finish_when()) {
      outcome.status = ExecutionStatus::kCompleted;
      break;
    }
    const double end_error = (state.position - q_end).cwiseAbs().maxCoeff();
    if (!stopping && controller.reference().finished &&
        (options.settle ? at_rest && end_error < options.settle_position_tol
                        : end_error < options.handover_tol)) {
      outcome.status = ExecutionStatus::kCompleted;
      break;
    }
    // Held at a standstill by the area category (not by our own stop request): waiting, not moving.
    if (!stopping && std::abs(controller.reference().k) < 1e-9 && at_rest) safety_wait_s += arm.period_s();
    if (safety_wait_s > options.safety_wait_timeout_s) {
      outcome.status = ExecutionStatus::kSafetyHoldTimeout;
      const std::string held =
          "held the arm at a standstill for more than " + FormatSeconds(options.safety_wait_timeout_s);
      if (!surrounding) {
        outcome.hold_cause = ExecutionOutcome::HoldCause::kNoMonitor;
        outcome.message = "the category configured for a cell without surrounding recognition " + held;
      } else if (controller.arbiter().silent()) {
        outcome.hold_cause = ExecutionOutcome::HoldCause::kSilence;
        const double last = controller.arbiter().last_report_time();
        outcome.message = "the surrounding recognition subsystem is silent (" +
                          (std::isfinite(last) ? "no valid message for " + FormatSeconds(now - last)
                                               : std::string("no valid message yet")) +
                          "), which " + held;
      } else {
        outcome.hold_cause = ExecutionOutcome::HoldCause::kIntrusion;
        outcome.message = "an intrusion reported by the surrounding recognition subsystem " + held;
      }
      break;
    }
    if (now - start - safety_wait_s > options.timeout_s) {
      outcome.status = ExecutionStatus::kTimeout;
      outcome.message = "the motion did not finish within " + FormatSeconds(options.timeout_s) +
                        " of motion (not counting " + FormatSeconds(safety_wait_s) +
                        " held at a standstill by the area category)";
      break;
    }
  }
  outcome.duration_s = clock.Now() - start;
  return outcome;
}

}  // namespace hcm::manipulation
