#include "hcm/planning/time_optimal.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace hcm::planning {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTiny = 1e-12;
// The dense check aims at this fraction of the jerk limit, so that what falls between its samples (the jerk
// is piecewise constant) stays within it; velocity and acceleration are continuous and checked at 1.
constexpr double kCheckTarget = 0.99;

// Distance of a 2-D point from the union of the rays {-t e1} and {t (cos θ, sin θ)}, t >= 0.
double DistanceToCorner(double x, double y, double c, double s) {
  const double d_in = x <= 0.0 ? std::abs(y) : std::hypot(x, y);  // ray along -e1
  const double t = std::max(0.0, x * c + y * s);
  const double d_out = std::hypot(x - t * c, y - t * s);
  return std::min(d_in, d_out);
}

// Blend shape (see BlendedPath): q(λ) - w = l (u_in A(λ) + u_out B(λ)).
double BlendA(double l) { return -1.0 + 2.0 * l - 2.0 * l * l * l + l * l * l * l; }
double BlendB(double l) { return 2.0 * l * l * l - l * l * l * l; }

// Largest distance of the unit blend (l = 1) from its corner's two rays, for a turn angle θ.
double UnitBlendDeviation(double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  double worst = 0.0;
  for (int k = 0; k <= 200; ++k) {
    const double l = k / 200.0;
    const double a = BlendA(l), b = BlendB(l);
    worst = std::max(worst, DistanceToCorner(a + b * c, b * s, c, s));
  }
  return worst;
}

double TurnAngle(const Eigen::VectorXd& u_in, const Eigen::VectorXd& u_out) {
  return std::acos(std::clamp(u_in.dot(u_out), -1.0, 1.0));
}

// Throws std::invalid_argument ("<who>: waypoint i ...") unless every waypoint is finite and has the size of
// the first.
void CheckWaypoints(const std::vector<Eigen::VectorXd>& waypoints, const std::string& who) {
  for (size_t i = 0; i < waypoints.size(); ++i) {
    if (waypoints[i].size() != waypoints.front().size())
      throw std::invalid_argument(who + ": waypoint " + std::to_string(i) + " has " +
                                  std::to_string(waypoints[i].size()) + " entries, waypoint 0 has " +
                                  std::to_string(waypoints.front().size()));
    if (!waypoints[i].allFinite())
      throw std::invalid_argument(who + ": waypoint " + std::to_string(i) + " is not finite");
  }
}

std::vector<Eigen::VectorXd> WithoutDuplicates(const std::vector<Eigen::VectorXd>& waypoints) {
  std::vector<Eigen::VectorXd> out;
  for (const Eigen::VectorXd& w : waypoints)
    if (out.empty() || (w - out.back()).norm() > kTiny) out.push_back(w);
  return out;
}

}  // namespace

bool BlendOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "BlendOptions." + m;
    return false;
  };
  if (!(max_deviation >= 0.0) || !std::isfinite(max_deviation))
    return fail("max_deviation must be >= 0 and finite");
  if (!(max_turn_angle > 0.0 && max_turn_angle <= M_PI)) return fail("max_turn_angle must be in (0, pi]");
  return true;
}

bool TimeOptimalOptions::IsValid(std::string* why) const {
  if (!blend.IsValid(why)) return false;
  auto fail = [&](const std::string& m) {
    if (why) *why = "TimeOptimalOptions." + m;
    return false;
  };
  if (!(grid_step > 0.0) || !std::isfinite(grid_step)) return fail("grid_step must be > 0");
  if (grid_per_blend < 1) return fail("grid_per_blend must be >= 1");
  if (!(check_step > 0.0) || !std::isfinite(check_step)) return fail("check_step must be > 0");
  if (max_refinements < 0) return fail("max_refinements must be >= 0");
  return true;
}

// ---------------------------------------------------------------------------------------------------------
// BlendedPath

BlendedPath::BlendedPath(std::vector<Eigen::VectorXd> waypoints, const BlendOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("BlendedPath: " + why);
  if (waypoints.empty()) throw std::invalid_argument("BlendedPath: needs at least two distinct waypoints");
  dof_ = static_cast<int>(waypoints.front().size());
  CheckWaypoints(waypoints, "BlendedPath");
  waypoints_ = WithoutDuplicates(waypoints);
  if (waypoints_.size() < 2)
    throw std::invalid_argument("BlendedPath: needs at least two distinct waypoints");
  const int segments = static_cast<int>(waypoints_.size()) - 1;
  std::vector<Eigen::VectorXd> u(segments);
  std::vector<double> length(segments);
  for (int j = 0; j < segments; ++j) {
    const Eigen::VectorXd d = waypoints_[j + 1] - waypoints_[j];
    length[j] = d.norm();
    u[j] = d / length[j];
    max_tangent_ = j == 0 ? u[j].cwiseAbs().maxCoeff() : std::max(max_tangent_, u[j].cwiseAbs().maxCoeff());
  }
  // Blend half-lengths l_k at the interior waypoints k = 1 .. segments - 1 (0 at the ends).
  std::vector<double> l(waypoints_.size(), 0.0);
  auto share = [&](int j) { return (j == 0 || j == segments - 1) ? 1.0 : 0.5; };
  std::vector<double> unit_deviation(waypoints_.size(), 0.0);
  for (int k = 1; k < segments; ++k) {
    const double theta = TurnAngle(u[k - 1], u[k]);
    if (theta > options.max_turn_angle) {
      std::ostringstream m;
      m << "BlendedPath: the corner at waypoint " << k << " turns " << theta
        << " rad, more than max_turn_angle " << options.max_turn_angle << " (split the path there)";
      throw std::invalid_argument(m.str());
    }
    unit_deviation[k] = UnitBlendDeviation(theta);
    double cap = std::min(share(k - 1) * length[k - 1], share(k) * length[k]);
    if (segments == 2) cap = std::min(length[0], length[1]);
    l[k] = unit_deviation[k] > kTiny ? std::min(cap, options.max_deviation / unit_deviation[k]) : cap;
    if (!(l[k] > 0.0)) {
      std::ostringstream m;
      m << "BlendedPath: the corner at waypoint " << k << " cannot be blended within max_deviation "
        << options.max_deviation << " rad (split the path there)";
      throw std::invalid_argument(m.str());
    }
  }
  // Pieces: line j (shortened by the blends at its ends), then the blend at waypoint j + 1.
  piece_start_.push_back(0.0);
  for (int j = 0; j < segments; ++j) {
    const double line = length[j] - l[j] - l[j + 1];
    if (line > kTiny) {
      Piece p;
      p.origin = waypoints_[j] + l[j] * u[j];
      p.u_in = u[j];
      pieces_.push_back(p);
      piece_start_.push_back(piece_start_.back() + line);
    }
    if (j + 1 < segments) {
      Piece b;
      b.blend = true;
      b.origin = waypoints_[j + 1];
      b.u_in = u[j];
      b.u_out = u[j + 1];
      b.half_length = l[j + 1];
      pieces_.push_back(b);
      piece_start_.push_back(piece_start_.back() + 2.0 * l[j + 1]);
      deviation_ = std::max(deviation_, l[j + 1] * unit_deviation[j + 1]);
      ++blends_;
    }
  }
}

void BlendedPath::Evaluate(double s, Eigen::VectorXd* q, Eigen::VectorXd* dq, Eigen::VectorXd* ddq,
                           Eigen::VectorXd* dddq) const {
  s = std::clamp(s, 0.0, length());
  const auto it = std::upper_bound(piece_start_.begin(), piece_start_.end(), s);
  size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(0, (it - piece_start_.begin()) - 1));
  i = std::min(i, pieces_.size() - 1);
  const Piece& p = pieces_[i];
  const double sigma = s - piece_start_[i];
  if (!p.blend) {
    if (q) *q = p.origin + sigma * p.u_in;
    if (dq) *dq = p.u_in;
    if (ddq) ddq->setZero(dof_);
    if (dddq) dddq->setZero(dof_);
    return;
  }
  // λ in [0, 1] over the blend's length 2 l. The tangent is the smoothstep m(λ) = 3λ² - 2λ³ between the
  // unit directions in and out, so dq/ds never vanishes for turns below π.
  const double l = p.half_length;
  const double lambda = std::clamp(sigma / (2.0 * l), 0.0, 1.0);
  const double m = lambda * lambda * (3.0 - 2.0 * lambda);
  if (q) *q = p.origin + l * (BlendA(lambda) * p.u_in + BlendB(lambda) * p.u_out);
  if (dq) *dq = (1.0 - m) * p.u_in + m * p.u_out;
  if (ddq) *ddq = (3.0 * lambda * (1.0 - lambda) / l) * (p.u_out - p.u_in);
  if (dddq) *dddq = ((1.5 - 3.0 * lambda) / (l * l)) * (p.u_out - p.u_in);
}

std::vector<Eigen::VectorXd> BlendedPath::Sample(double max_joint_step) const {
  if (!(max_joint_step > 0.0)) throw std::invalid_argument("BlendedPath::Sample: max_joint_step must be > 0");
  const int n = std::max(1, static_cast<int>(std::ceil(length() * max_tangent_ / max_joint_step)));
  std::vector<Eigen::VectorXd> out(n + 1);
  for (int k = 0; k <= n; ++k) Evaluate(length() * k / n, &out[k], nullptr, nullptr, nullptr);
  return out;
}

// ---------------------------------------------------------------------------------------------------------
// TOPP by reachability analysis on one BlendedPath, then the FIR filter.

namespace {

// Piecewise-constant path acceleration: s(t) on knots t_k with s_k, v_k = s-dot, u_k on [t_k, t_k+1].
struct PathTiming {
  std::vector<double> t, s, v, u, S;  // S: integral of s(t) from 0 to t_k
  double length = 0.0;
  double T() const { return t.back(); }

  // s, s-dot, s-dot-dot and the integral of s at time t (s = 0 before 0, s = length after T()).
  void Eval(double time, double* s_out, double* sd, double* sdd, double* integral) const {
    if (time <= 0.0) {
      *s_out = 0.0;
      *sd = 0.0;
      *sdd = 0.0;
      *integral = 0.0;
      return;
    }
    if (time >= T()) {
      *s_out = length;
      *sd = 0.0;
      *sdd = 0.0;
      *integral = S.back() + length * (time - T());
      return;
    }
    const auto it = std::upper_bound(t.begin(), t.end(), time);
    const size_t k = static_cast<size_t>((it - t.begin()) - 1);
    const double d = time - t[k];
    *s_out = s[k] + v[k] * d + 0.5 * u[k] * d * d;
    *sd = v[k] + u[k] * d;
    *sdd = u[k];
    *integral = S[k] + s[k] * d + 0.5 * v[k] * d * d + u[k] * d * d * d / 6.0;
  }
};

struct GridPoint {
  double s = 0.0;
  Eigen::VectorXd dq, ddq, dddq;  // dddq on the interval that starts here
};

// Feasible constant path accelerations u on the grid interval from g to g_next (length delta) for s-dot² = x
// at g, with the next point's s-dot² = x + 2 delta u in [0, next_hi] (interval [*lo, *up]); false when empty.
// The joint acceleration limits are imposed at both ends of the interval (q' u + q'' s-dot² at g with x and
// at g_next with x + 2 delta u), so that they hold to second order in between.
bool AccelerationRange(const GridPoint& g, const GridPoint& g_next, const Eigen::VectorXd& a,
                       const Eigen::VectorXd& jerk_budget, double scale_a, double scale_j, double x,
                       double delta, double next_hi, double* lo, double* up) {
  double l = -x / (2.0 * delta), h = (next_hi - x) / (2.0 * delta);
  auto impose = [&](double c, double b, double limit) {
    if (std::abs(c) > kTiny) {
      const double r1 = (-limit - b) / c, r2 = (limit - b) / c;
      l = std::max(l, std::min(r1, r2));
      h = std::min(h, std::max(r1, r2));
      return true;
    }
    return std::abs(b) <= limit;
  };
  for (int i = 0; i < a.size(); ++i) {
    if (!impose(g.dq[i], g.ddq[i] * x, scale_a * a[i])) return false;
    if (!impose(g_next.dq[i] + 2.0 * delta * g_next.ddq[i], g_next.ddq[i] * x, scale_a * a[i])) return false;
    // The path's share of the joint jerk, 3 q'' s-dot u + q''' s-dot^3, within its budget.
    if (std::isfinite(jerk_budget[i])) {
      const double sd = std::sqrt(x);
      if (!impose(3.0 * g.ddq[i] * sd, g.dddq[i] * x * sd, scale_j * jerk_budget[i])) return false;
    }
  }
  *lo = l;
  *up = h;
  return l <= h + 1e-12 * (1.0 + std::abs(l));
}

// Grid: every piece boundary is a grid point; lines at grid_step, blends with >= grid_per_blend intervals.
std::vector<double> TimingGrid(const BlendedPath& path, const TimeOptimalOptions& options) {
  std::vector<double> grid{0.0};
  const auto& starts = path.piece_starts();
  for (size_t i = 0; i + 1 < starts.size(); ++i) {
    const double len = starts[i + 1] - starts[i];
    int n = std::max(1, static_cast<int>(std::ceil(len / options.grid_step)));
    if (path.piece_is_blend(i)) n = std::max(n, options.grid_per_blend);
    for (int k = 1; k <= n; ++k) grid.push_back(starts[i] + len * k / n);
  }
  grid.back() = path.length();
  return grid;
}

// Per grid point factors on the limits (velocity, acceleration, path-jerk budget), each in (0, 1].
struct LimitScales {
  std::vector<double> v, a, j;
  explicit LimitScales(size_t n) : v(n, 1.0), a(n, 1.0), j(n, 1.0) {}
};

// The path's derivatives at the grid points, independent of the limits (computed once per section, reused by
// every refinement).
struct GridPath {
  std::vector<GridPoint> points;
  std::vector<Eigen::VectorXd> d3;  // largest |third derivative| of both sides of each point (it jumps there)
};

GridPath SampleGrid(const BlendedPath& path, const std::vector<double>& grid) {
  const int n = static_cast<int>(grid.size());
  GridPath out;
  out.points.resize(n);
  out.d3.resize(n);
  Eigen::VectorXd d3a(path.dof()), d3b(path.dof());
  for (int k = 0; k < n; ++k) {
    GridPoint& g = out.points[k];
    g.s = grid[k];
    path.Evaluate(grid[k], nullptr, &g.dq, &g.ddq, nullptr);
    path.Evaluate(std::max(0.0, grid[k] - 1e-9), nullptr, nullptr, nullptr, &d3a);
    path.Evaluate(std::min(path.length(), grid[k] + 1e-9), nullptr, nullptr, nullptr, &d3b);
    g.dddq = d3b;
    out.d3[k] = d3a.cwiseAbs().cwiseMax(d3b.cwiseAbs());
  }
  return out;
}

PathTiming Topp(const BlendedPath& path, const std::vector<double>& grid, const GridPath& gp,
                const Eigen::VectorXd& v, const Eigen::VectorXd& a, const Eigen::VectorXd& jerk_budget,
                const LimitScales& scale) {
  const int n = static_cast<int>(grid.size());
  const int dof = path.dof();
  const std::vector<GridPoint>& g = gp.points;
  std::vector<double> x_cap(n, kInf);  // velocity and path-jerk caps on s-dot²
  for (int k = 0; k < n; ++k) {
    for (int i = 0; i < dof; ++i) {
      const double c = std::abs(g[k].dq[i]);
      const double vk = scale.v[k] * v[i];
      if (c > kTiny) x_cap[k] = std::min(x_cap[k], (vk / c) * (vk / c));
      const double d3 = gp.d3[k][i];
      if (d3 > kTiny && std::isfinite(jerk_budget[i]))
        x_cap[k] = std::min(x_cap[k], std::pow(scale.j[k] * jerk_budget[i] / d3, 2.0 / 3.0));
    }
  }
  // Backward pass: hi[k] = largest s-dot² at k from which the end can still be reached at rest.
  std::vector<double> hi(n, 0.0);
  for (int k = n - 2; k >= 0; --k) {
    const double delta = grid[k + 1] - grid[k];
    // Feasibility at s-dot² = xx, and the slack up - lo plus the tolerance AccelerationRange accepts (>= 0
    // where feasible; -inf where a constraint without a u term fails).
    auto slack = [&](double xx, bool* feasible) {
      double lo = kInf, up = -kInf;
      *feasible = AccelerationRange(g[k], g[k + 1], a, jerk_budget, scale.a[k], scale.j[k], xx, delta,
                                    hi[k + 1], &lo, &up);
      return std::isfinite(lo) && std::isfinite(up) ? up - lo + 1e-12 * (1.0 + std::abs(lo)) : -kInf;
    };
    double x_hi = x_cap[k];
    if (!std::isfinite(x_hi)) x_hi = 1e12;
    bool feasible = false;
    double f_hi = slack(x_hi, &feasible);
    if (feasible) {
      hi[k] = x_hi;
      continue;
    }
    // The boundary between x_lo (feasible: rest is always controllable) and x_hi (infeasible), to the width a
    // bisection stops at, by false position with the Illinois rule (the slack is piecewise smooth in x,
    // mostly piecewise linear); a bisection step where the slack is not finite or the last two steps did not
    // halve the bracket.
    double x_lo = 0.0;
    double f_lo = std::max(0.0, slack(0.0, &feasible));
    int kept = 0;  // +1: the last step moved x_lo, -1: it moved x_hi
    double width_before = kInf;
    for (int it = 0; it < 80 && x_hi - x_lo > 1e-10 * (1.0 + x_lo); ++it) {
      const double width = x_hi - x_lo, tolerance = 0.25e-10 * (1.0 + x_lo);
      double mid = 0.5 * (x_lo + x_hi);
      if (std::isfinite(f_hi) && f_lo - f_hi > 0.0 && width < 0.5 * width_before)
        mid = std::clamp(x_lo + width * (f_lo / (f_lo - f_hi)), x_lo + tolerance, x_hi - tolerance);
      if (it % 2 == 0) width_before = it == 0 ? kInf : width;
      const double f = slack(mid, &feasible);
      if (feasible) {
        x_lo = mid;
        f_lo = std::max(0.0, f);
        if (kept > 0) f_hi *= 0.5;
        kept = 1;
      } else {
        x_hi = mid;
        f_hi = f;
        if (kept < 0) f_lo *= 0.5;
        kept = -1;
      }
    }
    hi[k] = x_lo;
  }
  // Forward pass: the largest feasible acceleration from rest.
  std::vector<double> x(n, 0.0);
  for (int k = 0; k + 1 < n; ++k) {
    const double delta = grid[k + 1] - grid[k];
    double lo = 0.0, up = 0.0;
    AccelerationRange(g[k], g[k + 1], a, jerk_budget, scale.a[k], scale.j[k], x[k], delta, hi[k + 1], &lo,
                      &up);
    x[k + 1] = std::clamp(x[k] + 2.0 * delta * std::max(up, lo), 0.0, hi[k + 1]);
  }
  x[n - 1] = 0.0;
  PathTiming out;
  out.length = path.length();
  out.t.assign(1, 0.0);
  out.S.assign(1, 0.0);
  for (int k = 0; k < n; ++k) {
    out.s.push_back(grid[k]);
    out.v.push_back(std::sqrt(x[k]));
  }
  for (int k = 0; k + 1 < n; ++k) {
    const double delta = grid[k + 1] - grid[k];
    const double sum = out.v[k] + out.v[k + 1];
    assert(sum > 0.0);
    const double h = 2.0 * delta / sum;
    const double u = (out.v[k + 1] - out.v[k]) / h;
    out.u.push_back(u);
    out.S.push_back(out.S.back() + out.s[k] * h + 0.5 * out.v[k] * h * h + u * h * h * h / 6.0);
    out.t.push_back(out.t.back() + h);
  }
  out.u.push_back(0.0);
  return out;
}

}  // namespace

// One rest-to-rest section: its path, the TOPP timing, the filter, the uniform stretch.
struct TimeOptimalTrajectory::Section {
  const BlendedPath* path = nullptr;
  PathTiming timing;
  double filter = 0.0;   // FIR width T_f (s)
  double stretch = 1.0;  // c >= 1: section time = c * filtered time
  // A single straight line with jerk limits: the exact double-S profile of its tightest joint instead.
  bool line = false;
  RestToRestProfile profile;
  double duration() const { return stretch * (line ? profile.duration() : timing.T() + filter); }

  // s and its time derivatives at filtered (unstretched) time t.
  void PathState(double t, double* s, double* sd, double* sdd, double* sddd) const {
    if (line) {
      profile.Evaluate(t, s, sd, sdd, sddd);
      return;
    }
    double s1, sd1, sdd1, S1;
    timing.Eval(t, &s1, &sd1, &sdd1, &S1);
    if (filter <= 0.0) {
      *s = s1;
      *sd = sd1;
      *sdd = sdd1;
      *sddd = 0.0;
      return;
    }
    double s0, sd0, sdd0, S0;
    timing.Eval(t - filter, &s0, &sd0, &sdd0, &S0);
    *s = std::clamp((S1 - S0) / filter, 0.0, timing.length);
    *sd = (s1 - s0) / filter;
    *sdd = (sd1 - sd0) / filter;
    *sddd = (sdd1 - sdd0) / filter;
  }

  // q and derivatives at section time t (stretched). Work vectors must have the path's dof.
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd, Eigen::VectorXd& dq, Eigen::VectorXd& ddq, Eigen::VectorXd& dddq,
                double* jerk_filter_part = nullptr, Eigen::VectorXd* jerk_path_part = nullptr) const {
    double s, sd, sdd, sddd;
    PathState(t / stretch, &s, &sd, &sdd, &sddd);
    path->Evaluate(s, q, &dq, &ddq, &dddq);
    const double c1 = 1.0 / stretch, c2 = c1 * c1, c3 = c2 * c1;
    if (qd) *qd = (sd * c1) * dq;
    if (qdd) *qdd = (sdd * c2) * dq + (sd * sd * c2) * ddq;
    if (qddd) *qddd = (sddd * c3) * dq + (3.0 * sd * sdd * c3) * ddq + (sd * sd * sd * c3) * dddq;
    if (jerk_filter_part) *jerk_filter_part = sddd * c3;
    if (jerk_path_part) *jerk_path_part = (3.0 * sd * sdd * c3) * ddq + (sd * sd * sd * c3) * dddq;
  }
};

namespace {

struct Ratios {
  double v = 0.0, a = 0.0, j = 0.0;
  double j_filter = 0.0, j_path = 0.0;  // parts of the jerk ratio at its worst sample
};

}  // namespace

TimeOptimalTrajectory::~TimeOptimalTrajectory() = default;

std::vector<BlendedPath> BlendedSections(const std::vector<Eigen::VectorXd>& waypoints,
                                         const BlendOptions& blend) {
  std::string why;
  if (!blend.IsValid(&why)) throw std::invalid_argument("BlendedSections: " + why);
  if (waypoints.empty()) throw std::invalid_argument("BlendedSections: needs at least one waypoint");
  CheckWaypoints(waypoints, "BlendedSections");
  const std::vector<Eigen::VectorXd> w = WithoutDuplicates(waypoints);
  // Split into sections at corners that are not blended (too sharp, or no deviation allowed).
  std::vector<std::vector<Eigen::VectorXd>> parts;
  if (w.size() >= 2) {
    parts.push_back({w[0], w[1]});
    for (size_t k = 1; k + 1 < w.size(); ++k) {
      const Eigen::VectorXd u_in = (w[k] - w[k - 1]).normalized(), u_out = (w[k + 1] - w[k]).normalized();
      const double theta = TurnAngle(u_in, u_out);
      const bool blended = blend.max_deviation > 0.0 && theta <= blend.max_turn_angle;
      if (!blended) parts.push_back({w[k]});
      parts.back().push_back(w[k + 1]);
    }
  }
  std::vector<BlendedPath> paths;
  paths.reserve(parts.size());
  for (auto& part : parts) paths.emplace_back(std::move(part), blend);
  return paths;
}

TimeOptimalTrajectory::TimeOptimalTrajectory(std::vector<Eigen::VectorXd> waypoints,
                                             const KinematicLimits& limits,
                                             const TimeOptimalOptions& options) {
  if (waypoints.empty()) throw std::invalid_argument("TimeOptimalTrajectory: needs at least one waypoint");
  dof_ = static_cast<int>(waypoints.front().size());
  std::string why;
  if (!limits.IsValid(dof_, &why)) throw std::invalid_argument("TimeOptimalTrajectory: " + why);
  if (!options.IsValid(&why)) throw std::invalid_argument("TimeOptimalTrajectory: " + why);
  CheckWaypoints(waypoints, "TimeOptimalTrajectory");
  rest_ = waypoints.front();
  paths_ = BlendedSections(waypoints, options.blend);
  Time(limits, options);
}

std::shared_ptr<TimeOptimalTrajectory> TimeOptimalTrajectory::FromSections(
    std::vector<BlendedPath> sections, const KinematicLimits& limits, const TimeOptimalOptions& options) {
  if (sections.empty()) throw std::invalid_argument("TimeOptimalTrajectory: needs at least one section");
  std::shared_ptr<TimeOptimalTrajectory> t(new TimeOptimalTrajectory());
  t->InitFromSections(std::move(sections), limits, options);
  return t;
}

void TimeOptimalTrajectory::InitFromSections(std::vector<BlendedPath> sections, const KinematicLimits& limits,
                                             const TimeOptimalOptions& options) {
  dof_ = sections.front().dof();
  std::string why;
  if (!limits.IsValid(dof_, &why)) throw std::invalid_argument("TimeOptimalTrajectory: " + why);
  if (!options.IsValid(&why)) throw std::invalid_argument("TimeOptimalTrajectory: " + why);
  for (size_t k = 0; k < sections.size(); ++k) {
    if (sections[k].dof() != dof_)
      throw std::invalid_argument("TimeOptimalTrajectory: sections of different sizes");
    if (k > 0 && (sections[k].waypoints().front() - sections[k - 1].waypoints().back()).norm() > 1e-9)
      throw std::invalid_argument("TimeOptimalTrajectory: section " + std::to_string(k) +
                                  " does not start where the previous one ends");
  }
  rest_ = sections.front().waypoints().front();
  paths_ = std::move(sections);
  Time(limits, options);
}

void TimeOptimalTrajectory::Time(const KinematicLimits& limits, const TimeOptimalOptions& options) {
  const Eigen::VectorXd& v = limits.velocity;
  const Eigen::VectorXd& a = limits.acceleration;
  const Eigen::VectorXd& j = limits.jerk;
  Eigen::VectorXd dq(dof_), ddq(dof_), dddq(dof_), qd(dof_), qdd(dof_), qddd(dof_), jp(dof_);
  section_start_.push_back(0.0);
  for (const BlendedPath& path : paths_) {
    if (options.use_jerk && path.piece_starts().size() == 2 && !path.piece_is_blend(0)) {
      // One straight line: per unit of path length the limits are those of the tightest joint.
      Eigen::VectorXd u;
      path.Evaluate(0.0, nullptr, &u, nullptr, nullptr);
      double vs = kInf, as = kInf, js = kInf;
      for (int i = 0; i < dof_; ++i) {
        if (std::abs(u[i]) <= kTiny) continue;
        vs = std::min(vs, v[i] / std::abs(u[i]));
        as = std::min(as, a[i] / std::abs(u[i]));
        js = std::min(js, j[i] / std::abs(u[i]));
      }
      auto line = std::make_unique<Section>();
      line->path = &path;
      line->line = true;
      line->profile = RestToRestProfile(path.length(), vs, as, js);
      section_start_.push_back(section_start_.back() + line->duration());
      sections_.push_back(std::move(line));
      continue;
    }
    // Refinement: time, filter, check densely; where a limit was exceeded, tighten it on the grid points
    // whose raw timing feeds the offending sample (the filter window [t - T_f, t]); repeat.
    const std::vector<double> grid = TimingGrid(path, options);
    const GridPath grid_path = SampleGrid(path, grid);
    const size_t n = grid.size();
    LimitScales scale(n);
    const double filter = options.use_jerk ? (a.array() / j.array()).maxCoeff() : 0.0;
    const Eigen::VectorXd jerk_budget =
        options.use_jerk ? Eigen::VectorXd(0.5 * j) : Eigen::VectorXd::Constant(dof_, kInf);
    auto best = std::make_unique<Section>();
    double best_duration = kInf;
    for (int it = 0; it <= options.max_refinements; ++it) {
      Section trial;
      trial.path = &path;
      trial.timing = Topp(path, grid, grid_path, v, a, jerk_budget, scale);
      trial.filter = filter;
      const double T = trial.duration();
      Ratios r;
      LimitScales excess(n);  // per grid point: the largest ratio of the samples it feeds (>= 1)
      const int samples = std::max(2, static_cast<int>(std::ceil(T / options.check_step)));
      // Between samples a value can exceed its sampled neighbours by about its rate times half a step: that
      // first-order margin is added (velocity: from the acceleration; acceleration: from the jerk, when
      // limited; the jerk itself is piecewise constant and checked against kCheckTarget of its limit).
      const double half = 0.5 * T / samples;
      // The uniform samples, and both sides of every instant the path crosses a piece boundary (where the
      // path's third derivative jumps, so the jerk can peak between uniform samples).
      std::vector<double> times(samples + 1);
      for (int k = 0; k <= samples; ++k) times[k] = T * k / samples;
      const std::vector<double>& starts = path.piece_starts();
      for (size_t b = 1; b + 1 < starts.size(); ++b) {
        double t_lo = 0.0, t_hi = T, s_b, unused;
        for (int bisect = 0; bisect < 50; ++bisect) {
          const double mid = 0.5 * (t_lo + t_hi);
          trial.PathState(mid, &s_b, &unused, &unused, &unused);
          (s_b < starts[b] ? t_lo : t_hi) = mid;
        }
        times.push_back(std::max(0.0, t_lo - 1e-7));
        times.push_back(std::min(T, t_hi + 1e-7));
      }
      for (const double t : times) {
        double jf = 0.0;
        trial.Evaluate(t, nullptr, &qd, &qdd, options.use_jerk ? &qddd : nullptr, dq, ddq, dddq, &jf,
                       options.use_jerk ? &jp : nullptr);
        double rv = 0.0, ra = 0.0, rj = 0.0, rj_filter = 0.0, rj_path = 0.0;
        for (int i = 0; i < dof_; ++i) {
          rv = std::max(rv, (std::abs(qd[i]) + half * std::abs(qdd[i])) / v[i]);
          ra = std::max(ra, (std::abs(qdd[i]) + (options.use_jerk ? half * std::abs(qddd[i]) : 0.0)) / a[i]);
          if (options.use_jerk) {
            const double rji = std::abs(qddd[i]) / (kCheckTarget * j[i]);
            if (rji > rj) {
              rj = rji;
              rj_filter = std::abs(jf * dq[i]) / (kCheckTarget * j[i]);
              rj_path = std::abs(jp[i]) / (kCheckTarget * j[i]);
            }
          }
        }
        r.v = std::max(r.v, rv);
        r.a = std::max(r.a, ra);
        r.j = std::max(r.j, rj);
        if (rv <= 1.0 && ra <= 1.0 && rj <= 1.0) continue;
        // The grid points under the raw timing's window [t - T_f, t] (plus the interval around it).
        double s0, s1, unused;
        trial.timing.Eval(t - filter, &s0, &unused, &unused, &unused);
        trial.timing.Eval(t, &s1, &unused, &unused, &unused);
        const size_t k0 = static_cast<size_t>(
            std::max<std::ptrdiff_t>(0, (std::upper_bound(grid.begin(), grid.end(), s0) - grid.begin()) - 2));
        const size_t k1 = std::min(
            n - 1, static_cast<size_t>(std::upper_bound(grid.begin(), grid.end(), s1) - grid.begin()));
        for (size_t g = k0; g <= k1; ++g) {
          excess.v[g] = std::max(excess.v[g], rv);
          // The filter's jerk grows with the jumps of the path acceleration: lower the acceleration.
          excess.a[g] = std::max({excess.a[g], ra, rj_filter >= rj_path ? rj : 1.0});
          if (rj_path > rj_filter) excess.j[g] = std::max(excess.j[g], rj * rj);
        }
      }
      trial.stretch = std::max({1.0, r.v, std::sqrt(r.a), std::cbrt(r.j)});
      if (trial.duration() < best_duration) {
        best_duration = trial.duration();
        *best = std::move(trial);
      }
      if (r.v <= 1.0 && r.a <= 1.0 && r.j <= 1.0) break;
      for (size_t g = 0; g < n; ++g) {
        if (excess.v[g] > 1.0) scale.v[g] /= excess.v[g] * 1.001;
        if (excess.a[g] > 1.0) scale.a[g] /= excess.a[g] * 1.001;
        if (excess.j[g] > 1.0) scale.j[g] /= excess.j[g] * 1.001;
      }
    }
    filter_width_ = std::max(filter_width_, best->filter);
    stretch_ = std::max(stretch_, best->stretch);
    section_start_.push_back(section_start_.back() + best->duration());
    sections_.push_back(std::move(best));
  }
}

double TimeOptimalTrajectory::duration() const { return section_start_.back(); }

void TimeOptimalTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                     Eigen::VectorXd* qddd) const {
  if (sections_.empty()) {
    if (q) *q = rest_;
    if (qd) qd->setZero(dof_);
    if (qdd) qdd->setZero(dof_);
    if (qddd) qddd->setZero(dof_);
    return;
  }
  t = std::clamp(t, 0.0, duration());
  const auto it = std::upper_bound(section_start_.begin(), section_start_.end(), t);
  size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(0, (it - section_start_.begin()) - 1));
  i = std::min(i, sections_.size() - 1);
  thread_local Eigen::VectorXd dq, ddq, dddq;
  dq.resize(dof_);
  ddq.resize(dof_);
  dddq.resize(dof_);
  sections_[i]->Evaluate(t - section_start_[i], q, qd, qdd, qddd, dq, ddq, dddq);
}

std::vector<Eigen::VectorXd> TimeOptimalTrajectory::SamplePath(double max_joint_step) const {
  std::vector<Eigen::VectorXd> out;
  if (paths_.empty()) return {rest_};
  for (const BlendedPath& p : paths_) {
    std::vector<Eigen::VectorXd> part = p.Sample(max_joint_step);
    out.insert(out.end(), part.begin() + (out.empty() ? 0 : 1), part.end());
  }
  return out;
}

double TimeOptimalTrajectory::deviation() const {
  double d = 0.0;
  for (const BlendedPath& p : paths_) d = std::max(d, p.deviation());
  return d;
}

JerkLimitedStop::JerkLimitedStop(const Eigen::VectorXd& q, const Eigen::VectorXd& qd,
                                 const Eigen::VectorXd& qdd, const KinematicLimits& limits)
    : q0_(q) {
  const int n = static_cast<int>(q.size());
  std::string why;
  if (qd.size() != n || qdd.size() != n)
    throw std::invalid_argument("JerkLimitedStop: q, qd and qdd need the same size");
  if (!q.allFinite() || !qd.allFinite() || !qdd.allFinite())
    throw std::invalid_argument("JerkLimitedStop: the state must be finite");
  if (!limits.IsValid(n, &why)) throw std::invalid_argument("JerkLimitedStop: " + why);
  phases_.resize(n);
  rest_q_.resize(n);
  for (int i = 0; i < n; ++i) {
    const double J = limits.jerk[i], A = std::max(limits.acceleration[i], std::abs(qdd[i]));
    // Braking direction: the sign of the velocity left after the acceleration is ramped to zero at -J.
    const double released = qd[i] + qdd[i] * std::abs(qdd[i]) / (2.0 * J);
    const double sigma = released > 0.0 ? 1.0 : released < 0.0 ? -1.0 : (qdd[i] >= 0.0 ? 1.0 : -1.0);
    const double v = sigma * qd[i], a = sigma * qdd[i];  // v + a|a| / 2J >= 0
    double peak = std::sqrt(std::max(0.0, J * v + 0.5 * a * a));
    double cruise = 0.0;
    if (peak > A) {
      peak = A;
      cruise = std::max(0.0, (v + a * a / (2.0 * J) - A * A / J) / A);
    }
    const double t1 = std::max(0.0, (a + peak) / J), t3 = peak / J;
    const double durations[3] = {t1, cruise, t3};
    const double jerks[3] = {-sigma * J, 0.0, sigma * J};
    double t = 0.0, x = q[i], xv = qd[i], xa = qdd[i];
    for (int k = 0; k < 3; ++k) {
      Phase& ph = phases_[i][k];
      ph.q = x;
      ph.v = xv;
      ph.a = xa;
      ph.jerk = jerks[k];
      const double h = durations[k];
      x += xv * h + xa * h * h / 2.0 + ph.jerk * h * h * h / 6.0;
      xv += xa * h + ph.jerk * h * h / 2.0;
      xa += ph.jerk * h;
      t += h;
      ph.t_end = t;
    }
    rest_q_[i] = x;
    duration_ = std::max(duration_, t);
  }
}

void JerkLimitedStop::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                               Eigen::VectorXd* qddd) const {
  const int n = dof();
  if (q) q->resize(n);
  if (qd) qd->resize(n);
  if (qdd) qdd->resize(n);
  if (qddd) qddd->resize(n);
  t = std::clamp(t, 0.0, duration_);
  for (int i = 0; i < n; ++i) {
    double x = rest_q_[i], v = 0.0, a = 0.0, j = 0.0;
    double begin = 0.0;
    for (const Phase& ph : phases_[i]) {
      if (t <= ph.t_end) {
        const double h = t - begin;
        x = ph.q + ph.v * h + ph.a * h * h / 2.0 + ph.jerk * h * h * h / 6.0;
        v = ph.v + ph.a * h + ph.jerk * h * h / 2.0;
        a = ph.a + ph.jerk * h;
        j = ph.jerk;
        break;
      }
      begin = ph.t_end;
    }
    if (q) (*q)[i] = x;
    if (qd) (*qd)[i] = v;
    if (qdd) (*qdd)[i] = a;
    if (qddd) (*qddd)[i] = j;
  }
}

Eigen::VectorXd JerkLimitedStop::RestPosition() const {
  return Eigen::Map<const Eigen::VectorXd>(rest_q_.data(), static_cast<Eigen::Index>(rest_q_.size()));
}

BlendedTimingResult ChooseBlendedTiming(
    const std::vector<Eigen::VectorXd>& waypoints, const KinematicLimits& limits,
    const TimeOptimalOptions& options, const std::function<bool(const TimeOptimalTrajectory&)>& accept,
    int attempts, double must_beat, const std::function<bool(const std::vector<BlendedPath>&)>& path_accept) {
  if (attempts < 1) throw std::invalid_argument("ChooseBlendedTiming: attempts must be >= 1");
  BlendedTimingResult out;
  auto polyline = std::make_shared<PolylineTrajectory>(waypoints, limits);
  out.trajectory = polyline;
  TimeOptimalOptions o = options;
  for (int k = 0; k < attempts; ++k) {
    ++out.attempts;
    std::vector<BlendedPath> sections = BlendedSections(waypoints, o.blend);
    if (path_accept && !path_accept(sections)) {
      out.note =
          "blended path rejected down to a deviation of " + std::to_string(o.blend.max_deviation) + " rad";
      o.blend.max_deviation *= 0.5;
      continue;
    }
    std::shared_ptr<TimeOptimalTrajectory> timed =
        TimeOptimalTrajectory::FromSections(std::move(sections), limits, o);
    if (timed->duration() >= std::min(polyline->duration() * (1.0 - 1e-9), must_beat)) {
      out.note = "the blended timing is not faster than the polyline or must_beat";
      return out;
    }
    if (accept && !accept(*timed)) {
      out.note =
          "blended path rejected down to a deviation of " + std::to_string(o.blend.max_deviation) + " rad";
      o.blend.max_deviation *= 0.5;
      continue;
    }
    out.trajectory = timed;
    out.blended = true;
    out.deviation = timed->deviation();
    out.note.clear();
    return out;
  }
  return out;
}

}  // namespace hcm::planning
