#include "nearest_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hcm::perception::internal {

void NearestGrid::Grid::Init(const Eigen::AlignedBox3d& box, double edge) {
  cell = edge;
  inv_cell = 1.0 / edge;
  origin = box.min();
  const Eigen::Vector3d extent = box.max() - box.min();
  nx = std::max(1, static_cast<int>(std::ceil(extent.x() * inv_cell)));
  ny = std::max(1, static_cast<int>(std::ceil(extent.y() * inv_cell)));
  nz = std::max(1, static_cast<int>(std::ceil(extent.z() * inv_cell)));
}

std::ptrdiff_t NearestGrid::Grid::Index(const Eigen::Vector3d& q) const {
  const Eigen::Vector3d a = (q - origin) * inv_cell;
  if (!(a.x() >= 0 && a.y() >= 0 && a.z() >= 0 && a.x() < nx && a.y() < ny && a.z() < nz)) return -1;
  return static_cast<std::ptrdiff_t>(
      (static_cast<std::size_t>(a.z()) * ny + static_cast<std::size_t>(a.y())) * nx +
      static_cast<std::size_t>(a.x()));
}

void NearestGrid::Build(const std::vector<Eigen::Vector3d>* points, double cell, double band, int max_list) {
  if (!points || points->empty()) throw std::invalid_argument("NearestGrid::Build: no points");
  if (!(cell > 0) || !std::isfinite(cell))
    throw std::invalid_argument("NearestGrid::Build: cell must be finite and > 0, got " +
                                std::to_string(cell));
  if (!(band >= 0) || !std::isfinite(band))
    throw std::invalid_argument("NearestGrid::Build: band must be finite and >= 0, got " +
                                std::to_string(band));
  points_ = points;
  tree_.Build(points);
  band_ = band;
  box_.setEmpty();
  for (const auto& p : *points) box_.extend(p);
  list_cells_ = tree_cells_ = 0;
  lists_.clear();

  // Fine grid: cells whose centre lies within band + h of a point (in every coordinate) can have
  // d0 − h ≤ band; the grid spans the box grown by that much.
  const double h = 0.5 * std::sqrt(3.0) * cell;
  const double reach = band + h;
  {
    Eigen::AlignedBox3d g = box_;
    g.min().array() -= reach + cell, g.max().array() += reach + cell;
    fine_.Init(g, cell);
  }
  const std::size_t n_cells = fine_.size();
  start_.assign(n_cells, kFar);
  length_.assign(n_cells, 0);
  std::vector<char> mark(n_cells, 0);
  auto index = [&](int x, int y, int z) {
    return (static_cast<std::size_t>(z) * fine_.ny + y) * fine_.nx + x;
  };
  const double r = reach * fine_.inv_cell;
  for (const auto& p : *points) {
    const Eigen::Vector3d a = (p - fine_.origin) * fine_.inv_cell;
    const int x0 = std::max(0, static_cast<int>(std::ceil(a.x() - r - 0.5)));
    const int y0 = std::max(0, static_cast<int>(std::ceil(a.y() - r - 0.5)));
    const int z0 = std::max(0, static_cast<int>(std::ceil(a.z() - r - 0.5)));
    const int x1 = std::min(fine_.nx - 1, static_cast<int>(std::floor(a.x() + r - 0.5)));
    const int y1 = std::min(fine_.ny - 1, static_cast<int>(std::floor(a.y() + r - 0.5)));
    const int z1 = std::min(fine_.nz - 1, static_cast<int>(std::floor(a.z() + r - 0.5)));
    if (x1 < x0) continue;
    for (int z = z0; z <= z1; ++z)
      for (int y = y0; y <= y1; ++y) std::fill_n(mark.begin() + index(x0, y, z), x1 - x0 + 1, 1);
  }
  std::vector<int> nbr;
  for (int z = 0; z < fine_.nz; ++z)
    for (int y = 0; y < fine_.ny; ++y)
      for (int x = 0; x < fine_.nx; ++x) {
        const std::size_t ci = index(x, y, z);
        if (!mark[ci]) continue;
        const Eigen::Vector3d c = fine_.Centre(x, y, z);
        double d0_2 = 0;
        if (tree_.Nearest(c, std::numeric_limits<double>::infinity(), &d0_2) < 0) continue;
        const double d0 = std::sqrt(d0_2);
        if (d0 - h > band) continue;  // every query in the cell is farther than band from every point
        tree_.Radius(c, d0 + 2 * h + 1e-9, &nbr);
        if (static_cast<int>(nbr.size()) > max_list) {
          start_[ci] = kTree;
          ++tree_cells_;
          continue;
        }
        std::sort(nbr.begin(), nbr.end());
        start_[ci] = static_cast<std::uint32_t>(lists_.size());
        length_[ci] = static_cast<std::uint16_t>(nbr.size());
        lists_.insert(lists_.end(), nbr.begin(), nbr.end());
        ++list_cells_;
      }

  // Coarse grid of lower bounds (4 fine cells, over the box grown by a quarter of its diagonal): a query
  // in a coarse cell with centre C and half-diagonal H is at least d(C) − H from every point.
  {
    const double edge = 4 * cell, H = 0.5 * std::sqrt(3.0) * edge;
    Eigen::AlignedBox3d g = box_;
    const double margin = std::max(reach, 0.25 * box_.diagonal().norm()) + edge;
    g.min().array() -= margin, g.max().array() += margin;
    coarse_.Init(g, edge);
    coarse_lower_.assign(coarse_.size(), 0.0f);
    for (int z = 0; z < coarse_.nz; ++z)
      for (int y = 0; y < coarse_.ny; ++y)
        for (int x = 0; x < coarse_.nx; ++x) {
          double d2 = 0;
          tree_.Nearest(coarse_.Centre(x, y, z), std::numeric_limits<double>::infinity(), &d2);
          // Rounded down to float (a bound that stays a bound).
          const double lower = std::max(0.0, std::sqrt(d2) - H);
          float f = static_cast<float>(lower);
          if (static_cast<double>(f) > lower) f = std::nextafter(f, 0.0f);
          coarse_lower_[(static_cast<std::size_t>(z) * coarse_.ny + y) * coarse_.nx + x] = f;
        }
  }
}

void NearestGrid::Build(const std::vector<Eigen::Vector3d>* points) {
  if (!points || points->empty()) throw std::invalid_argument("NearestGrid::Build: no points");
  KdTree tree(points);
  std::vector<double> spacing;
  const std::size_t stride = std::max<std::size_t>(1, points->size() / 256);
  std::vector<int> knn;
  for (std::size_t i = 0; i < points->size(); i += stride) {
    tree.KNearest((*points)[i], 2, &knn);
    if (knn.size() == 2) spacing.push_back(((*points)[knn[1]] - (*points)[i]).norm());
  }
  double cell = 1e-3;
  if (!spacing.empty()) {
    std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2, spacing.end());
    if (spacing[spacing.size() / 2] > 0) cell = 2 * spacing[spacing.size() / 2];
  }
  Build(points, cell, 3 * cell);
}

int NearestGrid::Nearest(const Eigen::Vector3d& q, double max_dist2) const {
  const std::ptrdiff_t ci = fine_.Index(q);
  const std::uint32_t s = ci >= 0 ? start_[static_cast<std::size_t>(ci)] : kFar;
  if (s == kTree) return tree_.Nearest(q, max_dist2);
  if (s != kFar) {
    int best = -1;
    double best_d2 = max_dist2;
    const int* it = lists_.data() + s;
    const int* end = it + length_[static_cast<std::size_t>(ci)];
    for (; it != end; ++it) {
      const double d2 = ((*points_)[*it] - q).squaredNorm();
      if (d2 < best_d2) best_d2 = d2, best = *it;
    }
    return best;
  }
  // Farther than band from every point (or outside the fine grid, which is farther still): a lower bound
  // on the distance may settle "nothing within the limit".
  double lower = band_;
  const std::ptrdiff_t cc = coarse_.Index(q);
  if (cc >= 0)
    lower = std::max(lower, static_cast<double>(coarse_lower_[static_cast<std::size_t>(cc)]));
  else
    lower = std::max(lower, box_.exteriorDistance(q));
  if (lower * lower >= max_dist2) return -1;
  return tree_.Nearest(q, max_dist2);
}

}  // namespace hcm::perception::internal
