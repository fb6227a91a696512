#include "hcm/hw_sim/arm_plant.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "hcm/robot/dynamics.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::hw_sim {

using interface::HardwareStatus;

namespace {

bool Fail(std::string* why, const std::string& text) {
  if (why) *why = text;
  return false;
}

std::string Num(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

}  // namespace

bool ArmPlantConfig::IsValid(int dof, std::string* why) const {
  if (!(dt > 0.0) || !std::isfinite(dt)) return Fail(why, "dt: expected a finite value > 0, got " + Num(dt));
  if (substeps < 1) return Fail(why, "substeps: expected >= 1, got " + std::to_string(substeps));
  if (viscous.size() != 0 && viscous.size() != dof)
    return Fail(
        why, "viscous: expected " + std::to_string(dof) + " values, got " + std::to_string(viscous.size()));
  if (coulomb.size() != 0 && coulomb.size() != dof)
    return Fail(
        why, "coulomb: expected " + std::to_string(dof) + " values, got " + std::to_string(coulomb.size()));
  if (viscous.size() && !(viscous.array() >= 0.0).all()) return Fail(why, "viscous: expected values >= 0");
  if (coulomb.size() && !(coulomb.array() >= 0.0).all()) return Fail(why, "coulomb: expected values >= 0");
  if (!(coulomb_velocity > 0.0))
    return Fail(why, "coulomb_velocity: expected > 0, got " + Num(coulomb_velocity));
  if (!(stop_stiffness >= 0.0)) return Fail(why, "stop_stiffness: expected >= 0, got " + Num(stop_stiffness));
  if (!(stop_damping >= 0.0)) return Fail(why, "stop_damping: expected >= 0, got " + Num(stop_damping));
  if (!(encoder_resolution >= 0.0))
    return Fail(why, "encoder_resolution: expected >= 0, got " + Num(encoder_resolution));
  if (!(encoder_noise >= 0.0)) return Fail(why, "encoder_noise: expected >= 0, got " + Num(encoder_noise));
  if (!(velocity_noise >= 0.0)) return Fail(why, "velocity_noise: expected >= 0, got " + Num(velocity_noise));
  if (!(brake_time_constant > 0.0))
    return Fail(why, "brake_time_constant: expected > 0, got " + Num(brake_time_constant));
  if (!(category1_rate > 0.0)) return Fail(why, "category1_rate: expected > 0, got " + Num(category1_rate));
  if (!(category1_timeout > 0.0))
    return Fail(why, "category1_timeout: expected > 0, got " + Num(category1_timeout));
  if (!(stop_velocity_threshold > 0.0))
    return Fail(why, "stop_velocity_threshold: expected > 0, got " + Num(stop_velocity_threshold));
  std::string payload_why;
  if (!unknown_payload.IsValid(&payload_why)) return Fail(why, "unknown_payload: " + payload_why);
  return true;
}

robot::Payload CombinePayloads(const robot::Payload& a, const robot::Payload& b) {
  if (a.mass <= 0.0) return b;
  if (b.mass <= 0.0) return a;
  const robot::Inertia sum = robot::Inertia{a.mass, a.com_in_tcp, a.inertia_about_com} +
                             robot::Inertia{b.mass, b.com_in_tcp, b.inertia_about_com};
  robot::Payload out;
  out.mass = sum.mass;
  out.com_in_tcp = sum.com;
  out.inertia_about_com = sum.inertia_about_com;
  return out;
}

ArmPlant::ArmPlant(robot::RobotModel model, ArmPlantConfig config)
    : model_(std::move(model)),
      config_(std::move(config)),
      dof_(model_.dof()),
      data_(model_),
      rng_(config_.seed) {
  std::string why;
  if (!config_.IsValid(dof_, &why)) throw std::invalid_argument("ArmPlantConfig: " + why);
  const int n = dof_;
  for (Eigen::VectorXd* v :
       {&q_, &qd_, &command_, &delayed_command_, &applied_, &previous_applied_, &k1q_, &k2q_, &k3q_, &k4q_,
        &k1v_, &k2v_, &k3v_, &k4v_, &tq_, &tv_, &tau_net_, &measured_q_, &measured_qd_}) {
    v->setZero(n);
  }
  effort_max_ = model_.EffortLimits();
  effort_min_ = -effort_max_;
  rate_.resize(n);
  for (int i = 0; i < n; ++i) rate_(i) = model_.joints()[i].limits.effort_rate;
  if (config_.viscous.size() == 0) config_.viscous.setZero(n);
  if (config_.coulomb.size() == 0) config_.coulomb.setZero(n);
  in_stop_.assign(n, false);
  // Start inside the limits (mid-range where limits are finite, else 0).
  for (int i = 0; i < n; ++i) {
    const auto& lim = model_.joints()[i].limits;
    if (std::isfinite(lim.position_min) && std::isfinite(lim.position_max) &&
        (lim.position_min > 0.0 || lim.position_max < 0.0))
      q_(i) = 0.5 * (lim.position_min + lim.position_max);
  }
  UpdatePayloadLocked();
  measured_q_ = q_;
}

void ArmPlant::UpdatePayloadLocked() {
  const robot::Payload total = CombinePayloads(config_.unknown_payload, held_payload_);
  if (total.mass > 0.0) {
    data_.AttachPayload(model_, total);
  } else {
    data_.DetachPayload(model_);
  }
}

void ArmPlant::SetHeldPayload(const robot::Payload& payload) {
  std::string why;
  if (!payload.IsValid(&why)) throw std::invalid_argument("SetHeldPayload: " + why);
  std::lock_guard lock(mutex_);
  held_payload_ = payload;
  UpdatePayloadLocked();
}

void ArmPlant::Derivative(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& tau,
                          Eigen::VectorXd& qdd) {
  for (int i = 0; i < dof_; ++i) {
    double t = tau(i);
    const robot::Joint& joint = model_.joints()[i];
    if (config_.use_model_friction) t -= joint.friction.Torque(qd(i));
    t -= config_.viscous(i) * qd(i);
    if (config_.coulomb(i) != 0.0) t -= config_.coulomb(i) * std::tanh(qd(i) / config_.coulomb_velocity);
    if (config_.stop_stiffness > 0.0) {
      if (q(i) > joint.limits.position_max) {
        t -= config_.stop_stiffness * (q(i) - joint.limits.position_max) +
             config_.stop_damping * std::max(qd(i), 0.0);
      } else if (q(i) < joint.limits.position_min) {
        t -= config_.stop_stiffness * (q(i) - joint.limits.position_min) +
             config_.stop_damping * std::min(qd(i), 0.0);
      }
    }
    tau_net_(i) = t;
  }
  qdd = robot::Aba(model_, data_, q, qd, tau_net_);
}

void ArmPlant::ApplyDriveLimits(const Eigen::VectorXd& command) {
  for (int i = 0; i < dof_; ++i) {
    double t = command(i);
    if (!std::isfinite(t)) {
      t = 0.0;
      ++counters_.torque_clip_count;
    }
    if (config_.enforce_effort_limits && std::isfinite(effort_max_(i))) {
      if (t > effort_max_(i) || t < effort_min_(i)) {
        t = std::clamp(t, effort_min_(i), effort_max_(i));
        ++counters_.torque_clip_count;
      }
    }
    if (config_.enforce_effort_rate_limits && std::isfinite(rate_(i))) {
      const double max_change = rate_(i) * config_.dt;
      const double change = t - previous_applied_(i);
      if (change > max_change || change < -max_change) {
        t = previous_applied_(i) + std::clamp(change, -max_change, max_change);
        ++counters_.rate_clip_count;
      }
    }
    applied_(i) = t;
  }
}

void ArmPlant::EngageBrakes() {
  mode_ = Mode::kBraked;
  applied_.setZero();
  previous_applied_.setZero();
}

void ArmPlant::Step(double stamp_s) {
  std::lock_guard lock(mutex_);
  ++counters_.steps;
  const double dt = config_.dt;

  if (mode_ == Mode::kBraked) {
    // Kinematic brakes: exponential velocity decay, joints locked once (almost) still.
    const double decay = std::exp(-dt / config_.brake_time_constant);
    for (int i = 0; i < dof_; ++i) {
      const double v0 = qd_(i);
      const double v1 = v0 * decay;
      q_(i) += (v0 - v1) * config_.brake_time_constant;  // ∫ v0 e^{-t/T} dt over the period
      qd_(i) = std::abs(v1) < config_.stop_velocity_threshold ? 0.0 : v1;
    }
    applied_.setZero();
  } else {
    if (mode_ == Mode::kCategory1Stopping) {
      // Controlled stop by the drive: gravity compensation plus inertia-scaled damping.
      robot::Crba(model_, data_, q_);
      for (int i = 0; i < dof_; ++i) tv_(i) = data_.mass_matrix(i, i) * config_.category1_rate * qd_(i);
      const Eigen::VectorXd& g = robot::Gravity(model_, data_, q_);
      for (int i = 0; i < dof_; ++i) tq_(i) = g(i) - tv_(i);
      ApplyDriveLimits(tq_);
    } else {
      ApplyDriveLimits(config_.command_delay ? delayed_command_ : command_);
      delayed_command_ = command_;
    }
    // RK4 with the applied torque held over the period.
    const int m = config_.substeps;
    const double h = dt / m;
    for (int s = 0; s < m; ++s) {
      Derivative(q_, qd_, applied_, k1v_);
      k1q_ = qd_;
      tq_ = q_ + (0.5 * h) * k1q_;
      tv_ = qd_ + (0.5 * h) * k1v_;
      k2q_ = tv_;
      Derivative(tq_, tv_, applied_, k2v_);
      tq_ = q_ + (0.5 * h) * k2q_;
      tv_ = qd_ + (0.5 * h) * k2v_;
      k3q_ = tv_;
      Derivative(tq_, tv_, applied_, k3v_);
      tq_ = q_ + h * k3q_;
      tv_ = qd_ + h * k3v_;
      k4q_ = tv_;
      Derivative(tq_, tv_, applied_, k4v_);
      q_ += (h / 6.0) * (k1q_ + 2.0 * k2q_ + 2.0 * k3q_ + k4q_);
      qd_ += (h / 6.0) * (k1v_ + 2.0 * k2v_ + 2.0 * k3v_ + k4v_);
    }
    previous_applied_ = applied_;
    if (mode_ == Mode::kCategory1Stopping) {
      category1_elapsed_ += dt;
      if (qd_.cwiseAbs().maxCoeff() < config_.stop_velocity_threshold ||
          category1_elapsed_ >= config_.category1_timeout) {
        EngageBrakes();
      }
    }
  }

  for (int i = 0; i < dof_; ++i) {
    const auto& lim = model_.joints()[i].limits;
    const bool inside = q_(i) > lim.position_max || q_(i) < lim.position_min;
    if (inside && !in_stop_[i]) ++counters_.stop_hit_count;
    in_stop_[i] = inside;
  }

  // Encoders.
  for (int i = 0; i < dof_; ++i) {
    double p = q_(i);
    if (config_.encoder_resolution > 0.0)
      p = std::round(p / config_.encoder_resolution) * config_.encoder_resolution;
    if (config_.encoder_noise > 0.0) p += config_.encoder_noise * rng_.Gaussian();
    double v = qd_(i);
    if (config_.velocity_noise > 0.0) v += config_.velocity_noise * rng_.Gaussian();
    measured_q_(i) = p;
    measured_qd_(i) = v;
  }
  stamp_s_ = stamp_s;
}

HardwareStatus ArmPlant::AwaitNextCycle() {
  if (cycle_driver_) {
    cycle_driver_();
  } else {
    double next;
    {
      std::lock_guard lock(mutex_);
      next = stamp_s_ + config_.dt;
    }
    Step(next);
  }
  return status();
}

HardwareStatus ArmPlant::Read(interface::JointState& state) {
  std::lock_guard lock(mutex_);
  if (state.position.size() == dof_ && state.velocity.size() == dof_ && state.effort.size() == dof_) {
    state.stamp_s = stamp_s_;
    state.position = measured_q_;
    state.velocity = measured_qd_;
    state.effort = applied_;
  }
  return status_;
}

HardwareStatus ArmPlant::CommandTorque(const Eigen::Ref<const Eigen::VectorXd>& torque) {
  std::lock_guard lock(mutex_);
  if (status_ != HardwareStatus::kOk || torque.size() != dof_) {
    ++counters_.ignored_commands;
    return status_;
  }
  ++counters_.commands;
  command_ = torque;
  if (awaiting_first_command_) {
    // Brakes release: the drive has been holding the arm, so the rate limiter starts at the gravity torque.
    awaiting_first_command_ = false;
    previous_applied_ = robot::Gravity(model_, data_, q_);
    delayed_command_ = command_;
    qd_.setZero();
    mode_ = Mode::kDriven;
  }
  return status_;
}

HardwareStatus ArmPlant::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

HardwareStatus ArmPlant::Recover() {
  std::lock_guard lock(mutex_);
  if (status_ == HardwareStatus::kOk) return status_;
  if (estop_input_ && status_ == HardwareStatus::kEmergencyStop) return status_;
  if (mode_ != Mode::kBraked || qd_.cwiseAbs().maxCoeff() > 0.0) return status_;
  status_ = HardwareStatus::kOk;
  awaiting_first_command_ = true;
  command_.setZero();
  delayed_command_.setZero();
  return status_;
}

void ArmPlant::TriggerEStop(StopCategory category) {
  std::lock_guard lock(mutex_);
  estop_input_ = true;
  awaiting_first_command_ = false;
  if (status_ == HardwareStatus::kOk) status_ = HardwareStatus::kEmergencyStop;
  if (mode_ == Mode::kBraked) return;
  if (category == StopCategory::kCategory0) {
    EngageBrakes();
  } else if (mode_ == Mode::kDriven) {
    mode_ = Mode::kCategory1Stopping;
    category1_elapsed_ = 0.0;
  }
}

void ArmPlant::ReleaseEStop() {
  std::lock_guard lock(mutex_);
  estop_input_ = false;
}

void ArmPlant::InjectFault() {
  std::lock_guard lock(mutex_);
  status_ = HardwareStatus::kFault;
  awaiting_first_command_ = false;
  EngageBrakes();
}

void ArmPlant::SetState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  if (q.size() != dof_ || qd.size() != dof_)
    throw std::invalid_argument("ArmPlant::SetState: expected " + std::to_string(dof_) + " values");
  std::lock_guard lock(mutex_);
  q_ = q;
  qd_ = qd;
  measured_q_ = q;
  measured_qd_ = qd;
  applied_.setZero();
  previous_applied_.setZero();
  command_.setZero();
  delayed_command_.setZero();
}

Eigen::VectorXd ArmPlant::q() const {
  std::lock_guard lock(mutex_);
  return q_;
}
Eigen::VectorXd ArmPlant::qd() const {
  std::lock_guard lock(mutex_);
  return qd_;
}
Eigen::VectorXd ArmPlant::applied_torque() const {
  std::lock_guard lock(mutex_);
  return applied_;
}
bool ArmPlant::braked() const {
  std::lock_guard lock(mutex_);
  return mode_ == Mode::kBraked;
}
ArmPlantCounters ArmPlant::counters() const {
  std::lock_guard lock(mutex_);
  return counters_;
}

Eigen::Isometry3d ArmPlant::X_base_tcp() const {
  std::lock_guard lock(mutex_);
  robot::ForwardKinematics(model_, data_, q_);
  return data_.X_base_tcp;
}

Eigen::Matrix<double, 6, 1> ArmPlant::TcpTwist() const {
  std::lock_guard lock(mutex_);
  return robot::TcpTwist(model_, data_, q_, qd_, robot::JacobianFrame::kWorldAligned);
}

double ArmPlant::KineticEnergy() const {
  std::lock_guard lock(mutex_);
  const Eigen::MatrixXd& M = robot::Crba(model_, data_, q_);
  return 0.5 * qd_.dot(M * qd_);
}

double ArmPlant::PotentialEnergy() const {
  std::lock_guard lock(mutex_);
  robot::ForwardKinematics(model_, data_, q_);
  const Eigen::Vector3d& g = model_.gravity();
  double u = 0.0;
  const int nb = static_cast<int>(model_.bodies().size());
  for (int i = 0; i < nb; ++i) {
    const robot::SpatialInertia& s =
        (i == nb - 1 && data_.has_payload()) ? data_.last_body_with_payload : model_.bodies()[i].spatial;
    const Eigen::Isometry3d& X = data_.X_base_body[i];
    // m·c in base = m·p + R·h
    const Eigen::Vector3d mc = s.mass * X.translation() + X.linear() * s.first_moment;
    u -= g.dot(mc);
  }
  return u;
}

}  // namespace hcm::hw_sim
