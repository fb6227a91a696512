// SensedOccupancy: sensed points (e.g. the WS subsystem's PointInfo) accumulated in an OctoMap occupancy
// octree, with free space cleared along the sensor rays and stale cells forgotten, turned into obstacles for
// the planner and the path watch.
//
// Rule (what counts as an obstacle at time `now`):
//  * Insert(points, origin, stamp) is one scan: OctoMap's insertPointCloud marks the cell of every point as
//    hit and every cell a ray from the sensor origin to a point crosses as a miss (hits win within one scan).
//    Occupancy is OctoMap's log-odds (probability_hit / probability_miss per hit / miss, clamped), so a cell
//    seen once is occupied, and a cell that rays of later scans cross (the obstacle has gone) is cleared.
//  * Each cell remembers the stamp of its last hit. A cell whose last hit is more than memory_s before `now`
//    is set to free (Expire), whatever its occupancy: an obstacle that nobody sees any more, and that no ray
//    crosses, vanishes memory_s after it was last seen.
//  * An obstacle is an occupied leaf after Expire(now): a cube of the resolution (or a larger cube where
//    OctoMap pruned 8 equal children into one), as a box Primitive.
// Frames: points, origins and cells in the world frame W; Obstacles() expresses the boxes in a frame F given
// X_FW. Units: m, s (the caller's clock: simulated or wall, as long as it is one clock).
// Not thread-safe: the caller serialises the calls. OctoMap stays in the implementation.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/collision_world.hpp"

namespace hcm::planning {

struct SensedOccupancyOptions {
  double resolution = 0.05;       // m, edge of a cell (> 0)
  double memory_s = 0.5;          // s, a cell not hit for longer is forgotten (> 0)
  bool clear_along_rays = true;   // false: points only mark cells (no free-space clearing)
  double max_range = -1.0;        // m, points farther from the origin are ignored (<= 0: no limit)
  double probability_hit = 0.7;   // OctoMap sensor model, in (0.5, 1)
  double probability_miss = 0.4;  // in (0, 0.5)
  bool IsValid(std::string* why) const;
};

struct OccupiedCell {
  Eigen::Vector3d centre_W = Eigen::Vector3d::Zero();
  double size = 0.0;  // m, edge length of the cube
};

class SensedOccupancy {
 public:
  // Throws std::invalid_argument for invalid options.
  explicit SensedOccupancy(const SensedOccupancyOptions& options = {});
  ~SensedOccupancy();
  SensedOccupancy(SensedOccupancy&&) noexcept;
  SensedOccupancy& operator=(SensedOccupancy&&) noexcept;

  // One scan: non-finite points (and points beyond max_range) are skipped. stamp_s: when it was measured.
  void Insert(const std::vector<Eigen::Vector3d>& points_W, const Eigen::Vector3d& origin_W, double stamp_s);
  // Frees the cells last hit more than memory_s before now_s; returns how many.
  int Expire(double now_s);
  // Expire(now_s), then the occupied cells.
  std::vector<OccupiedCell> OccupiedCells(double now_s);
  // Expire(now_s), then one box per occupied cell, in frame F (X_FW), named prefix + 1, prefix + 2, ...
  CollisionWorld Obstacles(double now_s, const Eigen::Isometry3d& X_FW = Eigen::Isometry3d::Identity(),
                           const std::string& prefix = "ws");
  void Clear();
  const SensedOccupancyOptions& options() const;
  int tracked_cells() const;  // cells with a hit stamp (occupied or cleared, not yet expired)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::planning
