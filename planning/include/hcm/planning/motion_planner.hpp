// MotionPlanner: joint-space motion planning from a start configuration at rest to a goal configuration at
// rest, in a CollisionWorld, on the sphere model of a robot.
//
// Methods:
//  * kOmplRrtConnect (the baseline): OMPL RRTConnect on the SphereChecker, OMPL's PathSimplifier, then the
//    PolylineTrajectory parameterisation (jerk-limited, rest at every waypoint).
//  * kHcm: a straight-line seed when it is collision-free (timed by the jerk-limited double-S, time-optimal
//    for a rest-to-rest line), otherwise RRTConnect + PathSimplifier + random shortcuts in the time metric
//    (sum of max_i |dq_i| / v_i). A seed of > 2 waypoints is timed by TimeOptimalTrajectory (corners blended,
//    a colliding blend made smaller on its own, TOPP-RA, no stop at the waypoints; method
//    "...+blended-topp"); when that is not available the trajectory optimiser (optimiser.hpp: a smooth C²
//    cubic B-spline within the limits with clearance constraints; OptimiserPolicy says when it runs); if
//    both fail, the seed's polyline (PlanOutcome::fallback), and when even that fails validation, a new
//    seed (up to 3 in all, within the time limit). Every kHcm timing uses the jerk limits times
//    PlannerConfig::jerk_fraction.
// Every returned trajectory has passed ValidateTrajectory at 1 kHz against a checker with
// PlannerConfig::validation_margin; otherwise the status is kValidationFailed. With
// PlannerConfig::exact_validation (default on) it then also passes ExactValidator (exact_validator.hpp: FCL,
// the robot's collision primitives and the world's primitives and meshes, every 1 kHz sample, robot–world
// distance >= the enforced clearance_margin; self pairs are left to the sphere validation, whose spheres
// contain the exact shapes: ExactValidationOptions::AfterSphereValidation); otherwise kExactValidationFailed.
//
// Clearance: every returned trajectory keeps a robot–world clearance of at least validation_margin
// (default 5 mm) at every 1 kHz sample, and self pairs stay apart (distance >= 0). A query whose start or
// goal is itself nearer to an obstacle than planning_margin cannot keep it: for that query the search margin
// is reduced to the endpoints' own clearance c (less 50 µm, more than the checker's single-precision slack)
// and the validated margin to min(validation_margin, c - b), buffer b = min(planning_margin -
// validation_margin, c / 2, max(0.5 mm, c - validation_margin)): the full validation margin holds down to
// c = validation_margin + 0.5 mm and the search stays above it. PlanOutcome::clearance_margin says what was
// enforced. Start and goal are "in collision" only when they penetrate (clearance < 0), not when they are
// within a margin.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "hcm/planning/collision_world.hpp"
#include "hcm/planning/exact_validator.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/termination.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning {

enum class PlanStatus {
  kSuccess,
  kInvalidRequest,        // wrong sizes, non-finite values
  kStartOutOfLimits,      // start outside the joint position limits
  kGoalOutOfLimits,       // goal outside the joint position limits (unreachable for this robot)
  kStartInCollision,      // start state collides (world or self)
  kGoalInCollision,       // goal state collides (world or self)
  kNoSolutionWithinTime,  // no collision-free path found before the time limit
  kValidationFailed,      // a trajectory was found but failed dense validation
  // the sphere model's dense validation passed but the exact-geometry (FCL) validation rejected it
  kExactValidationFailed,
  kCancelled,  // the caller's cancellation (Termination) stopped the planning; no trajectory
};
const char* ToString(PlanStatus status);

enum class PlanMethod { kOmplRrtConnect, kHcm };
const char* ToString(PlanMethod method);

struct StageTiming {
  std::string stage;  // "check", "seed", "simplify", "optimise", "parameterise", "validate"
  double seconds = 0.0;
};

struct PlanOutcome {
  PlanStatus status = PlanStatus::kInvalidRequest;
  std::string message;
  std::string method;     // what actually produced the trajectory, e.g. "straight-line+optimiser"
  bool fallback = false;  // kHcm only: neither blended timing nor optimiser: the polyline seed was returned
  std::vector<StageTiming> timings;
  double total_seconds = 0.0;
  int iterations = 0;                 // optimiser iterations (kHcm), 0 otherwise
  int rrt_attempts = 0;               // RRTConnect attempts (restarts + 1), 0 if not run
  double min_clearance = 0.0;         // m, over the validation samples (when computed), else NaN
  double max_jerk = 0.0;              // rad/s³, over the validation samples
  double clearance_margin = 0.0;      // m, robot–world clearance the validation enforced for this query
  std::vector<Eigen::VectorXd> path;  // the geometric seed/path (waypoints)
  std::shared_ptr<const Trajectory> trajectory;  // set on success
  // m, the exact (FCL) minimum robot–world distance over the trajectory, capped at 5 cm; robot shapes the
  // sphere validation certified count as clearance_margin, a lower bound (ExactValidationOptions::
  // sphere_validated_margin) (PlannerConfig::exact_validation; NaN when it did not run)
  double exact_min_clearance = 0.0;
  bool ok() const { return status == PlanStatus::kSuccess; }
};

struct PlannerConfig {
  // Margins are robot–world clearances (sphere inflation against obstacles); each is reduced per query to the
  // start's and goal's own clearance when they are nearer (see above).
  // m, while searching (RRTConnect, shortcuts, blends) and in the optimiser's dense checks (>= 0). 6 mm costs
  // half the RRTConnect time of 8 mm in MotionBenchMaker's cage family and keeps the 5 mm validated
  // clearance (a polyline that then fails validation gets a new seed, see above).
  double planning_margin = 0.006;
  double validation_margin = 0.005;  // m, guaranteed by the dense validation (>= 0, <= planning_margin)
  double edge_resolution = 0.02;     // rad, max joint step between checked states on an edge (> 0)
  // rad, kHcm's RRTConnect range (0 = OMPL's default, 0.2 x the joint-space extent: 2.6 rad for the Panda).
  // 0.7 rad on 15 problems per Panda MotionBenchMaker family: success 100 % (default 96.7 %), CPU p50 / p95
  // 16.7 / 69.4 ms (default 18.1 / 188.6), cage 30.9 / 89.5 ms (default 107.8 / 350.7); 1.0 and 1.5 were
  // slower (p95 113 / 128 ms), 0.5 slower on cage.
  // The kOmplRrtConnect baseline always runs with OMPL's default range.
  double rrt_range = 0.7;
  // s of thread CPU time: RRTConnect restarts with fresh trees after this budget, doubling it each attempt
  // (cuts the heavy tail of its run time); 0 = one attempt until the deadline. Both methods use it.
  double rrt_restart_s = 0.05;
  double simplify_fraction = 0.25;     // share of the remaining time the simplifier may use (0, 1]
  unsigned int seed = 1;               // OMPL's RNG seed (set once per process, at the first planner)
  bool compute_min_clearance = false;  // exact clearance over the validation samples (slow; reported)
  // Trajectory optimiser (kHcm).
  int optimiser_segments = 0;       // B-spline segments; 0 = chosen from the seed's length
  double optimiser_margin = 0.012;  // m, robot–world clearance the optimiser's constraints ask for at
                                    // its samples (>= planning_margin; relaxed near start and goal)
  // m, lower bound on self-pair distances in the optimiser (>= 0), capped per pair by the pair's distance at
  // start and goal (some sphere models keep neighbouring links a few mm apart in every configuration).
  double optimiser_self_margin = 0.003;
  double optimiser_activation = 0.015;  // m, pairs nearer than margin + this enter the active set
  int optimiser_max_iterations = 40;    // Ipopt iterations per round
  // s of thread CPU time the optimiser may use within the call (CPU rather than wall-clock, so that a loaded
  // machine does not change which method wins; the call's wall-clock limit still applies).
  double optimiser_cpu_time_limit_s = 0.1;
  int optimiser_samples_per_segment = 6;  // collision samples per B-spline segment
  // kHcm, seeds with > 2 waypoints: the seed polyline timed by TimeOptimalTrajectory (corners blended within
  // this joint-space deviation, rad; a blend that collides under the search checker at edge_resolution is
  // made smaller on its own — two collinear waypoints inserted on its legs, its half-length quartered — up
  // to 4 times, the other corners keep theirs; 0 = never) ...
  double blend_deviation = 0.2;
  // ... replaces the optimiser's trajectory when it is shorter in time (else only the failed optimiser's
  // polyline fallback is blended).
  bool blend_when_faster = true;
  // kHcm: when the Ipopt optimiser runs. kWhenBlendFails (default): only when the blended timing of the seed
  // is not available (its blended path collides down to the smallest deviation, it is not faster than the
  // polyline, or it fails validation) — the blended timing is faster than the optimiser's uniformly scaled
  // curve in almost every case and takes a few ms, the optimiser up to optimiser_cpu_time_limit_s;
  // kAlways: on every seed (the blended timing replaces it when faster, see blend_when_faster); kNever.
  enum class OptimiserPolicy { kWhenBlendFails, kAlways, kNever };
  OptimiserPolicy optimiser_policy = OptimiserPolicy::kWhenBlendFails;
  // kHcm: every timing (double-S, blended TOPP, polyline, the optimiser's scaling) uses the jerk limits
  // times this factor, in (0, 1]; validation still checks the full limits. Below 1 the motion's jerk stays
  // well inside the limits (smoother) at the cost of max_i a_i / j_i × (1 / factor - 1) s per acceleration
  // change (2–3 ms on the MotionBenchMaker robots, 0.1 s at the UR5e's 6 rad/s² / 60 rad/s³).
  double jerk_fraction = 0.45;
  // kHcm, RRTConnect seeds: random shortcuts of the simplified path that shorten its time metric
  // sum over segments of max_i |Δq_i| / v_i (OMPL's simplifier shortens the Euclidean length), each checked
  // at edge_resolution; this many attempts (0 = none) within shortcut_cpu_s of thread CPU time.
  int shortcut_attempts = 150;
  double shortcut_cpu_s = 0.004;
  // Then partial shortcuts (one joint at a time, the others following the path) in the same metric, this
  // many attempts (0 = none) within another shortcut_cpu_s.
  int partial_shortcut_attempts = 0;
  double partial_corner_factor = 0.5;  // a waypoint it adds costs this × max_i v_i / a_i (s)
  // Validate the returned trajectory against the exact geometry with FCL as well (ExactValidator).
  bool exact_validation = true;
  // PlanFromState (kHcm, from a moving state): when the B-spline optimiser plans from the moving state itself
  // (no stop first: its first control points carry (q, qd, qdd), its duration is a variable, the limits
  // are constraints; bspline_optimiser.hpp) along the path Plan() finds from q: kWhenStopFails (default)
  // only when the stop route (overlap, stop then plan) fails, e.g. because the stop runs into a new
  // obstacle; kFirst before it (the stop route when it fails); kNever.
  enum class MovingStartOptimiser { kNever, kWhenStopFails, kFirst };
  MovingStartOptimiser moving_start_optimiser = MovingStartOptimiser::kWhenStopFails;
  // s of thread CPU time for that optimiser (> 0). Its B-spline has 8..16 segments, more when the moving
  // state leaves a short first segment (an accelerating joint near its velocity limit).
  double moving_start_cpu_time_limit_s = 3.0;
  bool IsValid(std::string* why) const;
};

// The previous solution of a motion that is being replanned (MotionPlanner::PlanFromState's warm start).
struct WarmStart {
  // The previous motion's joint-space waypoint path, from about where it was interrupted on to its goal (e.g.
  // the interrupted plan's PlanOutcome::path or SegmentPlan::path; waypoints it has passed may stay: the path
  // is joined at its point nearest to the state planned from and what lies before is dropped). >= 2
  // waypoints, each with dof() finite values; when the last one is not the goal the goal is appended.
  std::vector<Eigen::VectorXd> path;
  // From a moving state: overlap the stop with the new motion (OverlapTrajectory: the new motion starts
  // while the stop still brakes) when that passes the limits and the validation, instead of stopping first.
  bool overlap = true;
};

class MotionPlanner {
 public:
  // Throws std::invalid_argument for invalid config/limits or a model without spheres.
  MotionPlanner(const robot::RobotModel& model, const std::vector<robot::LinkPair>& disabled_pairs,
                const KinematicLimits& limits, const PlannerConfig& config = {});
  ~MotionPlanner();
  MotionPlanner(const MotionPlanner&) = delete;
  MotionPlanner& operator=(const MotionPlanner&) = delete;

  void SetWorld(const CollisionWorld& world);
  const SphereChecker& checker() const;  // the planning checker (planning_margin)
  const SphereChecker& validation_checker() const;
  const ExactValidator* exact_validator() const;  // null without PlannerConfig::exact_validation
  const KinematicLimits& limits() const;
  const PlannerConfig& config() const;

  // Plans within `termination`: its deadline (no solution by then: kNoSolutionWithinTime) and the caller's
  // cancellation, polled in every loop that can run long (sampling, simplifier, shortcuts, optimiser
  // iterations, validations): once it says stop the call returns kCancelled within about one iteration
  // (a few ms). A Termination without a deadline is a caller mistake (kInvalidRequest).
  PlanOutcome Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, PlanMethod method,
                   const Termination& termination);
  // Plan() within time_limit_s of wall-clock time (> 0), without cancellation.
  PlanOutcome Plan(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, PlanMethod method,
                   double time_limit_s);

  // Replanning from a moving state (q, qd, qdd; e.g. mid-trajectory, when the world changed): the fastest
  // jerk-limited stop of every joint (JerkLimitedStop, with the planner's timing limits), validated at 1 kHz
  // like every trajectory, then Plan() from where it comes to rest; the trajectory is the two in sequence
  // and starts exactly at (q, qd, qdd) (continuous in q, qd, qdd with the interrupted motion). The stop is
  // timed as stage "stop" (and its check "validate_stop"); time_limit_s covers both. Status as Plan(), with
  // kStartInCollision (message "the stop from the moving state ...") when the stopping motion itself
  // collides or leaves the limits, and kInvalidRequest for sizes or non-finite values.
  //
  // With a warm start (kHcm; kOmplRrtConnect, the baseline, ignores it):
  //  * Seed: when the straight line to the goal is not free, the previous path (WarmStart::path) joined at
  //    its point nearest to the rest point (or at the first point after it that no joint moving now has to
  //    turn back to, when the straight connection there is free) is checked edge by edge at edge_resolution
  //    in the present world; when every edge passes it is the seed, its first two edges (to and past the
  //    join) shortcut (method "warm-kept(N edges)..."); else
  //    each run of blocked edges is replaced, from the waypoint before it to the one after it, by a straight
  //    line when that is free, else by RRTConnect + simplifier between those two (half the remaining time
  //    each), then time-metric shortcuts inside each bridge (the first one together with the way to it from
  //    the rest point; method "warm-repaired(edges ...)..."): every waypoint after the first blocked run,
  //    outside the later runs, is the previous path's, unchanged. When a bridge cannot be found,
  //    the cold seed (RRTConnect from the rest point) follows within the time left. The seed is then timed
  //    and validated exactly as in Plan().
  //  * From a moving state with WarmStart::overlap: first a gentler stop (half the acceleration limits)
  //    whose new motion starts at an offset into it (OverlapTrajectory; offsets on the 1 ms grid in 1/16ths
  //    of the stop, the smallest whose overlap keeps the velocity, acceleration and jerk limits and passes
  //    the 1 kHz sphere validation and the exact validation), method "overlap+..." and stage "overlap"; when
  //    no offset passes, the fastest stop as without a warm start (seeded with the first attempt's repaired
  //    path), overlapped when an offset passes, else played before the motion ("stop+..."). Either way the
  //    trajectory starts exactly at (q, qd, qdd), continuous in q, qd, qdd.
  //  * From rest (qd = qdd = 0): no stop; the trajectory is the warm-seeded motion from q.
  // Moving start optimiser (PlannerConfig::moving_start_optimiser, kHcm, qd or qdd not zero): the path that
  // Plan() finds from q (as if at rest; warm-seeded when given) seeds the B-spline optimiser from (q, qd,
  // qdd), whose trajectory is validated like every other (1 kHz, exact); method "moving-start-optimiser",
  // stages "optimise_moving", "validate", "exact_validate" after the seed's; the message starts "the stop
  // route failed (<why>); " when it ran after the stop route (kWhenStopFails; not when the goal is in
  // collision or out of limits). When it fails after the stop route failed, the stop route's outcome is
  // returned with "; moving-start optimiser: <why>" appended to its message; with kFirst the stop route's
  // outcome then has a message that starts "the moving-start optimiser failed (<why>); ".
  // A warm start whose path has < 2 waypoints, a waypoint of another size or a non-finite value gives
  // kInvalidRequest with a message that starts "warm start: " and names the waypoint.
  PlanOutcome PlanFromState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                            const Eigen::VectorXd& goal, PlanMethod method, double time_limit_s,
                            const WarmStart* warm_start = nullptr);
  // The same within `termination` (deadline and cancellation, as Plan()).
  PlanOutcome PlanFromState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd,
                            const Eigen::VectorXd& goal, PlanMethod method, const Termination& termination,
                            const WarmStart* warm_start = nullptr);

 private:
  // Plan() with an optional previous path to repair as the seed (PlanFromState's warm start), joined where
  // no joint moving along `heading` (optional: the velocity of the interrupted motion) turns back.
  PlanOutcome PlanSeeded(const Eigen::VectorXd& start, const Eigen::VectorXd& goal, PlanMethod method,
                         const Termination& termination, const std::vector<Eigen::VectorXd>* warm_path,
                         const Eigen::VectorXd* heading);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::planning
