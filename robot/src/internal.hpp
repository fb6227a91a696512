// Small helpers shared by the kinematics and dynamics recursions (not part of the public API).
#pragma once

#include <cmath>

#include "hcm/common/throw.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::robot::internal {

// A joint-space vector passed in must have one entry per DOF (caller's mistake otherwise: throws).
inline void CheckJointVector(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& v,
                             const char* name) {
  HCM_THROW_UNLESS(v.size() == model.dof(), name << " has " << v.size() << " entries; robot '" << model.name()
                                                 << "' has " << model.dof() << " DOF");
}

// The RobotData must have been made for this model (RobotData(model)).
inline void CheckData(const RobotModel& model, const RobotData& data) {
  HCM_THROW_UNLESS(
      static_cast<int>(data.body.size()) == model.dof() && data.X_base_link.size() == model.links().size(),
      "the RobotData was made for another model than robot '" << model.name() << "' (" << data.body.size()
                                                              << " bodies, not " << model.dof() << ")");
}

// z × v for the unit z axis.
inline Eigen::Vector3d CrossZ(const Eigen::Vector3d& v) { return Eigen::Vector3d(-v.y(), v.x(), 0.0); }

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

// Pose of body i in its parent at joint position q: X_parent_body0 · (rotation about / translation along z).
inline void UpdateJointTransform(const Body& body, bool rotational, double q, RobotData::BodyState& state) {
  const auto C = body.X_parent_body0.linear();
  if (rotational) {
    double s, c;
    ::sincos(q, &s, &c);  // glibc: one call for both
    state.R_parent.col(0) = c * C.col(0) + s * C.col(1);
    state.R_parent.col(1) = c * C.col(1) - s * C.col(0);
    state.R_parent.col(2) = C.col(2);
    state.p_parent = body.X_parent_body0.translation();
  } else {
    state.R_parent = C;
    state.p_parent = body.X_parent_body0.translation() + q * C.col(2);
  }
}

// The rigid inertia the dynamics use for body i (the payload-augmented one for the last body).
inline const SpatialInertia& BodyInertia(const RobotModel& model, const RobotData& data, int i) {
  if (i == model.dof() - 1 && data.has_payload()) return data.last_body_with_payload;
  return model.bodies()[i].spatial;
}

}  // namespace hcm::robot::internal
