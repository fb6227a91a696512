// The trajectory optimiser: a uniform cubic B-spline in joint space whose interior control points are the
// variables of an Ipopt NLP (interior point, MUMPS).
//
// Curve: control points P_0..P_{M-1} (M = segments + 3), segment duration h. P_0 = P_1 = P_2 = start and
// P_{M-3} = P_{M-2} = P_{M-1} = goal (fixed), so the curve starts and ends at rest with zero acceleration;
// q(t) is C², its jerk is piecewise constant. Velocity, acceleration and jerk are bounded by the finite
// differences of the control points (convex-hull property), so limits are enforced by a uniform time
// scaling after the solve (FitTimeScale). Control points lie within the position limits (variable bounds),
// hence so does the curve.
//
// NLP (TrajectoryNlp):
//  * variables x: P_3..P_{M-4} stacked (dof each);
//  * objective: sum over the control polygon of the squared velocity, acceleration and jerk differences
//    (ΔP/h, Δ²P/h², Δ³P/h³ at a nominal h), each divided by its joint limit and weighted — a quadratic with a
//    constant, exact, sparse (banded) Hessian;
//  * constraints: for every active pair (a robot sphere and an obstacle, or two robot spheres) at a sample
//    time inside a segment (so between knots too), distance(q(t)) >= lower bound. Exact first derivatives
//    (sphere Jacobians). Their second derivatives are left out of the Lagrangian Hessian (Gauss–Newton-like);
//    the objective's Hessian is exact.
// The active set is rebuilt from scratch around the current curve between solves (OptimiseTrajectory).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/trajectory.hpp"

namespace hcm::planning {

class BSplineTrajectory : public Trajectory {
 public:
  // control_points: dof x (segments + 3), segments >= 1; segment_duration > 0 (s).
  BSplineTrajectory(Eigen::MatrixXd control_points, double segment_duration);
  int dof() const override { return static_cast<int>(P_.rows()); }
  double duration() const override { return h_ * segments(); }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;
  int segments() const { return static_cast<int>(P_.cols()) - 3; }
  double segment_duration() const { return h_; }
  const Eigen::MatrixXd& control_points() const { return P_; }
  // Smallest segment duration for which every control-point difference is within the limits:
  // max over joints/differences of |ΔP|/(v) , sqrt(|Δ²P|/a), cbrt(|Δ³P|/j).
  double FitTimeScale(const KinematicLimits& limits) const;

 private:
  Eigen::MatrixXd P_;
  double h_;
};

// Cubic uniform B-spline basis at u in [0, 1] and its first three derivatives with respect to u.
void CubicBasis(double u, double b[4], double db[4], double ddb[4], double dddb[4]);

// One collision constraint: the pair at the curve point of `segment` at parameter u.
struct ActivePair {
  int segment = 0;
  double u = 0.0;
  bool self = false;
  int a = -1;          // robot sphere
  int b = -1;          // obstacle (world pair) or robot sphere (self pair)
  double lower = 0.0;  // m, the constraint is distance >= lower
};

// Weights of the squared velocity, acceleration and jerk differences, each normalised by its joint limit at
// the nominal segment duration (so each term is a squared fraction of the limit).
struct SmoothnessWeights {
  double velocity = 1.0;
  double acceleration = 1.0;
  double jerk = 1.0;  // > 0
};

// The NLP in plain C++ (what the Ipopt adapter evaluates; also used by the derivative tests).
class TrajectoryNlp {
 public:
  TrajectoryNlp(const SphereChecker& checker, const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                int segments, const KinematicLimits& limits, const SmoothnessWeights& weights,
                double nominal_segment_duration);
  int num_variables() const { return nvar_; }
  int num_constraints() const { return static_cast<int>(pairs_.size()); }
  int segments() const { return segments_; }
  void set_active_pairs(std::vector<ActivePair> pairs) { pairs_ = std::move(pairs); }
  const std::vector<ActivePair>& active_pairs() const { return pairs_; }

  Eigen::MatrixXd ControlPoints(const double* x) const;  // dof x (segments + 3)
  void Pack(const Eigen::MatrixXd& control_points, double* x) const;
  Eigen::VectorXd PointAt(const double* x, int segment, double u) const;

  double Objective(const double* x) const;
  void ObjectiveGradient(const double* x, double* g) const;
  // Lower triangle (row >= col) of the constant objective Hessian, as triplets.
  int hessian_nonzeros() const { return static_cast<int>(h_rows_.size()); }
  void HessianStructure(int* rows, int* cols) const;
  void HessianValues(double objective_factor, double* values) const;

  void Constraints(const double* x, double* c) const;
  int jacobian_nonzeros() const;
  void JacobianStructure(int* rows, int* cols) const;
  void JacobianValues(const double* x, double* values) const;

 private:
  // Pair distance at the curve point, with the gradient wrt q when grad_q != null. Uses the checker's
  // placement at q (PlaceAll must have been called).
  double PairDistance(const ActivePair& p, Eigen::VectorXd* grad_q) const;
  // First variable control point touched by segment s, and how many (<= 4).
  void SegmentVariables(int segment, int* first_cp, int* count, int* first_local) const;

  const SphereChecker& checker_;
  int dof_, segments_, nvar_;
  Eigen::VectorXd start_, goal_;
  // Objective residual r = D x + e, objective = |r|².
  std::vector<std::vector<std::pair<int, double>>> d_rows_;  // each residual row: (variable, coeff)
  Eigen::VectorXd e_;
  std::vector<int> h_rows_, h_cols_;
  std::vector<double> h_vals_;  // 2 D^T D entries (lower triangle)
  std::vector<ActivePair> pairs_;
};

struct OptimiserOptions {
  int segments = 8;            // >= 4
  double margin = 0.012;       // m, required robot–world clearance (relaxed near start and goal); keep it a
                               // few mm above the checker's world margin (the dense check between samples)
  double self_margin = 0.003;  // m, required self-pair distance, capped by the pair's start/goal distance
  double activation = 0.05;    // m, pairs within margin + activation of the curve become constraints
  int samples_per_segment = 6;  // collision samples per segment (between knots)
  int max_iterations = 60;      // Ipopt iterations per solve
  int max_rounds = 3;           // active-set rebuilds
  SmoothnessWeights weights;
  double cpu_time_limit_s = 1e9;  // s of this thread's CPU time (the wall-clock deadline is an argument)
  bool IsValid(std::string* why) const;
};

struct OptimiserOutcome {
  bool success = false;
  std::string message;
  int iterations = 0;  // Ipopt iterations over all rounds
  int rounds = 0;
  int constraints = 0;                            // active pairs in the last round
  std::shared_ptr<BSplineTrajectory> trajectory;  // time-scaled to the limits
};

// Fits the initial control points to a seed polyline (uniform in arc length), solves, rebuilds the active set
// from the solution's samples and re-solves up to max_rounds times until every sample of the curve is
// collision-free (distance > 0 for every pair, checked at 4x the constraint sampling). Returns the
// time-scaled trajectory; deadline bounds the wall-clock time, options.cpu_time_limit_s the thread's CPU
// time.
OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    std::chrono::steady_clock::time_point deadline);

}  // namespace hcm::planning
