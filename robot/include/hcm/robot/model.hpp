// RobotModel: the immutable description of a serial manipulator read from URDF (through urdfdom).
//
// Conventions (all SI: m, rad, kg, s, N, N·m):
//  * X_AB is the pose of frame B in frame A (Eigen::Isometry3d). "base" is the URDF root link frame;
//    every pose this module returns is expressed in it.
//  * The model is the chain from the root link to a tip link (chosen by name, or the deepest leaf). Each
//    movable joint on that chain (revolute, continuous, prismatic) is one degree of freedom, in chain order.
//    Fixed joints are merged: the child's inertia is added to the body it is welded to, and the child's
//    frame stays available as a link frame. Links hanging off the chain are welded the same way; any
//    movable joint off the chain is locked at 0 (and reported in locked_joints()).
//  * Internally every moving body has a "body frame" whose z axis is the joint axis (a constant rotation
//    of the URDF child-link frame); this keeps the recursions cheap. Users rarely need it: link poses,
//    inertias and Jacobians are offered in URDF link frames.
//  * The tool centre point (TCP) is the tip link composed with an optional fixed offset X_tip_tcp.
//
// Extra per-joint data that URDF cannot hold (acceleration, jerk, torque-rate limits, armature, friction),
// an optional tool offset, and analytic-IK parameters are read from "<urdf stem>.limits.yaml" beside the
// URDF when it exists (format: docs/robot.md).
//
// Collision meshes (<collision><geometry><mesh filename=... scale=.../>) are resolved (resource.hpp: relative
// to the URDF, package:// through LoadOptions::package_path and $HCM_PACKAGE_PATH, file://), read
// (geometry::ReadMesh: STL, OBJ, DAE, PLY, OFF), scaled and covered by spheres (CoverMeshWithSpheres) at load
// time; a mesh that cannot be resolved or read is an error naming the link and the file (kMeshError).
//
// Errors: loading throws RobotModelError whose message names the file and the offending link or joint.
#pragma once

#include <Eigen/Geometry>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hcm/robot/collision.hpp"

namespace hcm::robot {

// Why a model could not be built; RobotModelError::code() tells callers which case it was.
enum class ModelErrorCode {
  kFileNotFound,
  kParseError,        // not XML, or urdfdom rejected it
  kKinematicLoop,     // a link with two parent joints, or no root
  kUnknownJointType,  // planar, floating or an unknown type string on the chain
  kMissingInertial,   // a moving body without mass
  kNonPhysicalInertial,
  kUnknownLink,     // a requested tip link that does not exist
  kInvalidLimits,   // bad limits YAML or inconsistent URDF limits
  kMeshError,       // a collision mesh that cannot be resolved or read, or a bad scale attribute
  kInvalidOptions,  // LoadOptions::IsValid failed
};

class RobotModelError : public std::runtime_error {
 public:
  RobotModelError(ModelErrorCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  ModelErrorCode code() const { return code_; }

 private:
  ModelErrorCode code_;
};

enum class JointType { kRevolute, kContinuous, kPrismatic };

constexpr double kNoLimit = std::numeric_limits<double>::infinity();

// Per-joint limits. Units: rad, rad/s, ... for rotational joints; m, m/s, ... for prismatic ones; effort in
// N·m or N. kNoLimit (= +inf) where the source gives none (position limits of continuous joints are ±inf).
struct JointLimits {
  double position_min = -kNoLimit;
  double position_max = kNoLimit;
  double velocity = kNoLimit;
  double acceleration = kNoLimit;  // from the limits YAML
  double jerk = kNoLimit;          // from the limits YAML
  double effort = kNoLimit;
  double effort_rate = kNoLimit;  // "torque_rate" in the limits YAML, N·m/s
};

// Smoothed Coulomb friction (the Gaz et al. 2019 model):
// tau_f(qd) = phi1 / (1 + exp(-phi2 (qd + phi3))) - phi1 / (1 + exp(-phi2 phi3)), plus viscous·qd.
// It opposes nothing by itself: it is the torque the joint *consumes*; a simulator subtracts it.
struct JointFriction {
  double phi1 = 0.0;
  double phi2 = 0.0;
  double phi3 = 0.0;
  double viscous = 0.0;
  double Torque(double joint_velocity) const;
};

struct Joint {
  std::string name;
  JointType type = JointType::kRevolute;
  std::string parent_link;
  std::string child_link;
  JointLimits limits;
  double armature = 0.0;  // rotor inertia reflected to the joint, kg·m² (or kg): added to M's diagonal
  JointFriction friction;
  bool IsRotational() const { return type != JointType::kPrismatic; }
};

// Rigid-body inertia expressed in some frame F: mass, centre of mass in F, rotational inertia about the
// COM with axes parallel to F.
struct Inertia {
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_com = Eigen::Matrix3d::Zero();

  // The same body expressed in frame G, given X_GF.
  Inertia Transformed(const Eigen::Isometry3d& X_GF) const;
  // Sum of two bodies expressed in the same frame.
  Inertia operator+(const Inertia& other) const;
  // Rotational inertia about the frame origin.
  Eigen::Matrix3d InertiaAboutOrigin() const;
  // mass > 0, inertia symmetric positive definite, principal moments satisfying the triangle inequality.
  // On failure *why says which condition failed.
  bool IsPhysical(std::string* why) const;
};

// A payload rigidly held at the TCP: mass, COM and inertia about the COM in the TCP frame.
struct Payload {
  double mass = 0.0;
  Eigen::Vector3d com_in_tcp = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia_about_com = Eigen::Matrix3d::Zero();
  // mass >= 0; when mass > 0 a physical inertia or exactly zero (a point mass).
  bool IsValid(std::string* why) const;
};

// Every URDF link becomes a frame rigidly attached to one moving body (or to the fixed base: body == -1).
struct LinkFrame {
  std::string name;
  int body = -1;  // index into bodies(), -1 = fixed to the base
  Eigen::Isometry3d X_body_link = Eigen::Isometry3d::Identity();  // link frame in the body frame
  std::vector<CollisionShape> collision;                          // in the link frame
  std::vector<Sphere> spheres;                                    // sphere decomposition, in the link frame
};

// Inertia in the form the recursions use: mass, first moment m·c and rotational inertia about the frame
// origin.
struct SpatialInertia {
  double mass = 0.0;
  Eigen::Vector3d first_moment = Eigen::Vector3d::Zero();
  Eigen::Matrix3d about_origin = Eigen::Matrix3d::Zero();
  static SpatialInertia From(const Inertia& inertia);
};

// A moving body: the child link of one chain joint plus everything welded to it.
struct Body {
  int link = -1;  // index into links() of the joint's child link
  // Pose of this body frame in the parent body frame (or base) at q = 0; the joint moves along/about its z.
  Eigen::Isometry3d X_parent_body0 = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_link_body = Eigen::Isometry3d::Identity();  // body frame in the child-link frame
  Inertia inertia;         // in the body frame, including welded children
  SpatialInertia spatial;  // the same, in recursion form
};

struct LoadOptions {
  std::string tip_link;          // empty: the leaf with the most movable joints above it (ties: by name)
  std::string limits_yaml;       // empty: "<urdf stem>.limits.yaml" beside the URDF, if it exists
  bool has_tool_offset = false;  // true: X_tip_tcp below overrides the YAML's tool section
  Eigen::Isometry3d X_tip_tcp = Eigen::Isometry3d::Identity();
  Eigen::Vector3d gravity = Eigen::Vector3d(0.0, 0.0, -9.81);  // in the base frame, m/s²
  // false (default): an <inertial> with mass 0 is an error. true: such a link is a massless frame and its
  // (meaningless) inertia tensor is ignored; needed for e.g. the MotionBenchMaker URDFs.
  bool allow_zero_mass_links = false;
  // Collision meshes (resource.hpp): package:// is looked up in these directories first, then in
  // $HCM_PACKAGE_PATH when use_package_path_environment. Each must be an existing directory.
  std::vector<std::string> package_path;
  bool use_package_path_environment = true;
  // Relative mesh paths resolve against this directory (must exist when set). Empty: FromUrdfFile uses the
  // URDF's own directory; for FromUrdfString a relative mesh path is then an error.
  std::string base_directory;
  SphereCoverOptions sphere_cover;  // how mesh collision shapes are covered by spheres
  // Per link name, replaces sphere_cover for that link's meshes (e.g. a tighter cover for the tool, whose
  // spheres become the grasp planner's tool model). A name the URDF does not have is kInvalidOptions.
  std::map<std::string, SphereCoverOptions> link_sphere_cover;
  // Checked by FromUrdfFile/FromUrdfString before anything is read (kInvalidOptions): finite gravity, a
  // finite rigid X_tip_tcp when has_tool_offset, existing package_path and base_directory directories,
  // valid sphere_cover and link_sphere_cover (the link names are checked against the URDF when it is read).
  bool IsValid(std::string* why) const;
};

// Parameters for the closed-form solvers (ik.hpp), from the limits YAML's "analytic_ik" section.
struct AnalyticIkParameters {
  std::string type;  // "", "ur6r" or "scara"
  std::map<std::string, double> values;
};

class RobotModel {
 public:
  // Loads a URDF file. Throws RobotModelError (message names the file and the link/joint).
  static RobotModel FromUrdfFile(const std::string& path, const LoadOptions& options = {});
  // Same from a string; limits_yaml in options is read if given (no implicit file beside it).
  static RobotModel FromUrdfString(const std::string& urdf_xml, const LoadOptions& options = {});

  const std::string& name() const { return name_; }
  int dof() const { return static_cast<int>(joints_.size()); }
  const std::vector<Joint>& joints() const { return joints_; }
  const std::vector<Body>& bodies() const { return bodies_; }
  const std::vector<LinkFrame>& links() const { return links_; }
  const std::vector<std::string>& locked_joints() const { return locked_joints_; }
  const std::string& root_link() const { return links_.front().name; }
  const std::string& tip_link() const { return links_[tip_link_].name; }
  int tip_link_index() const { return tip_link_; }
  const Eigen::Isometry3d& X_tip_tcp() const { return X_tip_tcp_; }
  // TCP pose in the last body frame.
  const Eigen::Isometry3d& X_body_tcp() const { return X_body_tcp_; }
  const Eigen::Vector3d& gravity() const { return gravity_; }
  const AnalyticIkParameters& analytic_ik() const { return analytic_ik_; }
  const std::string& source() const { return source_; }

  // Index into links() of a link name; -1 if the model has no such link.
  int FindLink(std::string_view link_name) const;
  // Index into joints() of a joint name; -1 if absent.
  int FindJoint(std::string_view joint_name) const;
  // Inertia of body i expressed in its joint's child-link frame (URDF convention).
  Inertia BodyInertiaInLinkFrame(int body) const;

  Eigen::VectorXd PositionMin() const;
  Eigen::VectorXd PositionMax() const;
  Eigen::VectorXd VelocityLimits() const;
  Eigen::VectorXd EffortLimits() const;
  Eigen::VectorXd Armature() const;
  // True when every q_i is within [min - tolerance, max + tolerance].
  bool WithinLimits(const Eigen::VectorXd& q, double tolerance = 0.0) const;

  // Copies for a simulator's "true" plant or a controller's nominal model.
  // All masses and rotational inertias scaled by factor (> 0; COMs unchanged).
  RobotModel WithScaledInertials(double factor) const;
  // Replaces body i's inertia (given in the child-link frame); throws std::invalid_argument if non-physical.
  RobotModel WithBodyInertia(int body, const Inertia& inertia_in_link) const;
  // A payload welded permanently at the TCP (use RobotData::AttachPayload for run-time changes).
  RobotModel WithPayload(const Payload& payload) const;
  RobotModel WithToolOffset(const Eigen::Isometry3d& X_tip_tcp) const;
  RobotModel WithArmature(const Eigen::VectorXd& armature) const;
  // Extra collision spheres on link `link` (index into links(); centres in that link's frame), after its own:
  // e.g. a held workpiece at the TCP for planning. Throws std::invalid_argument for a bad index or a sphere
  // that is not finite with radius > 0.
  RobotModel WithLinkSpheres(int link, const std::vector<Sphere>& spheres) const;

 private:
  friend class ModelBuilder;
  RobotModel() = default;

  std::string name_;
  std::string source_;
  std::vector<Joint> joints_;
  std::vector<Body> bodies_;
  std::vector<LinkFrame> links_;  // links_[0] is the root
  std::vector<std::string> locked_joints_;
  int tip_link_ = 0;
  Eigen::Isometry3d X_tip_tcp_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d X_body_tcp_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d gravity_ = Eigen::Vector3d(0.0, 0.0, -9.81);
  AnalyticIkParameters analytic_ik_;
};

}  // namespace hcm::robot
