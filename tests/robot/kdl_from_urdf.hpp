// Test/bench helper: builds an orocos-KDL chain straight from a URDF file with urdfdom (what ROS's
// kdl_parser does), independently of hcm::robot's own model building. Used as the dynamics oracle.
#pragma once

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <kdl/segment.hpp>
#include <stdexcept>
#include <string>
#include <vector>

namespace hcm::robot::testing {

inline KDL::Frame ToKdl(const urdf::Pose& pose) {
  return KDL::Frame(
      KDL::Rotation::Quaternion(pose.rotation.x, pose.rotation.y, pose.rotation.z, pose.rotation.w),
      KDL::Vector(pose.position.x, pose.position.y, pose.position.z));
}

inline KDL::RigidBodyInertia ToKdl(const urdf::InertialSharedPtr& inertial) {
  if (!inertial) return KDL::RigidBodyInertia();
  const KDL::Frame origin = ToKdl(inertial->origin);
  const KDL::RotationalInertia about_com(inertial->ixx, inertial->iyy, inertial->izz, inertial->ixy,
                                         inertial->ixz, inertial->iyz);
  return origin * KDL::RigidBodyInertia(inertial->mass, KDL::Vector::Zero(), about_com);
}

// The chain from the URDF root to tip_link; armature (one per movable joint, may be empty) goes into
// KDL::Joint's inertia. Throws std::runtime_error if the file cannot be parsed.
inline KDL::Chain KdlChainFromUrdf(const std::string& urdf_path, const std::string& tip_link,
                                   const std::vector<double>& armature = {}) {
  // urdfdom knows no <capsule> and logs each one; the collision elements do not matter here.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDFFile(urdf_path);
  if (!model) throw std::runtime_error("KdlChainFromUrdf: cannot parse " + urdf_path);
  std::vector<urdf::LinkConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr link = model->getLink(tip_link); link && link->getParent();
       link = link->getParent()) {
    path.insert(path.begin(), link);
  }
  KDL::Chain chain;
  size_t movable = 0;
  for (const urdf::LinkConstSharedPtr& link : path) {
    const urdf::JointConstSharedPtr& joint = link->parent_joint;
    const KDL::Frame X_parent_joint = ToKdl(joint->parent_to_joint_origin_transform);
    const KDL::Vector axis = X_parent_joint.M * KDL::Vector(joint->axis.x, joint->axis.y, joint->axis.z);
    KDL::Joint kdl_joint(joint->name, KDL::Joint::None);
    const bool rotational = joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS;
    const bool prismatic = joint->type == urdf::Joint::PRISMATIC;
    if (rotational || prismatic) {
      const double a = movable < armature.size() ? armature[movable] : 0.0;
      kdl_joint = KDL::Joint(joint->name, X_parent_joint.p, axis,
                             rotational ? KDL::Joint::RotAxis : KDL::Joint::TransAxis, 1.0, 0.0, a);
      ++movable;
    }
    chain.addSegment(KDL::Segment(link->name, kdl_joint, X_parent_joint, ToKdl(link->inertial)));
  }
  return chain;
}

}  // namespace hcm::robot::testing
