#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "hcm/planning/bspline_optimiser.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/kinematics.hpp"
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

namespace {

constexpr double kDiff1[] = {-1.0, 1.0};
constexpr double kDiff2[] = {1.0, -2.0, 1.0};
constexpr double kDiff3[] = {-1.0, 3.0, -3.0, 1.0};
const double* DiffCoefficients(int order) { return order == 1 ? kDiff1 : order == 2 ? kDiff2 : kDiff3; }

// Velocity rows of segment 0 (kVariableDuration): its velocity, a quadratic in u, cut into this many pieces
// whose Bézier control points are bounded (de Casteljau subdivision): the middle point of the first piece
// is v0 + h a0 / (2 n) instead of the whole segment's v0 + h a0 / 2, so that a state near the velocity limit
// that still accelerates does not force a short segment (and with it a short motion).
constexpr int kStartVelocityPieces = 8;

// kVariableDuration: a solution whose LimitRatio exceeds 1 by more than this is rejected. Ipopt relaxes the
// rows' bounds by 1e-8 (bound_relax_factor) and holds them to constr_viol_tol (1e-9); the dense validation
// after the optimiser allows 1e-3.
constexpr double kLimitRatioSlack = 1e-6;
// The start state may exceed its limits by this fraction (rounding in the trajectory it was sampled from).
constexpr double kStartStateSlack = 1e-9;

void RequireSize(const Eigen::VectorXd& v, int n, bool allow_empty, const char* what) {
  if (allow_empty && v.size() == 0) return;
  if (v.size() != n)
    throw std::invalid_argument(std::string(what) + " has " + std::to_string(v.size()) +
                                " entries, expected " + std::to_string(n));
  if (!v.allFinite()) throw std::invalid_argument(std::string(what) + " has a non-finite entry");
}

NlpProblem RestToRest(const Eigen::VectorXd& start, const Eigen::VectorXd& goal) {
  NlpProblem p;
  p.start.q = start;
  p.goal = goal;
  return p;
}

}  // namespace

bool StartState::moving() const {
  return (qd.size() > 0 && !qd.isZero(0.0)) || (qdd.size() > 0 && !qdd.isZero(0.0));
}

bool TcpGoal::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "TcpGoal." + m;
    return false;
  };
  const Eigen::Matrix3d R = X_base_tcp.linear();
  if (!X_base_tcp.translation().allFinite() || !R.allFinite())
    return fail("X_base_tcp has a non-finite entry");
  const double orthonormality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orthonormality > 1e-9 || R.determinant() < 0.0) {
    std::ostringstream m;
    m << "X_base_tcp's rotation is not orthonormal with det +1 (max |RᵀR - I| = " << orthonormality
      << ", det = " << R.determinant() << "): normalise the quaternion or orthonormalise the rotation";
    return fail(m.str());
  }
  return true;
}

struct TrajectoryNlp::RobotDataHolder {
  explicit RobotDataHolder(const robot::RobotModel& model) : data(model) {}
  robot::RobotData data;
};

TrajectoryNlp::~TrajectoryNlp() = default;

TrajectoryNlp::TrajectoryNlp(const SphereChecker& checker, const Eigen::VectorXd& start,
                             const Eigen::VectorXd& goal, int segments, const KinematicLimits& limits,
                             const SmoothnessWeights& weights, double nominal_segment_duration)
    : TrajectoryNlp(checker, RestToRest(start, goal), segments, limits, weights, nominal_segment_duration) {}

TrajectoryNlp::TrajectoryNlp(const SphereChecker& checker, const NlpProblem& problem, int segments,
                             const KinematicLimits& limits, const SmoothnessWeights& weights,
                             double nominal_segment_duration)
    : checker_(checker), dof_(checker.dof()), segments_(segments), h_nominal_(nominal_segment_duration) {
  if (segments < 4) throw std::invalid_argument("TrajectoryNlp: needs at least 4 segments");
  if (!(h_nominal_ > 0.0) || !std::isfinite(h_nominal_))
    throw std::invalid_argument("TrajectoryNlp: nominal_segment_duration must be > 0 and finite");
  RequireSize(problem.start.q, dof_, false, "TrajectoryNlp: start.q");
  RequireSize(problem.start.qd, dof_, true, "TrajectoryNlp: start.qd");
  RequireSize(problem.start.qdd, dof_, true, "TrajectoryNlp: start.qdd");
  RequireSize(problem.goal, dof_, false, "TrajectoryNlp: goal");
  q0_ = problem.start.q;
  v0_ = problem.start.qd.size() ? problem.start.qd : Eigen::VectorXd::Zero(dof_);
  a0_ = problem.start.qdd.size() ? problem.start.qdd : Eigen::VectorXd::Zero(dof_);
  goal_ = problem.goal;
  moving_ = problem.start.moving();
  const bool variable = problem.timing == TimingMode::kVariableDuration;
  if (moving_ && !variable)
    throw std::invalid_argument("TrajectoryNlp: a moving start needs TimingMode::kVariableDuration");
  if (problem.tcp_goal) {
    std::string why;
    if (!problem.tcp_goal->IsValid(&why)) throw std::invalid_argument("TrajectoryNlp: " + why);
    if (!problem.model || problem.model->dof() != dof_)
      throw std::invalid_argument("TrajectoryNlp: a TcpGoal needs the checker's robot model (same dof)");
    tcp_ = true;
    tcp_goal_ = *problem.tcp_goal;
    model_ = problem.model;
    data_ = std::make_unique<RobotDataHolder>(*model_);
  }
  const int m = segments + 3;
  nvar_ = (m - 6) * dof_;
  if (tcp_) {
    goal_var_ = nvar_;
    nvar_ += dof_;
  }
  if (variable) {
    h_var_ = nvar_;
    nvar_ += 1;
    duration_weight_ = problem.duration_weight;
  }
  const double h = h_nominal_;
  const double hk[4] = {1.0, h, h * h, h * h * h};
  // Objective residual rows: per joint, jerk, acceleration and velocity differences over the whole polygon,
  // each normalised by its limit at the nominal segment duration.
  auto diff = [](int joint, int first, int order, double scale) {
    DiffRow r{joint, first, order, scale, {}, order + 1};
    std::copy(DiffCoefficients(order), DiffCoefficients(order) + order + 1, r.c.begin());
    return r;
  };
  for (int j = 0; j < dof_; ++j) {
    for (int i = 0; i + 3 < m; ++i)
      objective_rows_.push_back(diff(j, i, 3, std::sqrt(weights.jerk) / (limits.jerk[j] * hk[3])));
    for (int i = 0; i + 2 < m; ++i)
      objective_rows_.push_back(
          diff(j, i, 2, std::sqrt(weights.acceleration) / (limits.acceleration[j] * hk[2])));
    for (int i = 0; i + 1 < m; ++i)
      objective_rows_.push_back(diff(j, i, 1, std::sqrt(weights.velocity) / (limits.velocity[j] * hk[1])));
  }
  // Fixed constraint rows: goal, then limits (see the file comment for the ranges).
  auto unique_vars = [&](std::vector<int> v) {
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return v;
  };
  if (tcp_) {
    std::vector<int> g(dof_);
    for (int j = 0; j < dof_; ++j) g[j] = goal_var_ + j;
    for (int r = 0; r < 6; ++r) fixed_vars_.push_back(g);
  }
  if (variable) {
    auto add_limit_row = [&](const DiffRow& r) {
      limit_rows_.push_back(r);
      std::vector<int> v = {h_var_};
      for (int k = 0; k < r.n; ++k)
        if (CpVar(r.first_cp + k, r.joint) >= 0) v.push_back(CpVar(r.first_cp + k, r.joint));
      fixed_vars_.push_back(unique_vars(v));
    };
    for (int j = 0; j < dof_; ++j) {
      const double lim[4] = {0.0, limits.velocity[j], limits.acceleration[j], limits.jerk[j]};
      // Segment 0's velocity: the Bézier points of kStartVelocityPieces pieces (the middle point of each and
      // its end; the start is v0), each a combination of P0..P3 over h.
      const int n = kStartVelocityPieces;
      for (int piece = 0; piece < n; ++piece) {
        double b0[4], db0[4], ddb0[4], db1[4];
        CubicBasis(static_cast<double>(piece) / n, b0, db0, ddb0, nullptr);
        CubicBasis(static_cast<double>(piece + 1) / n, b0, db1, nullptr, nullptr);
        DiffRow middle{j, 0, 1, 1.0 / lim[1], {}, 4}, end{j, 0, 1, 1.0 / lim[1], {}, 4};
        for (int i = 0; i < 4; ++i) {
          middle.c[i] = db0[i] + ddb0[i] / (2.0 * n);
          end.c[i] = db1[i];
        }
        add_limit_row(middle);
        add_limit_row(end);
      }
      for (int order = 1; order <= 3; ++order) {
        const int first = order == 3 ? 0 : order == 2 ? 1 : 2;
        for (int i = first; i <= m - 4; ++i) add_limit_row(diff(j, i, order, 1.0 / lim[order]));
      }
    }
  }
  // Hessian structure (lower triangle): the objective rows' variables pairwise, (h, h), the g block.
  Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> pattern =
      Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic>::Constant(nvar_, nvar_, false);
  for (const DiffRow& r : objective_rows_) {
    std::vector<int> v;
    for (int k = 0; k < r.n; ++k)
      if (CpVar(r.first_cp + k, r.joint) >= 0) v.push_back(CpVar(r.first_cp + k, r.joint));
    for (int a : v)
      for (int b : v) pattern(std::max(a, b), std::min(a, b)) = true;
  }
  if (h_var_ >= 0) pattern(h_var_, h_var_) = true;
  for (size_t r = num_goal_rows(); r < fixed_vars_.size(); ++r)  // limit rows: the h row
    for (int v : fixed_vars_[r]) pattern(std::max(v, h_var_), std::min(v, h_var_)) = true;
  if (tcp_)
    for (int a = 0; a < dof_; ++a)
      for (int b = 0; b <= a; ++b) pattern(goal_var_ + a, goal_var_ + b) = true;
  h_slot_ = Eigen::MatrixXi::Constant(nvar_, nvar_, -1);
  for (int c = 0; c < nvar_; ++c)
    for (int r = c; r < nvar_; ++r)
      if (pattern(r, c)) {
        h_slot_(r, c) = static_cast<int>(h_rows_.size());
        h_rows_.push_back(r);
        h_cols_.push_back(c);
      }
}

int TrajectoryNlp::CpVar(int cp, int joint) const {
  const int m = segments_ + 3;
  if (cp <= 2) return moving_ ? h_var_ : -1;
  if (cp >= m - 3) return tcp_ ? goal_var_ + joint : -1;
  return (cp - 3) * dof_ + joint;
}

double TrajectoryNlp::CpD1(double h, int cp, int joint) const {
  if (cp > 2) return 1.0;
  const double a = a0_[joint], v = v0_[joint];
  if (cp == 0) return 2.0 * h * a / 3.0 - v;
  if (cp == 1) return -h * a / 3.0;
  return 2.0 * h * a / 3.0 + v;
}

double TrajectoryNlp::CpD2(int cp, int joint) const {
  if (cp > 2 || !moving_) return 0.0;
  return cp == 1 ? -a0_[joint] / 3.0 : 2.0 * a0_[joint] / 3.0;
}

Eigen::VectorXd TrajectoryNlp::StartPoint(double h, int cp) const {
  if (!moving_) return q0_;
  if (cp == 1) return q0_ - (h * h / 6.0) * a0_;
  return q0_ + (h * h / 3.0) * a0_ + (cp == 0 ? -h : h) * v0_;
}

Eigen::MatrixXd TrajectoryNlp::ControlPoints(const double* x) const {
  const int m = segments_ + 3;
  const double h = SegmentDuration(x);
  Eigen::MatrixXd P(dof_, m);
  for (int c = 0; c < m; ++c) {
    if (c <= 2) {
      P.col(c) = StartPoint(h, c);
    } else if (c >= m - 3) {
      P.col(c) = tcp_ ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x + goal_var_, dof_)) : goal_;
    } else {
      P.col(c) = Eigen::Map<const Eigen::VectorXd>(x + (c - 3) * dof_, dof_);
    }
  }
  return P;
}

void TrajectoryNlp::Pack(const Eigen::MatrixXd& P, double h, double* x) const {
  for (int c = 3; c < segments_; ++c)
    for (int j = 0; j < dof_; ++j) x[(c - 3) * dof_ + j] = P(j, c);
  if (tcp_)
    for (int j = 0; j < dof_; ++j) x[goal_var_ + j] = P(j, P.cols() - 1);
  if (h_var_ >= 0) x[h_var_] = h;
}

Eigen::VectorXd TrajectoryNlp::PointAt(const double* x, int segment, double u) const {
  double b[4];
  CubicBasis(u, b, nullptr, nullptr, nullptr);
  const int m = segments_ + 3;
  const double h = SegmentDuration(x);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(dof_);
  for (int i = 0; i < 4; ++i) {
    const int c = segment + i;
    if (c <= 2) {
      q += b[i] * StartPoint(h, c);
    } else if (c >= m - 3) {
      q += b[i] * (tcp_ ? Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(x + goal_var_, dof_)) : goal_);
    } else {
      q += b[i] * Eigen::Map<const Eigen::VectorXd>(x + (c - 3) * dof_, dof_);
    }
  }
  return q;
}

void TrajectoryNlp::VariableBounds(const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax, double* xl,
                                   double* xu) const {
  const int joint_vars = h_var_ >= 0 ? nvar_ - 1 : nvar_;
  for (int i = 0; i < joint_vars; ++i) {
    xl[i] = std::isfinite(qmin[i % dof_]) ? qmin[i % dof_] : -1e19;
    xu[i] = std::isfinite(qmax[i % dof_]) ? qmax[i % dof_] : 1e19;
  }
  if (h_var_ >= 0) {
    xl[h_var_] = 1e-3;
    xu[h_var_] = 1e3;
  }
}

void TrajectoryNlp::ConstraintBounds(double* gl, double* gu) const {
  int k = 0;
  if (tcp_) {
    for (int r = 0; r < 6; ++r, ++k) gl[k] = gu[k] = 0.0;
    if (tcp_goal_.free_about_tool_axis) gu[k - 1] = 2e19;  // z · z_G >= 0
  }
  for (size_t r = 0; r < limit_rows_.size(); ++r, ++k) {
    gl[k] = -1.0;
    gu[k] = 1.0;
  }
  for (const ActivePair& p : pairs_) {
    gl[k] = p.lower;
    gu[k] = 2e19;
    ++k;
  }
}

double TrajectoryNlp::RowValue(const Eigen::MatrixXd& P, const DiffRow& r) const {
  const double* c = r.c.data();
  double v = 0.0;
  for (int k = 0; k < r.n; ++k) v += c[k] * P(r.joint, r.first_cp + k);
  return v;
}

void TrajectoryNlp::AddRowGradient(const DiffRow& r, double h, double factor, double* g) const {
  const double* c = r.c.data();
  for (int k = 0; k < r.n; ++k) {
    const int var = CpVar(r.first_cp + k, r.joint);
    if (var >= 0) g[var] += factor * c[k] * CpD1(h, r.first_cp + k, r.joint);
  }
}

double TrajectoryNlp::RowSecondH(const DiffRow& r) const {
  const double* c = r.c.data();
  double v = 0.0;
  for (int k = 0; k < r.n; ++k) v += c[k] * CpD2(r.first_cp + k, r.joint);
  return v;
}

double TrajectoryNlp::LimitRowValue(const Eigen::MatrixXd& P, double h, const DiffRow& r) const {
  return r.scale * RowValue(P, r) / std::pow(h, r.order);
}

double TrajectoryNlp::LimitRatio(const double* x) const {
  const Eigen::MatrixXd P = ControlPoints(x);
  const double h = SegmentDuration(x);
  double worst = 0.0;
  for (const DiffRow& r : limit_rows_) worst = std::max(worst, std::abs(LimitRowValue(P, h, r)));
  return worst;
}

double TrajectoryNlp::Objective(const double* x) const {
  const Eigen::MatrixXd P = ControlPoints(x);
  double f = 0.0;
  for (const DiffRow& r : objective_rows_) {
    const double v = r.scale * RowValue(P, r);
    f += v * v;
  }
  if (h_var_ >= 0) f += duration_weight_ * x[h_var_] / h_nominal_;
  return f;
}

void TrajectoryNlp::ObjectiveGradient(const double* x, double* g) const {
  std::fill(g, g + nvar_, 0.0);
  const Eigen::MatrixXd P = ControlPoints(x);
  const double h = SegmentDuration(x);
  for (const DiffRow& r : objective_rows_) {
    const double v = r.scale * RowValue(P, r);
    AddRowGradient(r, h, 2.0 * v * r.scale, g);
  }
  if (h_var_ >= 0) g[h_var_] += duration_weight_ / h_nominal_;
}

void TrajectoryNlp::HessianStructure(int* rows, int* cols) const {
  std::copy(h_rows_.begin(), h_rows_.end(), rows);
  std::copy(h_cols_.begin(), h_cols_.end(), cols);
}

void TrajectoryNlp::HessianValues(const double* x, double objective_factor, const double* lambda,
                                  double* values) const {
  std::fill(values, values + h_rows_.size(), 0.0);
  const Eigen::MatrixXd P = ControlPoints(x);
  const double h = SegmentDuration(x);
  auto add = [&](int a, int b, double v) { values[h_slot_(std::max(a, b), std::min(a, b))] += v; };
  // Objective: 2 Σ (∇r ∇rᵀ + r ∇²r); each control point depends on one variable.
  if (objective_factor != 0.0) {
    for (const DiffRow& r : objective_rows_) {
      const double* c = r.c.data();
      int vars[4];
      double grad[4];
      int n = 0;
      for (int k = 0; k < r.n; ++k) {
        const int var = CpVar(r.first_cp + k, r.joint);
        if (var < 0) continue;
        const double d = r.scale * c[k] * CpD1(h, r.first_cp + k, r.joint);
        int slot = 0;
        while (slot < n && vars[slot] != var) ++slot;
        if (slot == n) {
          vars[n] = var;
          grad[n++] = 0.0;
        }
        grad[slot] += d;
      }
      for (int a = 0; a < n; ++a)
        for (int b = 0; b <= a; ++b) add(vars[a], vars[b], 2.0 * objective_factor * grad[a] * grad[b]);
      if (h_var_ >= 0 && moving_)
        add(h_var_, h_var_, 2.0 * objective_factor * r.scale * RowValue(P, r) * r.scale * RowSecondH(r));
    }
  }
  if (!lambda) return;
  int k = 0;
  if (tcp_) {
    const Eigen::MatrixXd G = GoalHessian(Eigen::Map<const Eigen::VectorXd>(x + goal_var_, dof_), lambda);
    for (int a = 0; a < dof_; ++a)
      for (int b = 0; b <= a; ++b) add(goal_var_ + a, goal_var_ + b, G(a, b));
    k = 6;
  }
  // Limit rows c = s D / h^k (D linear in the control points, which are linear in x and, P0..P2, quadratic
  // in h): ∂²c/∂h² = s (D'' / h^k - 2k D' / h^(k+1) + k(k+1) D / h^(k+2)), ∂²c/∂h∂x = -k s (∂D/∂x) / h^(k+1).
  for (const DiffRow& r : limit_rows_) {
    const double* c = r.c.data();
    const int o = r.order;
    const double w = lambda[k++] * r.scale, hk = std::pow(h, o);
    double dh = 0.0;  // D'
    for (int i = 0; i < r.n; ++i) {
      const int cp = r.first_cp + i, var = CpVar(cp, r.joint);
      if (var < 0) continue;
      if (var == h_var_) {
        dh += c[i] * CpD1(h, cp, r.joint);
      } else {
        add(h_var_, var, -w * o * c[i] / (hk * h));
      }
    }
    add(h_var_, h_var_,
        w * (RowSecondH(r) / hk - 2.0 * o * dh / (hk * h) + o * (o + 1) * RowValue(P, r) / (hk * h * h)));
  }
}

void TrajectoryNlp::GoalRows(const Eigen::VectorXd& q, double* r, Eigen::MatrixXd* jac) const {
  robot::RobotData& data = data_->data;
  robot::ForwardKinematics(*model_, data, q);
  const Eigen::Isometry3d& T = data.X_base_tcp;
  const Eigen::Matrix3d R = T.linear(), G = tcp_goal_.X_base_tcp.linear();
  const Eigen::Vector3d dp = T.translation() - tcp_goal_.X_base_tcp.translation();
  for (int i = 0; i < 3; ++i) r[i] = dp[i];
  const Eigen::Vector3d z = R.col(2);
  if (tcp_goal_.free_about_tool_axis) {
    r[3] = z.dot(G.col(0));
    r[4] = z.dot(G.col(1));
    r[5] = z.dot(G.col(2));
  } else {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) e += 0.5 * R.col(k).cross(G.col(k));
    for (int i = 0; i < 3; ++i) r[3 + i] = e[i];
  }
  if (!jac) return;
  const robot::Matrix6Xd& J = robot::TcpJacobian(*model_, data, robot::JacobianFrame::kWorldAligned);
  jac->resize(6, dof_);
  for (int j = 0; j < dof_; ++j) {
    const Eigen::Vector3d w = J.block<3, 1>(3, j);
    jac->block<3, 1>(0, j) = J.block<3, 1>(0, j);
    if (tcp_goal_.free_about_tool_axis) {
      const Eigen::Vector3d dz = w.cross(z);
      for (int i = 0; i < 3; ++i) (*jac)(3 + i, j) = dz.dot(G.col(i));
    } else {
      Eigen::Vector3d de = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) de += 0.5 * w.cross(R.col(k)).cross(G.col(k));
      jac->block<3, 1>(3, j) = de;
    }
  }
}

Eigen::MatrixXd TrajectoryNlp::GoalHessian(const Eigen::VectorXd& q, const double* lambda) const {
  robot::RobotData& data = data_->data;
  robot::ForwardKinematics(*model_, data, q);
  const robot::Matrix6Xd& J = robot::TcpJacobian(*model_, data, robot::JacobianFrame::kWorldAligned);
  const Eigen::Matrix3d R = data.X_base_tcp.linear(), G = tcp_goal_.X_base_tcp.linear();
  const Eigen::Vector3d lp(lambda[0], lambda[1], lambda[2]);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dof_, dof_);
  for (int a = 0; a < dof_; ++a)
    for (int b = 0; b <= a; ++b) {
      // i = min = b, j = max = a.
      const Eigen::Vector3d wi = J.block<3, 1>(3, b), wj = J.block<3, 1>(3, a);
      double v = lp.dot(wi.cross(Eigen::Vector3d(J.block<3, 1>(0, a))));
      if (tcp_goal_.free_about_tool_axis) {
        const Eigen::Vector3d d2z = wi.cross(wj.cross(Eigen::Vector3d(R.col(2))));
        for (int i = 0; i < 3; ++i) v += lambda[3 + i] * d2z.dot(G.col(i));
      } else {
        Eigen::Vector3d d2e = Eigen::Vector3d::Zero();
        for (int k = 0; k < 3; ++k)
          d2e += 0.5 * wi.cross(wj.cross(Eigen::Vector3d(R.col(k)))).cross(G.col(k));
        v += Eigen::Vector3d(lambda[3], lambda[4], lambda[5]).dot(d2e);
      }
      H(a, b) = H(b, a) = v;
    }
  return H;
}

void TrajectoryNlp::GoalError(const Eigen::VectorXd& q, double* position_error, double* angle_error) const {
  if (!tcp_) throw std::logic_error("TrajectoryNlp::GoalError needs a TcpGoal");
  robot::RobotData& data = data_->data;
  robot::ForwardKinematics(*model_, data, q);
  const Eigen::Isometry3d& T = data.X_base_tcp;
  *position_error = (T.translation() - tcp_goal_.X_base_tcp.translation()).norm();
  const Eigen::Matrix3d R = T.linear(), G = tcp_goal_.X_base_tcp.linear();
  if (tcp_goal_.free_about_tool_axis) {
    *angle_error = std::atan2(R.col(2).cross(G.col(2)).norm(), R.col(2).dot(G.col(2)));
  } else {
    *angle_error = Eigen::AngleAxisd(G.transpose() * R).angle();
  }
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

std::vector<int> TrajectoryNlp::SegmentVars(int segment) const {
  std::vector<int> v;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < dof_; ++j)
      if (CpVar(segment + i, j) >= 0) v.push_back(CpVar(segment + i, j));
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

void TrajectoryNlp::set_active_pairs(std::vector<ActivePair> pairs) {
  pairs_ = std::move(pairs);
  pair_vars_.clear();
  std::map<int, std::vector<int>> by_segment;
  for (const ActivePair& p : pairs_) {
    auto it = by_segment.find(p.segment);
    if (it == by_segment.end()) it = by_segment.emplace(p.segment, SegmentVars(p.segment)).first;
    pair_vars_.push_back(it->second);
  }
}

void TrajectoryNlp::Constraints(const double* x, double* c) const {
  int k = 0;
  if (tcp_) {
    GoalRows(Eigen::Map<const Eigen::VectorXd>(x + goal_var_, dof_), c, nullptr);
    k = 6;
  }
  if (!limit_rows_.empty()) {
    const Eigen::MatrixXd P = ControlPoints(x);
    const double h = SegmentDuration(x);
    for (const DiffRow& r : limit_rows_) c[k++] = LimitRowValue(P, h, r);
  }
  int last_segment = -1;
  double last_u = -1.0;
  for (const ActivePair& p : pairs_) {
    if (p.segment != last_segment || p.u != last_u) {
      checker_.PlaceAll(PointAt(x, p.segment, p.u));
      last_segment = p.segment;
      last_u = p.u;
    }
    c[k++] = PairDistance(p, nullptr);
  }
}

int TrajectoryNlp::jacobian_nonzeros() const {
  size_t nnz = 0;
  for (const auto& v : fixed_vars_) nnz += v.size();
  for (const auto& v : pair_vars_) nnz += v.size();
  return static_cast<int>(nnz);
}

void TrajectoryNlp::JacobianStructure(int* rows, int* cols) const {
  int k = 0, row = 0;
  for (const auto* group : {&fixed_vars_, &pair_vars_})
    for (const auto& vars : *group) {
      for (int v : vars) {
        rows[k] = row;
        cols[k++] = v;
      }
      ++row;
    }
}

void TrajectoryNlp::JacobianValues(const double* x, double* values) const {
  int k = 0;
  std::vector<double> g(nvar_, 0.0);
  auto gather = [&](const std::vector<int>& vars) {
    for (int v : vars) {
      values[k++] = g[v];
      g[v] = 0.0;
    }
  };
  size_t row = 0;
  if (tcp_) {
    double r[6];
    Eigen::MatrixXd J;
    GoalRows(Eigen::Map<const Eigen::VectorXd>(x + goal_var_, dof_), r, &J);
    for (int i = 0; i < 6; ++i, ++row)
      for (int j = 0; j < dof_; ++j) values[k++] = J(i, j);
  }
  const double h = SegmentDuration(x);
  const Eigen::MatrixXd P = limit_rows_.empty() ? Eigen::MatrixXd() : ControlPoints(x);
  for (const DiffRow& r : limit_rows_) {
    const double hk = std::pow(h, r.order);
    AddRowGradient(r, h, r.scale / hk, g.data());
    g[h_var_] -= r.scale * r.order * RowValue(P, r) / (hk * h);
    gather(fixed_vars_[row++]);
  }
  int last_segment = -1;
  double last_u = -1.0;
  Eigen::VectorXd gq(dof_);
  for (size_t p = 0; p < pairs_.size(); ++p) {
    const ActivePair& pair = pairs_[p];
    if (pair.segment != last_segment || pair.u != last_u) {
      checker_.PlaceAll(PointAt(x, pair.segment, pair.u));
      last_segment = pair.segment;
      last_u = pair.u;
    }
    PairDistance(pair, &gq);
    double b[4];
    CubicBasis(pair.u, b, nullptr, nullptr, nullptr);
    for (int i = 0; i < 4; ++i) {
      const int cp = pair.segment + i;
      for (int j = 0; j < dof_; ++j) {
        const int var = CpVar(cp, j);
        if (var >= 0) g[var] += b[i] * gq[j] * CpD1(h, cp, j);
      }
    }
    gather(pair_vars_[p]);
  }
}

// ---------------------------------------------------------------------------------------------------------
// Ipopt adapter

namespace {

class IpoptProblem : public Ipopt::TNLP {
 public:
  IpoptProblem(const TrajectoryNlp& nlp, std::vector<double> x0, const Eigen::VectorXd& qmin,
               const Eigen::VectorXd& qmax, const Termination& termination)
      : nlp_(nlp), x_(std::move(x0)), qmin_(qmin), qmax_(qmax), termination_(termination) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac, Ipopt::Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = nlp_.num_variables();
    m = nlp_.num_constraints();
    nnz_jac = nlp_.jacobian_nonzeros();
    nnz_h = nlp_.hessian_nonzeros();
    style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* xl, Ipopt::Number* xu, Ipopt::Index, Ipopt::Number* gl,
                       Ipopt::Number* gu) override {
    nlp_.VariableBounds(qmin_, qmax_, xl, xu);
    nlp_.ConstraintBounds(gl, gu);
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
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
              Ipopt::Number* values) override {
    if (!values) {
      nlp_.HessianStructure(rows, cols);
    } else {
      nlp_.HessianValues(x, obj_factor, lambda, values);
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
    return !termination_.Reached() && ThreadCpuSeconds() < cpu_deadline_;
  }

  const std::vector<double>& x() const { return x_; }
  Ipopt::SolverReturn status() const { return status_; }
  int iterations() const { return iterations_; }

 private:
  const TrajectoryNlp& nlp_;
  std::vector<double> x_;
  Eigen::VectorXd qmin_, qmax_;
  Termination termination_;  // the caller's deadline and cancellation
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

// A few Gauss–Newton steps on the goal rows' equalities (position and orientation / axis) with respect to
// the goal variable only: Ipopt stops at a loose tolerance; the goal must be met to the goal tolerances.
void PolishGoal(const TrajectoryNlp& nlp, bool free_about_axis, std::vector<double>* x) {
  // Position (3) and the orientation equalities (3), or the 2 tool-axis ones (row 5 is z · z_G >= 0).
  const int m = free_about_axis ? 5 : 6;
  Eigen::Map<Eigen::VectorXd> g(x->data() + nlp.goal_offset(), nlp.dof());
  double r[6];
  Eigen::MatrixXd J;
  for (int it = 0; it < 5; ++it) {
    nlp.GoalRows(g, r, &J);
    const Eigen::Map<const Eigen::VectorXd> res(r, m);
    if (res.cwiseAbs().maxCoeff() < 1e-13) return;
    const Eigen::MatrixXd Jm = J.topRows(m);
    const Eigen::MatrixXd A = Jm * Jm.transpose() + 1e-12 * Eigen::MatrixXd::Identity(m, m);
    g -= Jm.transpose() * A.ldlt().solve(res);
  }
}

// OptimiseTrajectory's caller mistakes (its header's list), as std::invalid_argument.
void CheckOptimiserInputs(const SphereChecker& checker, const KinematicLimits& limits,
                          const std::vector<Eigen::VectorXd>& seed, const OptimiserRequest& request,
                          const OptimiserOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("OptimiseTrajectory: " + why);
  if (seed.size() < 2) throw std::invalid_argument("OptimiseTrajectory: the seed needs at least 2 waypoints");
  const int dof = checker.dof();
  for (size_t i = 0; i < seed.size(); ++i)
    RequireSize(seed[i], dof, false, ("OptimiseTrajectory: seed waypoint " + std::to_string(i)).c_str());
  RequireSize(request.start_velocity, dof, true, "OptimiseTrajectory: start_velocity");
  RequireSize(request.start_acceleration, dof, true, "OptimiseTrajectory: start_acceleration");
  if (!limits.IsValid(dof, &why)) throw std::invalid_argument("OptimiseTrajectory: " + why);
  if (request.tcp_goal) {
    if (!request.tcp_goal->IsValid(&why)) throw std::invalid_argument("OptimiseTrajectory: " + why);
    if (!request.model || request.model->dof() != dof)
      throw std::invalid_argument(
          "OptimiseTrajectory: a tcp_goal needs request.model, the checker's robot model (same dof)");
  }
}

// The start state must itself be within the limits (the constraints cannot hold otherwise): what is
// outside, or empty.
std::string StartOutsideLimits(const NlpProblem& problem, const KinematicLimits& limits, int dof) {
  for (int j = 0; j < dof; ++j) {
    const double v = problem.start.qd.size() ? problem.start.qd[j] : 0.0;
    const double a = problem.start.qdd.size() ? problem.start.qdd[j] : 0.0;
    if (std::abs(v) > limits.velocity[j] * (1.0 + kStartStateSlack) ||
        std::abs(a) > limits.acceleration[j] * (1.0 + kStartStateSlack)) {
      std::ostringstream m;
      m << "the start state of joint " << j << " (velocity " << v << ", acceleration " << a
        << ") is outside its limits (" << limits.velocity[j] << ", " << limits.acceleration[j] << ")";
      return m.str();
    }
  }
  return "";
}

// Initial control points uniform in arc length along the seed (M columns).
Eigen::MatrixXd InitialControlPoints(const std::vector<Eigen::VectorXd>& seed, int dof, int M) {
  std::vector<double> cumulative = {0.0};
  for (size_t i = 0; i + 1 < seed.size(); ++i)
    cumulative.push_back(cumulative.back() + (seed[i + 1] - seed[i]).norm());
  Eigen::MatrixXd P(dof, M);
  for (int c = 0; c < M; ++c) {
    const double f = std::clamp(static_cast<double>(c - 2) / (M - 5), 0.0, 1.0);
    P.col(c) = PolylineAt(seed, cumulative, f * cumulative.back());
  }
  return P;
}

// Ipopt set up for these problems; null when it does not initialise. tight: the limit and goal rows must
// hold tightly (kVariableDuration or a TCP goal).
Ipopt::SmartPtr<Ipopt::IpoptApplication> MakeIpopt(int max_iterations, bool tight) {
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  app->Options()->SetIntegerValue("print_level", 0);
  app->Options()->SetStringValue("sb", "yes");
  app->Options()->SetStringValue("hessian_approximation", "exact");
  app->Options()->SetStringValue("linear_solver", "mumps");
  app->Options()->SetStringValue("mu_strategy", "adaptive");
  // A feasible, nearly optimal curve is enough (it is validated densely afterwards): loose optimality
  // tolerances. The limit and goal rows must hold tightly (they are checked exactly afterwards).
  app->Options()->SetNumericValue("tol", 1e-2);
  app->Options()->SetNumericValue("acceptable_tol", 1e-1);
  app->Options()->SetIntegerValue("acceptable_iter", 2);
  app->Options()->SetNumericValue("constr_viol_tol", tight ? 1e-9 : 1e-4);
  if (tight) app->Options()->SetNumericValue("acceptable_constr_viol_tol", 1e-8);
  app->Options()->SetIntegerValue("max_iter", max_iterations);
  // The KKT systems are small; MUMPS's default 1000 % workspace over-allocation costs more than the solve.
  app->Options()->SetIntegerValue("mumps_mem_percent", 20);
  if (app->Initialize() != Ipopt::Solve_Succeeded) return Ipopt::SmartPtr<Ipopt::IpoptApplication>();
  return app;
}

// Keyed by (segment, u, a, b|self): pairs at the same curve point are consecutive (one placement each).
using ActiveSet = std::map<std::tuple<int, long, int, int>, ActivePair>;

// Adds to `active` the pairs within margin + activation at every sample of the current curve x, plus the
// points where the previous round's dense check found a collision (extra_samples): the nearest sphere pair
// per (link, obstacle) and per (link, link) at each sample; near the ends (and for self pairs anywhere) not
// asking for more than start and goal have.
void ExtendActiveSet(const SphereChecker& checker, const TrajectoryNlp& nlp, const std::vector<double>& x,
                     const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                     const std::vector<std::pair<int, double>>& extra_samples, ActiveSet* active) {
  const int S = options.segments;
  auto pair_distance_at = [&](const Eigen::VectorXd& q, bool self, int a, int b) {
    checker.PlaceAll(q);
    if (self)
      return (checker.SphereCentre(a) - checker.SphereCentre(b)).norm() - checker.sphere_radius(a) -
             checker.sphere_radius(b);
    return SignedDistance(checker.world().primitives()[b], checker.SphereCentre(a), nullptr) -
           checker.sphere_radius(a);
  };
  std::vector<Contact> contacts;
  std::vector<std::pair<int, double>> samples = extra_samples;
  for (int s = 0; s < S; ++s)
    for (int k = 0; k < options.samples_per_segment; ++k)
      samples.push_back({s, (k + 0.5) / options.samples_per_segment});
  for (const auto& [s, u] : samples) {
    const Eigen::VectorXd q = nlp.PointAt(x.data(), s, u);
    checker.Contacts(q, options.margin + options.activation, &contacts);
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
      if (active->count(key)) continue;
      ActivePair p{s, u, c.self, c.a, c.b, c.self ? options.self_margin : options.margin};
      if (s <= 1 || c.self)
        p.lower = std::min(p.lower, std::max(0.0, pair_distance_at(seed.front(), c.self, c.a, c.b)));
      if (s >= S - 2 || c.self)
        p.lower = std::min(p.lower, std::max(0.0, pair_distance_at(seed.back(), c.self, c.a, c.b)));
      (*active)[key] = p;
    }
  }
}

// Dense check of the curve x in joint-space steps of at most 0.01 rad: every segment is checked, the first
// colliding point of each appended to *extra_samples (the next round's). True when none collides.
bool DenseCurveValid(const SphereChecker& checker, const TrajectoryNlp& nlp, const std::vector<double>& x,
                     const Eigen::MatrixXd& Pc, const OptimiserOptions& options,
                     std::vector<std::pair<int, double>>* extra_samples) {
  bool valid = true;
  for (int s = 0; s < options.segments; ++s) {
    const double span =
        (Pc.middleCols(s, 4).rowwise().maxCoeff() - Pc.middleCols(s, 4).rowwise().minCoeff()).maxCoeff();
    const int n = std::max(4 * options.samples_per_segment, static_cast<int>(std::ceil(span / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const double u = static_cast<double>(k) / n;
      if (!checker.IsValid(nlp.PointAt(x.data(), s, u))) {
        valid = false;
        extra_samples->push_back({s, u});
        break;
      }
    }
  }
  return valid;
}

// What keeps a collision-free solution from being accepted (empty: nothing): a missed TCP goal, limits
// exceeded (kVariableDuration). Sets the outcome's goal errors and limit ratio.
std::string SolutionDefect(const TrajectoryNlp& nlp, const std::vector<double>& x,
                           const OptimiserRequest& request, const OptimiserOptions& options, bool variable,
                           OptimiserOutcome* out) {
  std::string defect;
  if (request.tcp_goal) {
    nlp.GoalError(out->goal, &out->goal_position_error, &out->goal_angle_error);
    if (out->goal_position_error > options.goal_position_tolerance ||
        out->goal_angle_error > options.goal_angle_tolerance) {
      std::ostringstream m;
      m << "TCP goal missed by " << out->goal_position_error << " m, " << out->goal_angle_error << " rad";
      defect = m.str();
    }
  }
  if (variable) {
    out->limit_ratio = nlp.LimitRatio(x.data());
    if (out->limit_ratio > 1.0 + kLimitRatioSlack)
      defect = "the limits are exceeded by a factor " + std::to_string(out->limit_ratio);
  }
  return defect;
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
  if (!(duration_weight > 0.0) || !std::isfinite(duration_weight))
    return fail("duration_weight must be > 0 and finite");
  if (!(goal_position_tolerance > 0.0) || !(goal_angle_tolerance > 0.0))
    return fail("goal tolerances must be > 0");
  return true;
}

OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    Clock::time_point deadline) {
  return OptimiseTrajectory(checker, limits, qmin, qmax, seed, OptimiserRequest{}, options,
                            Termination(deadline));
}

OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    const Termination& termination) {
  return OptimiseTrajectory(checker, limits, qmin, qmax, seed, OptimiserRequest{}, options, termination);
}

OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserRequest& request,
                                    const OptimiserOptions& options, Clock::time_point deadline) {
  return OptimiseTrajectory(checker, limits, qmin, qmax, seed, request, options, Termination(deadline));
}

OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserRequest& request,
                                    const OptimiserOptions& options, const Termination& termination) {
  OptimiserOutcome out;
  const double cpu_deadline = ThreadCpuSeconds() + options.cpu_time_limit_s;
  CheckOptimiserInputs(checker, limits, seed, request, options);
  const int dof = checker.dof();
  NlpProblem problem;
  problem.start = {seed.front(), request.start_velocity, request.start_acceleration};
  problem.goal = seed.back();
  problem.timing = request.variable_duration || problem.start.moving() ? TimingMode::kVariableDuration
                                                                       : TimingMode::kUniformScaling;
  problem.model = request.model;
  problem.tcp_goal = request.tcp_goal;
  problem.duration_weight = options.duration_weight;
  out.timing = problem.timing;
  const bool variable = problem.timing == TimingMode::kVariableDuration;
  out.message = StartOutsideLimits(problem, limits, dof);
  if (!out.message.empty()) return out;
  const int S = options.segments, M = S + 3;
  // Nominal segment duration: the seed's stop-at-every-waypoint duration spread over the segments, so that
  // the normalised velocity/acceleration/jerk terms are fractions of the limits at about the final timing.
  const double nominal_h = std::max(0.8 * PolylineTrajectory(seed, limits).duration() / S, 1e-3);
  TrajectoryNlp nlp(checker, problem, S, limits, options.weights, nominal_h);
  const Eigen::MatrixXd P = InitialControlPoints(seed, dof, M);
  // kVariableDuration starts at the rest-to-rest fit's time scale (at least the nominal one).
  const double h0 =
      variable ? std::max(nominal_h, BSplineTrajectory(P, 1.0).FitTimeScale(limits)) : nominal_h;
  std::vector<double> x(nlp.num_variables());
  nlp.Pack(P, h0, x.data());
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app =
      MakeIpopt(options.max_iterations, variable || request.tcp_goal.has_value());
  if (!Ipopt::IsValid(app)) {
    out.message = "Ipopt failed to initialise";
    return out;
  }
  ActiveSet active;
  std::vector<std::pair<int, double>> extra_samples;
  for (int round = 0; round < options.max_rounds; ++round) {
    if (termination.Reached() || ThreadCpuSeconds() > cpu_deadline) {
      out.message = std::string(termination.Cancelled() ? "cancelled" : "deadline reached") + " after " +
                    std::to_string(round) + " rounds";
      return out;
    }
    // Active set from the current curve, plus where the previous round's dense check found a collision.
    ExtendActiveSet(checker, nlp, x, seed, options, extra_samples, &active);
    std::vector<ActivePair> pairs;
    pairs.reserve(active.size());
    for (const auto& [key, p] : active) pairs.push_back(p);
    nlp.set_active_pairs(pairs);
    out.constraints = static_cast<int>(pairs.size());
    Ipopt::SmartPtr<IpoptProblem> ipopt = new IpoptProblem(nlp, x, qmin, qmax, termination);
    ipopt->set_cpu_deadline(cpu_deadline);
    app->OptimizeTNLP(ipopt);
    out.iterations += ipopt->iterations();
    out.rounds = round + 1;
    x = ipopt->x();
    const std::string status = "Ipopt status " + std::to_string(static_cast<int>(ipopt->status()));
    if (request.tcp_goal) PolishGoal(nlp, request.tcp_goal->free_about_tool_axis, &x);
    const Eigen::MatrixXd Pc = nlp.ControlPoints(x.data());
    const bool valid = DenseCurveValid(checker, nlp, x, Pc, options, &extra_samples);
    out.goal = Pc.col(M - 1);
    const std::string defect = SolutionDefect(nlp, x, request, options, variable, &out);
    if (valid && defect.empty()) {
      const double h =
          variable ? nlp.SegmentDuration(x.data()) : BSplineTrajectory(Pc, 1.0).FitTimeScale(limits);
      out.trajectory = std::make_shared<BSplineTrajectory>(Pc, h);
      out.success = true;
      out.message = status;
      return out;
    }
    out.message = (valid ? defect : "curve still in collision") + " after round " +
                  std::to_string(round + 1) + " (" + status + ")";
  }
  return out;
}

OptimiserOptions OptimiserOptionsFrom(const PlannerConfig& config, int segments, double cpu_time_limit_s) {
  OptimiserOptions options;
  options.segments = config.optimiser_segments > 0 ? config.optimiser_segments : segments;
  options.margin = config.optimiser_margin;
  options.self_margin = config.optimiser_self_margin;
  options.activation = config.optimiser_activation;
  options.samples_per_segment = config.optimiser_samples_per_segment;
  options.max_iterations = config.optimiser_max_iterations;
  options.cpu_time_limit_s = cpu_time_limit_s;
  return options;
}

OptimiserResult OptimiseSeed(const robot::RobotModel&, const SphereChecker& checker,
                             const KinematicLimits& limits, const Eigen::VectorXd& qmin,
                             const Eigen::VectorXd& qmax, const std::vector<Eigen::VectorXd>& seed,
                             const PlannerConfig& config, const Termination& termination) {
  const int corners = static_cast<int>(seed.size()) - 2;
  const OptimiserOptions options =
      OptimiserOptionsFrom(config, std::clamp(6 + 3 * corners, 6, 24), config.optimiser_cpu_time_limit_s);
  const OptimiserOutcome o = OptimiseTrajectory(checker, limits, qmin, qmax, seed, options, termination);
  OptimiserResult r;
  r.trajectory = o.trajectory;
  r.iterations = o.iterations;
  r.message = o.message + " (" + std::to_string(o.constraints) + " active pairs, " +
              std::to_string(o.rounds) + " rounds)";
  return r;
}

}  // namespace hcm::planning
