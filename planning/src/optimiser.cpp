#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <map>
#include <stdexcept>

#include "hcm/planning/bspline_optimiser.hpp"
#include "optimiser_internal.hpp"

namespace hcm::planning {

using Clock = std::chrono::steady_clock;

void CubicBasis(double u, double b[4], double db[4], double ddb[4], double dddb[4]) {
  const double u2 = u * u, u3 = u2 * u, w = 1.0 - u;
  if (b) {
    b[0] = w * w * w / 6.0;
    b[1] = (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0;
    b[2] = (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0;
    b[3] = u3 / 6.0;
  }
  if (db) {
    db[0] = -0.5 * w * w;
    db[1] = 1.5 * u2 - 2.0 * u;
    db[2] = -1.5 * u2 + u + 0.5;
    db[3] = 0.5 * u2;
  }
  if (ddb) {
    ddb[0] = w;
    ddb[1] = 3.0 * u - 2.0;
    ddb[2] = -3.0 * u + 1.0;
    ddb[3] = u;
  }
  if (dddb) {
    dddb[0] = -1.0;
    dddb[1] = 3.0;
    dddb[2] = -3.0;
    dddb[3] = 1.0;
  }
}

BSplineTrajectory::BSplineTrajectory(Eigen::MatrixXd control_points, double segment_duration)
    : P_(std::move(control_points)), h_(segment_duration) {
  if (P_.cols() < 4)
    throw std::invalid_argument("BSplineTrajectory: needs at least 4 control points (1 segment)");
  if (!(h_ > 0.0)) throw std::invalid_argument("BSplineTrajectory: segment_duration must be > 0");
}

void BSplineTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                 Eigen::VectorXd* qddd) const {
  t = std::clamp(t, 0.0, duration());
  int s = std::min(static_cast<int>(std::floor(t / h_)), segments() - 1);
  s = std::max(s, 0);
  const double u = std::clamp(t / h_ - s, 0.0, 1.0);
  double b[4], db[4], ddb[4], dddb[4];
  CubicBasis(u, b, db, ddb, dddb);
  const int n = dof();
  if (q) q->setZero(n);
  if (qd) qd->setZero(n);
  if (qdd) qdd->setZero(n);
  if (qddd) qddd->setZero(n);
  for (int i = 0; i < 4; ++i) {
    const auto p = P_.col(s + i);
    if (q) *q += b[i] * p;
    if (qd) *qd += (db[i] / h_) * p;
    if (qdd) *qdd += (ddb[i] / (h_ * h_)) * p;
    if (qddd) *qddd += (dddb[i] / (h_ * h_ * h_)) * p;
  }
}

double BSplineTrajectory::FitTimeScale(const KinematicLimits& limits) const {
  double h = 1e-6;
  const int m = static_cast<int>(P_.cols());
  for (int j = 0; j < dof(); ++j) {
    for (int i = 0; i + 1 < m; ++i) h = std::max(h, std::abs(P_(j, i + 1) - P_(j, i)) / limits.velocity[j]);
    for (int i = 0; i + 2 < m; ++i)
      h = std::max(h,
                   std::sqrt(std::abs(P_(j, i + 2) - 2 * P_(j, i + 1) + P_(j, i)) / limits.acceleration[j]));
    for (int i = 0; i + 3 < m; ++i)
      h = std::max(h, std::cbrt(std::abs(P_(j, i + 3) - 3 * P_(j, i + 2) + 3 * P_(j, i + 1) - P_(j, i)) /
                                limits.jerk[j]));
  }
  return h;
}

// ---------------------------------------------------------------------------------------------------------
// TrajectoryNlp

TrajectoryNlp::TrajectoryNlp(const SphereChecker& checker, const Eigen::VectorXd& start,
                             const Eigen::VectorXd& goal, int segments, const KinematicLimits& limits,
                             const SmoothnessWeights& weights, double nominal_segment_duration)
    : checker_(checker), dof_(checker.dof()), segments_(segments), start_(start), goal_(goal) {
  if (segments < 4) throw std::invalid_argument("TrajectoryNlp: needs at least 4 segments");
  const int m = segments + 3;
  nvar_ = (m - 6) * dof_;
  // Residual rows: for each joint, jerk differences (m - 3 of them) and acceleration differences (m - 2),
  // each normalised by its limit. Fixed control points go into the constant part e.
  std::vector<double> e;
  auto add_row = [&](int joint, int first_cp, const std::vector<double>& coeffs, double scale) {
    std::vector<std::pair<int, double>> row;
    double constant = 0.0;
    for (size_t k = 0; k < coeffs.size(); ++k) {
      const int cp = first_cp + static_cast<int>(k);
      const double c = coeffs[k] * scale;
      if (cp <= 2) {
        constant += c * start_[joint];
      } else if (cp >= m - 3) {
        constant += c * goal_[joint];
      } else {
        row.push_back({(cp - 3) * dof_ + joint, c});
      }
    }
    d_rows_.push_back(row);
    e.push_back(constant);
  };
  // The jerk scale is relative to the acceleration one for a typical segment duration of 0.1 s.
  const double h = nominal_segment_duration;
  for (int j = 0; j < dof_; ++j) {
    for (int i = 0; i + 3 < m; ++i)
      add_row(j, i, {-1.0, 3.0, -3.0, 1.0}, std::sqrt(weights.jerk) / (limits.jerk[j] * h * h * h));
    for (int i = 0; i + 2 < m; ++i)
      add_row(j, i, {1.0, -2.0, 1.0}, std::sqrt(weights.acceleration) / (limits.acceleration[j] * h * h));
    for (int i = 0; i + 1 < m; ++i)
      add_row(j, i, {-1.0, 1.0}, std::sqrt(weights.velocity) / (limits.velocity[j] * h));
  }
  e_ = Eigen::Map<Eigen::VectorXd>(e.data(), static_cast<Eigen::Index>(e.size()));
  // Hessian 2 D^T D (constant), lower triangle.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(nvar_, nvar_);
  for (const auto& row : d_rows_)
    for (const auto& [a, ca] : row)
      for (const auto& [b, cb] : row) H(a, b) += 2.0 * ca * cb;
  for (int c = 0; c < nvar_; ++c)
    for (int r = c; r < nvar_; ++r)
      if (H(r, c) != 0.0) {
        h_rows_.push_back(r);
        h_cols_.push_back(c);
        h_vals_.push_back(H(r, c));
      }
}

Eigen::MatrixXd TrajectoryNlp::ControlPoints(const double* x) const {
  const int m = segments_ + 3;
  Eigen::MatrixXd P(dof_, m);
  for (int c = 0; c < m; ++c) {
    if (c <= 2) {
      P.col(c) = start_;
    } else if (c >= m - 3) {
      P.col(c) = goal_;
    } else {
      P.col(c) = Eigen::Map<const Eigen::VectorXd>(x + (c - 3) * dof_, dof_);
    }
  }
  return P;
}

void TrajectoryNlp::Pack(const Eigen::MatrixXd& P, double* x) const {
  for (int c = 3; c < segments_; ++c)
    for (int j = 0; j < dof_; ++j) x[(c - 3) * dof_ + j] = P(j, c);
}

Eigen::VectorXd TrajectoryNlp::PointAt(const double* x, int segment, double u) const {
  double b[4];
  CubicBasis(u, b, nullptr, nullptr, nullptr);
  const int m = segments_ + 3;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(dof_);
  for (int i = 0; i < 4; ++i) {
    const int c = segment + i;
    if (c <= 2) {
      q += b[i] * start_;
    } else if (c >= m - 3) {
      q += b[i] * goal_;
    } else {
      q += b[i] * Eigen::Map<const Eigen::VectorXd>(x + (c - 3) * dof_, dof_);
    }
  }
  return q;
}

double TrajectoryNlp::Objective(const double* x) const {
  double f = 0.0;
  for (size_t r = 0; r < d_rows_.size(); ++r) {
    double v = e_[static_cast<Eigen::Index>(r)];
    for (const auto& [a, c] : d_rows_[r]) v += c * x[a];
    f += v * v;
  }
  return f;
}

void TrajectoryNlp::ObjectiveGradient(const double* x, double* g) const {
  std::fill(g, g + nvar_, 0.0);
  for (size_t r = 0; r < d_rows_.size(); ++r) {
    double v = e_[static_cast<Eigen::Index>(r)];
    for (const auto& [a, c] : d_rows_[r]) v += c * x[a];
    for (const auto& [a, c] : d_rows_[r]) g[a] += 2.0 * c * v;
  }
}

void TrajectoryNlp::HessianStructure(int* rows, int* cols) const {
  std::copy(h_rows_.begin(), h_rows_.end(), rows);
  std::copy(h_cols_.begin(), h_cols_.end(), cols);
}

void TrajectoryNlp::HessianValues(double objective_factor, double* values) const {
  for (size_t k = 0; k < h_vals_.size(); ++k) values[k] = objective_factor * h_vals_[k];
}

double TrajectoryNlp::PairDistance(const ActivePair& p, Eigen::VectorXd* grad_q) const {
  Contact c;
  c.self = p.self;
  c.a = p.a;
  c.b = p.b;
  const Eigen::Vector3d ca = checker_.SphereCentre(p.a);
  double d = 0.0;
  if (p.self) {
    const Eigen::Vector3d v = ca - checker_.SphereCentre(p.b);
    const double n = v.norm();
    d = n - checker_.sphere_radius(p.a) - checker_.sphere_radius(p.b);
    c.normal_W = n > 1e-12 ? Eigen::Vector3d(v / n) : Eigen::Vector3d::UnitX();
  } else {
    d = SignedDistance(checker_.world().primitives()[p.b], ca, &c.normal_W) - checker_.sphere_radius(p.a);
  }
  if (grad_q) checker_.ContactGradient(c, *grad_q);
  return d;
}

void TrajectoryNlp::SegmentVariables(int segment, int* first_cp, int* count, int* first_local) const {
  const int m = segments_ + 3;
  const int lo = std::max(segment, 3), hi = std::min(segment + 3, m - 4);
  *first_cp = lo;
  *count = std::max(0, hi - lo + 1);
  *first_local = lo - segment;
}

void TrajectoryNlp::Constraints(const double* x, double* c) const {
  int last_segment = -1;
  double last_u = -1.0;
  for (size_t k = 0; k < pairs_.size(); ++k) {
    const ActivePair& p = pairs_[k];
    if (p.segment != last_segment || p.u != last_u) {
      checker_.PlaceAll(PointAt(x, p.segment, p.u));
      last_segment = p.segment;
      last_u = p.u;
    }
    c[k] = PairDistance(p, nullptr);
  }
}

int TrajectoryNlp::jacobian_nonzeros() const {
  int nnz = 0;
  for (const ActivePair& p : pairs_) {
    int first, count, local;
    SegmentVariables(p.segment, &first, &count, &local);
    nnz += count * dof_;
  }
  return nnz;
}

void TrajectoryNlp::JacobianStructure(int* rows, int* cols) const {
  int k = 0;
  for (size_t r = 0; r < pairs_.size(); ++r) {
    int first, count, local;
    SegmentVariables(pairs_[r].segment, &first, &count, &local);
    for (int i = 0; i < count; ++i)
      for (int j = 0; j < dof_; ++j) {
        rows[k] = static_cast<int>(r);
        cols[k] = (first + i - 3) * dof_ + j;
        ++k;
      }
  }
}

void TrajectoryNlp::JacobianValues(const double* x, double* values) const {
  int k = 0;
  int last_segment = -1;
  double last_u = -1.0;
  Eigen::VectorXd g(dof_);
  for (const ActivePair& p : pairs_) {
    if (p.segment != last_segment || p.u != last_u) {
      checker_.PlaceAll(PointAt(x, p.segment, p.u));
      last_segment = p.segment;
      last_u = p.u;
    }
    PairDistance(p, &g);
    double b[4];
    CubicBasis(p.u, b, nullptr, nullptr, nullptr);
    int first, count, local;
    SegmentVariables(p.segment, &first, &count, &local);
    for (int i = 0; i < count; ++i)
      for (int j = 0; j < dof_; ++j) values[k++] = b[local + i] * g[j];
  }
}

// ---------------------------------------------------------------------------------------------------------
// Ipopt adapter

namespace {

class IpoptProblem : public Ipopt::TNLP {
 public:
  IpoptProblem(const TrajectoryNlp& nlp, std::vector<double> x0, const Eigen::VectorXd& qmin,
               const Eigen::VectorXd& qmax, Clock::time_point deadline)
      : nlp_(nlp), x_(std::move(x0)), qmin_(qmin), qmax_(qmax), deadline_(deadline) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac = nlp_.jacobian_nonzeros();
    nnz_h = nlp_.hessian_nonzeros();
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index m,
                       Ipopt::Number* gl, Ipopt::Number* gu) override {
    const int dof = static_cast<int>(qmin_.size());
    for (int i = 0; i < n; ++i) {
      xl[i] = std::isfinite(qmin_[i % dof]) ? qmin_[i % dof] : -1e19;
      xu[i] = std::isfinite(qmax_[i % dof]) ? qmax_[i % dof] : 1e19;
    }
    for (int k = 0; k < m; ++k) {
      gl[k] = nlp_.active_pairs()[k].lower;
      gu[k] = 2e19;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    std::copy(x_.begin(), x_.begin() + n, x);
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = nlp_.Objective(x);
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    nlp_.ObjectiveGradient(x, g);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    nlp_.Constraints(x, g);
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* rows,
                  Ipopt::Index* cols, Ipopt::Number* values) override {
    if (!values) {
      nlp_.JacobianStructure(rows, cols);
    } else {
      nlp_.JacobianValues(x, values);
    }
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    if (!values) {
      nlp_.HessianStructure(rows, cols);
    } else {
      nlp_.HessianValues(obj_factor, values);
    }
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    status_ = status;
    x_.assign(x, x + n);
  }
  void set_cpu_deadline(double cpu_deadline) { cpu_deadline_ = cpu_deadline; }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    iterations_ = iter;
    return Clock::now() < deadline_ && ThreadCpuSeconds() < cpu_deadline_;
  }

  const std::vector<double>& x() const { return x_; }
  Ipopt::SolverReturn status() const { return status_; }
  int iterations() const { return iterations_; }

 private:
  const TrajectoryNlp& nlp_;
  std::vector<double> x_;
  Eigen::VectorXd qmin_, qmax_;
  Clock::time_point deadline_;
  double cpu_deadline_ = std::numeric_limits<double>::infinity();
  Ipopt::SolverReturn status_ = Ipopt::UNASSIGNED;
  int iterations_ = 0;
};

Eigen::VectorXd PolylineAt(const std::vector<Eigen::VectorXd>& path, const std::vector<double>& cumulative,
                           double s) {
  if (s <= 0.0) return path.front();
  if (s >= cumulative.back()) return path.back();
  const size_t i =
      static_cast<size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), s) - cumulative.begin()) - 1;
  const double len = cumulative[i + 1] - cumulative[i];
  const double f = len > 0 ? (s - cumulative[i]) / len : 0.0;
  return path[i] + f * (path[i + 1] - path[i]);
}

}  // namespace

bool OptimiserOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = std::string("OptimiserOptions.") + m;
    return false;
  };
  if (segments < 4) return fail("segments must be >= 4");
  if (!(margin >= 0.0)) return fail("margin must be >= 0");
  if (!(self_margin >= 0.0)) return fail("self_margin must be >= 0");
  if (!(activation > 0.0)) return fail("activation must be > 0");
  if (samples_per_segment < 1) return fail("samples_per_segment must be >= 1");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (max_rounds < 1) return fail("max_rounds must be >= 1");
  if (!(cpu_time_limit_s > 0.0)) return fail("cpu_time_limit_s must be > 0");
  if (!(weights.velocity >= 0.0 && weights.acceleration >= 0.0 && weights.jerk > 0.0))
    return fail("weights must be >= 0 (jerk > 0)");
  return true;
}

OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    Clock::time_point deadline) {
  OptimiserOutcome out;
  const double cpu_deadline = ThreadCpuSeconds() + options.cpu_time_limit_s;
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("OptimiseTrajectory: " + why);
  if (seed.size() < 2) throw std::invalid_argument("OptimiseTrajectory: the seed needs at least 2 waypoints");
  const int dof = checker.dof();
  const int S = options.segments, M = S + 3;
  // Nominal segment duration: the seed's stop-at-every-waypoint duration spread over the segments, so that
  // the normalised velocity/acceleration/jerk terms are fractions of the limits at about the final timing.
  const double nominal_h = 0.8 * PolylineTrajectory(seed, limits).duration() / S;
  TrajectoryNlp nlp(checker, seed.front(), seed.back(), S, limits, options.weights,
                    std::max(nominal_h, 1e-3));
  // Initial control points uniform in arc length along the seed.
  std::vector<double> cumulative = {0.0};
  for (size_t i = 0; i + 1 < seed.size(); ++i)
    cumulative.push_back(cumulative.back() + (seed[i + 1] - seed[i]).norm());
  Eigen::MatrixXd P(dof, M);
  for (int c = 0; c < M; ++c) {
    const double f = std::clamp(static_cast<double>(c - 2) / (M - 5), 0.0, 1.0);
    P.col(c) = PolylineAt(seed, cumulative, f * cumulative.back());
  }
  std::vector<double> x(nlp.num_variables());
  nlp.Pack(P, x.data());

  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "exact");
  app->Options()->SetStringValue("linear_solver", "mumps");
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  // A feasible, nearly optimal curve is enough (it is validated densely afterwards): loose tolerances.
  app->Options()->SetNumericValue("tol", 1e-2);
  app->Options()->SetNumericValue("acceptable_tol", 1e-1);
  app->Options()->SetIntegerValue("acceptable_iter", 2);
  app->Options()->SetNumericValue("constr_viol_tol", 1e-4);
  app->Options()->SetIntegerValue("max_iter", options.max_iterations);
  // The KKT systems are small; MUMPS's default 1000 % workspace over-allocation costs more than the solve.
  app->Options()->SetIntegerValue("mumps_mem_percent", 20);
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    out.message = "Ipopt failed to initialise";
    return out;
  }

  // Distances of a pair at the start and goal configurations (near the ends, the bound cannot exceed them).
  auto pair_distance_at = [&](const Eigen::VectorXd& q, bool self, int a, int b) {
    checker.PlaceAll(q);
    if (self)
      return (checker.SphereCentre(a) - checker.SphereCentre(b)).norm() - checker.sphere_radius(a) -
             checker.sphere_radius(b);
    return SignedDistance(checker.world().primitives()[b], checker.SphereCentre(a), nullptr) -
           checker.sphere_radius(a);
  };
  // Keyed by (segment, u, a, b|self): pairs at the same curve point are consecutive (one placement each).
  std::map<std::tuple<int, long, int, int>, ActivePair> active;
  std::vector<Contact> contacts;
  std::vector<std::pair<int, double>> extra_samples;
  for (int round = 0; round < options.max_rounds; ++round) {
    if (Clock::now() > deadline || ThreadCpuSeconds() > cpu_deadline) {
      out.message = "deadline reached after " + std::to_string(round) + " rounds";
      return out;
    }
    // Active set from the current curve: pairs within margin + activation at every sample, plus the points
    // where the previous round's dense check found a collision between the samples.
    std::vector<std::pair<int, double>> samples = extra_samples;
    for (int s = 0; s < S; ++s)
      for (int k = 0; k < options.samples_per_segment; ++k)
        samples.push_back({s, (k + 0.5) / options.samples_per_segment});
    for (const auto& [s, u] : samples) {
      const Eigen::VectorXd q = nlp.PointAt(x.data(), s, u);
      checker.Contacts(q, options.margin + options.activation, &contacts);
      // Keep the nearest sphere pair per (link, obstacle) and per (link, link) at this sample.
      std::map<std::pair<long, long>, const Contact*> nearest;
      for (const Contact& c : contacts) {
        const long la = checker.sphere_link(c.a);
        const long other = c.self ? -1 - checker.sphere_link(c.b) : c.b;
        auto& slot = nearest[{la, other}];
        if (!slot || c.distance < slot->distance) slot = &c;
      }
      for (const auto& [group, cp] : nearest) {
        const Contact& c = *cp;
        const auto key = std::make_tuple(s, std::lround(u * 1e6), c.a, c.self ? -1 - c.b : c.b);
        if (active.count(key)) continue;
        ActivePair p{s, u, c.self, c.a, c.b, c.self ? options.self_margin : options.margin};
        // Near the fixed ends the curve stays close to start/goal: do not ask for more than they have.
        // Self pairs: not more than they have at either end, anywhere.
        if (s <= 1 || c.self)
          p.lower = std::min(p.lower, std::max(0.0, pair_distance_at(seed.front(), c.self, c.a, c.b)));
        if (s >= S - 2 || c.self)
          p.lower = std::min(p.lower, std::max(0.0, pair_distance_at(seed.back(), c.self, c.a, c.b)));
        active[key] = p;
      }
    }
    std::vector<ActivePair> pairs;
    pairs.reserve(active.size());
    for (const auto& [key, p] : active) pairs.push_back(p);
    nlp.set_active_pairs(pairs);
    out.constraints = static_cast<int>(pairs.size());
    Ipopt::SmartPtr<IpoptProblem> problem = new IpoptProblem(nlp, x, qmin, qmax, deadline);
    problem->set_cpu_deadline(cpu_deadline);
    app->OptimizeTNLP(problem);
    out.iterations += problem->iterations();
    out.rounds = round + 1;
    x = problem->x();
    // Dense check of the curve in joint-space steps of at most 0.01 rad.
    const Eigen::MatrixXd Pc = nlp.ControlPoints(x.data());
    // Every segment is checked; the first colliding point of each becomes a sample of the next round.
    bool valid = true;
    for (int s = 0; s < S; ++s) {
      const double span =
          (Pc.middleCols(s, 4).rowwise().maxCoeff() - Pc.middleCols(s, 4).rowwise().minCoeff()).maxCoeff();
      const int n = std::max(4 * options.samples_per_segment, static_cast<int>(std::ceil(span / 0.01)));
      for (int k = 0; k <= n; ++k) {
        const double u = static_cast<double>(k) / n;
        if (!checker.IsValid(nlp.PointAt(x.data(), s, u))) {
          valid = false;
          extra_samples.push_back({s, u});
          break;
        }
      }
    }
    if (valid) {
      auto traj = std::make_shared<BSplineTrajectory>(Pc, 1.0);
      out.trajectory = std::make_shared<BSplineTrajectory>(Pc, traj->FitTimeScale(limits));
      out.success = true;
      out.message = "Ipopt status " + std::to_string(static_cast<int>(problem->status()));
      return out;
    }
    out.message = "curve still in collision after round " + std::to_string(round + 1) + " (Ipopt status " +
                  std::to_string(static_cast<int>(problem->status())) + ")";
  }
  return out;
}

OptimiserResult OptimiseSeed(const robot::RobotModel&, const SphereChecker& checker,
                             const KinematicLimits& limits, const Eigen::VectorXd& qmin,
                             const Eigen::VectorXd& qmax, const std::vector<Eigen::VectorXd>& seed,
                             const PlannerConfig& config, Clock::time_point deadline) {
  OptimiserOptions options;
  const int corners = static_cast<int>(seed.size()) - 2;
  options.segments =
      config.optimiser_segments > 0 ? config.optimiser_segments : std::clamp(6 + 3 * corners, 6, 24);
  options.margin = config.optimiser_margin;
  options.self_margin = config.optimiser_self_margin;
  options.activation = config.optimiser_activation;
  options.samples_per_segment = config.optimiser_samples_per_segment;
  options.max_iterations = config.optimiser_max_iterations;
  options.cpu_time_limit_s = config.optimiser_cpu_time_limit_s;
  const OptimiserOutcome o = OptimiseTrajectory(checker, limits, qmin, qmax, seed, options, deadline);
  OptimiserResult r;
  r.trajectory = o.trajectory;
  r.iterations = o.iterations;
  r.message = o.message + " (" + std::to_string(o.constraints) + " active pairs, " +
              std::to_string(o.rounds) + " rounds)";
  return r;
}

}  // namespace hcm::planning
