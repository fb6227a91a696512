#include "hcm/robot/data.hpp"

#include <stdexcept>

namespace hcm::robot {

RobotData::RobotData(const RobotModel& model)
    : X_base_body(model.dof(), Eigen::Isometry3d::Identity()),
      X_base_link(model.links().size(), Eigen::Isometry3d::Identity()),
      jacobian(Matrix6Xd::Zero(6, model.dof())),
      tau(Eigen::VectorXd::Zero(model.dof())),
      mass_matrix(Eigen::MatrixXd::Zero(model.dof(), model.dof())),
      qdd(Eigen::VectorXd::Zero(model.dof())),
      body(model.dof()) {
  for (BodyState& state : body) {
    state.R_parent.setIdentity();
    state.p_parent.setZero();
    state.w.setZero();
    state.dw.setZero();
    state.v.setZero();
    state.dv.setZero();
    state.f.setZero();
    state.n.setZero();
  }
}

void RobotData::AttachPayload(const RobotModel& model, const Payload& payload) {
  std::string why;
  if (!payload.IsValid(&why)) throw std::invalid_argument("AttachPayload: " + why);
  payload_ = payload;
  has_payload_ = true;
  Inertia last = model.bodies().back().inertia;
  if (payload.mass > 0.0) {
    last = last + Inertia{payload.mass, payload.com_in_tcp, payload.inertia_about_com}.Transformed(
                      model.X_body_tcp());
  }
  last_body_with_payload = SpatialInertia::From(last);
}

void RobotData::DetachPayload(const RobotModel& model) {
  has_payload_ = false;
  payload_ = Payload{};
  last_body_with_payload = model.bodies().back().spatial;
}

}  // namespace hcm::robot
