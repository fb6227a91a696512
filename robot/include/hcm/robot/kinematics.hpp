// Forward kinematics and Jacobians. All poses are in the base (URDF root) frame. Twists and Jacobian rows
// are ordered [linear (3); angular (3)].
//  * kWorldAligned: the velocity of the frame origin and the angular velocity, both in base axes
//    (Pinocchio's LOCAL_WORLD_ALIGNED; what KDL's ChainJntToJacSolver returns for the tip).
//  * kLocal: the same two vectors in the frame's own axes (the "body" Jacobian of that frame).
// Vectors q, qd must have model.dof() entries and the RobotData must be made for the model, or
// std::invalid_argument names the mistake (in every build). No heap allocation.
#pragma once

#include <Eigen/Core>

#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::robot {

enum class JacobianFrame { kWorldAligned, kLocal };

// Poses of all bodies and of the TCP: fills data.X_base_body and data.X_base_tcp.
void ForwardKinematics(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q);

// After ForwardKinematics: fills data.X_base_link for every URDF link (for collision spheres).
void UpdateLinkPoses(const RobotModel& model, RobotData& data);

// After ForwardKinematics: the 6 x dof Jacobian of the TCP into data.jacobian.
const Matrix6Xd& TcpJacobian(const RobotModel& model, RobotData& data, JacobianFrame frame);

// After ForwardKinematics: the Jacobian of the point X_link_frame (a frame rigidly attached to link
// link_index) into data.jacobian; columns of joints after the link's body are zero.
const Matrix6Xd& FrameJacobian(const RobotModel& model, RobotData& data, int link_index,
                               const Eigen::Isometry3d& X_link_frame, JacobianFrame frame);

// J̇(q, q̇)·q̇ of the TCP (classical acceleration of the TCP origin and angular acceleration at q̈ = 0),
// in the given frame convention. Also runs ForwardKinematics.
Vector6d TcpJacobianDotTimesQdot(const RobotModel& model, RobotData& data,
                                 const Eigen::Ref<const Eigen::VectorXd>& q,
                                 const Eigen::Ref<const Eigen::VectorXd>& qd, JacobianFrame frame);

// TCP twist J(q)·q̇ in the given convention (runs ForwardKinematics).
Vector6d TcpTwist(const RobotModel& model, RobotData& data, const Eigen::Ref<const Eigen::VectorXd>& q,
                  const Eigen::Ref<const Eigen::VectorXd>& qd, JacobianFrame frame);

// Pose error as a 6-vector [p_target - p; log(R_target R^T)] in base axes (the IK residual).
Vector6d PoseError(const Eigen::Isometry3d& X_base_target, const Eigen::Isometry3d& X_base_current);

}  // namespace hcm::robot
