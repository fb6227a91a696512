#include "partial_shortcut.hpp"

#include <algorithm>

#include "edge_check.hpp"
#include "optimiser_internal.hpp"

namespace hcm::planning {

double SegmentTime(const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Eigen::VectorXd& inv_velocity) {
  return (b - a).cwiseAbs().cwiseProduct(inv_velocity).maxCoeff();
}

void CumulativeTime(const std::vector<Eigen::VectorXd>& path, const Eigen::VectorXd& inv_velocity,
                    std::vector<double>* cumulative) {
  cumulative->assign(1, 0.0);
  for (size_t k = 0; k + 1 < path.size(); ++k)
    cumulative->push_back(cumulative->back() + SegmentTime(path[k], path[k + 1], inv_velocity));
}

int PartialShortcutForTime(const SphereChecker& checker, double resolution,
                           const Eigen::VectorXd& inv_velocity, double corner_cost_s, int attempts,
                           double cpu_budget_s, const Termination& termination, std::mt19937* rng,
                           std::vector<Eigen::VectorXd>* path) {
  const double cpu_end = ThreadCpuSeconds() + cpu_budget_s;
  const int dof = static_cast<int>(inv_velocity.size());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> cumulative;
  std::vector<Eigen::VectorXd> middle;
  int taken = 0;
  for (int attempt = 0; attempt < attempts && path->size() > 2; ++attempt) {
    if ((attempt & 7) == 7 && (ThreadCpuSeconds() > cpu_end || termination.Reached())) break;
    const std::vector<Eigen::VectorXd>& p = *path;
    const int segments = static_cast<int>(p.size()) - 1;
    CumulativeTime(p, inv_velocity, &cumulative);
    const double total = cumulative.back();
    if (!(total > 0.0)) break;
    double u1 = unit(*rng) * total, u2 = unit(*rng) * total;
    if (u1 > u2) std::swap(u1, u2);
    auto segment_of = [&](double u) {
      const int s =
          static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), u) - cumulative.begin()) -
          1;
      return std::clamp(s, 0, segments - 1);
    };
    const int i = segment_of(u1), j = segment_of(u2);
    if (i == j || !(u2 - u1 > 0.0)) continue;
    // Fractions along segments i and j, snapped to the vertices when close (no near-duplicate waypoints).
    double fi = (u1 - cumulative[i]) / std::max(1e-12, cumulative[i + 1] - cumulative[i]);
    double fj = (u2 - cumulative[j]) / std::max(1e-12, cumulative[j + 1] - cumulative[j]);
    const bool a_vertex = fi<0.05, b_vertex = fj> 0.95;
    if (a_vertex) fi = 0.0, u1 = cumulative[i];
    if (b_vertex) fj = 1.0, u2 = cumulative[j + 1];
    const Eigen::VectorXd a = p[i] + fi * (p[i + 1] - p[i]);
    const Eigen::VectorXd b = p[j] + fj * (p[j + 1] - p[j]);
    const int r = std::min(dof - 1, static_cast<int>(unit(*rng) * dof));
    // The waypoints p[i+1..j] with joint r on the line from a_r to b_r.
    middle.clear();
    bool changed = false;
    for (int v = i + 1; v <= j; ++v) {
      Eigen::VectorXd w = p[v];
      w[r] = a[r] + (b[r] - a[r]) * (cumulative[v] - u1) / (u2 - u1);
      changed = changed || std::abs(w[r] - p[v][r]) > 1e-9;
      middle.push_back(std::move(w));
    }
    if (!changed) continue;
    double cost = SegmentTime(a, middle.front(), inv_velocity) + SegmentTime(middle.back(), b, inv_velocity);
    for (size_t k = 0; k + 1 < middle.size(); ++k)
      cost += SegmentTime(middle[k], middle[k + 1], inv_velocity);
    // Each waypoint added is a corner the timing must slow down for: charged corner_cost_s.
    const int added = (a_vertex ? 0 : 1) + (b_vertex ? 0 : 1);
    if (cost + added * corner_cost_s >= (u2 - u1) * (1.0 - 1e-3)) continue;
    if ((!a_vertex && !checker.IsValid(a)) || (!b_vertex && !checker.IsValid(b))) continue;
    bool valid = SegmentValid(checker, a, middle.front(), resolution, true);
    for (size_t k = 0; valid && k + 1 < middle.size(); ++k)
      valid = SegmentValid(checker, middle[k], middle[k + 1], resolution, true);
    if (!valid || !SegmentValid(checker, middle.back(), b, resolution, false)) continue;
    std::vector<Eigen::VectorXd> next(p.begin(), p.begin() + i + 1);
    if (!a_vertex) next.push_back(a);
    next.insert(next.end(), middle.begin(), middle.end());
    if (!b_vertex) next.push_back(b);
    next.insert(next.end(), p.begin() + j + 1, p.end());  // p[j + 1] is b when b_vertex
    *path = std::move(next);
    ++taken;
  }
  return taken;
}

}  // namespace hcm::planning
