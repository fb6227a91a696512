#include "kd_tree.hpp"

#include <algorithm>
#include <utility>

namespace hcm::perception::internal {

namespace {
constexpr int kLeafSize = 10;
}

void KdTree::Build(const std::vector<Eigen::Vector3d>* points) {
  points_ = points;
  index_.resize(points ? points->size() : 0);
  for (std::size_t i = 0; i < index_.size(); ++i) index_[i] = static_cast<int>(i);
  nodes_.clear();
  if (!index_.empty()) {
    nodes_.reserve(2 * index_.size() / kLeafSize + 2);
    BuildNode(0, static_cast<int>(index_.size()), 0);
  }
}

int KdTree::BuildNode(int begin, int end, int depth) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{begin, end});
  if (end - begin <= kLeafSize || depth > 40) return id;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int i = begin; i < end; ++i) {
    lo = lo.cwiseMin((*points_)[index_[i]]);
    hi = hi.cwiseMax((*points_)[index_[i]]);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const int mid = (begin + end) / 2;
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                   [&](int a, int b) { return (*points_)[a][axis] < (*points_)[b][axis]; });
  const double split = (*points_)[index_[mid]][axis];
  const int left = BuildNode(begin, mid, depth + 1);
  const int right = BuildNode(mid, end, depth + 1);
  Node& n = nodes_[id];
  n.axis = axis;
  n.split = split;
  n.left = left;
  n.right = right;
  return id;
}

void KdTree::NearestRec(int node, const Eigen::Vector3d& q, int* best, double* best_d2) const {
  const Node& n = nodes_[node];
  if (n.axis < 0) {
    for (int i = n.begin; i < n.end; ++i) {
      const double d2 = ((*points_)[index_[i]] - q).squaredNorm();
      if (d2 < *best_d2) {
        *best_d2 = d2;
        *best = index_[i];
      }
    }
    return;
  }
  const double diff = q[n.axis] - n.split;
  const int first = diff < 0 ? n.left : n.right;
  const int second = diff < 0 ? n.right : n.left;
  NearestRec(first, q, best, best_d2);
  if (diff * diff < *best_d2) NearestRec(second, q, best, best_d2);
}

int KdTree::Nearest(const Eigen::Vector3d& q, double max_dist2, double* dist2) const {
  int best = -1;
  double best_d2 = max_dist2;
  if (!nodes_.empty()) NearestRec(0, q, &best, &best_d2);
  if (dist2) *dist2 = best_d2;
  return best;
}

void KdTree::RadiusRec(int node, const Eigen::Vector3d& q, double r2, double r, std::vector<int>* out) const {
  const Node& n = nodes_[node];
  if (n.axis < 0) {
    for (int i = n.begin; i < n.end; ++i) {
      if (((*points_)[index_[i]] - q).squaredNorm() <= r2) out->push_back(index_[i]);
    }
    return;
  }
  const double diff = q[n.axis] - n.split;
  if (diff <= r) RadiusRec(n.left, q, r2, r, out);
  if (diff >= -r) RadiusRec(n.right, q, r2, r, out);
}

void KdTree::Radius(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const {
  out->clear();
  if (!nodes_.empty()) RadiusRec(0, q, radius * radius, radius, out);
}

void KdTree::KNearestRec(int node, const Eigen::Vector3d& q, int k, double max_d2, int* idx, double* d2,
                         int* count) const {
  const Node& n = nodes_[node];
  // The current pruning bound: the k-th distance once k are found, else the caller's limit.
  auto bound = [&] { return *count == k ? d2[k - 1] : max_d2; };
  if (n.axis < 0) {
    for (int i = n.begin; i < n.end; ++i) {
      const double dd = ((*points_)[index_[i]] - q).squaredNorm();
      if (dd >= bound()) continue;
      int pos = (*count < k) ? (*count)++ : k - 1;
      while (pos > 0 && d2[pos - 1] > dd) {
        d2[pos] = d2[pos - 1];
        idx[pos] = idx[pos - 1];
        --pos;
      }
      d2[pos] = dd;
      idx[pos] = index_[i];
    }
    return;
  }
  const double diff = q[n.axis] - n.split;
  KNearestRec(diff < 0 ? n.left : n.right, q, k, max_d2, idx, d2, count);
  if (diff * diff < bound()) KNearestRec(diff < 0 ? n.right : n.left, q, k, max_d2, idx, d2, count);
}

void KdTree::KNearest(const Eigen::Vector3d& q, int k, std::vector<int>* out, double max_dist2) const {
  out->clear();
  if (nodes_.empty() || k <= 0) return;
  constexpr int kMax = 64;
  k = std::min(k, kMax);
  int idx[kMax];
  double d2[kMax];
  int count = 0;
  KNearestRec(0, q, k, max_dist2, idx, d2, &count);
  out->assign(idx, idx + count);
}

}  // namespace hcm::perception::internal
