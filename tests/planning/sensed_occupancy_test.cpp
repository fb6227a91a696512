// SensedOccupancy: points land in the voxel grid cells (the same cells as a plain floor(p / voxel) grid),
// rays clear cells that later scans see through, stale cells expire after the memory, pruned cubes split
// when part of them expires, frames and option errors.
#include "hcm/planning/sensed_occupancy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

namespace hcm::planning {
namespace {

using Key = std::tuple<long, long, long>;

Key GridKey(const Eigen::Vector3d& p, double voxel) {
  return {std::lround(std::floor(p.x() / voxel)), std::lround(std::floor(p.y() / voxel)),
          std::lround(std::floor(p.z() / voxel))};
}

// Unit-volume-weighted set of resolution cells covered by the occupied cubes.
std::set<Key> Covered(const std::vector<OccupiedCell>& cells, double voxel) {
  std::set<Key> out;
  for (const OccupiedCell& c : cells) {
    const int n = static_cast<int>(std::lround(c.size / voxel));
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k)
          out.insert(GridKey(c.centre_W - Eigen::Vector3d::Constant(0.5 * c.size) +
                                 (Eigen::Vector3d(i, j, k) + Eigen::Vector3d::Constant(0.5)) * voxel,
                             voxel));
  }
  return out;
}

TEST(SensedOccupancyTest, PointsOccupyTheirGridCells) {
  SensedOccupancy occ;
  const double v = occ.options().resolution;
  std::vector<Eigen::Vector3d> points = {{0.52, 0.11, 0.33},
                                         {0.53, 0.12, 0.34},
                                         {-0.21, 0.71, 1.01},
                                         {1.01, -0.49, 0.06},
                                         {std::nan(""), 0.0, 0.0}};
  occ.Insert(points, Eigen::Vector3d(0, 0, 2.0), 1.0);
  const std::vector<OccupiedCell> cells = occ.OccupiedCells(1.0);
  std::set<Key> expected;
  for (const Eigen::Vector3d& p : points)
    if (p.allFinite()) expected.insert(GridKey(p, v));
  EXPECT_EQ(Covered(cells, v), expected);
  for (const OccupiedCell& c : cells) {
    // Centres on the grid's cell centres.
    const Eigen::Vector3d g = c.centre_W / v - Eigen::Vector3d::Constant(0.5);
    EXPECT_LT((g - g.array().round().matrix()).norm(), 1e-4);
  }
  // As obstacles in another frame: boxes of the cell size, moved by X_FW.
  Eigen::Isometry3d X_FW = Eigen::Isometry3d::Identity();
  X_FW.translation() = Eigen::Vector3d(0, 0, -1);
  const CollisionWorld w = occ.Obstacles(1.0, X_FW);
  ASSERT_EQ(w.size(), static_cast<int>(cells.size()));
  EXPECT_EQ(w.primitives()[0].name, "ws1");
  EXPECT_NEAR(w.primitives()[0].size.x(), v, 1e-9);
  EXPECT_LT(w.SignedDistance(Eigen::Vector3d(-0.21, 0.71, 0.01)),
            0.0);  // the cell of (-0.21, 0.71, 1.01), 1 m lower
}

TEST(SensedOccupancyTest, RaysClearCellsLaterScansSeeThrough) {
  SensedOccupancyOptions o;
  o.memory_s = 100.0;
  SensedOccupancy occ(o);
  const Eigen::Vector3d origin(0.0, 0.0, 0.0);
  std::vector<Eigen::Vector3d> wall, far;
  for (int i = -3; i <= 3; ++i)
    for (int j = -3; j <= 3; ++j) {
      // Cell centres (quarter-cell offsets keep every point off the cell boundaries).
      wall.emplace_back(1.025, 0.05 * i + 0.025, 0.05 * j + 0.025);
      far.emplace_back(2.025, 0.1 * i + 0.025, 0.1 * j + 0.025);
    }
  occ.Insert(wall, origin, 0.0);
  const size_t wall_cells = Covered(occ.OccupiedCells(0.0), o.resolution).size();
  EXPECT_EQ(wall_cells, 49u);
  // The wall has gone: scans of what is behind it cross its cells. One hit is outweighed by three misses
  // (log-odds 0.85 vs 3 x 0.41 with the defaults).
  for (int scan = 1; scan <= 3; ++scan) occ.Insert(far, origin, 0.1 * scan);
  const std::set<Key> now = Covered(occ.OccupiedCells(0.3), o.resolution);
  for (const Eigen::Vector3d& p : wall) EXPECT_EQ(now.count(GridKey(p, o.resolution)), 0u) << p.transpose();
  for (const Eigen::Vector3d& p : far) EXPECT_EQ(now.count(GridKey(p, o.resolution)), 1u) << p.transpose();

  // Without ray clearing the wall stays.
  o.clear_along_rays = false;
  SensedOccupancy keep(o);
  keep.Insert(wall, origin, 0.0);
  for (int scan = 1; scan <= 3; ++scan) keep.Insert(far, origin, 0.1 * scan);
  EXPECT_EQ(Covered(keep.OccupiedCells(0.3), o.resolution).size(), 49u + 49u);
}

TEST(SensedOccupancyTest, StaleCellsExpireAfterTheMemory) {
  SensedOccupancyOptions o;
  o.memory_s = 0.5;
  SensedOccupancy occ(o);
  // A 2 x 2 x 2 block of cells aligned with the octree: OctoMap prunes it into one cube of twice the edge.
  const double v = o.resolution;
  std::vector<Eigen::Vector3d> block;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 2; ++k) block.emplace_back((i + 0.5) * v, (j + 0.5) * v, (k + 0.5) * v);
  const Eigen::Vector3d origin(0.0, 0.0, 3.0);
  occ.Insert(block, origin, 0.0);
  const std::vector<OccupiedCell> pruned = occ.OccupiedCells(0.0);
  ASSERT_EQ(pruned.size(), 1u);
  EXPECT_NEAR(pruned[0].size, 2 * v, 1e-9);
  // Seven of the eight are seen again at 0.4 s; at 0.6 s the eighth has expired (the cube splits).
  occ.Insert(std::vector<Eigen::Vector3d>(block.begin(), block.begin() + 7), origin, 0.4);
  EXPECT_EQ(Covered(occ.OccupiedCells(0.5), v).size(), 8u);  // exactly memory_s old: still there
  const std::set<Key> later = Covered(occ.OccupiedCells(0.6), v);
  EXPECT_EQ(later.size(), 7u);
  EXPECT_EQ(later.count(GridKey(block[7], v)), 0u);
  EXPECT_EQ(occ.tracked_cells(), 7);
  EXPECT_TRUE(occ.Obstacles(1.0).primitives().empty());
  EXPECT_EQ(occ.tracked_cells(), 0);
  occ.Insert(block, origin, 2.0);
  occ.Clear();
  EXPECT_TRUE(occ.OccupiedCells(2.0).empty());
}

TEST(SensedOccupancyTest, InvalidOptionsAreNamed) {
  SensedOccupancyOptions o;
  o.resolution = 0.0;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("resolution"), std::string::npos);
  o = {};
  o.memory_s = -1.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("memory_s"), std::string::npos);
  try {
    SensedOccupancy bad(o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SensedOccupancy: SensedOccupancyOptions.memory_s"),
              std::string::npos);
  }
  // Points beyond max_range are ignored.
  o = {};
  o.max_range = 1.0;
  SensedOccupancy occ(o);
  occ.Insert({{0.5, 0.0, 0.0}, {3.0, 0.0, 0.0}}, Eigen::Vector3d::Zero(), 0.0);
  EXPECT_EQ(occ.OccupiedCells(0.0).size(), 1u);
}

}  // namespace
}  // namespace hcm::planning
