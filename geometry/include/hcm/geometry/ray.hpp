// Ray intersection: against triangles and meshes (Möller–Trumbore, double precision) and analytically
// against spheres, boxes and cylinders. Written as simple, exact test oracles (the mesh query is a brute
// force loop over all faces, O(faces)); not an acceleration structure.
//
// A ray is p(t) = origin + t·direction for t ≥ t_min; `direction` need not be unit length (t is then in
// units of |direction|). A hit reports the smallest such t, the hit point and the unit outward normal of
// the surface there (for triangles, the face's right-hand-rule normal, whichever side was hit).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::geometry {

struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double t_min = 0.0;
};

struct RayHit {
  double t = 0.0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  /// Face index for mesh queries; −1 for analytic primitives.
  int face = -1;
};

/// Intersection with triangle (a, b, c), both sides. Rays parallel to the plane (|det| tiny) miss.
std::optional<RayHit> IntersectRayTriangle(const Ray& ray, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c);

/// Nearest intersection with any face of `mesh` posed at X_WM (mesh frame M in the ray's frame W).
std::optional<RayHit> IntersectRayMesh(const Ray& ray, const TriangleMesh& mesh,
                                       const Eigen::Isometry3d& X_WM = Eigen::Isometry3d::Identity());

/// Sphere of `radius` centred at `center`. From inside, the exit point is reported (normal outward).
std::optional<RayHit> IntersectRaySphere(const Ray& ray, const Eigen::Vector3d& center, double radius);

/// Box of edge lengths `size`, centred on the origin of frame B and aligned with its axes, posed at X_WB.
std::optional<RayHit> IntersectRayBox(const Ray& ray, const Eigen::Isometry3d& X_WB,
                                      const Eigen::Vector3d& size);

/// Solid capped cylinder of `radius` along the z axis of frame C, z ∈ [−length/2, length/2], posed at X_WC.
std::optional<RayHit> IntersectRayCylinder(const Ray& ray, const Eigen::Isometry3d& X_WC, double radius,
                                           double length);

}  // namespace hcm::geometry
