// Limits of motion that follow from the robot's own dynamics model: each joint's torque (URDF effort) and
// torque rate (limits YAML torque_rate) with the payload at the TCP.
//
//  * DynamicKinematicLimits: the planner's kinematic limits tightened once per robot so that motions at
//    them are close to torque-feasible everywhere in the joint range: jerk_i <= rate budget_i / max_q
//    M_ii(q), acceleration_i <= (effort budget_i - max_q |g_i(q)|) / max_q M_ii(q) (M with the armature and
//    the payload; sampled at `samples` configurations within the limits). Off-diagonal coupling and the
//    velocity terms are what TorqueFeasibleTiming then checks exactly on each trajectory.
//  * TorqueFeasibleTiming: a timed trajectory checked densely by RNEA (torque, and its rate by finite
//    differences) against the budget, and stretched uniformly in time until it holds. With q(t / σ), the
//    torque is τ = g + (τ₁ − g) / σ² and its rate ġ / σ + (τ̇₁ − ġ) / σ³ (τ₁: the unstretched
//    trajectory's), so the smallest σ ≥ 1 that keeps every sample within the budget follows per sample in
//    closed form (torque) or by bisection (rate).
//
// Budget: effort_fraction · effort − friction amplitude (the controller's feedback and model error use the
// rest, as control::ComputedTorqueConfig::torque_margin), rate_fraction · torque_rate. Joints without a
// finite limit are not checked. Units: N·m (N), N·m/s, s.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>

#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning {

struct TorqueBudget {
  double effort_fraction = 0.8;  // (0, 1]: share of each effort limit the planned motion may use
  double rate_fraction = 0.6;    // (0, 1]: share of each torque-rate limit (feedback needs its own rate)
  double sample_step = 2e-3;     // s between the samples of TorqueFeasibleTiming's check (> 0)
  int samples = 200;             // configurations sampled by DynamicKinematicLimits (>= 1)
  bool IsValid(std::string* why) const;
};

// `limits` with acceleration and jerk lowered where the dynamics demand (see above); velocity unchanged.
// Throws std::invalid_argument for invalid limits/budget or a payload the model rejects.
KinematicLimits DynamicKinematicLimits(const robot::RobotModel& model, const robot::Payload& payload,
                                       const KinematicLimits& limits, const TorqueBudget& budget = {});

// A trajectory run slower by a constant factor: q_s(t) = q(t / stretch), duration × stretch.
class StretchedTrajectory : public Trajectory {
 public:
  // stretch >= 1 and finite; base not null. Throws std::invalid_argument otherwise.
  StretchedTrajectory(std::shared_ptr<const Trajectory> base, double stretch);
  int dof() const override { return base_->dof(); }
  double duration() const override { return base_->duration() * stretch_; }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;
  double stretch() const { return stretch_; }
  const std::shared_ptr<const Trajectory>& base() const { return base_; }

 private:
  std::shared_ptr<const Trajectory> base_;
  double stretch_;
};

enum class TorqueTimingStatus {
  kWithinBudget,  // the trajectory already keeps the budget (stretch 1, returned unchanged)
  kStretched,     // stretched by `stretch` > 1 to keep it
  kInfeasible,    // some sample needs more than the budget at standstill (holding against gravity)
};
const char* ToString(TorqueTimingStatus status);

struct TorqueTiming {
  TorqueTimingStatus status = TorqueTimingStatus::kWithinBudget;
  std::shared_ptr<const Trajectory> trajectory;  // the input, or a StretchedTrajectory of it
  double stretch = 1.0;
  int joint = -1;          // the joint that set the stretch (or is infeasible); -1 = none
  double time = 0.0;       // s along the input where it did
  bool by_rate = false;    // the torque rate (not the torque) set it
  double peak_torque = 0;  // N·m, |τ| of that joint at that sample, before stretching
  std::string message;     // kInfeasible: what and where, in words
};

// The trajectory checked against the budget on `model` with `payload` at the TCP (mass 0: none), and
// stretched when needed. Throws std::invalid_argument for an invalid budget, a null trajectory or a dof
// mismatch.
TorqueTiming TorqueFeasibleTiming(const robot::RobotModel& model, const robot::Payload& payload,
                                  std::shared_ptr<const Trajectory> trajectory,
                                  const TorqueBudget& budget = {});

}  // namespace hcm::planning
