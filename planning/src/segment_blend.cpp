#include "hcm/planning/segment_blend.hpp"

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>

namespace hcm::planning {

bool SegmentBlendOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (!(max_share > 0.0 && max_share <= 1.0)) return fail("max_share must be in (0, 1]");
  if (attempts < 1) return fail("attempts must be >= 1");
  if (!(rate_hz > 0.0)) return fail("rate_hz must be > 0");
  if (!(limit_tolerance >= 0.0)) return fail("limit_tolerance must be >= 0");
  return true;
}

bool WindowValid(const Trajectory& trajectory, double t0, double t1, const robot::RobotModel& model,
                 const SphereChecker& checker, const KinematicLimits& limits,
                 const SegmentBlendOptions& options) {
  const int n = trajectory.dof();
  Eigen::VectorXd q(n), qd(n), qdd(n), qddd(n);
  const double slack = 1.0 + options.limit_tolerance;
  const Eigen::VectorXd q_min = model.PositionMin(), q_max = model.PositionMax();
  const double step = 1.0 / options.rate_hz;
  for (double t = t0;; t += step) {
    const double at = std::min(t, t1);
    trajectory.Evaluate(at, &q, &qd, &qdd, &qddd);
    if ((q.array() < q_min.array() - 1e-9).any() || (q.array() > q_max.array() + 1e-9).any()) return false;
    if ((qd.cwiseAbs().array() > slack * limits.velocity.array()).any()) return false;
    if ((qdd.cwiseAbs().array() > slack * limits.acceleration.array()).any()) return false;
    if ((qddd.cwiseAbs().array() > slack * limits.jerk.array()).any()) return false;
    if (!checker.IsValid(q)) return false;
    if (at >= t1) break;
  }
  return true;
}

SegmentPlan BlendSegments(const std::vector<SegmentPlan>& pieces, const robot::RobotModel& model,
                          const SphereChecker& checker, const KinematicLimits& limits,
                          const std::function<bool(const Trajectory&)>& accept,
                          const SegmentBlendOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SegmentBlendOptions: " + why);
  if (pieces.empty()) throw std::invalid_argument("BlendSegments: no segment to blend");
  for (const SegmentPlan& p : pieces)
    if (!p.trajectory)
      throw std::invalid_argument("BlendSegments: segment '" + p.name + "' has no trajectory");
  if (pieces.size() == 1) return pieces.front();
  SegmentPlan out;
  out.kind = pieces.back().kind;
  out.q_start = pieces.front().q_start;
  out.q_end = pieces.back().q_end;
  out.pieces = pieces;
  std::shared_ptr<const Trajectory> blended = pieces.front().trajectory;
  out.name = pieces.front().name;
  out.method = "blended";
  out.piece_end_s.push_back(blended->duration());
  for (size_t i = 1; i < pieces.size(); ++i) {
    const SegmentPlan& next = pieces[i];
    out.name += "+" + next.name;
    const double T1 = blended->duration();
    const double previous = pieces[i - 1].trajectory->duration();
    const double largest = options.max_share * std::min(previous, next.trajectory->duration());
    std::shared_ptr<const Trajectory> chosen;
    for (int k = options.attempts; k >= 1 && !chosen; --k) {
      const double overlap = largest * k / options.attempts;
      auto candidate = std::make_shared<OverlapTrajectory>(blended, next.trajectory, T1 - overlap);
      if (!WindowValid(*candidate, T1 - overlap, T1, model, checker, limits, options)) continue;
      if (accept && !accept(*candidate)) continue;
      chosen = candidate;
    }
    // No overlap passes: the two in sequence (at rest where they meet).
    if (!chosen) chosen = std::make_shared<OverlapTrajectory>(blended, next.trajectory, T1);
    const double offset = static_cast<const OverlapTrajectory&>(*chosen).offset();
    blended = chosen;
    out.piece_end_s.push_back(offset + next.trajectory->duration());
  }
  out.trajectory = blended;
  for (const SegmentPlan& p : pieces) out.planning_seconds += p.planning_seconds;
  return out;
}

}  // namespace hcm::planning
