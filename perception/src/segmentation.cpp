#include "segmentation.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "hcm/geometry/random.hpp"
#include "kd_tree.hpp"

namespace hcm::perception::internal {

std::optional<Plane> FitPlaneRansac(const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<int>& subset_in, double threshold, int iterations,
                                    std::uint64_t seed) {
  std::vector<int> subset = subset_in;
  if (subset.empty()) {
    subset.resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) subset[i] = static_cast<int>(i);
  }
  if (subset.size() < 3) return std::nullopt;
  geometry::Rng rng(seed);
  const auto n = subset.size();
  // Score on a subsample for speed, then collect the inliers of the winner over all points.
  const std::size_t stride = std::max<std::size_t>(1, n / 3000);
  Eigen::Vector3d best_n = Eigen::Vector3d::UnitZ();
  double best_d = 0;
  std::size_t best_count = 0;
  for (int it = 0; it < iterations; ++it) {
    const auto& a = points[subset[rng.NextU64() % n]];
    const auto& b = points[subset[rng.NextU64() % n]];
    const auto& c = points[subset[rng.NextU64() % n]];
    Eigen::Vector3d nn = (b - a).cross(c - a);
    const double len = nn.norm();
    if (len < 1e-12) continue;
    nn /= len;
    const double d = -nn.dot(a);
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; i += stride)
      if (std::abs(nn.dot(points[subset[i]]) + d) < threshold) ++count;
    if (count > best_count) best_count = count, best_n = nn, best_d = d;
  }
  if (best_count == 0) return std::nullopt;
  Plane plane;
  plane.normal = best_n;
  plane.d = best_d;
  // Least-squares polish over the inliers (twice: the inlier set moves a little).
  for (int round = 0; round < 2; ++round) {
    plane.inliers.clear();
    for (int i : subset)
      if (std::abs(plane.Distance(points[i])) < threshold) plane.inliers.push_back(i);
    if (plane.inliers.size() < 3) break;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i : plane.inliers) mean += points[i];
    mean /= static_cast<double>(plane.inliers.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int i : plane.inliers) C += (points[i] - mean) * (points[i] - mean).transpose();
    Eigen::Vector3d nn = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0);
    if (nn.dot(plane.normal) < 0) nn = -nn;
    plane.normal = nn;
    plane.d = -nn.dot(mean);
  }
  plane.inliers.clear();
  for (int i : subset)
    if (std::abs(plane.Distance(points[i])) < threshold) plane.inliers.push_back(i);
  return plane;
}

std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points, double tolerance,
                                                int min_points) {
  KdTree tree(&points);
  std::vector<char> seen(points.size(), 0);
  std::vector<std::vector<int>> out;
  std::vector<int> nbr, queue;
  for (std::size_t s = 0; s < points.size(); ++s) {
    if (seen[s]) continue;
    queue.assign(1, static_cast<int>(s));
    seen[s] = 1;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      tree.Radius(points[queue[q]], tolerance, &nbr);
      for (int j : nbr)
        if (!seen[j]) seen[j] = 1, queue.push_back(j);
    }
    if (static_cast<int>(queue.size()) >= min_points) out.push_back(queue);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.size() > b.size(); });
  return out;
}

Eigen::AlignedBox3d LargestClusterBox(const std::vector<Eigen::Vector3d>& points, double tolerance) {
  Eigen::AlignedBox3d best_box;
  if (points.empty()) return best_box;
  const double inv = 1.0 / tolerance, tol2 = tolerance * tolerance;
  auto cell_of = [&](const Eigen::Vector3d& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv)),
                           static_cast<int>(std::floor(p.y() * inv)),
                           static_cast<int>(std::floor(p.z() * inv)));
  };
  auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.x()) & 0x1fffff) << 42) |
           (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.y()) & 0x1fffff) << 21) |
           (static_cast<std::uint64_t>(static_cast<std::uint32_t>(c.z()) & 0x1fffff));
  };
  // Points bucketed by cell (CSR over the distinct cells).
  std::unordered_map<std::uint64_t, int> cell_id;
  std::vector<int> of(points.size());
  std::vector<Eigen::Vector3i> cells;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3i c = cell_of(points[i]);
    const auto [it, fresh] = cell_id.emplace(key(c), static_cast<int>(cells.size()));
    if (fresh) cells.push_back(c);
    of[i] = it->second;
  }
  std::vector<int> start(cells.size() + 1, 0), members(points.size());
  for (int c : of) ++start[c + 1];
  for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < points.size(); ++i) members[fill[of[i]]++] = static_cast<int>(i);
  }
  // Neighbouring cells (including itself) per cell: a point within tolerance lies in one of the 27.
  std::vector<char> seen(points.size(), 0);
  std::vector<int> queue;
  std::size_t best_size = 0;
  for (std::size_t s = 0; s < points.size(); ++s) {
    if (seen[s]) continue;
    queue.assign(1, static_cast<int>(s));
    seen[s] = 1;
    Eigen::AlignedBox3d box;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const Eigen::Vector3d& p = points[queue[q]];
      box.extend(p);
      const Eigen::Vector3i c = cells[of[queue[q]]];
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const auto it = cell_id.find(key(c + Eigen::Vector3i(dx, dy, dz)));
            if (it == cell_id.end()) continue;
            for (int k = start[it->second]; k < start[it->second + 1]; ++k) {
              const int j = members[k];
              if (!seen[j] && (points[j] - p).squaredNorm() <= tol2) seen[j] = 1, queue.push_back(j);
            }
          }
    }
    if (queue.size() > best_size) best_size = queue.size(), best_box = box;
  }
  return best_box;
}

}  // namespace hcm::perception::internal
