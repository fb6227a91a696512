#include "hcm/planning/motion_planner.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>

#include "edge_check.hpp"
#include "exact_hook.hpp"
#include "hcm/planning/time_optimal.hpp"
#include "hcm/planning/validation.hpp"
#include "moving_start.hpp"
#include "optimiser_internal.hpp"
#include "partial_shortcut.hpp"

namespace hcm::planning {
namespace ob = ompl::base;
namespace og = ompl::geometric;

using Clock = std::chrono::steady_clock;

const char* ToString(PlanStatus status) {
  switch (status) {
    case PlanStatus::kSuccess:
      return "success";
    case PlanStatus::kInvalidRequest:
      return "invalid_request";
    case PlanStatus::kStartOutOfLimits:
      return "start_out_of_limits";
    case PlanStatus::kGoalOutOfLimits:
      return "goal_out_of_limits";
    case PlanStatus::kStartInCollision:
      return "start_in_collision";
    case PlanStatus::kGoalInCollision:
      return "goal_in_collision";
    case PlanStatus::kNoSolutionWithinTime:
      return "no_solution_within_time";
    case PlanStatus::kValidationFailed:
      return "validation_failed";
    case PlanStatus::kExactValidationFailed:
      return "exact_validation_failed";
    case PlanStatus::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

const char* ToString(PlanMethod method) { return method == PlanMethod::kHcm ? "hcm" : "ompl-rrtconnect"; }

bool PlannerConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "PlannerConfig." + m;
    return false;
  };
  if (!(planning_margin >= 0.0)) return fail("planning_margin must be >= 0");
  if (!(validation_margin >= 0.0) || validation_margin > planning_margin)
    return fail("validation_margin must be in [0, planning_margin]");
  if (!(edge_resolution > 0.0)) return fail("edge_resolution must be > 0");
  if (!(rrt_range >= 0.0)) return fail("rrt_range must be >= 0");
  if (!(rrt_restart_s >= 0.0)) return fail("rrt_restart_s must be >= 0");
  if (!(simplify_fraction > 0.0 && simplify_fraction <= 1.0))
    return fail("simplify_fraction must be in (0, 1]");
  if (optimiser_segments < 0) return fail("optimiser_segments must be >= 0");
  if (!(optimiser_margin >= planning_margin)) return fail("optimiser_margin must be >= planning_margin");
  if (!(optimiser_self_margin >= 0.0)) return fail("optimiser_self_margin must be >= 0");
  if (!(optimiser_activation > 0.0)) return fail("optimiser_activation must be > 0");
  if (optimiser_max_iterations < 1) return fail("optimiser_max_iterations must be >= 1");
  if (!(optimiser_cpu_time_limit_s > 0.0)) return fail("optimiser_cpu_time_limit_s must be > 0");
  if (moving_start_optimiser != MovingStartOptimiser::kNever &&
      moving_start_optimiser != MovingStartOptimiser::kWhenStopFails &&
      moving_start_optimiser != MovingStartOptimiser::kFirst)
    return fail("moving_start_optimiser must be kNever, kWhenStopFails or kFirst");
  if (!(moving_start_cpu_time_limit_s > 0.0)) return fail("moving_start_cpu_time_limit_s must be > 0");
  if (optimiser_samples_per_segment < 1) return fail("optimiser_samples_per_segment must be >= 1");
  if (!(blend_deviation >= 0.0) || !std::isfinite(blend_deviation))
    return fail("blend_deviation must be >= 0 and finite");
  if (!(jerk_fraction > 0.0 && jerk_fraction <= 1.0)) return fail("jerk_fraction must be in (0, 1]");
  if (shortcut_attempts < 0) return fail("shortcut_attempts must be >= 0");
  if (partial_shortcut_attempts < 0) return fail("partial_shortcut_attempts must be >= 0");
  if (!(shortcut_cpu_s >= 0.0)) return fail("shortcut_cpu_s must be >= 0");
  return true;
}

namespace {

// OMPL motion validator on our checker: the end state, then interior states in bisection order.
class SphereMotionValidator : public ob::MotionValidator {
 public:
  SphereMotionValidator(const ob::SpaceInformationPtr& si, const SphereChecker* checker, double resolution)
      : ob::MotionValidator(si), checker_(checker), resolution_(resolution) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const int n = checker_->dof();
    Eigen::Map<const Eigen::VectorXd> a(s1->as<ob::RealVectorStateSpace::StateType>()->values, n);
    Eigen::Map<const Eigen::VectorXd> b(s2->as<ob::RealVectorStateSpace::StateType>()->values, n);
    const bool ok = SegmentValid(*checker_, a, b, resolution_, /*check_end=*/true);
    ok ? ++valid_ : ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    const int n = checker_->dof();
    Eigen::Map<const Eigen::VectorXd> a(s1->as<ob::RealVectorStateSpace::StateType>()->values, n);
    Eigen::Map<const Eigen::VectorXd> b(s2->as<ob::RealVectorStateSpace::StateType>()->values, n);
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).cwiseAbs().maxCoeff() / resolution_)));
    Eigen::VectorXd q(n);
    for (int k = 1; k <= steps; ++k) {
      q = a + (b - a) * (static_cast<double>(k) / steps);
      if (!checker_->IsValid(q)) {
        last_valid.second = static_cast<double>(k - 1) / steps;
        if (last_valid.first) si_->getStateSpace()->interpolate(s1, s2, last_valid.second, last_valid.first);
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }

 private:
  const SphereChecker* checker_;
  double resolution_;
};

// Share of the acceleration limits the stop uses when PlanFromState tries to overlap it with the new motion.
constexpr double kOverlapStopAcceleration = 0.5;

// m, the smallest buffer between the search and the validated margin when the endpoints force a reduction.
constexpr double kMinimumBuffer = 0.0005;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

// Random shortcuts of a checked path (>= 3 waypoints) in the time metric: two points on different segments,
// drawn uniformly in the metric (or the two neighbours of a vertex), joined by a straight segment when that
// is shorter in the metric and collision-free at `resolution` (both new points and the segment checked).
// Stops after `attempts`, `cpu_budget_s` of thread CPU time or `termination`. Returns the shortcuts taken.
int ShortcutForTime(const SphereChecker& checker, double resolution, const Eigen::VectorXd& inv_velocity,
                    int attempts, double cpu_budget_s, const Termination& termination, std::mt19937* rng,
                    std::vector<Eigen::VectorXd>* path) {
  const double cpu_end = ThreadCpuSeconds() + cpu_budget_s;
  std::vector<double> cumulative;
  int taken = 0;
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int attempt = 0; attempt < attempts && path->size() > 2; ++attempt) {
    if ((attempt & 7) == 7 && (ThreadCpuSeconds() > cpu_end || termination.Reached())) break;
    const std::vector<Eigen::VectorXd>& p = *path;
    const int segments = static_cast<int>(p.size()) - 1;
    CumulativeTime(p, inv_velocity, &cumulative);
    const double total = cumulative.back();
    if (!(total > 0.0)) break;
    // Segment i holds the first point, segment j the second; fractions along them.
    int i = 0, j = 0;
    double fi = 0.0, fj = 1.0;
    if (attempt % 3 == 0) {
      // Remove a vertex: its two neighbours joined.
      const int v = 1 + static_cast<int>(unit(*rng) * (segments - 1)) % (segments - 1);
      i = v - 1;
      j = v;
    } else {
      double u1 = unit(*rng) * total, u2 = unit(*rng) * total;
      if (u1 > u2) std::swap(u1, u2);
      i = static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), u1) - cumulative.begin()) -
          1;
      j = static_cast<int>(std::upper_bound(cumulative.begin(), cumulative.end(), u2) - cumulative.begin()) -
          1;
      i = std::clamp(i, 0, segments - 1);
      j = std::clamp(j, 0, segments - 1);
      if (i == j) continue;
      const double li = cumulative[i + 1] - cumulative[i], lj = cumulative[j + 1] - cumulative[j];
      fi = li > 0.0 ? (u1 - cumulative[i]) / li : 0.0;
      fj = lj > 0.0 ? (u2 - cumulative[j]) / lj : 1.0;
      // Snap to the vertices when close (no near-duplicate waypoints).
      if (fi < 0.05) fi = 0.0;
      if (fj > 0.95) fj = 1.0;
    }
    const Eigen::VectorXd a = p[i] + fi * (p[i + 1] - p[i]);
    const Eigen::VectorXd b = p[j] + fj * (p[j + 1] - p[j]);
    const double old_cost = (cumulative[j] + fj * (cumulative[j + 1] - cumulative[j])) -
                            (cumulative[i] + fi * (cumulative[i + 1] - cumulative[i]));
    if (SegmentTime(a, b, inv_velocity) >= old_cost * (1.0 - 1e-3)) continue;
    if (fi > 0.0 && !checker.IsValid(a)) continue;
    if (!SegmentValid(checker, a, b, resolution, fj < 1.0)) continue;
    std::vector<Eigen::VectorXd> next(p.begin(), p.begin() + i + 1);
    if (fi > 0.0) next.push_back(a);
    if (fj < 1.0) next.push_back(b);
    next.insert(next.end(), p.begin() + j + 1, p.end());
    *path = std::move(next);
    ++taken;
  }
  return taken;
}

// The blended sections of a checked polyline with every blend collision-free at `resolution` under
// `checker`: a colliding blend is made smaller by inserting two collinear waypoints on its legs, half its
// half-length l from the corner (its half-length becomes at most l / 4, the other corners keep theirs); up to
// `rounds` rounds; a blend that still collides after the last round is not blended: the motion rests at its
// corner (the sections split there; *rests counts those corners, and the other blends are checked again).
// Lines need no check (they lie on the polyline's segments). *waypoints is the polyline with the inserted
// points.
void BlendLocally(const SphereChecker& checker, double resolution, const BlendOptions& blend, int rounds,
                  std::vector<Eigen::VectorXd>* waypoints, std::vector<BlendedPath>* sections, int* rests) {
  Eigen::VectorXd q;
  Eigen::MatrixXd states;  // one blend's states, checked in SIMD lane blocks
  std::vector<Eigen::VectorXd> rest_corners;
  auto is_rest = [&](const Eigen::VectorXd& w) {
    for (const Eigen::VectorXd& r : rest_corners)
      if ((w - r).norm() <= 1e-12) return true;
    return false;
  };
  for (int round = 0;; ++round) {
    // Sections split at the rest corners, each blended as TimeOptimalTrajectory would.
    sections->clear();
    std::vector<Eigen::VectorXd> part;
    for (size_t k = 0; k < waypoints->size(); ++k) {
      part.push_back((*waypoints)[k]);
      if (k == 0 || k + 1 == waypoints->size() || !is_rest((*waypoints)[k])) continue;
      for (BlendedPath& p : BlendedSections(part, blend)) sections->push_back(std::move(p));
      part = {(*waypoints)[k]};
    }
    for (BlendedPath& p : BlendedSections(part, blend)) sections->push_back(std::move(p));
    std::vector<std::pair<Eigen::VectorXd, double>> colliding;  // corner, blend half-length
    for (const BlendedPath& section : *sections) {
      const std::vector<double>& starts = section.piece_starts();
      int corner = 0;
      for (size_t p = 0; p + 1 < starts.size(); ++p) {
        if (!section.piece_is_blend(p)) continue;
        ++corner;  // the m-th blend rounds the section's waypoint m (1-based)
        // A waypoint inserted on a leg (below) is collinear: its blend lies on the polyline's segment, which
        // was checked as an edge, so it needs no check (sampled at other points it could catch what the
        // edge check's sampling let pass, and a rest there would stop the motion on a straight line).
        const std::vector<Eigen::VectorXd>& w = section.waypoints();
        if ((w[corner] - w[corner - 1]).normalized().dot((w[corner + 1] - w[corner]).normalized()) >
            1.0 - 1e-12)
          continue;
        const double a = starts[p], b = starts[p + 1];
        // |dq/ds| <= 1 on a blend, so s steps of `resolution` move every joint at most that much.
        const int n = std::max(2, static_cast<int>(std::ceil((b - a) / resolution)));
        states.resize(checker.dof(), n + 1);
        for (int k = 0; k <= n; ++k) {
          section.Evaluate(a + (b - a) * k / n, &q, nullptr, nullptr, nullptr);
          states.col(k) = q;
        }
        if (!checker.AllValid(states)) colliding.push_back({section.waypoints()[corner], 0.5 * (b - a)});
      }
    }
    if (colliding.empty()) {
      *rests = static_cast<int>(rest_corners.size());
      return;
    }
    if (round >= rounds) {
      for (const auto& [corner, l] : colliding) rest_corners.push_back(corner);
      continue;
    }
    for (const auto& [corner, l] : colliding) {
      std::vector<Eigen::VectorXd>& w = *waypoints;
      for (size_t k = 1; k + 1 < w.size(); ++k) {
        if ((w[k] - corner).norm() > 1e-12) continue;
        const Eigen::VectorXd in = w[k] - 0.5 * l * (w[k] - w[k - 1]).normalized();
        const Eigen::VectorXd out = w[k] + 0.5 * l * (w[k + 1] - w[k]).normalized();
        w.insert(w.begin() + static_cast<std::ptrdiff_t>(k) + 1, out);
        w.insert(w.begin() + static_cast<std::ptrdiff_t>(k), in);
        break;
      }
    }
  }
}

// The first point of the polyline w at or after (segment k0, fraction f0) reached from `start` without
// reversing a joint that moves along `heading` (|heading_i| > 5 % of its largest entry: (c_i - start_i)
// heading_i >= 0), as (segment, fraction); nullopt when there is none.
std::optional<std::pair<size_t, double>> ForwardPoint(const std::vector<Eigen::VectorXd>& w, size_t k0,
                                                      double f0, const Eigen::VectorXd& start,
                                                      const Eigen::VectorXd& heading) {
  const double significant = 0.05 * heading.cwiseAbs().maxCoeff();
  if (!(significant > 0.0)) return std::nullopt;
  for (size_t k = k0; k + 1 < w.size(); ++k) {
    double lo = k == k0 ? f0 : 0.0, hi = 1.0;
    const Eigen::VectorXd d = w[k + 1] - w[k];
    for (int i = 0; i < start.size() && lo <= hi; ++i) {
      if (std::abs(heading[i]) <= significant) continue;
      const double sign = heading[i] > 0.0 ? 1.0 : -1.0;
      const double a = (w[k][i] - start[i]) * sign, b = d[i] * sign;  // need a + b f >= 0
      if (b > 0.0)
        lo = std::max(lo, -a / b);
      else if (b < 0.0)
        hi = std::min(hi, -a / b);
      else if (a < 0.0)
        hi = -1.0;
    }
    if (lo <= hi) return std::make_pair(k, lo);
  }
  return std::nullopt;
}

// A warm-start seed from the previous path (MotionPlanner::PlanFromState's contract): joined at its point
// nearest to `start` (or, with a `heading`, at the first point after it that no moving joint has to reverse
// to, when the straight connection there is free), checked edge by edge, the blocked stretch replaced by a
// straight line when free, else by `rrt`, and shortcut only inside it. False when the seed could not be made
// (then the caller seeds cold); *name says what was kept.
bool WarmSeed(const SphereChecker& checker, const PlannerConfig& config, const Eigen::VectorXd& inv_velocity,
              const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
              const std::vector<Eigen::VectorXd>& previous, const Eigen::VectorXd* heading,
              const Termination& termination, std::mt19937* rng,
              const std::function<bool(const Eigen::VectorXd&, const Eigen::VectorXd&, const Termination&,
                                       std::vector<Eigen::VectorXd>*)>& rrt,
              std::vector<Eigen::VectorXd>* path, std::string* name) {
  const double res = config.edge_resolution;
  std::vector<Eigen::VectorXd> w = previous;
  if ((w.back() - goal).norm() > 1e-9) w.push_back(goal);
  // The join: the point of the polyline nearest to start.
  size_t join_segment = 0;
  double join_fraction = 0.0;
  double best = (start - w.front()).squaredNorm();
  for (size_t k = 0; k + 1 < w.size(); ++k) {
    const Eigen::VectorXd d = w[k + 1] - w[k];
    const double dd = d.squaredNorm();
    const double f = dd > 0.0 ? std::clamp((start - w[k]).dot(d) / dd, 0.0, 1.0) : 0.0;
    const double e = (start - (w[k] + f * d)).squaredNorm();
    if (e < best) {
      best = e;
      join_segment = k;
      join_fraction = f;
    }
  }
  if (heading) {
    const auto ahead = ForwardPoint(w, join_segment, join_fraction, start, *heading);
    if (ahead) {
      const Eigen::VectorXd c = w[ahead->first] + ahead->second * (w[ahead->first + 1] - w[ahead->first]);
      if (checker.IsValid(c) && SegmentValid(checker, start, c, res, false)) {
        join_segment = ahead->first;
        join_fraction = ahead->second;
      }
    }
  }
  const Eigen::VectorXd join = w[join_segment] + join_fraction * (w[join_segment + 1] - w[join_segment]);
  std::vector<Eigen::VectorXd> p{start};
  auto append = [&](const Eigen::VectorXd& x) {
    if ((x - p.back()).norm() > 1e-9) p.push_back(x);
  };
  append(join);
  for (size_t k = join_segment + 1; k < w.size(); ++k) append(w[k]);
  if (p.size() < 2) return false;
  // Blocked edges: an end state or an interior state invalid (start is checked by the caller), in runs of
  // consecutive edges [first, last].
  std::vector<std::pair<int, int>> runs;
  bool from_ok = true;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const bool to_ok = checker.IsValid(p[k + 1]);
    if (!(from_ok && to_ok && SegmentValid(checker, p[k], p[k + 1], res, false))) {
      const int edge = static_cast<int>(k);
      if (!runs.empty() && runs.back().second == edge - 1)
        runs.back().second = edge;
      else
        runs.push_back({edge, edge});
    }
    from_ok = to_ok;
  }
  const int edges = static_cast<int>(p.size()) - 1;
  if (runs.empty()) {
    // The way from start past the join shortcut (start, join and the waypoint after it), the rest kept.
    if (p.size() > 3 && config.shortcut_attempts > 0) {
      std::vector<Eigen::VectorXd> head(p.begin(), p.begin() + 3);
      ShortcutForTime(checker, res, inv_velocity, config.shortcut_attempts, config.shortcut_cpu_s,
                      termination, rng, &head);
      head.insert(head.end(), p.begin() + 3, p.end());
      p = std::move(head);
    }
    *path = std::move(p);
    *name = "warm-kept(" + std::to_string(edges) + " edges)";
    return true;
  }
  // Each run from its first waypoint a to the waypoint b after it replaced by a bridge (straight when free,
  // else RRTConnect), shortcut within itself (the first one together with the way to it from start); the
  // waypoints after the first run's b, outside the later runs, stay.
  std::vector<Eigen::VectorXd> seed(p.begin(), p.begin() + runs.front().first);
  std::string what;
  int searched = 0;
  auto shortcut = [&](std::vector<Eigen::VectorXd>* waypoints) {
    if (waypoints->size() > 2 && config.shortcut_attempts > 0)
      ShortcutForTime(checker, res, inv_velocity, config.shortcut_attempts, config.shortcut_cpu_s,
                      termination, rng, waypoints);
  };
  for (size_t r = 0; r < runs.size(); ++r) {
    const auto [first, last] = runs[r];
    const Eigen::VectorXd& a = p[first];
    const Eigen::VectorXd& b = p[last + 1];
    if (!checker.IsValid(b)) return false;
    std::vector<Eigen::VectorXd> bridge;
    if (SegmentValid(checker, a, b, res, false)) {
      bridge = {a, b};
    } else {
      if (!rrt(a, b, termination.Within(0.5 * termination.RemainingSeconds()), &bridge) || bridge.size() < 2)
        return false;
      ++searched;
    }
    if (r == 0) {
      bridge.insert(bridge.begin(), seed.begin(), seed.end());  // start .. a, then the bridge to b
      seed.clear();
    }
    shortcut(&bridge);
    seed.insert(seed.end(), bridge.begin(), bridge.end() - 1);
    const int next = r + 1 < runs.size() ? runs[r + 1].first : edges;
    seed.insert(seed.end(), p.begin() + last + 1, p.begin() + next);
    what += (r ? ", " : "") + std::to_string(first + 1) +
            (last > first ? "-" + std::to_string(last + 1) : std::string());
  }
  seed.push_back(p.back());
  *name = "warm-repaired(edges " + what + " of " + std::to_string(edges) + ", " + std::to_string(searched) +
          " by rrtconnect)";
  *path = std::move(seed);
  return true;
}

// The caller's warm start: >= 2 waypoints of dof finite values; *why names the first problem.
bool WarmStartValid(const WarmStart& warm, int dof, std::string* why) {
  if (warm.path.size() < 2) {
    *why = "warm start: the path has " + std::to_string(warm.path.size()) + " waypoint(s), needs >= 2";
    return false;
  }
  for (size_t k = 0; k < warm.path.size(); ++k) {
    if (warm.path[k].size() != dof) {
      *why = "warm start: waypoint " + std::to_string(k) + " has " + std::to_string(warm.path[k].size()) +
             " values, the robot has " + std::to_string(dof) + " joints";
      return false;
    }
    if (!warm.path[k].allFinite()) {
      *why = "warm start: waypoint " + std::to_string(k) + " has a non-finite value";
      return false;
    }
  }
  return true;
}

// [t0, t1] of a trajectory as a trajectory of its own (to validate part of one).
class TimeWindow : public Trajectory {
 public:
  TimeWindow(const Trajectory& t, double t0, double t1) : t_(t), t0_(t0), t1_(t1) {}
  int dof() const override { return t_.dof(); }
  double duration() const override { return t1_ - t0_; }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override {
    t_.Evaluate(t0_ + std::clamp(t, 0.0, duration()), q, qd, qdd, qddd);
  }

 private:
  const Trajectory& t_;
  double t0_, t1_;
};

// The stop overlapped with the motion planned from its rest point (PlanFromState's contract): the smallest
// offset (1 ms grid, 1/16ths of the stop) whose overlap [offset, stop end] keeps the limits (1 kHz samples,
// ValidationOptions' tolerance) and passes the sphere validation there and the exact validation over the
// stop's span. The stop was validated on [0, offset) and the motion after the stop's end on the same 1 kHz
// grid (the offset is on it), so the whole trajectory has passed. Null when no offset passes.
std::shared_ptr<const Trajectory> OverlapStop(const std::shared_ptr<const Trajectory>& stop,
                                              const std::shared_ptr<const Trajectory>& motion,
                                              const SphereChecker& validation_checker,
                                              const KinematicLimits& limits, const Eigen::VectorXd& qmin,
                                              const Eigen::VectorXd& qmax, const ExactValidator* exact,
                                              double margin, double* max_jerk, PlanOutcome* out) {
  const double T1 = stop->duration();
  constexpr int kOffsets = 16;
  const ValidationOptions vopt;
  const double slack = 1.0 + vopt.limit_tolerance;
  const int n = stop->dof();
  Eigen::VectorXd qd(n), qdd(n), qddd(n);
  double previous = -1.0;
  for (int k = 0; k < kOffsets; ++k) {
    const double offset = std::floor(T1 * k / kOffsets * 1e3) * 1e-3;
    if (offset <= previous) continue;
    previous = offset;
    auto x = std::make_shared<OverlapTrajectory>(stop, motion, offset);
    bool within = true;
    const int steps = static_cast<int>(std::ceil((T1 - offset) * 1e3 - 1e-9));
    for (int i = 0; i <= steps && within; ++i) {
      x->Evaluate(std::min(T1, offset + i * 1e-3), nullptr, &qd, &qdd, &qddd);
      within = (qd.cwiseAbs().array() <= limits.velocity.array() * slack).all() &&
               (qdd.cwiseAbs().array() <= limits.acceleration.array() * slack).all() &&
               (qddd.cwiseAbs().array() <= limits.jerk.array() * slack).all();
    }
    if (!within) continue;
    const ValidationReport r =
        ValidateTrajectory(TimeWindow(*x, offset, T1), validation_checker, limits, qmin, qmax, vopt);
    if (!r.valid) continue;
    PlanOutcome scratch;
    if (exact && !ExactValidateInto(*exact, TimeWindow(*x, 0.0, T1), margin, limits, &scratch)) continue;
    if (exact) out->exact_min_clearance = std::min(out->exact_min_clearance, scratch.exact_min_clearance);
    *max_jerk = r.max_jerk;
    return x;
  }
  return nullptr;
}

// One PlanSeeded call: the request and what its stages share.
struct SeededQuery {
  Eigen::VectorXd start;  // the caller's start, put onto a joint limit it is within 1e-9 of
  const Eigen::VectorXd& goal;
  PlanMethod method;
  const Termination& termination;
  const std::vector<Eigen::VectorXd>* warm_path;  // PlanFromState's warm start, or null
  const Eigen::VectorXd* heading;                 // the interrupted motion's velocity, or null
  Clock::time_point t_begin;
  bool hcm = false;
  KinematicLimits timing_limits;  // what kHcm times its motions with (jerk x jerk_fraction)
  PlanOutcome out;
};

// A stage's verdict that ends the call.
struct StageFailure {
  PlanStatus status;
  std::string message;
};

// The seed path of one attempt and what made it.
struct SeedPath {
  std::vector<Eigen::VectorXd> path;
  std::string name;   // the method so far, e.g. "rrtconnect+simplify+shortcut"
  bool warm = false;  // from the warm start
};

// The trajectory chosen for a seed path (null: none yet) with its 1 kHz validation report.
struct TimedSeed {
  std::shared_ptr<const Trajectory> trajectory;
  ValidationReport report;
  bool curved = false;  // kHcm and the path has corners (false again when a late shortcut leaves a line)
};

// The checkers' margins reduced for one query, restored on destruction.
struct MarginGuard {
  std::vector<std::pair<SphereChecker*, CheckerOptions>> saved;
  MarginGuard() = default;
  MarginGuard(const MarginGuard&) = delete;
  MarginGuard& operator=(const MarginGuard&) = delete;
  ~MarginGuard() {
    for (auto& [checker, options] : saved) checker->set_options(options);
  }
};

}  // namespace

struct MotionPlanner::Impl {
  const robot::RobotModel& model;
  KinematicLimits limits;
  PlannerConfig config;
  SphereChecker checker;
  SphereChecker validation_checker;
  std::unique_ptr<ExactValidator> exact;  // PlannerConfig::exact_validation
  Eigen::VectorXd qmin, qmax;
  std::shared_ptr<ob::RealVectorStateSpace> space;
  ob::SpaceInformationPtr si;
  std::mt19937 rng;  // the time-metric shortcuts

  Impl(const robot::RobotModel& m, const std::vector<robot::LinkPair>& disabled, const KinematicLimits& l,
       const PlannerConfig& c)
      : model(m),
        limits(l),
        config(c),
        checker(m, disabled, CheckerOptions{c.planning_margin, 0.0, true}),
        validation_checker(m, disabled, CheckerOptions{c.validation_margin, 0.0, true}),
        qmin(m.PositionMin()),
        qmax(m.PositionMax()),
        rng(c.seed) {
    if (c.exact_validation) exact = std::make_unique<ExactValidator>(m, disabled);
    const int n = m.dof();
    static bool seeded = false;
    if (!seeded) {
      ompl::msg::setLogLevel(ompl::msg::LOG_ERROR);
      ompl::RNG::setSeed(c.seed);
      seeded = true;
    }
    space = std::make_shared<ob::RealVectorStateSpace>(n);
    ob::RealVectorBounds bounds(n);
    for (int i = 0; i < n; ++i) {
      // Continuous joints get one turn either way (MBM robots have none).
      bounds.setLow(i, std::isfinite(qmin[i]) ? qmin[i] : -2.0 * M_PI);
      bounds.setHigh(i, std::isfinite(qmax[i]) ? qmax[i] : 2.0 * M_PI);
    }
    space->setBounds(bounds);
    si = std::make_shared<ob::SpaceInformation>(space);
    const SphereChecker* chk = &checker;
    si->setStateValidityChecker([chk, n](const ob::State* s) {
      return chk->IsValid(
          Eigen::Map<const Eigen::VectorXd>(s->as<ob::RealVectorStateSpace::StateType>()->values, n));
    });
    si->setMotionValidator(std::make_shared<SphereMotionValidator>(si, &checker, c.edge_resolution));
    si->setup();
  }

  // RRTConnect + PathSimplifier. range: RRTConnect's range (rad), 0 = OMPL's default. Returns false on
  // timeout.
  bool RrtConnect(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, const Termination& termination,
                  double range, std::vector<Eigen::VectorXd>* path, PlanOutcome* out) {
    const int n = model.dof();
    const auto t0 = Clock::now();
    ob::ScopedState<ob::RealVectorStateSpace> s(space), g(space);
    for (int i = 0; i < n; ++i) {
      s[i] = start[i];
      g[i] = goal[i];
    }
    // RRTConnect's run time is heavy-tailed: restart it with fresh trees after a budget of thread CPU time
    // (so that a loaded machine does not change when it restarts) that doubles each attempt (the RNG stream
    // continues, so every attempt differs), until the wall-clock deadline.
    std::shared_ptr<ob::ProblemDefinition> pdef;
    ob::PlannerStatus status = ob::PlannerStatus::TIMEOUT;
    double budget =
        config.rrt_restart_s > 0.0 ? config.rrt_restart_s : std::numeric_limits<double>::infinity();
    int attempts = 0;
    while (status != ob::PlannerStatus::EXACT_SOLUTION && !termination.Reached()) {
      pdef = std::make_shared<ob::ProblemDefinition>(si);
      pdef->setStartAndGoalStates(s, g);
      auto planner = std::make_shared<og::RRTConnect>(si);
      if (range > 0.0) planner->setRange(range);
      planner->setProblemDefinition(pdef);
      planner->setup();
      const double cpu_end = ThreadCpuSeconds() + budget;  // infinite without restarts
      const ob::PlannerTerminationCondition ptc(
          [cpu_end, &termination] { return termination.Reached() || ThreadCpuSeconds() > cpu_end; });
      status = planner->solve(ptc);
      budget *= 2.0;
      ++attempts;
    }
    const auto t1 = Clock::now();
    out->timings.push_back({"seed", Seconds(t0, t1)});
    out->rrt_attempts = attempts;
    if (status != ob::PlannerStatus::EXACT_SOLUTION) return false;
    auto* geometric = pdef->getSolutionPath()->as<og::PathGeometric>();
    og::PathGeometric solution(*geometric);
    // The simplifier may use a share of the remaining time.
    const Termination simplify_until =
        termination.Within(config.simplify_fraction * std::max(0.0, termination.RemainingSeconds()));
    og::PathSimplifier simplifier(si);
    const ob::PlannerTerminationCondition sptc([&simplify_until] { return simplify_until.Reached(); });
    simplifier.simplify(solution, sptc);
    if (termination.Cancelled()) return false;
    out->timings.push_back({"simplify", Seconds(t1, Clock::now())});
    path->clear();
    for (size_t k = 0; k < solution.getStateCount(); ++k) {
      const double* v = solution.getState(k)->as<ob::RealVectorStateSpace::StateType>()->values;
      path->push_back(Eigen::Map<const Eigen::VectorXd>(v, n));
    }
    // OMPL's B-spline smoothing step can leave a path whose vertices are not all re-checked at our
    // resolution; keep it only when every edge passes.
    for (size_t k = 0; k + 1 < path->size(); ++k)
      if (!SegmentValid(checker, (*path)[k], (*path)[k + 1], config.edge_resolution, true)) {
        path->clear();
        for (size_t m = 0; m < geometric->getStateCount(); ++m) {
          const double* v = geometric->getState(m)->as<ob::RealVectorStateSpace::StateType>()->values;
          path->push_back(Eigen::Map<const Eigen::VectorXd>(v, n));
        }
        break;
      }
    return true;
  }

  // PlanSeeded's stages (motion_planner.hpp's contract), in the order they run.
  std::optional<StageFailure> CheckRequest(const SeededQuery& q) const;
  std::string DescribePenetration(const Eigen::VectorXd& q) const;
  std::optional<StageFailure> CheckEndpoints(SeededQuery* q, MarginGuard* guard);
  std::optional<StageFailure> FindSeed(SeededQuery* q, int seed_attempt, SeedPath* seed);
  bool ShortcutSeed(SeededQuery* q, SeedPath* seed);
  bool ValidateInto(SeededQuery* q, const Trajectory& trajectory, ValidationReport* report);
  void OptimiseInto(SeededQuery* q, const SeedPath& seed, TimedSeed* timed);
  void BlendInto(SeededQuery* q, const SeedPath& seed, TimedSeed* timed);
  void TimeSeed(SeededQuery* q, SeedPath* seed, TimedSeed* timed);
};

MotionPlanner::MotionPlanner(const robot::RobotModel& model,
                             const std::vector<robot::LinkPair>& disabled_pairs,
                             const KinematicLimits& limits, const PlannerConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("MotionPlanner: " + why);
  if (!limits.IsValid(model.dof(), &why)) throw std::invalid_argument("MotionPlanner: " + why);
  impl_ = std::make_unique<Impl>(model, disabled_pairs, limits, config);
}

MotionPlanner::~MotionPlanner() = default;

void MotionPlanner::SetWorld(const CollisionWorld& world) {
  impl_->checker.SetWorld(world);
  impl_->validation_checker.SetWorld(world);
  if (impl_->exact) impl_->exact->SetWorld(world);
}
const SphereChecker& MotionPlanner::checker() const { return impl_->checker; }
const SphereChecker& MotionPlanner::validation_checker() const { return impl_->validation_checker; }
const ExactValidator* MotionPlanner::exact_validator() const { return impl_->exact.get(); }
const KinematicLimits& MotionPlanner::limits() const { return impl_->limits; }
const PlannerConfig& MotionPlanner::config() const { return impl_->config; }

PlanOutcome MotionPlanner::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, PlanMethod method,
                                const Termination& termination) {
  return PlanSeeded(start, goal, method, termination, nullptr, nullptr);
}

PlanOutcome MotionPlanner::Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, PlanMethod method,
                                double time_limit_s) {
  if (!(time_limit_s > 0.0)) {
    PlanOutcome out;
    out.status = PlanStatus::kInvalidRequest;
    out.message = "time_limit_s must be > 0";
    return out;
  }
  return PlanSeeded(start, goal, method, Termination::After(time_limit_s), nullptr, nullptr);
}

namespace {

PlanOutcome Finish(SeededQuery* q, PlanStatus status, const std::string& message) {
  q->out.status = status;
  q->out.message = message;
  q->out.total_seconds = Seconds(q->t_begin, Clock::now());
  return q->out;
}

StageFailure CancelledFailure(const SeededQuery& q) {
  return {PlanStatus::kCancelled, q.out.message + "cancelled by the caller after " +
                                      std::to_string(Seconds(q.t_begin, Clock::now())) + " s"};
}

}  // namespace

// Sizes, finite values, a deadline, the joint limits.
std::optional<StageFailure> MotionPlanner::Impl::CheckRequest(const SeededQuery& q) const {
  const int n = model.dof();
  if (q.start.size() != n || q.goal.size() != n || !q.start.allFinite() || !q.goal.allFinite())
    return StageFailure{PlanStatus::kInvalidRequest,
                        "start and goal need " + std::to_string(n) + " finite joint values"};
  if (q.termination.deadline() == Termination::Clock::time_point::max())
    return StageFailure{PlanStatus::kInvalidRequest, "the termination has no deadline"};
  for (int i = 0; i < n; ++i) {
    for (const bool is_start : {true, false}) {
      const double v = is_start ? q.start[i] : q.goal[i];
      if (v >= qmin[i] && v <= qmax[i]) continue;
      std::ostringstream m;
      m << (is_start ? "start" : "goal") << " joint '" << model.joints()[i].name << "' = " << v
        << " is outside [" << qmin[i] << ", " << qmax[i] << "]";
      return StageFailure{is_start ? PlanStatus::kStartOutOfLimits : PlanStatus::kGoalOutOfLimits, m.str()};
    }
  }
  return std::nullopt;
}

std::string MotionPlanner::Impl::DescribePenetration(const Eigen::VectorXd& q) const {
  Contact worst;
  const double d = checker.Clearance(q, &worst);
  std::ostringstream m;
  const auto& links = model.links();
  m << "penetration " << -d * 1000.0 << " mm between link '" << links[checker.sphere_link(worst.a)].name
    << "'";
  if (worst.self) {
    m << " and link '" << links[checker.sphere_link(worst.b)].name << "'";
  } else {
    m << " and obstacle '" << checker.world().primitives()[worst.b].name << "'";
  }
  return m.str();
}

// Start and goal must not penetrate; when either is nearer to an obstacle than a margin, the margins are
// reduced for this query to what they have (the header's rule; restored by `guard`). Stage "check".
std::optional<StageFailure> MotionPlanner::Impl::CheckEndpoints(SeededQuery* q, MarginGuard* guard) {
  const auto t_check = Clock::now();
  PlanOutcome& out = q->out;
  auto penetrates = [&](const Eigen::VectorXd& x) {
    return validation_checker.WorldClearance(x) < 0.0 || validation_checker.SelfClearance(x) < 0.0;
  };
  if (penetrates(q->start))
    return StageFailure{PlanStatus::kStartInCollision,
                        "start state in collision: " + DescribePenetration(q->start)};
  if (penetrates(q->goal))
    return StageFailure{PlanStatus::kGoalInCollision,
                        "goal state in collision: " + DescribePenetration(q->goal)};
  const double end_clearance =
      std::min(validation_checker.WorldClearance(q->start), validation_checker.WorldClearance(q->goal));
  const double available = std::max(0.0, end_clearance - 2.0 * SphereChecker::kFloatSlack - 1e-5);
  // The search keeps what the endpoints allow up to planning_margin; validation keeps a buffer below it (the
  // configured difference, at most half the search margin, and no more than keeps the full validation
  // margin, but at least kMinimumBuffer) so that motion between checked states fits.
  const double search_margin = std::min(config.planning_margin, available);
  const double buffer = std::min({config.planning_margin - config.validation_margin, 0.5 * search_margin,
                                  std::max(kMinimumBuffer, search_margin - config.validation_margin)});
  out.clearance_margin = std::min(config.validation_margin, search_margin - buffer);
  for (auto [c, margin] : {std::pair<SphereChecker*, double>{&validation_checker, out.clearance_margin},
                           std::pair<SphereChecker*, double>{&checker, search_margin}}) {
    if (c->options().world_margin <= margin) continue;
    guard->saved.push_back({c, c->options()});
    CheckerOptions reduced = c->options();
    reduced.world_margin = margin;
    c->set_options(reduced);
  }
  if (out.clearance_margin < config.validation_margin) {
    std::ostringstream m;
    m << "start or goal only " << end_clearance * 1000.0
      << " mm from an obstacle: clearance margin reduced to " << out.clearance_margin * 1000.0 << " mm; ";
    out.message = m.str();
  }
  out.timings.push_back({"check", Seconds(t_check, Clock::now())});
  return std::nullopt;
}

// The seed path of attempt `seed_attempt`: kHcm's straight line (first attempt), the warm start repaired
// (first attempt, PlanFromState's contract), else RRTConnect + simplifier, then (kHcm, not warm) the
// time-metric shortcuts.
std::optional<StageFailure> MotionPlanner::Impl::FindSeed(SeededQuery* q, int seed_attempt, SeedPath* seed) {
  PlanOutcome& out = q->out;
  seed->path.clear();
  bool straight = false;
  if (q->hcm && seed_attempt == 1) {
    const auto t0 = Clock::now();
    straight = SegmentValid(checker, q->start, q->goal, config.edge_resolution, true);
    out.timings.push_back({"straight_line", Seconds(t0, Clock::now())});
    if (straight) seed->path = {q->start, q->goal};
  }
  std::string warm_name;
  const bool try_warm = !straight && q->hcm && q->warm_path && seed_attempt == 1;
  if (try_warm) {
    const auto t_warm = Clock::now();
    seed->warm = WarmSeed(
        checker, config, limits.velocity.cwiseInverse(), q->start, q->goal, *q->warm_path, q->heading,
        q->termination, &rng,
        [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b, const Termination& until,
            std::vector<Eigen::VectorXd>* bridge) {
          return RrtConnect(a, b, until, config.rrt_range, bridge, &out);
        },
        &seed->path, &warm_name);
    out.timings.push_back({"warm_seed", Seconds(t_warm, Clock::now())});
  }
  if (q->termination.Cancelled()) return CancelledFailure(*q);
  if (!straight && !seed->warm &&
      !RrtConnect(q->start, q->goal, q->termination, q->hcm ? config.rrt_range : 0.0, &seed->path, &out)) {
    if (q->termination.Cancelled()) return CancelledFailure(*q);
    return StageFailure{PlanStatus::kNoSolutionWithinTime,
                        "RRTConnect found no path within " +
                            std::to_string(Seconds(q->t_begin, q->termination.deadline())) + " s"};
  }
  seed->name = straight ? "straight-line" : seed->warm ? warm_name : "rrtconnect+simplify";
  if (q->hcm && !seed->warm && seed->path.size() > 2 && config.shortcut_attempts > 0) ShortcutSeed(q, seed);
  out.path = seed->path;
  if (q->termination.Cancelled()) return CancelledFailure(*q);
  return std::nullopt;
}

// Shortcuts for time (and partial ones when configured); true when the path changed. Stage "shortcut".
bool MotionPlanner::Impl::ShortcutSeed(SeededQuery* q, SeedPath* seed) {
  bool changed = false;
  const auto t0 = Clock::now();
  const Eigen::VectorXd inv_velocity = limits.velocity.cwiseInverse();
  if (ShortcutForTime(checker, config.edge_resolution, inv_velocity, config.shortcut_attempts,
                      config.shortcut_cpu_s, q->termination, &rng, &seed->path) > 0)
    seed->name += "+shortcut", changed = true;
  // A corner costs about half the time to stop and restart the fastest-stopping joint.
  const double corner_cost =
      config.partial_corner_factor * limits.velocity.cwiseQuotient(limits.acceleration).maxCoeff();
  if (config.partial_shortcut_attempts > 0 &&
      PartialShortcutForTime(checker, config.edge_resolution, inv_velocity, corner_cost,
                             config.partial_shortcut_attempts, config.shortcut_cpu_s, q->termination, &rng,
                             &seed->path) > 0) {
    seed->name += "+partial", changed = true;
    ShortcutForTime(checker, config.edge_resolution, inv_velocity, config.shortcut_attempts,
                    config.shortcut_cpu_s, q->termination, &rng, &seed->path);
  }
  q->out.timings.push_back({"shortcut", Seconds(t0, Clock::now())});
  return changed;
}

// The 1 kHz validation of every returned trajectory (stage "validate"); stopped only by a cancellation.
bool MotionPlanner::Impl::ValidateInto(SeededQuery* q, const Trajectory& trajectory,
                                       ValidationReport* report) {
  const auto t0 = Clock::now();
  ValidationOptions vopt;
  vopt.compute_min_clearance = config.compute_min_clearance;
  vopt.termination = q->termination.CancellationOnly();
  *report = ValidateTrajectory(trajectory, validation_checker, limits, qmin, qmax, vopt);
  q->out.timings.push_back({"validate", Seconds(t0, Clock::now())});
  return report->valid;
}

// The B-spline optimiser on the seed (stage "optimise"); its trajectory when it passes validation.
void MotionPlanner::Impl::OptimiseInto(SeededQuery* q, const SeedPath& seed, TimedSeed* timed) {
  PlanOutcome& out = q->out;
  const auto t0 = Clock::now();
  OptimiserResult opt =
      OptimiseSeed(model, checker, q->timing_limits, qmin, qmax, seed.path, config, q->termination);
  out.timings.push_back({"optimise", Seconds(t0, Clock::now())});
  out.iterations = opt.iterations;
  if (!opt.trajectory) {
    out.message += "optimiser: " + opt.message + "; ";
    return;
  }
  if (ValidateInto(q, *opt.trajectory, &timed->report)) {
    timed->trajectory = opt.trajectory;
    out.method = seed.name + "+bspline-optimiser";
  } else {
    out.message += "optimised trajectory rejected by validation (" + timed->report.message + "); ";
  }
}

// The seed polyline timed without stopping at its waypoints (blended corners, TOPP; stage "blend"), kept
// when it is faster than what there is and passes the dense validation.
void MotionPlanner::Impl::BlendInto(SeededQuery* q, const SeedPath& seed, TimedSeed* timed) {
  PlanOutcome& out = q->out;
  const auto t0 = Clock::now();
  TimeOptimalOptions timing;
  timing.blend.max_deviation = config.blend_deviation;
  timing.check_step = 1e-3;
  std::vector<Eigen::VectorXd> blended_waypoints = seed.path;
  std::vector<BlendedPath> sections;
  int rests = 0;
  BlendLocally(checker, config.edge_resolution, timing.blend, 4, &blended_waypoints, &sections, &rests);
  std::shared_ptr<TimeOptimalTrajectory> blended =
      TimeOptimalTrajectory::FromSections(std::move(sections), q->timing_limits, timing);
  const double polyline_s = PolylineTrajectory(seed.path, q->timing_limits).duration();
  if (blended->duration() >=
      std::min(polyline_s, timed->trajectory ? timed->trajectory->duration() : polyline_s)) {
    out.message += "blended timing";
    if (rests > 0) out.message += " (resting at " + std::to_string(rests) + " corners whose blends collide)";
    out.message += ": not faster than the polyline or the optimiser; ";
    blended.reset();
  }
  out.timings.push_back({"blend", Seconds(t0, Clock::now())});
  if (!blended) return;
  ValidationReport blended_report;
  if (ValidateInto(q, *blended, &blended_report)) {
    timed->trajectory = blended;
    timed->report = blended_report;
    out.method = seed.name + "+blended-topp" +
                 (rests > 0 ? "(rest at " + std::to_string(rests) + " corners)" : std::string());
  } else {
    out.message += "blended timing rejected by validation (" + blended_report.message + "); ";
  }
}

// kHcm's timing of a path with corners: the optimiser first with kAlways, the blended timing, for a warm
// seed whose blends fail a shortcut and the blended timing again, the optimiser with kWhenBlendFails.
void MotionPlanner::Impl::TimeSeed(SeededQuery* q, SeedPath* seed, TimedSeed* timed) {
  timed->curved = q->hcm && seed->path.size() > 2;
  const auto policy = config.optimiser_policy;
  if (timed->curved && policy == PlannerConfig::OptimiserPolicy::kAlways) OptimiseInto(q, *seed, timed);
  const bool blend = timed->curved && config.blend_deviation > 0.0;
  if (blend && (!timed->trajectory || config.blend_when_faster)) BlendInto(q, *seed, timed);
  // A warm seed is not shortcut (its kept part already was); when its blends fail (a repaired stretch is
  // a raw RRTConnect bridge whose corners hug the new obstacle), shortcut it and blend again before the
  // optimiser (bin suite, obstacle on the path: the optimiser took ~100 ms for these).
  if (blend && !timed->trajectory && seed->warm && config.shortcut_attempts > 0 && ShortcutSeed(q, seed)) {
    q->out.path = seed->path;
    timed->curved = seed->path.size() > 2;
    if (timed->curved) BlendInto(q, *seed, timed);
  }
  if (timed->curved && !timed->trajectory && policy == PlannerConfig::OptimiserPolicy::kWhenBlendFails)
    OptimiseInto(q, *seed, timed);
}

PlanOutcome MotionPlanner::PlanSeeded(const Eigen::VectorXd& start_given, const Eigen::VectorXd& goal,
                                      PlanMethod method, const Termination& termination,
                                      const std::vector<Eigen::VectorXd>* warm_path,
                                      const Eigen::VectorXd* heading) {
  Impl& im = *impl_;
  SeededQuery q{start_given, goal,         method,       termination,
                warm_path,   heading,      Clock::now(), method == PlanMethod::kHcm,
                im.limits,   PlanOutcome{}};
  // A start at a joint limit may come back from the timing of the motion that ended there a rounding error
  // outside it (-1e-17): within 1e-9 it counts as at the limit.
  if (q.start.size() == im.qmin.size())
    for (Eigen::Index i = 0; i < q.start.size(); ++i)
      if (std::abs(q.start[i] - std::clamp(q.start[i], im.qmin[i], im.qmax[i])) <= 1e-9)
        q.start[i] = std::clamp(q.start[i], im.qmin[i], im.qmax[i]);
  q.out.min_clearance = q.out.exact_min_clearance = std::numeric_limits<double>::quiet_NaN();
  if (auto failure = im.CheckRequest(q)) return Finish(&q, failure->status, failure->message);
  MarginGuard guard;
  if (auto failure = im.CheckEndpoints(&q, &guard)) return Finish(&q, failure->status, failure->message);
  // kHcm times its motions with reduced jerk limits (validation checks the full ones).
  if (q.hcm) q.timing_limits.jerk *= im.config.jerk_fraction;
  PlanOutcome& out = q.out;
  // kHcm plans again from a new seed when even the polyline fails validation (up to kSeedAttempts).
  constexpr int kSeedAttempts = 3;
  for (int seed_attempt = 1;; ++seed_attempt) {
    SeedPath seed;
    if (auto failure = im.FindSeed(&q, seed_attempt, &seed))
      return Finish(&q, failure->status, failure->message);
    TimedSeed timed;
    im.TimeSeed(&q, &seed, &timed);
    if (termination.Cancelled()) return Finish(&q, PlanStatus::kCancelled, CancelledFailure(q).message);
    if (!timed.trajectory) {
      const auto t0 = Clock::now();
      auto poly = std::make_shared<PolylineTrajectory>(seed.path, q.timing_limits);
      out.timings.push_back({"parameterise", Seconds(t0, Clock::now())});
      out.method = seed.name + (seed.path.size() == 2 ? "+double-S" : "+polyline");
      out.fallback = timed.curved;
      if (!im.ValidateInto(&q, *poly, &timed.report)) {
        if (termination.Cancelled()) return Finish(&q, PlanStatus::kCancelled, CancelledFailure(q).message);
        // kHcm: another seed while there is time (the polyline's sag between checked states depends on it).
        if (q.hcm && seed_attempt < kSeedAttempts && !termination.Reached()) {
          out.message += "polyline: " + timed.report.message + "; seed " + std::to_string(seed_attempt) +
                         " rejected, planning again; ";
          out.fallback = false;
          continue;
        }
        return Finish(&q, PlanStatus::kValidationFailed, out.message + "polyline: " + timed.report.message);
      }
      timed.trajectory = poly;
    }
    // timed.trajectory passed ValidateInto (validation_checker at 1 kHz, on the same world) just before.
    if (im.exact &&
        !ExactValidateInto(*im.exact, *timed.trajectory, out.clearance_margin, im.limits, &out,
                           termination.CancellationOnly(), im.validation_checker.options().world_margin)) {
      if (termination.Cancelled()) return Finish(&q, PlanStatus::kCancelled, CancelledFailure(q).message);
      return Finish(&q, PlanStatus::kExactValidationFailed, out.message);
    }
    out.trajectory = timed.trajectory;
    out.min_clearance = timed.report.min_clearance;
    out.max_jerk = timed.report.max_jerk;
    return Finish(&q, PlanStatus::kSuccess, out.message);
  }
}

PlanOutcome MotionPlanner::PlanFromState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                         const Eigen::VectorXd& qdd, const Eigen::VectorXd& goal,
                                         PlanMethod method, double time_limit_s,
                                         const WarmStart* warm_start) {
  if (!(time_limit_s > 0.0)) {
    PlanOutcome out;
    out.status = PlanStatus::kInvalidRequest;
    out.message = "time_limit_s must be > 0";
    return out;
  }
  return PlanFromState(q, qd, qdd, goal, method, Termination::After(time_limit_s), warm_start);
}

PlanOutcome MotionPlanner::PlanFromState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                         const Eigen::VectorXd& qdd, const Eigen::VectorXd& goal,
                                         PlanMethod method, const Termination& termination,
                                         const WarmStart* warm_start) {
  Impl& im = *impl_;
  const auto t_begin = Clock::now();
  const int n = im.model.dof();
  PlanOutcome out;
  out.min_clearance = std::numeric_limits<double>::quiet_NaN();
  auto fail = [&](PlanStatus status, const std::string& message) {
    out.status = status;
    out.message = message;
    out.total_seconds = Seconds(t_begin, Clock::now());
    return out;
  };
  if (q.size() != n || qd.size() != n || qdd.size() != n || goal.size() != n || !q.allFinite() ||
      !qd.allFinite() || !qdd.allFinite() || !goal.allFinite())
    return fail(PlanStatus::kInvalidRequest,
                "q, qd, qdd and goal need " + std::to_string(n) + " finite joint values");
  if (termination.deadline() == Termination::Clock::time_point::max())
    return fail(PlanStatus::kInvalidRequest, "the termination has no deadline");
  std::string why;
  if (warm_start && !WarmStartValid(*warm_start, n, &why)) return fail(PlanStatus::kInvalidRequest, why);
  const bool hcm = method == PlanMethod::kHcm;
  const std::vector<Eigen::VectorXd>* warm_path = warm_start && hcm ? &warm_start->path : nullptr;
  if (warm_path && qd.isZero(0.0) && qdd.isZero(0.0))
    return PlanSeeded(q, goal, method, termination, warm_path, nullptr);
  KinematicLimits timing_limits = im.limits;
  if (hcm) timing_limits.jerk *= im.config.jerk_fraction;
  const bool overlap = warm_path && warm_start->overlap;
  // The optimiser from the moving state itself, seeded with the path planned from q (moving_start.hpp).
  using MovingPolicy = PlannerConfig::MovingStartOptimiser;
  const bool moving_optimiser =
      hcm && im.config.moving_start_optimiser != MovingPolicy::kNever && !(qd.isZero(0.0) && qdd.isZero(0.0));
  auto optimise_moving = [&]() {
    PlanOutcome seed =
        !termination.Reached() ? PlanSeeded(q, goal, method, termination, warm_path, &qd) : PlanOutcome{};
    if (seed.status == PlanStatus::kCancelled) return seed;
    if (seed.path.size() < 2) {
      seed.message = "moving-start optimiser: no seed path (" + seed.message + ")";
      return seed;
    }
    PlanOutcome o = PlanMovingStartOptimised({im.model, im.checker, im.validation_checker, im.exact.get(),
                                              im.limits, timing_limits, im.qmin, im.qmax, im.config},
                                             qd, qdd, seed.path, termination);
    o.timings.insert(o.timings.begin(), seed.timings.begin(), seed.timings.end());
    o.total_seconds = Seconds(t_begin, Clock::now());
    return o;
  };
  // kFirst: the optimiser's failure is noted in the stop route's message.
  std::string first_failure;
  if (moving_optimiser && im.config.moving_start_optimiser == MovingPolicy::kFirst) {
    out = optimise_moving();
    if (out.ok()) return out;
    first_failure = out.message;
    out = PlanOutcome{};
  }
  // The stop with `stop_limits`, validated, then the motion from its rest point (warm-seeded with `seed_path`
  // when not null), overlapped with it when `try_overlap` and an offset passes, else played after it.
  // *overlapped says which.
  auto stop_and_plan = [&](const KinematicLimits& stop_limits, const std::vector<Eigen::VectorXd>* seed_path,
                           bool try_overlap, bool* overlapped) {
    const auto t_stop = Clock::now();
    PlanOutcome o;
    o.min_clearance = std::numeric_limits<double>::quiet_NaN();
    auto stop = std::make_shared<JerkLimitedStop>(q, qd, qdd, stop_limits);
    const double stop_s = Seconds(t_stop, Clock::now());
    const auto t1 = Clock::now();
    ValidationOptions vopt;
    vopt.termination = termination.CancellationOnly();
    const ValidationReport stop_report =
        ValidateTrajectory(*stop, im.validation_checker, im.limits, im.qmin, im.qmax, vopt);
    if (stop_report.stopped) {
      o.status = PlanStatus::kCancelled;
      o.message = "cancelled by the caller while validating the stop";
      return o;
    }
    const double validate_stop_s = Seconds(t1, Clock::now());
    if (!stop_report.valid) {
      o.status = PlanStatus::kStartInCollision;
      o.message = "the stop from the moving state (" + std::to_string(stop->duration()) +
                  " s) is not valid: " + stop_report.message;
      return o;
    }
    if (termination.Reached()) {
      o.status = termination.Cancelled() ? PlanStatus::kCancelled : PlanStatus::kNoSolutionWithinTime;
      o.message =
          termination.Cancelled() ? "cancelled by the caller after the stop" : "no time left after the stop";
      return o;
    }
    // The warm seed joins the previous path where no joint moving now has to turn back (overlap-friendly).
    o = PlanSeeded(stop->RestPosition(), goal, method, termination, seed_path, &qd);
    o.timings.insert(o.timings.begin(), {{"stop", stop_s}, {"validate_stop", validate_stop_s}});
    if (!o.ok()) return o;
    const auto t2 = Clock::now();
    std::shared_ptr<const Trajectory> x;
    double overlap_jerk = 0.0;
    if (try_overlap)
      x = OverlapStop(stop, o.trajectory, im.validation_checker, im.limits, im.qmin, im.qmax, im.exact.get(),
                      o.clearance_margin, &overlap_jerk, &o);
    *overlapped = x != nullptr;
    if (x) {
      o.trajectory = x;
      o.max_jerk = std::max(o.max_jerk, overlap_jerk);
      o.method = "overlap+" + o.method;
      std::ostringstream m;
      m << "overlap: the motion starts " << static_cast<const OverlapTrajectory&>(*x).offset()
        << " s into the " << stop->duration() << " s stop; ";
      o.message += m.str();
    } else {
      o.trajectory = std::make_shared<SequenceTrajectory>(
          std::vector<std::shared_ptr<const Trajectory>>{stop, o.trajectory});
      o.method = "stop+" + o.method;
    }
    if (try_overlap) o.timings.push_back({"overlap", Seconds(t2, Clock::now())});
    o.max_jerk = std::max(o.max_jerk, stop_report.max_jerk);
    return o;
  };
  auto stop_route_done = [&]() {
    if (!first_failure.empty())
      out.message = "the moving-start optimiser failed (" + first_failure + "); " + out.message;
    out.total_seconds = Seconds(t_begin, Clock::now());
    return out;
  };
  bool overlapped = false;
  if (overlap) {
    // First a gentler stop (kOverlapStopAcceleration of the acceleration limits): the new motion's own
    // acceleration fits beside its braking.
    KinematicLimits gentle = timing_limits;
    gentle.acceleration *= kOverlapStopAcceleration;
    out = stop_and_plan(gentle, warm_path, true, &overlapped);
    if (overlapped || out.status == PlanStatus::kCancelled) return stop_route_done();
  }
  // Then the fastest stop, seeded with the first attempt's path when it had one (already repaired).
  const std::vector<StageTiming> earlier = out.timings;
  const std::vector<Eigen::VectorXd> repaired = out.ok() ? out.path : std::vector<Eigen::VectorXd>{};
  out = stop_and_plan(timing_limits, repaired.size() >= 2 ? &repaired : warm_path, overlap, &overlapped);
  out.timings.insert(out.timings.begin(), earlier.begin(), earlier.end());
  // Not when the goal is the trouble (the optimiser has the same goal).
  const bool goal_failed = out.status == PlanStatus::kGoalInCollision ||
                           out.status == PlanStatus::kGoalOutOfLimits || out.status == PlanStatus::kCancelled;
  if (!out.ok() && !goal_failed && moving_optimiser &&
      im.config.moving_start_optimiser == MovingPolicy::kWhenStopFails) {
    PlanOutcome o = optimise_moving();
    if (o.ok()) {
      o.message = "the stop route failed (" + out.message + "); " + o.message;
      return o;
    }
    out.message += "; " + o.message;
  }
  return stop_route_done();
}

}  // namespace hcm::planning
