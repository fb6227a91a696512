// Collision geometry of a robot: URDF <collision> primitives per link, a sphere decomposition per link
// (read from a spherized URDF or generated from the primitives), and the link pairs that never need a
// self-collision check (from an SRDF and/or from adjacency).
//
// Frames: every shape and sphere is expressed in its URDF link frame (X_link_shape / centre_in_link).
// Units: metres.
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <utility>
#include <vector>

namespace hcm::robot {

class RobotModel;

enum class ShapeType { kSphere, kBox, kCylinder, kCapsule, kMesh };

// One <collision> element. Dimensions by type: sphere radius; box size (full edge lengths, x y z);
// cylinder and capsule radius + length (along the shape's z; a capsule's length excludes the caps);
// mesh: filename and scale (no spheres are generated for meshes).
struct CollisionShape {
  ShapeType type = ShapeType::kSphere;
  Eigen::Isometry3d X_link_shape = Eigen::Isometry3d::Identity();
  double radius = 0.0;
  double length = 0.0;
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();
  std::string mesh_filename;
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
};

struct Sphere {
  Eigen::Vector3d centre_in_link = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

// Spheres that contain the primitive (conservative cover; a sphere shape maps to itself). Boxes are covered
// by a grid of spheres whose radius is the half-diagonal of a cell; cylinders and capsules by spheres along
// the axis spaced at most one radius apart. Meshes yield no spheres.
std::vector<Sphere> SpheresCovering(const CollisionShape& shape);

// A pair of link names whose self-collision is never checked, names ordered (first < second).
using LinkPair = std::pair<std::string, std::string>;

struct SelfCollisionOptions {
  bool skip_same_body = true;          // links welded to the same body (or both to the base) never collide
  bool skip_adjacent = true;           // bodies one joint apart
  bool skip_two_joints_apart = false;  // bodies two joints apart (off by default: they can collide)
};

// Reads the <disable_collisions link1=".." link2=".."/> entries of an SRDF file. Throws std::runtime_error
// naming the file if it cannot be read or parsed. Pairs naming links the model lacks are dropped.
std::vector<LinkPair> ReadSrdfDisabledPairs(const std::string& srdf_path, const RobotModel& model);

// Pairs to skip from the model's structure (per options), merged with extra pairs (e.g. from an SRDF);
// sorted and unique.
std::vector<LinkPair> DisabledCollisionPairs(const RobotModel& model, const SelfCollisionOptions& options,
                                             const std::vector<LinkPair>& extra = {});

// The link pairs (indices into model.links(), i < j) that both carry spheres and are not disabled.
std::vector<std::pair<int, int>> SelfCollisionCheckPairs(const RobotModel& model,
                                                         const std::vector<LinkPair>& disabled);

int TotalSphereCount(const RobotModel& model);

}  // namespace hcm::robot
