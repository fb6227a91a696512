// Discrete check of a straight joint-space segment (internal).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

#include "hcm/planning/sphere_checker.hpp"

namespace hcm::planning {

// States a + (b - a) k / n for k = 1..n-1 (n = ceil(max |b - a| / resolution)) in bisection order, and b
// itself when check_end; a is assumed checked.
inline bool SegmentValid(const SphereChecker& checker, const Eigen::Ref<const Eigen::VectorXd>& a,
                         const Eigen::Ref<const Eigen::VectorXd>& b, double resolution, bool check_end) {
  if (check_end && !checker.IsValid(b)) return false;
  const int n = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / resolution)));
  int stride = 1;
  while (stride < n) stride *= 2;
  Eigen::VectorXd q(a.size());
  for (; stride >= 1; stride /= 2) {
    for (int k = stride; k < n; k += 2 * stride) {
      q = a + (b - a) * (static_cast<double>(k) / n);
      if (!checker.IsValid(q)) return false;
    }
  }
  return true;
}

}  // namespace hcm::planning
