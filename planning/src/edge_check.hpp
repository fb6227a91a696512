// Discrete check of a straight joint-space segment (internal).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "hcm/planning/sphere_checker.hpp"

namespace hcm::planning {

// States a + (b - a) k / n for k = 1..n-1 (n = ceil(max |b - a| / resolution)) in bisection order, and b
// itself first when check_end; a is assumed checked. The states go to the checker in blocks of
// SphereChecker::kBatchLanes (one state per SIMD lane); the first block holding an invalid state ends the
// test.
inline bool SegmentValid(const SphereChecker& checker, const Eigen::Ref<const Eigen::VectorXd>& a,
                         const Eigen::Ref<const Eigen::VectorXd>& b, double resolution, bool check_end) {
  constexpr int kLanes = SphereChecker::kBatchLanes;
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / resolution)));
  Eigen::Matrix<double, Eigen::Dynamic, kLanes> block(a.size(), kLanes);
  int filled = 0;
  auto flush = [&]() {
    const bool ok = filled == 0 || checker.AllValid(block.leftCols(filled));
    filled = 0;
    return ok;
  };
  if (check_end) block.col(filled++) = b;
  int stride = 1;
  while (stride < n) stride *= 2;
  for (; stride >= 1; stride /= 2) {
    for (int k = stride; k < n; k += 2 * stride) {
      block.col(filled++) = a + (b - a) * (static_cast<double>(k) / n);
      if (filled == kLanes && !flush()) return false;
    }
  }
  return flush();
}

}  // namespace hcm::planning
