// Supervision of the control loop: tracking-error limits and the fault object the function reports.
#pragma once

#include <Eigen/Core>
#include <string>
#include <string_view>

namespace hcm::control {

// Why the controller stopped on its own. kNone: no fault.
enum class FaultCode {
  kNone = 0,
  kPositionTracking,  // |q_d - q| exceeded the position-error limit on some joint
  kVelocityTracking,  // |q̇_d - q̇| exceeded the velocity-error limit on some joint
  kBadMeasurement,    // a non-finite (NaN/inf) or wrongly sized joint measurement
  kTorqueSaturation,  // the computed torque stayed beyond a joint's effort limit for saturation_fault_time
};

std::string_view ToString(FaultCode code);  // "none", "position_tracking", ...

// A latched fault: what happened, where and when. `message` is human-readable and complete (names the joint,
// the value and the limit); the numeric details repeat it for programs.
struct Fault {
  FaultCode code = FaultCode::kNone;
  std::string message;
  int joint = -1;      // joint index, -1 when not joint-specific
  double value = 0.0;  // the offending value (rad, rad/s, N·m)
  double limit = 0.0;  // the limit it exceeded
  double time = 0.0;   // caller's clock (s) when raised

  bool active() const { return code != FaultCode::kNone; }
};

struct SupervisionConfig {
  // Per-joint tracking-error limits. Defaults: 50 mrad, 0.5 rad/s — an order of magnitude above the
  // expected error with a 20 % model error (≈ 10 mrad at ωn = 30 rad/s), well below a collision-size error.
  double position_error_limit = 0.05;
  double velocity_error_limit = 0.5;
  // Per-joint limits (rad or m, rad/s or m/s; size dof, each > 0) that replace the two scalars when not
  // empty: ControllerConfigForRobot (arm_controller.hpp) derives them from the robot's own joint limits.
  Eigen::VectorXd position_error_limits;
  Eigen::VectorXd velocity_error_limits;
  // The command beyond an effort limit (limited to it by the controller) for this long (s) is a fault: the
  // reference is kept feasible, so persistent saturation means the model or the plant is badly off.
  double saturation_fault_time = 0.02;

  bool IsValid(std::string* why) const;
};

// Checks each tick's tracking error; the first violation latches a fault until Clear(). The message buffer is
// reserved in the constructor, so raising a fault does not allocate.
class TrackingSupervisor {
 public:
  explicit TrackingSupervisor(const SupervisionConfig& config = {});

  // Returns the (possibly newly raised) fault. All vectors of equal size.
  const Fault& Check(const Eigen::VectorXd& q_desired, const Eigen::VectorXd& qd_desired,
                     const Eigen::VectorXd& q, const Eigen::VectorXd& qd, double now);
  // Raises a fault from elsewhere in the loop (bad measurement, infeasible reference) unless one is latched.
  const Fault& Raise(FaultCode code, int joint, double value, double limit, double now);

  const Fault& fault() const { return fault_; }
  void Clear();
  const SupervisionConfig& config() const { return config_; }

 private:
  SupervisionConfig config_;
  Fault fault_;
};

}  // namespace hcm::control
