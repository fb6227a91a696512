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
#pragma once

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace hcm::planning {

enum class PrimitiveType { kBox, kCylinder, kSphere };

struct Primitive {
  PrimitiveType type = PrimitiveType::kBox;
  std::string name;  // for messages ("side_cap", "Can1/0", ...)
  Eigen::Isometry3d X_WO = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box only: full side lengths, m
  double radius = 0.0;                             // cylinder, sphere, m
  double length = 0.0;                             // cylinder only: full length along z, m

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

// A set of primitives. Adding an invalid primitive throws std::invalid_argument with the reason.
class CollisionWorld {
 public:
  void Add(const Primitive& primitive);
  void Clear() { primitives_.clear(); }
  const std::vector<Primitive>& primitives() const { return primitives_; }
  int size() const { return static_cast<int>(primitives_.size()); }

  // Minimum signed distance over all primitives (+inf for an empty world); *index gets the argmin (-1 if
  // empty) and *gradient_W its gradient.
  double SignedDistance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W = nullptr,
                        int* index = nullptr) const;

 private:
  std::vector<Primitive> primitives_;
};

}  // namespace hcm::planning
