// ArmController: one control tick = area arbitration + trajectory follower (speed override along the path)
// + tracking supervision + computed torque. This is what the function runs at 1 kHz.
//
// Per Tick(q, q̇, now):
//   1. the arbiter turns the surrounding reports into an effective category (silence > timeout = danger);
//   2. the follower advances τ by the shaped override and produces q_d, q̇_d, q̈_d on the planned path;
//   3. the supervisor checks |q_d − q|, |q̇_d − q̇|; a violation latches a Fault and commands a controlled
//      stop on the path (k -> 0 at the stop limits);
//   4. the computed-torque law gives the joint torques.
// Before the first Tick the reference is undefined; the first Tick holds the measured position. No heap
// allocation inside Tick() (everything is preallocated in the constructor; SetTrajectory allocates: three
// RNEA calls and one Jacobian per trajectory sample, ~5 µs per sample). Not thread-safe: call every method
// from the control thread (queue surrounding reports into it).
//
// Not a safety function (see speed_override.hpp): this is the productivity/comfort layer above a rated
// safety system.
#pragma once

#include <Eigen/Core>

#include "hcm/control/computed_torque.hpp"
#include "hcm/control/config.hpp"
#include "hcm/control/speed_override.hpp"
#include "hcm/control/supervision.hpp"
#include "hcm/control/trajectory_follower.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::control {

struct TickOutput {
  Eigen::VectorXd tau;  // joint torque command (N·m), size dof, within the effort limits
  AreaCategory category = AreaCategory::kDanger;  // effective category this tick
  bool surrounding_silent = true;  // the surrounding subsystem counts as silent (treated as danger)
  bool saturated = false;  // the computed torque exceeded an effort limit and was limited to it (should not
                           // happen with a feasible reference; counts in saturation_ticks)
  long saturation_ticks = 0;  // ticks with saturation since construction
  long saturation_run = 0;    // consecutive saturated ticks (a fault after saturation_fault_time)
};

// `base` with what follows from the robot's own model and limits (computed-torque gains are in acceleration
// units, so the same omega_n gives the same error dynamics on every arm; the fault thresholds are not):
//  * velocity_error_limits_j = velocity_error_limit · v_max_j / π: the scalar default (0.5 rad/s) is the
//    share of a 180 deg/s joint (the UR5e's) it was set for, scaled to each joint's own velocity limit;
//  * position_error_limits_j = position_error_limit for rotational joints, × 0.2 m for prismatic ones (the
//    same error at a 0.2 m lever), raised to 3 × the error that an unmodelled torque (friction, a payload
//    the model lacks) of unmodelled_torque_fraction × effort_j leaves on the joint at its lightest:
//    τ_u / (min_q M_jj(q) · ωn²) (a light tool-yaw joint of a SCARA, 5 g m², against 0.3 N·m of unknown
//    friction: 63 mrad);
//  * torque.integral_accel_limit raised to 2 × that unmodelled torque over the lightest joint's inertia, so
//    that the integral action can hold it (the SCARA's tool-yaw joint: 113 rad/s², the UR5e's wrist 25).
// Joints without a finite velocity limit keep the scalar. Throws std::invalid_argument for a model without
// joints or a fraction outside [0, 1).
ControllerConfig ControllerConfigForRobot(const robot::RobotModel& model, ControllerConfig base = {},
                                          double unmodelled_torque_fraction = 0.025);

class ArmController {
 public:
  // `nominal` is the controller's model (it must outlive the controller). Throws std::invalid_argument if the
  // config is invalid (message from IsValid).
  ArmController(const robot::RobotModel& nominal, const ControllerConfig& config);

  // A surrounding-subsystem report (the riskiest category it currently sees) received at `now` (s).
  void OnSurroundingReport(AreaCategory category, double now) { arbiter_.OnReport(category, now); }

  // Follows `trajectory` from its start (which must continue the current reference; see
  // TrajectoryFollower::SetTrajectory). Computes the feasibility/TCP profile on the nominal model (including
  // the attached payload). Throws std::invalid_argument with the reason, also if the trajectory needs more
  // torque than the budget even at standstill somewhere. Allocates: not for the loop.
  void SetTrajectory(JointTrajectory trajectory);

  // One control period. q, qd: measured joint state (size dof). now: the caller's clock (s), monotone.
  const TickOutput& Tick(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, double now);

  // Clears a latched fault and the controlled-stop latch; allowed only at standstill of the reference
  // (returns false and changes nothing otherwise). Motion resumes under the category override.
  bool ClearFault();

  // Resets the reference to hold q at rest (e.g. the measured position after an e-stop brought the arm to a
  // stop away from its reference). The next trajectory must start at q.
  void HoldAt(const Eigen::VectorXd& q) { follower_.Hold(q); }
  // The largest speed override from now on, in (0, 1] (TrajectoryFollower::SetMaxOverride).
  void SetMaxOverride(double k_max) { follower_.SetMaxOverride(k_max); }

  // Payload at the TCP for the nominal model (affects the torque computation and the next SetTrajectory).
  void AttachPayload(const robot::Payload& payload) { ct_.data().AttachPayload(model_, payload); }
  void DetachPayload() { ct_.data().DetachPayload(model_); }

  StopPrediction PredictStop() const { return follower_.PredictStop(); }
  const Fault& fault() const { return supervisor_.fault(); }
  const JointReference& reference() const { return follower_.reference(); }
  const TickOutput& output() const { return out_; }
  const TrajectoryFollower& follower() const { return follower_; }
  const AreaArbiter& arbiter() const { return arbiter_; }
  const ComputedTorqueController& computed_torque() const { return ct_; }
  const ControllerConfig& config() const { return config_; }
  const robot::RobotModel& model() const { return model_; }

 private:
  static const ControllerConfig& Validated(const ControllerConfig& config);

  const robot::RobotModel& model_;
  ControllerConfig config_;
  AreaArbiter arbiter_;
  TrajectoryFollower follower_;
  TrackingSupervisor supervisor_;
  ComputedTorqueController ct_;
  Eigen::VectorXd effort_;
  TickOutput out_;
  bool started_ = false;
};

}  // namespace hcm::control
