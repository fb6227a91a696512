#include "hcm/control/arm_controller.hpp"

#include <cassert>
#include <cmath>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "hcm/robot/dynamics.hpp"

namespace hcm::control {

ControllerConfig ControllerConfigForRobot(const robot::RobotModel& model, ControllerConfig base,
                                          double unmodelled_torque_fraction) {
  const int n = model.dof();
  if (n < 1) throw std::invalid_argument("ControllerConfigForRobot: the model has no joints");
  if (!(unmodelled_torque_fraction >= 0.0 && unmodelled_torque_fraction < 1.0))
    throw std::invalid_argument("ControllerConfigForRobot: unmodelled_torque_fraction must be in [0, 1)");
  // The lightest each joint gets (the smallest diagonal of M over configurations in the limits).
  robot::RobotData data(model);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd lightest = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::infinity());
  Eigen::VectorXd q(n);
  for (int s = 0; s < 100; ++s) {
    for (int j = 0; j < n; ++j) {
      const robot::JointLimits& l = model.joints()[j].limits;
      const double lo = std::isfinite(l.position_min) ? l.position_min : -M_PI;
      const double hi = std::isfinite(l.position_max) ? l.position_max : M_PI;
      q[j] = lo + unit(rng) * (hi - lo);
    }
    lightest = lightest.cwiseMin(robot::Crba(model, data, q).diagonal());
  }
  const double kp = base.torque.omega_n * base.torque.omega_n;
  SupervisionConfig& s = base.supervision;
  s.position_error_limits.resize(n);
  s.velocity_error_limits.resize(n);
  for (int j = 0; j < n; ++j) {
    const robot::Joint& joint = model.joints()[j];
    double position = s.position_error_limit * (joint.IsRotational() ? 1.0 : 0.2);
    if (std::isfinite(joint.limits.effort) && lightest[j] > 0.0)
      position =
          std::max(position, 3.0 * unmodelled_torque_fraction * joint.limits.effort / (lightest[j] * kp));
    s.position_error_limits[j] = position;
    // The integral must be able to hold that unmodelled torque on the lightest joint (anti-windup bound).
    if (std::isfinite(joint.limits.effort) && lightest[j] > 0.0)
      base.torque.integral_accel_limit =
          std::max(base.torque.integral_accel_limit,
                   2.0 * unmodelled_torque_fraction * joint.limits.effort / lightest[j]);
    const double v = joint.limits.velocity;
    s.velocity_error_limits[j] =
        std::isfinite(v) && v > 0.0 ? s.velocity_error_limit * v / M_PI : s.velocity_error_limit;
  }
  return base;
}

const ControllerConfig& ArmController::Validated(const ControllerConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("ArmController: invalid config: " + why);
  return config;
}

ArmController::ArmController(const robot::RobotModel& nominal, const ControllerConfig& config)
    : model_(nominal),
      config_(Validated(config)),
      arbiter_(config.arbiter),
      follower_(config.follower, nominal.dof()),
      supervisor_(config.supervision),
      ct_(nominal, config.torque, config.dt),
      effort_(nominal.EffortLimits()) {
  out_.tau = Eigen::VectorXd::Zero(nominal.dof());
}

void ArmController::SetTrajectory(JointTrajectory trajectory) {
  std::string why;
  if (!trajectory.IsValid(&why, model_.dof()))
    throw std::invalid_argument("ArmController::SetTrajectory: " + why);
  PathSpeedAnalysis analysis =
      AnalyzePathSpeed(model_, ct_.data(), trajectory, config_.torque, config_.follower.shaper.kdot_max);
  if (analysis.infeasible_sample >= 0) {
    std::ostringstream os;
    os << "ArmController::SetTrajectory: at s = " << analysis.infeasible_sample * trajectory.dt
       << " s (sample " << analysis.infeasible_sample << ") joint " << analysis.infeasible_joint << " ('"
       << model_.joints()[analysis.infeasible_joint].name << "') needs " << analysis.infeasible_torque
       << " N*m even when slowed to standstill, more than its budget " << analysis.usable_torque
       << " N*m (torque_margin * effort - friction); the trajectory cannot be followed on this robot/payload";
    throw std::invalid_argument(os.str());
  }
  follower_.SetTrajectory(std::move(trajectory), std::move(analysis.profile));
}

const TickOutput& ArmController::Tick(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, double now) {
  assert(q.size() == model_.dof() && qd.size() == model_.dof());
  const bool finite = q.allFinite() && qd.allFinite();
  if (!started_) {
    if (!follower_.has_trajectory() && finite) follower_.Hold(q);
    started_ = true;
  }
  out_.category = arbiter_.Update(now);
  out_.surrounding_silent = arbiter_.silent();
  const JointReference& ref = follower_.Step(out_.category, config_.dt);
  if (!finite) {
    int joint = 0;
    double value = 0.0;
    for (int j = 0; j < model_.dof(); ++j) {
      if (!std::isfinite(q[j]) || !std::isfinite(qd[j])) {
        joint = j;
        value = std::isfinite(q[j]) ? qd[j] : q[j];
        break;
      }
    }
    supervisor_.Raise(FaultCode::kBadMeasurement, joint, value, 0.0, now);
    follower_.CommandStop();
    // No usable measurement: command the reference's own torque (feed-forward only).
    out_.tau = ct_.ReferenceTorque(ref);
  } else {
    if (supervisor_.Check(ref.q, ref.qd, q, qd, now).active()) follower_.CommandStop();
    out_.tau = ct_.Compute(ref, q, qd);
  }
  // Last resort only: the reference is kept feasible by the follower; a command beyond the effort limit
  // means model error or a disturbance. The drive cannot deliver more, so say so and limit it.
  out_.saturated = false;
  int worst_joint = -1;
  double worst_excess = 0.0, worst_value = 0.0;
  for (int j = 0; j < model_.dof(); ++j) {
    const double excess = std::abs(out_.tau[j]) - effort_[j];
    if (excess > 0.0) {
      if (excess > worst_excess) {
        worst_excess = excess;
        worst_joint = j;
        worst_value = out_.tau[j];
      }
      out_.tau[j] = std::copysign(effort_[j], out_.tau[j]);
      out_.saturated = true;
    }
  }
  if (out_.saturated) {
    ++out_.saturation_ticks;
    ++out_.saturation_run;
    if (out_.saturation_run * config_.dt > config_.supervision.saturation_fault_time + 1e-12) {
      supervisor_.Raise(FaultCode::kTorqueSaturation, worst_joint, worst_value, effort_[worst_joint], now);
      follower_.CommandStop();
    }
  } else {
    out_.saturation_run = 0;
  }
  return out_;
}

bool ArmController::ClearFault() {
  const JointReference& r = follower_.reference();
  if (r.k != 0.0 || r.kdot != 0.0) return false;
  supervisor_.Clear();
  follower_.ClearStop();
  return true;
}

}  // namespace hcm::control
