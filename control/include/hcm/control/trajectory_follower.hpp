// Trajectory follower with a speed override along the path.
//
// The planned trajectory q(s) is run through with a virtual time τ, dτ/dt = k(t), where k is the shaped
// override (speed_override.hpp). The reference handed to the controller is
//   q_d = q(τ),   q̇_d = q'(τ) k,   q̈_d = q''(τ) k² + q'(τ) k̇,
// so the arm never leaves the planned path: slowing down, stopping (k -> 0) and resuming only change the
// timing. The target override each tick is the smallest of
//   * the category's k (OverrideMap),
//   * the category's TCP speed cap divided by the TCP speed per unit k, ‖J(q) q'‖, looked ahead over the
//     time a full stop takes (so the shaper has time to slow down before a fast stretch of the path),
//   * the path's feasible override (velocity and torque limits, PathSpeedProfile::k_max), looked ahead too,
//   * the maximum override set by the caller (SetMaxOverride: a work command's "speed" property),
//   * 0 while a controlled stop is commanded (CommandStop; shaped with the stop limits).
#pragma once

#include <Eigen/Core>
#include <string>

#include "hcm/control/joint_trajectory.hpp"
#include "hcm/control/speed_override.hpp"

namespace hcm::control {

struct FollowerConfig {
  OverrideMap override_map;
  ShaperLimits shaper;                  // category transitions (defaults 4 /s, 20 /s²)
  ShaperLimits stop_shaper{8.0, 40.0};  // controlled stop after a fault: the maximum deceleration
  // The TCP cap is enforced as ‖v_TCP‖ <= tcp_cap_margin * cap on the samples (leaves room for the
  // interpolation between samples and for tracking error).
  double tcp_cap_margin = 0.95;
  // A new trajectory must start within start_position_tolerance (rad, max over joints) of the current
  // reference and, while the reference moves, continue its velocity within start_velocity_tolerance (rad/s).
  double start_position_tolerance = 1e-3;
  double start_velocity_tolerance = 1e-2;

  bool IsValid(std::string* why) const;
};

// Per-sample speed limits along a trajectory (same sample count N as the trajectory); either may be empty.
struct PathSpeedProfile {
  // Largest override that keeps sample i within the robot's velocity and torque limits (>= 0; values above
  // 1 are fine). Empty: no limit beyond the category's.
  Eigen::VectorXd k_max;
  // ‖v_TCP‖ at sample i when k = 1 (m/s), i.e. ‖J_v(q_i) q'_i‖. Empty: TCP speed unknown; the TCP cap can
  // then not be applied and TCP distances are reported as NaN.
  Eigen::VectorXd tcp_speed_per_k;

  bool IsValid(int samples, std::string* why) const;
};

// Reference for the controller at the current tick (all vectors of size dof).
struct JointReference {
  Eigen::VectorXd q;      // q_d (rad)
  Eigen::VectorXd qd;     // q̇_d (rad/s)
  Eigen::VectorXd qdd;    // q̈_d (rad/s²)
  Eigen::VectorXd dq_ds;  // q'(τ): path tangent (rad per path second)
  double tau = 0.0;       // virtual time (s of the trajectory's own time)
  double k = 0.0;         // override
  double kdot = 0.0;      // dk/dt (1/s)
  double kddot = 0.0;     // d²k/dt² (1/s²)
  double k_target = 0.0;  // what the shaper was steering to this tick
  bool finished = false;  // τ reached the end of the trajectory (the reference holds its last sample)
};

// Prediction of a stop on the path starting now (if danger were reported this instant, or with the stop
// limits if `fault_stop`): time to standstill of the reference and distances travelled along the path.
struct StopPrediction {
  double time = 0.0;              // s
  double path_time = 0.0;         // Δτ, s of trajectory time
  double joint_distance = 0.0;    // joint-space arc length ‖Δq‖ along the path (rad)
  double max_joint_travel = 0.0;  // largest single-joint travel (rad)
  double tcp_distance = 0.0;      // TCP path length (m); NaN when no TCP profile was given
};

class TrajectoryFollower {
 public:
  // Throws std::invalid_argument if config.IsValid() fails or dof < 1 (the message says why).
  TrajectoryFollower(const FollowerConfig& config, int dof);

  // Sets the reference to hold q (zero velocity), e.g. the measured position at start-up. Drops any
  // trajectory. Shaper state is reset to rest at k = 0.
  void Hold(const Eigen::VectorXd& q);

  // Starts following `trajectory` from τ = 0. Throws std::invalid_argument (with the reason) if it is invalid
  // for this dof, the profile does not match it, or it does not continue the current reference (start
  // position within start_position_tolerance; while moving, q'(0) k within start_velocity_tolerance of q̇_d).
  // The shaper state carries over (a replanned continuation keeps its speed). Allocates (not for the loop).
  void SetTrajectory(JointTrajectory trajectory, PathSpeedProfile profile = {});

  // Latched controlled stop on the path at the stop limits (e.g. after a fault); ClearStop() lets the
  // category override act again.
  void CommandStop() { stop_commanded_ = true; }
  void ClearStop() { stop_commanded_ = false; }

  // Caps the target override at k_max in (0, 1] (default 1) until set again: a fraction of full speed for
  // everything that follows, on top of the category's override. Throws std::invalid_argument otherwise.
  void SetMaxOverride(double k_max);
  double max_override() const { return max_override_; }
  bool stop_commanded() const { return stop_commanded_; }

  // Advances by dt (> 0) under `category`; `extra_k_limit` is an additional cap on the target (e.g. the
  // controller's torque governor; +inf for none). Returns the new reference. No allocation.
  const JointReference& Step(AreaCategory category, double dt,
                             double extra_k_limit = std::numeric_limits<double>::infinity());

  const JointReference& reference() const { return ref_; }
  // The override target for `category` at the current τ (before shaping), without the stop latch.
  double TargetOverride(AreaCategory category) const;
  StopPrediction PredictStop(bool fault_stop = false) const;
  // Worst-case time from full speed (k = 1) to standstill with the category limits (for sizing areas).
  double WorstCaseStopTime() const { return TransitionTime(1.0, 0.0, config_.shaper); }

  bool has_trajectory() const { return has_trajectory_; }
  bool has_tcp_profile() const { return tcp_ahead_.size() > 0; }
  const JointTrajectory& trajectory() const { return traj_; }
  const FollowerConfig& config() const { return config_; }
  const OverrideShaper& shaper() const { return shaper_; }
  int dof() const { return dof_; }

 private:
  int SampleIndex(double tau) const;
  double Interp(const Eigen::VectorXd& cumulative, double tau) const;

  FollowerConfig config_;
  int dof_;
  JointTrajectory traj_;
  TrajectorySampler sampler_;
  bool has_trajectory_ = false;
  bool has_reference_ = false;
  bool stop_commanded_ = false;
  double max_override_ = 1.0;
  OverrideShaper shaper_;
  JointReference ref_;
  Eigen::VectorXd ddq_ds2_;  // q''(τ) scratch

  // Look-ahead profiles per sample (empty when not available).
  Eigen::VectorXd kmax_ahead_;  // min of k_max over [i, i + window]
  Eigen::VectorXd tcp_ahead_;   // max of tcp_speed_per_k over [i, i + window]
  // Cumulative path lengths per sample, for stop distances.
  Eigen::VectorXd cum_joint_;
  Eigen::MatrixXd cum_joint_abs_;  // dof x N, per-joint cumulative |Δq|
  Eigen::VectorXd cum_tcp_;
};

}  // namespace hcm::control
