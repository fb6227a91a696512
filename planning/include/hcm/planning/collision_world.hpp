// Collision world of static primitives (boxes, cylinders, spheres) and their exact signed distances.
//
// Frames and units: every pose is X_WO, the pose of the obstacle frame O in the world (planning) frame W,
// which for the robot checker is the robot model's base (URDF root) frame. Metres throughout.
//  * Box: full side lengths `size` along O's x, y, z; centred at O's origin.
//  * Cylinder: `radius` and full `length` along O's z; centred at O's origin.
//  * Sphere: `radius`, centred at O's origin (orientation ignored).
// Signed distance: > 0 outside (Euclidean distance to the surface), < 0 inside (minus the depth to the
// nearest surface point), 0 on the surface. The gradient is the unit outward direction in W (for points on
// medial sets one of the equally valid directions is returned).
//
// Meshes: AddMesh keeps a triangle-mesh obstacle (for the exact FCL validation, exact_validator.hpp) and, by
// default, adds its bounding box (axis-aligned in the mesh frame, so it contains the mesh) as a proxy
// primitive with Primitive::mesh = the mesh's index: the sphere checker and everything else that only knows
// primitives sees the box; the exact validator checks the mesh instead. With MeshProxy::kNone the caller
// represents the mesh for the sphere model by primitives of their own (or not at all): only the exact
// validation sees the mesh then.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::planning {

enum class PrimitiveType { kBox, kCylinder, kSphere };

struct Primitive {
  PrimitiveType type = PrimitiveType::kBox;
  std::string name;  // for messages ("side_cap", "Can1/0", ...)
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box only: full side lengths, m
  double radius = 0.0;                             // cylinder, sphere, m
  double length = 0.0;                             // cylinder only: full length along z, m
  int mesh = -1;  // >= 0: this box is the bounding-box proxy of meshes()[mesh] (set by AddMesh only)

  static Primitive Box(std::string name, const Eigen::Isometry3d& X_WO, const Eigen::Vector3d& size);
  static Primitive Cylinder(std::string name, const Eigen::Isometry3d& X_WO, double radius, double length);
  static Primitive Sphere(std::string name, const Eigen::Vector3d& centre, double radius);

  // Dimensions positive and finite, rotation orthonormal. On failure *why names the primitive and field.
  bool IsValid(std::string* why) const;
  // Radius of a sphere about X_WO's origin that contains the primitive.
  double BoundingRadius() const;
};

// Signed distance from point p_W to the primitive, and optionally its gradient (unit, in W).
double SignedDistance(const Primitive& primitive, const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W);

// A closed triangle mesh obstacle: the mesh in its frame O (metres), posed by X_WO.
struct MeshObstacle {
  std::string name;
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  int proxy = -1;  // index into primitives() of its bounding-box proxy, -1 without one
  // A non-empty mesh and a finite rigid pose; on failure *why names the mesh.
  bool IsValid(std::string* why) const;
};

enum class MeshProxy { kBoundingBox, kNone };

// A set of primitives and meshes. Adding an invalid primitive or mesh throws std::invalid_argument with the
// reason.
class CollisionWorld {
 public:
  // Adds a primitive (its `mesh` field is reset to -1: proxies come from AddMesh only).
  void Add(const Primitive& primitive);
  // Adds a mesh obstacle (see the header comment); returns its index in meshes().
  int AddMesh(MeshObstacle mesh, MeshProxy proxy = MeshProxy::kBoundingBox);
  // Adds every primitive and mesh of `other` (proxies stay linked to their meshes).
  void Append(const CollisionWorld& other);
  void Clear() {
    primitives_.clear();
    meshes_.clear();
  }
  const std::vector<Primitive>& primitives() const { return primitives_; }
  const std::vector<MeshObstacle>& meshes() const { return meshes_; }
  int size() const { return static_cast<int>(primitives_.size()); }

  // Minimum signed distance over all primitives (+inf for an empty world); *index gets the argmin (-1 if
  // empty) and *gradient_W its gradient.
  double SignedDistance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W = nullptr,
                        int* index = nullptr) const;

 private:
  std::vector<Primitive> primitives_;
  std::vector<MeshObstacle> meshes_;
};

}  // namespace hcm::planning
