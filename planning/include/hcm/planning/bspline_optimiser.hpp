// The trajectory optimiser: a uniform cubic B-spline in joint space whose control points are the
// variables of an Ipopt NLP (interior point, MUMPS).
//
// Curve: control points P_0..P_{M-1} (M = segments + 3), segment duration h; q(t) is C², its jerk is
// piecewise constant. The first three control points carry the start state, the last three the goal:
//  * Start (q0, v0, a0) at segment duration h: q(0) = (P0 + 4 P1 + P2) / 6, q̇(0) = (P2 - P0) / (2h),
//    q̈(0) = (P0 - 2 P1 + P2) / h², hence P1 = q0 - h² a0 / 6, P0 = q0 + h² a0 / 3 - h v0,
//    P2 = q0 + h² a0 / 3 + h v0. At rest (v0 = a0 = 0) P0 = P1 = P2 = q0 for every h.
//  * Goal: P_{M-3} = P_{M-2} = P_{M-1} = g (the curve ends at rest with zero acceleration); g is the joint
//    goal, or a variable when the goal is a Cartesian TCP pose (TcpGoal).
// Control points lie within the position limits (variable bounds), hence so does the curve.
//
// Timing, two formulations:
//  * Rest to rest (kUniformScaling): h is not a variable. The objective is evaluated at a nominal h; after
//    the solve the whole curve is scaled uniformly to the smallest h whose control-point differences are
//    within the limits (FitTimeScale; convex-hull property). Exact because a rest start does not depend on h.
//  * Moving start (kVariableDuration, forced when v0 or a0 is not zero): scaling h afterwards would change
//    P0..P2 and so the start state, so h is a variable of the NLP (P0..P2 are recomputed from the start
//    state at every h and the returned curve starts exactly at (q0, v0, a0)), the objective adds a duration
//    term (OptimiserOptions::duration_weight · h / h_nominal), and the limits are constraints, one row per
//    difference with bounds [-1, 1] (smooth in (P, h) for h > 0; one row instead of one per sign halves the
//    KKT system: 57 instead of 169 ms CPU for the moving-start test problem):
//      velocity      (P_{i+1} - P_i) / (v h)                        for i = 2..M-4, and for segment 0
//                    (whose Bézier middle point V_1 = v0 + h a0 / 2 would force a short h when the start is
//                    near the velocity limit and accelerating) the Bézier points of its velocity cut into
//                    8 pieces (de Casteljau; each a combination of P0..P3 over h)
//      acceleration  (P_i - 2 P_{i+1} + P_{i+2}) / (a h²)           for i = 1..M-4
//      jerk          (P_{i+3} - 3 P_{i+2} + 3 P_{i+1} - P_i) / (j h³) for i = 0..M-4
//    These are sufficient for the limits at every t: the jerk is exactly the third difference / h³ on
//    each segment, the acceleration is piecewise linear between the knot values (second difference / h²;
//    the first is a0, the last 0), and the velocity of a segment is a quadratic whose Bézier control points
//    are q̇ at its knots and V_{i+1} = (P_{i+2} - P_{i+1}) / h (the first knot velocity is v0, the last 0;
//    the convex hull of the B-spline differences would also bound V_0 = v0 - h a0 / 2, which a state at
//    the velocity limit that is braking already exceeds). The start must itself be within the limits
//    (|v0| <= v, |a0| <= a). No time scaling after the solve.
//
// NLP (TrajectoryNlp):
//  * variables x: P_3..P_{M-4} stacked (dof each); then g (dof) with a TcpGoal; then h with
//    kVariableDuration;
//  * objective: sum over the control polygon of the squared velocity, acceleration and jerk differences
//    (ΔP/h, Δ²P/h², Δ³P/h³ at the nominal h), each divided by its joint limit and weighted, plus the
//    duration term. Exact, sparse Hessian: constant (2 DᵀD) at rest; with a moving start P0..P2 are
//    quadratic in h and the Hessian gains the h row and an (h, h) curvature term;
//  * constraints, in this order:
//    - TcpGoal (6 rows), on the TCP pose T(g) = robot::ForwardKinematics(model, g).X_base_tcp against the
//      goal G: position p(g) - p_G = 0 (3 rows, m); then either the full orientation
//      ½ Σ_k R(g) e_k × R_G e_k = 0 (3 rows; = sin θ · axis, well conditioned near the goal), or, free about
//      the tool axis, z(g) · x_G = 0 and z(g) · y_G = 0 (2 rows: the tool axis z lies along ±z_G) and
//      z(g) · z_G >= 0 (the + sign). Exact first derivatives from the geometric Jacobian (kWorldAligned:
//      ∂p/∂g_j = J_v,j, ∂R e_k/∂g_j = ω_j × R e_k), and exact second derivatives in the Lagrangian Hessian
//      (∂²p/∂g_i∂g_j = ω_min(i,j) × J_v,max(i,j); ∂²(R e_k)/∂g_i∂g_j = ω_min(i,j) × (ω_max(i,j) × R e_k));
//    - kVariableDuration: the limit rows above, with their exact second derivatives (the h row);
//    - for every active pair (a robot sphere and an obstacle, or two robot spheres) at a sample time inside
//      a segment (so between knots too), distance(q(t)) >= lower bound. Exact first derivatives (sphere
//      Jacobians, through P0..P2 also with respect to h); their second derivatives are left out of the
//      Lagrangian Hessian (Gauss–Newton-like).
// The active set is rebuilt from scratch around the current curve between solves (OptimiseTrajectory).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/termination.hpp"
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

// The state the motion starts from (t = 0): position (rad), velocity (rad/s), acceleration (rad/s²), dof
// entries each; empty velocity / acceleration = zero. Moving when either is not zero.
struct StartState {
  Eigen::VectorXd q, qd, qdd;
  bool moving() const;
};

// A Cartesian goal for the TCP (robot::RobotModel's tip link with its tool offset): its pose in the model's
// base frame (= the CollisionWorld's frame W). The rotation must be orthonormal with det +1 (within 1e-9).
// free_about_tool_axis: any rotation about the TCP's z axis is accepted (a grasp symmetric about its
// axis); only the direction of z is constrained.
struct TcpGoal {
  Eigen::Isometry3d X_base_tcp = Eigen::Isometry3d::Identity();
  bool free_about_tool_axis = false;
  bool IsValid(std::string* why) const;
};

enum class TimingMode { kUniformScaling, kVariableDuration };

// What TrajectoryNlp optimises (see the file comment).
struct NlpProblem {
  StartState start;      // start.q required
  Eigen::VectorXd goal;  // the joint goal; with tcp_goal, the initial value of the goal variable g
  TimingMode timing = TimingMode::kUniformScaling;  // kVariableDuration required for a moving start
  const robot::RobotModel* model = nullptr;         // the checker's model; required with tcp_goal
  std::optional<TcpGoal> tcp_goal;
  double duration_weight = 10.0;  // kVariableDuration: objective term duration_weight · h / h_nominal
};

// The NLP in plain C++ (what the Ipopt adapter evaluates; also used by the derivative tests). Throws
// std::invalid_argument for inconsistent sizes, non-finite values, an invalid TcpGoal or a moving start
// without kVariableDuration.
class TrajectoryNlp {
 public:
  TrajectoryNlp(const SphereChecker& checker, const NlpProblem& problem, int segments,
                const KinematicLimits& limits, const SmoothnessWeights& weights,
                double nominal_segment_duration);
  // Rest to rest, joint goal, kUniformScaling.
  TrajectoryNlp(const SphereChecker& checker, const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                int segments, const KinematicLimits& limits, const SmoothnessWeights& weights,
                double nominal_segment_duration);
  ~TrajectoryNlp();
  int num_variables() const { return nvar_; }
  int num_constraints() const { return num_fixed_rows() + static_cast<int>(pairs_.size()); }
  // Rows before the collision pairs: the goal rows (6 with a TcpGoal) then the limit rows.
  int num_fixed_rows() const { return static_cast<int>(fixed_vars_.size()); }
  int num_goal_rows() const { return tcp_ ? 6 : 0; }
  int segments() const { return segments_; }
  int dof() const { return dof_; }
  int goal_offset() const { return goal_var_; }     // first variable of g, -1 without a TcpGoal
  int duration_variable() const { return h_var_; }  // index of h, -1 with kUniformScaling
  double nominal_segment_duration() const { return h_nominal_; }
  void set_active_pairs(std::vector<ActivePair> pairs);
  const std::vector<ActivePair>& active_pairs() const { return pairs_; }

  double SegmentDuration(const double* x) const { return h_var_ >= 0 ? x[h_var_] : h_nominal_; }
  Eigen::MatrixXd ControlPoints(const double* x) const;  // dof x (segments + 3)
  // The variables of control points P (the interior ones, g from the last column) and segment duration h.
  void Pack(const Eigen::MatrixXd& control_points, double h, double* x) const;
  void Pack(const Eigen::MatrixXd& control_points, double* x) const { Pack(control_points, h_nominal_, x); }
  Eigen::VectorXd PointAt(const double* x, int segment, double u) const;
  // Bounds of the variables: joint position limits (infinite -> ±1e19), h in [1e-3, 1e3] s.
  void VariableBounds(const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax, double* xl, double* xu) const;
  void ConstraintBounds(double* gl, double* gu) const;
  // TCP position error (m) and the angle (rad) between the reached and the goal orientation (full) or tool
  // axis (free about it). Requires a TcpGoal.
  void GoalError(const Eigen::VectorXd& q, double* position_error, double* angle_error) const;
  // Largest |value| / limit over the velocity, acceleration and jerk rows of the control polygon at the
  // segment duration of x (the rows above; < 1 + 1e-9 means the limits hold at every t).
  double LimitRatio(const double* x) const;
  // The 6 goal rows (the constraint values) at the goal configuration q, with their Jacobian with respect to
  // q (6 x dof) when jac != null. Requires a TcpGoal.
  void GoalRows(const Eigen::VectorXd& q, double* r, Eigen::MatrixXd* jac) const;

  double Objective(const double* x) const;
  void ObjectiveGradient(const double* x, double* g) const;
  // Lower triangle (row >= col) of the Lagrangian Hessian obj_factor ∇²f + Σ λ_k ∇²c_k (collision rows
  // left out), as triplets in a fixed structure.
  int hessian_nonzeros() const { return static_cast<int>(h_rows_.size()); }
  void HessianStructure(int* rows, int* cols) const;
  void HessianValues(const double* x, double objective_factor, const double* lambda, double* values) const;

  void Constraints(const double* x, double* c) const;
  int jacobian_nonzeros() const;
  void JacobianStructure(int* rows, int* cols) const;
  void JacobianValues(const double* x, double* values) const;

 private:
  struct DiffRow {
    int joint = 0, first_cp = 0, order = 1;
    double scale = 1.0;         // residual scale, or 1 / the joint limit of this order (limit rows)
    std::array<double, 4> c{};  // coefficients of P(joint, first_cp + k), k < n (the differences' by default)
    int n = 0;
  };
  // The variable a control point's joint depends on (-1: none) and the first/second derivatives of the
  // control point's value with respect to it.
  int CpVar(int cp, int joint) const;
  double CpD1(double h, int cp, int joint) const;
  double CpD2(int cp, int joint) const;
  Eigen::VectorXd StartPoint(double h, int cp) const;                 // P0..P2 at h
  double RowValue(const Eigen::MatrixXd& P, const DiffRow& r) const;  // Σ c_k P(joint, first_cp + k)
  // Adds ∂(factor · RowValue)/∂x into g (dense, size nvar).
  void AddRowGradient(const DiffRow& r, double h, double factor, double* g) const;
  double RowSecondH(const DiffRow& r) const;  // ∂²RowValue / ∂h² (kVariableDuration)
  double LimitRowValue(const Eigen::MatrixXd& P, double h, const DiffRow& r) const;
  // Σ λ_k ∇² (goal row k) wrt g (dof x dof, symmetric).
  Eigen::MatrixXd GoalHessian(const Eigen::VectorXd& q, const double* lambda) const;
  double PairDistance(const ActivePair& p, Eigen::VectorXd* grad_q) const;
  std::vector<int> SegmentVars(int segment) const;

  const SphereChecker& checker_;
  int dof_, segments_, nvar_;
  int goal_var_ = -1, h_var_ = -1;
  bool moving_ = false;
  double h_nominal_ = 0.1;
  double duration_weight_ = 0.0;
  Eigen::VectorXd q0_, v0_, a0_, goal_;
  const robot::RobotModel* model_ = nullptr;
  bool tcp_ = false;
  TcpGoal tcp_goal_;
  struct RobotDataHolder;
  std::unique_ptr<RobotDataHolder> data_;
  std::vector<DiffRow> objective_rows_, limit_rows_;
  std::vector<std::vector<int>> fixed_vars_;  // variables of each goal / limit row
  std::vector<std::vector<int>> pair_vars_;   // variables of each active pair row
  std::vector<int> h_rows_, h_cols_;
  Eigen::MatrixXi h_slot_;  // dense (row, col) -> index into the Hessian triplets, -1 outside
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
  // kVariableDuration (moving start): weight of the duration term h / h_nominal against the smoothness sum
  // (> 0; larger = faster, less smooth motions).
  double duration_weight = 10.0;
  // TcpGoal: the reached TCP must be within these of the goal (m; rad, orientation or tool axis), after a
  // few Gauss–Newton steps on the goal configuration alone that polish Ipopt's solution (> 0).
  double goal_position_tolerance = 1e-5;
  double goal_angle_tolerance = 1e-5;
  bool IsValid(std::string* why) const;
};

struct OptimiserOutcome {
  bool success = false;
  std::string message;
  int iterations = 0;  // Ipopt iterations over all rounds
  int rounds = 0;
  int constraints = 0;  // active pairs in the last round
  // Time-scaled to the limits (kUniformScaling), or at the optimised segment duration (kVariableDuration).
  std::shared_ptr<BSplineTrajectory> trajectory;
  TimingMode timing = TimingMode::kUniformScaling;
  Eigen::VectorXd goal;  // the goal configuration reached (with a TcpGoal: the optimised one)
  // With a TcpGoal: the reached TCP's position error (m) and orientation / tool-axis angle error (rad).
  double goal_position_error = 0.0;
  double goal_angle_error = 0.0;
  double limit_ratio = 0.0;  // kVariableDuration: LimitRatio of the solution (<= 1 + 1e-6)
};

// Fits the initial control points to a seed polyline (uniform in arc length), solves, rebuilds the active set
// from the solution's samples and re-solves up to max_rounds times until every sample of the curve is
// collision-free (distance > 0 for every pair, checked at 4x the constraint sampling). Returns the
// time-scaled trajectory; deadline bounds the wall-clock time, options.cpu_time_limit_s the thread's CPU
// time. Rest to rest from seed.front() to seed.back(). Throws std::invalid_argument for invalid options or a
// seed of < 2 waypoints.
OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    std::chrono::steady_clock::time_point deadline);
// The same, stopped by `termination` (deadline or the caller's cancellation, polled at every Ipopt
// iteration).
OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserOptions& options,
                                    const Termination& termination);

// A moving start and/or a Cartesian goal (OptimiseTrajectory with more than rest-to-rest joint goals).
struct OptimiserRequest {
  // Velocity and acceleration at seed.front() (dof finite entries each, or empty = zero). When either is
  // not zero the timing is kVariableDuration (see the file comment) and the trajectory starts exactly at
  // (seed.front(), start_velocity, start_acceleration).
  Eigen::VectorXd start_velocity, start_acceleration;
  // kVariableDuration also from rest (otherwise chosen only for a moving start).
  bool variable_duration = false;
  // A TCP pose goal: the goal configuration becomes a variable, initialised at seed.back() (e.g. an IK
  // solution near the seed), constrained to reach the pose. Needs model (the checker's model, same dof).
  std::optional<TcpGoal> tcp_goal;
  const robot::RobotModel* model = nullptr;
};

// Throws std::invalid_argument (message starts "OptimiseTrajectory: ") for wrong sizes, non-finite values, a
// TcpGoal without a model or with a rotation that is not orthonormal, as well as what the overload above
// throws for. A start outside the velocity or acceleration limits is a failed outcome with a message that
// names the joint. Success also requires, with kVariableDuration, LimitRatio <= 1 + 1e-9 and, with a
// TcpGoal, the goal tolerances.
OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserRequest& request,
                                    const OptimiserOptions& options,
                                    std::chrono::steady_clock::time_point deadline);
OptimiserOutcome OptimiseTrajectory(const SphereChecker& checker, const KinematicLimits& limits,
                                    const Eigen::VectorXd& qmin, const Eigen::VectorXd& qmax,
                                    const std::vector<Eigen::VectorXd>& seed, const OptimiserRequest& request,
                                    const OptimiserOptions& options, const Termination& termination);

}  // namespace hcm::planning
