// A small static 3-D k-d tree over a borrowed point array: nearest neighbour and radius queries.
//
// Internal to perception/. The tree stores indices into the caller's vector, which must outlive the tree and
// must not change after Build. Queries are const and thread-safe.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <vector>

namespace hcm::perception::internal {

class KdTree {
 public:
  KdTree() = default;
  explicit KdTree(const std::vector<Eigen::Vector3d>* points) { Build(points); }
  void Build(const std::vector<Eigen::Vector3d>* points);
  bool empty() const { return index_.empty(); }
  std::size_t size() const { return index_.size(); }

  // Index of the nearest point with squared distance < max_dist2, or -1; *dist2 receives that distance.
  int Nearest(const Eigen::Vector3d& q, double max_dist2 = std::numeric_limits<double>::infinity(),
              double* dist2 = nullptr) const;
  // Appends the indices of every point within `radius` of q (unordered) to *out (cleared first).
  void Radius(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const;
  // The k nearest points (1 ≤ k ≤ 64) with squared distance < max_dist2, nearest first; fewer if the tree
  // is smaller or fewer lie that close.
  void KNearest(const Eigen::Vector3d& q, int k, std::vector<int>* out,
                double max_dist2 = std::numeric_limits<double>::infinity()) const;

 private:
  struct Node {
    int begin = 0, end = 0;  // range in index_ (leaves)
    int left = -1, right = -1;
    int axis = -1;  // -1 for a leaf
    double split = 0.0;
  };
  int BuildNode(int begin, int end, int depth);
  void NearestRec(int node, const Eigen::Vector3d& q, int* best, double* best_d2) const;
  void KNearestRec(int node, const Eigen::Vector3d& q, int k, double max_d2, int* idx, double* d2,
                   int* count) const;
  void RadiusRec(int node, const Eigen::Vector3d& q, double r2, double r, std::vector<int>* out) const;

  const std::vector<Eigen::Vector3d>* points_ = nullptr;
  std::vector<int> index_;
  std::vector<Node> nodes_;
};

}  // namespace hcm::perception::internal
