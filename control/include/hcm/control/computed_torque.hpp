// Computed-torque control on the nominal robot model, and the path speed profile that keeps the reference
// torque- and velocity-feasible.
#pragma once

#include <Eigen/Core>
#include <string>

#include "hcm/control/config.hpp"
#include "hcm/control/joint_trajectory.hpp"
#include "hcm/control/trajectory_follower.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::control {

// Friction compensation hook: adds the torque the joints' friction consumes to tau (N·m), given the measured
// state and the reference. Must not allocate. `context` is passed through.
using FrictionHook = void (*)(void* context, const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                              const JointReference& reference, Eigen::VectorXd& tau);

// τ = M̂(q) (q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q) + K_i ∫(q_d − q) dt) + ĥ(q, q̇) + τ_friction,
// evaluated as one RNEA call on the nominal model (M̂ includes the armature; the payload attached to data()
// is included). K_p = ωn², K_d = 2 ζ ωn, K_i = integral_ratio·ωn³ (with an exact model and K_i = 0 the error
// obeys ë + K_d ė + K_p e = 0). The integral is advanced by dt per Compute() and clamped (anti-windup).
// Friction: with friction_compensation the model's JointFriction at the desired velocity q̇_d (the reference
// is smooth, the measurement is not); a FrictionHook replaces it. No allocation after construction.
class ComputedTorqueController {
 public:
  // Keeps a reference to `model` (it must outlive the controller). Throws std::invalid_argument for an
  // invalid config.
  ComputedTorqueController(const robot::RobotModel& model, const ComputedTorqueConfig& config,
                           double dt = 1e-3);

  // Returns the joint torque command (size dof). q, qd: measured state.
  const Eigen::VectorXd& Compute(const JointReference& reference, const Eigen::VectorXd& q,
                                 const Eigen::VectorXd& qd);
  void ResetIntegral() { integral_.setZero(); }
  // Feed-forward torque of the reference alone: RNEA(q_d, q̇_d, q̈_d) + friction (what the reference needs).
  const Eigen::VectorXd& ReferenceTorque(const JointReference& reference);

  void SetFrictionHook(FrictionHook hook, void* context) {
    hook_ = hook;
    hook_context_ = context;
  }

  double kp() const { return kp_; }
  double kd() const { return kd_; }
  double ki() const { return ki_; }
  robot::RobotData& data() { return data_; }
  const robot::RobotModel& model() const { return model_; }
  const ComputedTorqueConfig& config() const { return config_; }

 private:
  void AddFriction(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const JointReference& ref);

  const robot::RobotModel& model_;
  ComputedTorqueConfig config_;
  robot::RobotData data_;
  double dt_;
  double kp_, kd_, ki_;
  double integral_limit_;     // |∫e| bound per joint (rad·s) from integral_accel_limit
  Eigen::VectorXd integral_;  // ∫ (q_d − q) dt
  Eigen::VectorXd v_;         // commanded acceleration
  Eigen::VectorXd tau_;       // output
  FrictionHook hook_ = nullptr;
  void* hook_context_ = nullptr;
};

// Result of the feasibility analysis of a trajectory.
struct PathSpeedAnalysis {
  PathSpeedProfile profile;
  // The first sample where even k = 0 (standing still on the path, with the shaper's k̇ bound) needs more
  // torque than torque_margin·effort on some joint; -1 if none.
  int infeasible_sample = -1;
  int infeasible_joint = -1;
  double infeasible_torque = 0.0;  // N·m, predicted |τ| at that sample
  double usable_torque = 0.0;      // N·m, torque_margin·effort of that joint
};

// For every sample of `trajectory`, the largest override k that keeps the reference within the joint
// velocity, acceleration and jerk limits (at a steady k: |q'| k, |q''| k², |q'''| k³, q''' from the samples
// by finite differences; joints without a finite limit are not limited) and the torque budget
// torque_margin·effort (minus the friction amplitude), for any |k̇| <= kdot_max: with τ(k, k̇) = a k² + b k̇ +
// g, where g = g(q), b = M(q) q', a = M(q) q'' + C(q, q') q' (exactly the RNEA split), and the TCP speed per
// unit k, ‖J_v(q) q'‖ (base frame). Uses (and overwrites) `data`, so its attached payload counts. Allocates
// the profile (not for the loop).
PathSpeedAnalysis AnalyzePathSpeed(const robot::RobotModel& model, robot::RobotData& data,
                                   const JointTrajectory& trajectory, const ComputedTorqueConfig& config,
                                   double kdot_max);

}  // namespace hcm::control
