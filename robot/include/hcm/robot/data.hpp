// RobotData: the mutable workspace of one RobotModel (the Model/Data split of Pinocchio). Construct it
// once; every kinematics/dynamics call after that reuses its buffers and allocates nothing.
// A RobotData is tied to the model it was built from (same dof and link count; checked by assert).
// Not thread-safe: use one RobotData per thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "hcm/robot/model.hpp"

namespace hcm::robot {

using Matrix6Xd = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

class RobotData {
 public:
  explicit RobotData(const RobotModel& model);

  // Run-time payload at the TCP: changes the last body's inertia for all dynamics calls on this data.
  // Throws std::invalid_argument (with the reason) for a non-physical payload.
  void AttachPayload(const RobotModel& model, const Payload& payload);
  void DetachPayload(const RobotModel& model);
  bool has_payload() const { return has_payload_; }
  const Payload& payload() const { return payload_; }

  // ---- Outputs (valid after the call that fills them) ----
  std::vector<Eigen::Isometry3d> X_base_body;  // ForwardKinematics: body frames
  std::vector<Eigen::Isometry3d> X_base_link;  // UpdateLinkPoses: every URDF link frame (model.links())
  Eigen::Isometry3d X_base_tcp = Eigen::Isometry3d::Identity();  // ForwardKinematics
  Matrix6Xd jacobian;           // TcpJacobian / FrameJacobian: 6 x dof, rows [linear; angular]
  Eigen::VectorXd tau;          // Rnea, NonlinearEffects, Gravity
  Eigen::MatrixXd mass_matrix;  // Crba: dof x dof, symmetric, armature on the diagonal
  Eigen::VectorXd qdd;          // Aba

  // ---- Workspace (implementation detail; body frames, parent->child quantities) ----
  struct BodyState {
    Eigen::Matrix3d R_parent;  // rotation of the body frame in its parent body frame
    Eigen::Vector3d p_parent;  // body origin in its parent body frame
    Eigen::Vector3d w, dw;     // angular velocity / acceleration (body frame)
    Eigen::Vector3d v, dv;     // linear velocity / acceleration of the origin (body frame)
    Eigen::Vector3d f, n;      // force / moment about the origin (body frame)
    // Composite rigid inertia (CRBA): mass, first moment, rotational inertia about the origin.
    double mc = 0.0;
    Eigen::Vector3d hc;
    Eigen::Matrix3d Ic;
    // Articulated inertia and bias force (ABA), spatial angular-first convention, about the origin.
    Eigen::Matrix<double, 6, 6> IA;
    Eigen::Matrix<double, 6, 1> pA;
    Eigen::Vector3d c_w, c_v;  // velocity-product acceleration
    Eigen::Matrix<double, 6, 1> U;
    double D = 0.0, u = 0.0;
  };
  std::vector<BodyState> body;
  // The last body's inertia including the attached payload (used instead of the model's when attached).
  SpatialInertia last_body_with_payload;

 private:
  bool has_payload_ = false;
  Payload payload_;
};

}  // namespace hcm::robot
