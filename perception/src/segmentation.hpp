// Plane fitting (RANSAC + least-squares polish) and Euclidean clustering on a k-d tree (internal).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <vector>

namespace hcm::perception::internal {

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit
  double d = 0.0;                                     // n·p + d = 0
  std::vector<int> inliers;
  double Distance(const Eigen::Vector3d& p) const { return normal.dot(p) + d; }
};

// Largest plane among `points` (indices `subset`, or all when empty) with inliers within `threshold`;
// deterministic for a given seed. nullopt with fewer than 3 points.
std::optional<Plane> FitPlaneRansac(const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<int>& subset, double threshold, int iterations,
                                    std::uint64_t seed);

// Connected components under distance ≤ tolerance; components smaller than min_points are dropped.
std::vector<std::vector<int>> EuclideanClusters(const std::vector<Eigen::Vector3d>& points, double tolerance,
                                                int min_points);

// The bounding box of the largest of those components (the same components, found through a hash grid of
// cell = tolerance instead of k-d tree queries: only its members matter, not their order). Empty box for
// no points; tolerance must be > 0.
Eigen::AlignedBox3d LargestClusterBox(const std::vector<Eigen::Vector3d>& points, double tolerance);

}  // namespace hcm::perception::internal
