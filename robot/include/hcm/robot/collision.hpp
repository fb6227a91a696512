// Collision geometry of a robot: URDF <collision> primitives and meshes per link, a sphere decomposition per
// link (read from a spherized URDF or generated from the shapes: a conservative cover of each primitive and
// of each mesh), and the link pairs that never need a self-collision check (from an SRDF and/or from
// adjacency).
//
// Frames: every shape and sphere is expressed in its URDF link frame (X_link_shape / centre_in_link); a
// mesh's vertices are in its shape frame (the <collision>'s <origin>), the URDF scale applied.
// Units: metres.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::robot {

class RobotModel;

enum class ShapeType { kSphere, kBox, kCylinder, kCapsule, kMesh };

// How tight a mesh's sphere cover is (see CoverMeshWithSpheres), for reports.
struct SphereCoverStats {
  int spheres = 0;
  int mesh_faces = 0;
  int surface_elements = 0;  // sub-triangles the surface was split into (each inside one sphere)
  int interior_points = 0;   // grid points inside the solid, each inside a sphere (0 for an open mesh)
  bool closed = false;       // every edge shared by exactly two faces
  // m, max over the spheres of (radius - depth of the centre inside the solid): a bound on how far the cover
  // reaches beyond the solid (closed mesh) or beyond the surface (open mesh).
  double max_excess_bound = 0.0;
  // Volume of the union of the spheres over the mesh's enclosed volume (grid estimate, 64 cells along the
  // union's longest bounding-box edge; 0 for an open mesh).
  double volume_ratio = 0.0;
  double seconds = 0.0;  // wall time to compute the cover
};

// One <collision> element. Dimensions by type: sphere radius; box size (full edge lengths, x y z);
// cylinder and capsule radius + length (along the shape's z; a capsule's length excludes the caps);
// mesh: the filename as written, the file it resolved to, the scale attribute, the mesh itself (read by
// the model loader, scale applied, in the shape frame) and how its sphere cover came out.
struct CollisionShape {
  ShapeType type = ShapeType::kSphere;
  Eigen::Isometry3d X_link_shape = Eigen::Isometry3d::Identity();
  double radius = 0.0;
  double length = 0.0;
  Eigen::Vector3d box_size = Eigen::Vector3d::Zero();
  std::string mesh_filename;  // as in the URDF (a relative path, package://..., file://...)
  std::string mesh_path;      // the file it was read from
  Eigen::Vector3d mesh_scale = Eigen::Vector3d::Ones();
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  SphereCoverStats mesh_cover;
};

struct Sphere {
  Eigen::Vector3d centre_in_link = Eigen::Vector3d::Zero();
  double radius = 0.0;
};

// Conservative sphere covers of triangle meshes (the planners' sphere model of mesh collision geometry).
//
// Guarantee: every point of every triangle of the mesh lies inside at least one sphere (each triangle is
// split into sub-triangles, and every sub-triangle has all three corners — hence, by convexity, all of
// it — inside one sphere). For a closed mesh the interior is covered as well at the points of a grid of
// spacing interior_spacing.
// Over-approximation: a sphere centred inside the solid at depth d (its distance to the surface) has a
// radius of at most d + max_excess, a sphere centred on the surface at most max_excess, so no point of the
// cover is farther than max_excess (+ 1 µm of slack for single-precision checkers) from the solid (closed
// mesh) or the surface (open mesh). SphereCoverStats::max_excess_bound is that bound for the actual cover.
// Method: candidate spheres at interior grid points and at shrinking-ball centres near the medial axis
// (radius depth + max_excess), and at surface pieces' centroids (radius max_excess); a greedy set cover,
// surface pieces first, then the interior points left; redundant spheres dropped; each sphere shrunk to the
// farthest corner it was kept for. Deterministic. Inside tests use the generalised winding number,
// distances are exact point-to-triangle distances; the cost is O((grid points + surface pieces) x faces):
// tens to hundreds of ms for a link mesh of 100–1 000 faces (hcm-bench-sphere_cover).
struct SphereCoverOptions {
  double max_excess = 0.01;  // m, how far the cover may reach beyond the mesh (> 0)
  // m, interior grid spacing (> 0); 0 (default): 2 max_excess, coarsened until the grid over the mesh's
  // bounding box has at most 8 000 points.
  double interior_spacing = 0.0;
  bool IsValid(std::string* why) const;
};

struct SphereCover {
  std::vector<Sphere> spheres;  // in the mesh's frame
  SphereCoverStats stats;
};

// Throws std::invalid_argument for invalid options or a mesh without faces.
SphereCover CoverMeshWithSpheres(const geometry::TriangleMesh& mesh, const SphereCoverOptions& options = {});

// Spheres that contain the shape (conservative cover; a sphere shape maps to itself), in the link frame.
// Boxes are covered by a grid of spheres whose radius is the half-diagonal of a cell; cylinders and capsules
// by spheres along the axis spaced at most one radius apart; meshes by CoverMeshWithSpheres(*shape.mesh,
// mesh_options) (std::invalid_argument if the mesh was not loaded).
std::vector<Sphere> SpheresCovering(const CollisionShape& shape, const SphereCoverOptions& mesh_options = {});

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
