#include "hcm/control/computed_torque.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::control {

ComputedTorqueController::ComputedTorqueController(const robot::RobotModel& model,
                                                   const ComputedTorqueConfig& config, double dt)
    : model_(model), config_(config), data_(model), dt_(dt) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("ComputedTorqueController: " + why);
  kp_ = config.omega_n * config.omega_n;
  kd_ = 2.0 * config.zeta * config.omega_n;
  ki_ = config.integral_ratio * config.omega_n * config.omega_n * config.omega_n;
  if (!(dt > 0.0)) throw std::invalid_argument("ComputedTorqueController: dt must be > 0 s");
  integral_limit_ = ki_ > 0.0 ? config.integral_accel_limit / ki_ : 0.0;
  integral_ = Eigen::VectorXd::Zero(model.dof());
  v_ = Eigen::VectorXd::Zero(model.dof());
  tau_ = Eigen::VectorXd::Zero(model.dof());
}

void ComputedTorqueController::AddFriction(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                           const JointReference& ref) {
  if (hook_ != nullptr) {
    hook_(hook_context_, q, qd, ref, tau_);
    return;
  }
  if (!config_.friction_compensation) return;
  const auto& joints = model_.joints();
  for (int j = 0; j < model_.dof(); ++j) tau_[j] += joints[j].friction.Torque(ref.qd[j]);
}

const Eigen::VectorXd& ComputedTorqueController::Compute(const JointReference& ref, const Eigen::VectorXd& q,
                                                         const Eigen::VectorXd& qd) {
  if (ki_ > 0.0) {
    integral_ = (integral_ + dt_ * (ref.q - q)).cwiseMax(-integral_limit_).cwiseMin(integral_limit_);
  }
  v_ = ref.qdd + kd_ * (ref.qd - qd) + kp_ * (ref.q - q) + ki_ * integral_;
  tau_ = robot::Rnea(model_, data_, q, qd, v_);
  AddFriction(q, qd, ref);
  return tau_;
}

const Eigen::VectorXd& ComputedTorqueController::ReferenceTorque(const JointReference& ref) {
  tau_ = robot::Rnea(model_, data_, ref.q, ref.qd, ref.qdd);
  AddFriction(ref.q, ref.qd, ref);
  return tau_;
}

PathSpeedAnalysis AnalyzePathSpeed(const robot::RobotModel& model, robot::RobotData& data,
                                   const JointTrajectory& traj, const ComputedTorqueConfig& config,
                                   double kdot_max) {
  const int n = traj.size();
  const int dof = model.dof();
  PathSpeedAnalysis out;
  out.profile.k_max.resize(n);
  out.profile.tcp_speed_per_k.resize(n);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dof);
  Eigen::VectorXd g(dof), a(dof), b(dof), budget(dof), vel(dof), acc(dof), jerk(dof), dddq(dof);
  for (int j = 0; j < dof; ++j) {
    const robot::Joint& joint = model.joints()[j];
    // Friction compensation can take up to phi1 + viscous·v_max of the budget.
    double friction = 0.0;
    if (config.friction_compensation) {
      friction = std::abs(joint.friction.phi1);
      if (std::isfinite(joint.limits.velocity))
        friction += std::abs(joint.friction.viscous) * joint.limits.velocity;
    }
    budget[j] = config.torque_margin * joint.limits.effort - friction;
    vel[j] = joint.limits.velocity;
    acc[j] = joint.limits.acceleration;
    jerk[j] = joint.limits.jerk;
  }
  for (int i = 0; i < n; ++i) {
    const auto q = traj.positions.col(i);
    const auto dq = traj.velocities.col(i);
    const auto ddq = traj.accelerations.col(i);
    g = robot::Gravity(model, data, q);
    a = robot::Rnea(model, data, q, dq, ddq) - g;
    b = robot::Rnea(model, data, q, zero, dq) - g;
    // q''' by central differences of the samples' q'' (one-sided at the ends).
    const int i0 = std::max(0, i - 1), i1 = std::min(n - 1, i + 1);
    if (i1 > i0) {
      dddq = (traj.accelerations.col(i1) - traj.accelerations.col(i0)) / ((i1 - i0) * traj.dt);
    } else {
      dddq.setZero();
    }
    double k = std::numeric_limits<double>::infinity();
    for (int j = 0; j < dof; ++j) {
      if (std::isfinite(vel[j]) && std::abs(dq[j]) > 0.0) k = std::min(k, vel[j] / std::abs(dq[j]));
      // Acceleration and jerk at a steady override: q'' k² and q''' k³ (the shaper bounds what its own
      // changes of k add: q' k̇ and 3 q'' k k̇ + q' k̈).
      if (std::isfinite(acc[j]) && std::abs(ddq[j]) > 0.0)
        k = std::min(k, std::sqrt(acc[j] / std::abs(ddq[j])));
      if (std::isfinite(jerk[j]) && std::abs(dddq[j]) > 0.0)
        k = std::min(k, std::cbrt(jerk[j] / std::abs(dddq[j])));
      if (!std::isfinite(budget[j])) continue;
      // Need -L <= a k² + g ± |b| k̇max <= L.
      const double L = budget[j];
      const double slack = std::abs(b[j]) * kdot_max;
      const double hi = L - g[j] - slack;   // a k² <= hi
      const double lo = -L - g[j] + slack;  // a k² >= lo
      if (hi < 0.0 || lo > 0.0) {
        k = 0.0;
        if (out.infeasible_sample < 0) {
          out.infeasible_sample = i;
          out.infeasible_joint = j;
          out.infeasible_torque = std::abs(g[j]) + slack;
          out.usable_torque = L;
        }
        continue;
      }
      if (a[j] > 0.0) k = std::min(k, std::sqrt(hi / a[j]));
      if (a[j] < 0.0) k = std::min(k, std::sqrt(lo / a[j]));
    }
    out.profile.k_max[i] = std::max(0.0, k);
    robot::ForwardKinematics(model, data, q);
    const robot::Matrix6Xd& J = robot::TcpJacobian(model, data, robot::JacobianFrame::kWorldAligned);
    out.profile.tcp_speed_per_k[i] = (J.topRows<3>() * dq).norm();
  }
  // k_max may be +inf where nothing limits; the follower only needs values >= the categories' (<= 1).
  out.profile.k_max = out.profile.k_max.cwiseMin(1e3);
  return out;
}

}  // namespace hcm::control
