#include "hcm/robot/kinematics.hpp"

#include "internal.hpp"

namespace hcm::robot {

using internal::UpdateJointTransform;

void ForwardKinematics(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q) {
  const int n = model.dof();
  internal::CheckJointVector(model, q, "q");
  internal::CheckData(model, data);
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int i = 0; i < n; ++i) {
    RobotData::BodyState& s = data.body[i];
    UpdateJointTransform(model.bodies()[i], model.joints()[i].IsRotational(), q(i), s);
    p += R * s.p_parent;
    R = R * s.R_parent;
    data.X_base_body[i].linear() = R;
    data.X_base_body[i].translation() = p;
  }
  data.X_base_tcp = data.X_base_body[n - 1] * model.X_body_tcp();
}

void UpdateLinkPoses(const RobotModel& model, RobotData& data) {
  const auto& links = model.links();
  internal::CheckData(model, data);
  for (size_t k = 0; k < links.size(); ++k) {
    const LinkFrame& link = links[k];
    data.X_base_link[k] = link.body < 0 ? link.X_body_link : data.X_base_body[link.body] * link.X_body_link;
  }
}

namespace {

void FillJacobian(const RobotModel& model, RobotData& data, int last_body,
                  const Eigen::Isometry3d& X_base_point, JacobianFrame frame) {
  const Eigen::Vector3d& point = X_base_point.translation();
  for (int i = 0; i < model.dof(); ++i) {
    if (i > last_body) {
      data.jacobian.col(i).setZero();
      continue;
    }
    const Eigen::Vector3d z = data.X_base_body[i].linear().col(2);
    if (model.joints()[i].IsRotational()) {
      data.jacobian.col(i).head<3>() = z.cross(point - data.X_base_body[i].translation());
      data.jacobian.col(i).tail<3>() = z;
    } else {
      data.jacobian.col(i).head<3>() = z;
      data.jacobian.col(i).tail<3>().setZero();
    }
  }
  if (frame == JacobianFrame::kLocal) {
    const Eigen::Matrix3d Rt = X_base_point.linear().transpose();
    for (int i = 0; i <= last_body && i < model.dof(); ++i) {
      data.jacobian.col(i).head<3>() = Rt * data.jacobian.col(i).head<3>();
      data.jacobian.col(i).tail<3>() = Rt * data.jacobian.col(i).tail<3>();
    }
  }
}

}  // namespace

const Matrix6Xd& TcpJacobian(const RobotModel& model, RobotData& data, JacobianFrame frame) {
  FillJacobian(model, data, model.dof() - 1, data.X_base_tcp, frame);
  return data.jacobian;
}

const Matrix6Xd& FrameJacobian(const RobotModel& model, RobotData& data, int link_index,
                               const Eigen::Isometry3d& X_link_frame, JacobianFrame frame) {
  HCM_THROW_UNLESS(link_index >= 0 && link_index < static_cast<int>(model.links().size()),
                   "link index " << link_index << " is not one of robot '" << model.name() << "'s "
                                 << model.links().size() << " links");
  const LinkFrame& link = model.links()[link_index];
  const Eigen::Isometry3d X_base_frame =
      (link.body < 0 ? link.X_body_link : data.X_base_body[link.body] * link.X_body_link) * X_link_frame;
  FillJacobian(model, data, link.body, X_base_frame, frame);
  return data.jacobian;
}

namespace {

// Velocities and q̈ = 0 accelerations of the TCP in base axes: v (origin velocity), w, a (classical), dw.
void TcpMotion(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
               const Eigen::Ref<const Eigen::VectorXd>& qd, Eigen::Vector3d& v, Eigen::Vector3d& w,
               Eigen::Vector3d& a, Eigen::Vector3d& dw) {
  ForwardKinematics(model, data, q);
  v.setZero();
  w.setZero();
  a.setZero();
  dw.setZero();
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  auto advance = [&](const Eigen::Vector3d& next_origin) {
    const Eigen::Vector3d r = next_origin - origin;
    a += dw.cross(r) + w.cross(w.cross(r));
    v += w.cross(r);
    origin = next_origin;
  };
  for (int i = 0; i < model.dof(); ++i) {
    advance(data.X_base_body[i].translation());
    const Eigen::Vector3d z = data.X_base_body[i].linear().col(2);
    if (model.joints()[i].IsRotational()) {
      dw += w.cross(z) * qd(i);
      w += z * qd(i);
    } else {
      a += 2.0 * w.cross(z) * qd(i);
      v += z * qd(i);
    }
  }
  advance(data.X_base_tcp.translation());
}

}  // namespace

Vector6d TcpJacobianDotTimesQdot(const RobotModel& model, RobotData& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& qd, JacobianFrame frame) {
  Eigen::Vector3d v, w, a, dw;
  TcpMotion(model, data, q, qd, v, w, a, dw);
  Vector6d out;
  if (frame == JacobianFrame::kWorldAligned) {
    out << a, dw;
  } else {
    // d/dt (Rᵀ J) q̇ = Rᵀ (J̇ q̇) − Rᵀ (ω × (J q̇)).
    const Eigen::Matrix3d Rt = data.X_base_tcp.linear().transpose();
    out << Rt * (a - w.cross(v)), Rt * dw;
  }
  return out;
}

Vector6d TcpTwist(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                  const Eigen::Ref<const Eigen::VectorXd>& qd, JacobianFrame frame) {
  Eigen::Vector3d v, w, a, dw;
  TcpMotion(model, data, q, qd, v, w, a, dw);
  Vector6d out;
  if (frame == JacobianFrame::kWorldAligned) {
    out << v, w;
  } else {
    const Eigen::Matrix3d Rt = data.X_base_tcp.linear().transpose();
    out << Rt * v, Rt * w;
  }
  return out;
}

Vector6d PoseError(const Eigen::Isometry3d& X_base_target, const Eigen::Isometry3d& X_base_current) {
  Vector6d e;
  e.head<3>() = X_base_target.translation() - X_base_current.translation();
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(X_base_target.linear() * X_base_current.linear().transpose()));
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

}  // namespace hcm::robot
