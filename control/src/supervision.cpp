#include "hcm/control/supervision.hpp"

#include <cassert>
#include <cmath>
#include <cstdio>

namespace hcm::control {

std::string_view ToString(FaultCode code) {
  switch (code) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kPositionTracking:
      return "position_tracking";
    case FaultCode::kVelocityTracking:
      return "velocity_tracking";
    case FaultCode::kBadMeasurement:
      return "bad_measurement";
    case FaultCode::kTorqueSaturation:
      return "torque_saturation";
  }
  return "unknown";
}

bool SupervisionConfig::IsValid(std::string* why) const {
  if (!(position_error_limit > 0.0 && std::isfinite(position_error_limit))) {
    if (why)
      *why = "supervision.position_error_limit must be > 0 rad and finite, got " +
             std::to_string(position_error_limit);
    return false;
  }
  if (!(velocity_error_limit > 0.0 && std::isfinite(velocity_error_limit))) {
    if (why)
      *why = "supervision.velocity_error_limit must be > 0 rad/s and finite, got " +
             std::to_string(velocity_error_limit);
    return false;
  }
  for (const Eigen::VectorXd* v : {&position_error_limits, &velocity_error_limits}) {
    if (v->size() > 0 && !(v->array() > 0.0).all()) {
      if (why) *why = "supervision: per-joint tracking-error limits must all be > 0";
      return false;
    }
  }
  if (!(saturation_fault_time >= 0.0 && std::isfinite(saturation_fault_time))) {
    if (why)
      *why = "supervision.saturation_fault_time must be >= 0 s and finite, got " +
             std::to_string(saturation_fault_time);
    return false;
  }
  return true;
}

TrackingSupervisor::TrackingSupervisor(const SupervisionConfig& config) : config_(config) {
  fault_.message.reserve(256);
}

void TrackingSupervisor::Clear() {
  fault_.code = FaultCode::kNone;
  fault_.message.clear();  // keeps the capacity
  fault_.joint = -1;
  fault_.value = fault_.limit = fault_.time = 0.0;
}

const Fault& TrackingSupervisor::Raise(FaultCode code, int joint, double value, double limit, double now) {
  if (fault_.active() || code == FaultCode::kNone) return fault_;
  fault_.code = code;
  fault_.joint = joint;
  fault_.value = value;
  fault_.limit = limit;
  fault_.time = now;
  char buf[256];
  switch (code) {
    case FaultCode::kPositionTracking:
      std::snprintf(buf, sizeof buf,
                    "position tracking error on joint %d: |q_d - q| = %.6g rad exceeds the limit %.6g rad at "
                    "t = %.4f s; controlled stop on the path",
                    joint, value, limit, now);
      break;
    case FaultCode::kVelocityTracking:
      std::snprintf(
          buf, sizeof buf,
          "velocity tracking error on joint %d: |qd_d - qd| = %.6g rad/s exceeds the limit %.6g rad/s "
          "at t = %.4f s; controlled stop on the path",
          joint, value, limit, now);
      break;
    case FaultCode::kBadMeasurement:
      std::snprintf(buf, sizeof buf,
                    "bad joint measurement (joint %d: value %.6g) at t = %.4f s; controlled stop on the path",
                    joint, value, now);
      break;
    case FaultCode::kTorqueSaturation:
      std::snprintf(
          buf, sizeof buf,
          "commanded torque on joint %d is %.6g N*m, beyond its effort limit %.6g N*m for longer than "
          "saturation_fault_time, at t = %.4f s; controlled stop on the path",
          joint, value, limit, now);
      break;
    case FaultCode::kNone:
      buf[0] = '\0';
      break;
  }
  fault_.message.assign(buf);  // fits the reserved capacity
  return fault_;
}

const Fault& TrackingSupervisor::Check(const Eigen::VectorXd& q_desired, const Eigen::VectorXd& qd_desired,
                                       const Eigen::VectorXd& q, const Eigen::VectorXd& qd, double now) {
  assert(q_desired.size() == q.size() && qd_desired.size() == qd.size() && q.size() == qd.size());
  if (fault_.active()) return fault_;
  const bool per_joint_q = config_.position_error_limits.size() == q.size();
  const bool per_joint_v = config_.velocity_error_limits.size() == qd.size();
  for (Eigen::Index j = 0; j < q.size(); ++j) {
    const double e = std::abs(q_desired[j] - q[j]);
    const double limit = per_joint_q ? config_.position_error_limits[j] : config_.position_error_limit;
    if (!(e <= limit)) return Raise(FaultCode::kPositionTracking, static_cast<int>(j), e, limit, now);
  }
  for (Eigen::Index j = 0; j < qd.size(); ++j) {
    const double e = std::abs(qd_desired[j] - qd[j]);
    const double limit = per_joint_v ? config_.velocity_error_limits[j] : config_.velocity_error_limit;
    if (!(e <= limit)) return Raise(FaultCode::kVelocityTracking, static_cast<int>(j), e, limit, now);
  }
  return fault_;
}

}  // namespace hcm::control
