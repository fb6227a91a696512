// Exact nearest-neighbour lookup near a fixed point set (a model's dense samples) through voxel grids.
//
// Internal to perception/. Every cell of a fine grid within `band` of the points stores the points that can
// be the nearest one for some query inside the cell: with c the cell's centre, h its half-diagonal and d0
// the distance from c to its nearest point, every point within d0 + 2h of c (a query q in the cell has a
// point within |q − c| + d0 ≤ d0 + h, and a point farther than d0 + 2h from c is farther than that from
// q). A query scans its cell's short list instead of descending a k-d tree; the answer is the same as
// KdTree::Nearest's (up to ties between equal distances). Farther away, a coarse grid of lower bounds on
// the distance (and the distance to the points' bounding box) answers "nothing within the limit" at once;
// only queries that neither settles (and cells whose list would exceed `max_list`) ask the k-d tree.
//
// The points must outlive the grid and must not change after Build. Queries are const and thread-safe.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <vector>

#include "kd_tree.hpp"

namespace hcm::perception::internal {

class NearestGrid {
 public:
  NearestGrid() = default;
  // cell: fine grid edge (m, > 0); band: distance from the points up to which fine cells hold lists (m,
  // ≥ 0). Throws std::invalid_argument for a non-positive cell, a negative band or an empty point set.
  void Build(const std::vector<Eigen::Vector3d>* points, double cell, double band, int max_list = 48);
  // The same with cell = 2 × the median nearest-neighbour spacing of the points (of up to 256 of them,
  // evenly strided) and band = 3 cells: about a dozen candidates per cell near the surface.
  void Build(const std::vector<Eigen::Vector3d>* points);
  bool empty() const { return tree_.empty(); }
  const KdTree& tree() const { return tree_; }
  double band() const { return band_; }

  // Index of the nearest point with squared distance < max_dist2, or -1 (as KdTree::Nearest).
  int Nearest(const Eigen::Vector3d& q, double max_dist2 = std::numeric_limits<double>::infinity()) const;

  // Build statistics: fine cells with a list, fine cells sent to the tree, the mean list length.
  int list_cells() const { return list_cells_; }
  int tree_cells() const { return tree_cells_; }
  double mean_list() const { return list_cells_ > 0 ? static_cast<double>(lists_.size()) / list_cells_ : 0; }

 private:
  static constexpr std::uint32_t kFar = 0xffffffffu;   // no point within band of the cell
  static constexpr std::uint32_t kTree = 0xfffffffeu;  // list too long: ask the tree
  struct Grid {
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // corner of cell (0, 0, 0)
    double cell = 1.0, inv_cell = 1.0;
    int nx = 0, ny = 0, nz = 0;
    void Init(const Eigen::AlignedBox3d& box, double edge);
    std::size_t size() const { return static_cast<std::size_t>(nx) * ny * nz; }
    // Cell index of q, or -1 outside.
    std::ptrdiff_t Index(const Eigen::Vector3d& q) const;
    Eigen::Vector3d Centre(int x, int y, int z) const {
      return origin + cell * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5);
    }
  };
  const std::vector<Eigen::Vector3d>* points_ = nullptr;
  KdTree tree_;
  Eigen::AlignedBox3d box_;  // of the points
  double band_ = 0.0;
  Grid fine_, coarse_;
  // Fine cells: the start of the cell's list in lists_ (or kFar, kTree) and its length.
  std::vector<std::uint32_t> start_;
  std::vector<std::uint16_t> length_;
  std::vector<int> lists_;
  std::vector<float> coarse_lower_;  // per coarse cell: a lower bound on the distance of its queries, m
  int list_cells_ = 0, tree_cells_ = 0;
};

}  // namespace hcm::perception::internal
