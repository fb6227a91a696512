// DistanceField: a Euclidean distance field on a regular grid over the static primitives of a
// CollisionWorld plus sensed occupied cells (SensedOccupancy), on dynamicEDT3D, updated incrementally when
// sensed cells appear or vanish.
//
// Model: the grid covers `bounds` (W) with cubic cells of edge `resolution`. A cell is an obstacle cell when
// its centre lies inside a static primitive or within half a cell of it (SignedDistance <= resolution / 2;
// mesh obstacles enter through their bounding-box proxy), or inside a sensed cube grown by half a cell.
// dynamicEDT3D keeps, per cell, the Euclidean distance between its centre and the nearest obstacle cell's
// centre, up to max_distance. Distance(p) interpolates that trilinearly and subtracts half a cell (the
// obstacle surface lies about half a cell beyond an obstacle cell's centre), clamped to >= 0: an unsigned
// approximation of the distance to the obstacles whose error is within about one cell (resolution·√3/2
// from the rasterisation plus the interpolation). The gradient is the interpolant's exact gradient (unit
// length away from obstacles, not normalised). Outside `bounds` Distance is max_distance with zero
// gradient.
// Updates: SetStatic rebuilds the whole field; SetSensed replaces the sensed cells and changes only the
// cells whose obstacle state changed (dynamicEDT3D's incremental raise/lower waves).
// Not thread-safe. dynamicEDT3D stays in the implementation.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/collision_world.hpp"
#include "hcm/planning/sensed_occupancy.hpp"
#include "hcm/planning/sphere_checker.hpp"

namespace hcm::planning {

struct DistanceFieldOptions {
  Eigen::AlignedBox3d bounds{Eigen::Vector3d(-1.0, -1.0, -0.2), Eigen::Vector3d(1.0, 1.0, 1.2)};  // W, m
  double resolution = 0.02;                                                                       // m (> 0)
  double max_distance = 0.3;  // m, distances saturate here (> resolution)
  bool IsValid(std::string* why) const;
};

struct FieldUpdate {
  int cells_added = 0;    // grid cells that became obstacle cells
  int cells_removed = 0;  // grid cells that stopped being obstacle cells
  double seconds = 0.0;   // wall time of the update
};

class DistanceField {
 public:
  // Throws std::invalid_argument for invalid options or a grid above 64 M cells.
  explicit DistanceField(const DistanceFieldOptions& options = {});
  ~DistanceField();

  // Rebuilds the field from the world's primitives (and the current sensed cells).
  FieldUpdate SetStatic(const CollisionWorld& world);
  // Replaces the sensed cells; incremental.
  FieldUpdate SetSensed(const std::vector<OccupiedCell>& cells);

  // m, see the model above; *gradient_W (optional) its gradient.
  double Distance(const Eigen::Vector3d& p_W, Eigen::Vector3d* gradient_W = nullptr) const;
  int obstacle_cells() const;
  Eigen::Vector3i grid_size() const;
  const DistanceFieldOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The narrow interface to the sphere model (for the optimiser's or a checker's use; nothing else in the
// planner depends on the field): the field clearance of the checker's robot spheres at q, min over spheres
// of field.Distance(centre) - radius (m, no margins; the field is unsigned, so a penetrating sphere gives
// -radius at most), the sphere that achieves it, and d(clearance)/dq through SphereChecker::ContactGradient
// (exact for the interpolated field, except where the minimising sphere or a cell changes). Calls
// checker.PlaceAll(q). Frames: the checker's world frame W must be the field's.
struct SphereFieldClearance {
  double clearance = 0.0;
  int sphere = -1;
  Eigen::VectorXd gradient;  // dof entries (zero when the nearest sphere is outside the field)
};
SphereFieldClearance FieldClearance(const DistanceField& field, const SphereChecker& checker,
                                    const Eigen::Ref<const Eigen::VectorXd>& q);

}  // namespace hcm::planning
