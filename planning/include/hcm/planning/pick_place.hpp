// Pick-and-place segment plans: one call that turns a grasp pose and a release pose of the TCP into the six
// motions of a pick and place, all at rest at their ends, for the robot's own IK branches:
//
//   "to_pregrasp"  free space (MotionPlanner) from the start to the pre-grasp pose;
//   "approach"     straight TCP line from the pre-grasp pose down the grasp's approach axis (TCP +z) by
//                  approach_distance to the grasp pose;            → the caller grips here
//   "lift"         straight TCP line up along the base frame's +z by lift_height;
//   "transfer"     free space from the lifted pose to the pre-place pose (place_distance back along the
//                  release pose's TCP −z, i.e. above it);
//   "place"        straight TCP line from the pre-place pose to the release pose;  → the caller releases here
//   "retreat"      straight TCP line back up by the same distance.
//
// Frames: every pose is X_base_tcp (TCP in the robot base frame); joint vectors have model.dof() entries.
// Straight lines are followed in joint space when the joint-space line keeps the TCP within
// max_line_deviation of the Cartesian line (checked at 1 mm steps), else through dense IK waypoints (resting
// at each, slower but exact). Line segments are checked against `line_checker` (the static cell: they go
// into the bin, where the detector's grasp check has already cleared the tool's volume of scene points);
// free-space segments against the MotionPlanner's world (the static cell plus everything sensed).
// IK branches: every branch of the pre-grasp pose, nearest to the start first, and every branch of the
// pre-place pose, nearest to the lifted configuration first; the first combination whose segments all
// plan wins.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/planning/trajectory.hpp"
#include "hcm/robot/ik.hpp"

namespace hcm::planning {

// Every IK solution of a TCP pose within the joint limits, nearest (joint space) to a reference first:
// closed form when the model has UR or SCARA parameters, else damped least squares from several seeds.
class TcpIk {
 public:
  explicit TcpIk(const robot::RobotModel& model);
  ~TcpIk();
  std::vector<Eigen::VectorXd> Solve(const Eigen::Isometry3d& X_base_tcp, const Eigen::VectorXd& q_reference);
  // The solution nearest to q_near, or nullopt (used to continue a branch along a line).
  std::optional<Eigen::VectorXd> SolveNear(const Eigen::Isometry3d& X_base_tcp,
                                           const Eigen::VectorXd& q_near);
  const char* method() const;  // "ur-analytic", "scara-analytic" or "numeric"
  const robot::RobotModel& model() const;
  // Why the last Solve() found nothing, in words that say the pose is outside what the arm can do (e.g.
  // "outside what the arm can reach: target outside the SCARA's reach"); empty after a Solve() that found
  // a solution.
  const std::string& last_failure() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The TCP z axis (base frame) that an arm whose tool turns about the vertical only always has: a 4-axis SCARA
// (analytic_ik type "scara"). nullopt for arms that reach tilted tool axes (6- and 7-axis arms).
std::optional<Eigen::Vector3d> FixedToolAxis(const robot::RobotModel& model);

// X with its z axis turned onto `axis` (unit, same frame) by the smallest rotation, its origin kept: the yaw
// about the axis is kept. nullopt when X's z axis is more than `tolerance` (rad) from `axis`. *tilt
// (optional) is that angle, rad.
std::optional<Eigen::Isometry3d> AlignToolAxis(const Eigen::Isometry3d& X, const Eigen::Vector3d& axis,
                                               double tolerance, double* tilt = nullptr);

// The worst pair of configuration q in words: "link 'wrist_3_link' 4 mm into obstacle 'bin/wall_x+'" or
// "link 'a' 1 mm into link 'b'"; empty when the checker has no pair.
std::string DescribeCollision(const SphereChecker& checker, const robot::RobotModel& model,
                              const Eigen::VectorXd& q);

enum class PickPlaceStatus {
  kSuccess,           // every segment planned
  kInvalidRequest,    // sizes, non-finite poses, non-positive distances (message says which)
  kGraspUnreachable,  // no IK branch reaches the pre-grasp or grasp pose (within limits, collision-free)
  kApproachBlocked,   // the grasp is reachable but no approach/lift line is collision-free on any branch
  kPlaceUnreachable,  // no IK branch reaches the pre-place or release pose
  kTransferFailed,    // the free-space motions failed for every branch combination (last planner message)
  kTimeLimit,         // the time limit ran out before a combination succeeded
  kCancelled,         // the caller's cancellation (Termination) stopped the planning
};
const char* ToString(PickPlaceStatus status);

struct PickPlaceRequest {
  Eigen::VectorXd q_start;                                           // at rest
  Eigen::Isometry3d X_base_grasp = Eigen::Isometry3d::Identity();    // TCP at the grasp
  Eigen::Isometry3d X_base_release = Eigen::Isometry3d::Identity();  // TCP where the part is let go
  double approach_distance = 0.08;                                   // m (> 0), along TCP −z from the grasp
  double lift_height = 0.12;                                         // m (> 0), along base +z from the grasp
  double place_distance = 0.08;  // m (> 0), along TCP −z from the release (pre-place and retreat)
  bool IsValid(int dof, std::string* why) const;
};

struct PickPlaceOptions {
  double max_line_deviation = 0.002;  // m: joint-space line accepted when the TCP stays this close
  double line_step = 0.01;            // m between dense IK waypoints (when the joint line deviates)
  double max_joint_jump = 0.25;       // rad between consecutive line waypoints (a branch switch otherwise)
  PlanMethod method = PlanMethod::kHcm;
  // rad: the largest angle between the TCP z axis (the cup axis) and world down while the part is carried
  // (a vacuum cup loses its part when tilted too far); a transfer that exceeds it is planned again (up to
  // carry_attempts times in all), then fails. The base frame's z is taken as up.
  double max_carry_tilt = 1.4;
  int carry_attempts = 4;
  // "to_pregrasp" when its straight joint line is blocked: seeded with the path up to the pick branch's lift
  // configuration and down to the pre-grasp (out of the container and back in; MotionPlanner::PlanFromState
  // from rest with that WarmStart: edges re-checked, blocked ones bridged, method "via lift: warm-..."),
  // instead of a cold RRTConnect: on the bin suite (hcm-bench-planning --suite bin) about a fifth less CPU
  // per pick-place call and a shorter to_pregrasp motion than the cold search.
  bool seed_through_lift = true;
  bool IsValid(std::string* why) const;
};

// What a segment is in a pick: its role decides whether it is a straight TCP line, whether the arm must
// settle at its end and what the gripper does then (SegmentTraits).
enum class SegmentKind {
  kFreeMotion,  // a free-space motion outside a pick's six (PlanFree, PlanCarry; e.g. "to_observe")
  kLine,        // a straight TCP line outside a pick's six (PlanLine)
  kToPregrasp,
  kApproach,
  kLift,
  kTransfer,
  kPlace,
  kRetreat,
};
enum class GripperAction { kNone, kGrip, kRelease };
struct SegmentTraits {
  bool line = false;     // a straight TCP line (replanned as one), else a free-space motion
  bool settles = false;  // the arm comes to rest within the settle tolerances at its end
  GripperAction after = GripperAction::kNone;  // what the gripper does at its end
  bool carries = false;                        // the part is held all along (lift, transfer)
};
SegmentTraits TraitsOf(SegmentKind kind);
const char* ToString(SegmentKind kind);  // "to_pregrasp", ..., "free", "line"

struct SegmentPlan {
  std::string name;  // see the header comment
  SegmentKind kind = SegmentKind::kFreeMotion;
  std::shared_ptr<const Trajectory> trajectory;
  Eigen::VectorXd q_start, q_end;
  std::string method;  // "joint-line", "ik-waypoints" or the MotionPlanner's method
  double planning_seconds = 0.0;
  // Free-space segments planned as one MotionPlanner motion: its waypoint path (PlanOutcome::path), e.g. the
  // warm start when this segment is replanned (WarmStart::path); empty otherwise.
  std::vector<Eigen::VectorXd> path;
  // Free-space segments: the MotionPlanner's stage timings (PlanOutcome::timings); empty for lines.
  std::vector<StageTiming> timings;
  // A blended segment (BlendSegments, segment_blend.hpp): the segments it is made of, unblended, in order,
  // and the time (s, along `trajectory`) at which each of them has ended; empty for a plain segment.
  std::vector<SegmentPlan> pieces;
  std::vector<double> piece_end_s;
};

struct PickPlacePlan {
  PickPlaceStatus status = PickPlaceStatus::kInvalidRequest;
  std::string message;
  std::vector<SegmentPlan> segments;  // all six on success, in execution order
  double total_seconds = 0.0;         // wall time of the call
  int branch_combinations_tried = 0;
  bool ok() const { return status == PickPlaceStatus::kSuccess; }
  const SegmentPlan* Find(SegmentKind kind) const;
  const SegmentPlan* Find(const std::string& name) const;  // by SegmentPlan::name
};

class PickPlacePlanner {
 public:
  // References must outlive the planner. Throws std::invalid_argument for invalid options.
  PickPlacePlanner(MotionPlanner& free_space, const SphereChecker& line_checker, TcpIk& ik,
                   PickPlaceOptions options = {});

  PickPlacePlan Plan(const PickPlaceRequest& request, double time_limit_s);
  // Plan() within `termination`: its deadline (kTimeLimit) and the caller's cancellation, passed on to every
  // motion planned (kCancelled within a few ms of the cancellation).
  PickPlacePlan Plan(const PickPlaceRequest& request, const Termination& termination);

  // One straight TCP line from the configuration q_from (at X_from) to X_to, same branch; nullopt with
  // *why when it leaves the branch, the limits or collides.
  std::optional<SegmentPlan> PlanLine(const std::string& name, const Eigen::VectorXd& q_from,
                                      const Eigen::Isometry3d& X_from, const Eigen::Isometry3d& X_to,
                                      std::string* why);
  // A free-space motion (MotionPlanner) as a segment; nullopt with *why on failure. With `warm` (the
  // previous solution when a segment is replanned, e.g. from where an obstacle stopped it): planned by
  // MotionPlanner::PlanFromState from rest at q_from with that warm start (its contract), else by Plan().
  std::optional<SegmentPlan> PlanFree(const std::string& name, const Eigen::VectorXd& q_from,
                                      const Eigen::VectorXd& q_to, double time_limit_s, std::string* why,
                                      const WarmStart* warm = nullptr);
  // The same within `termination` (deadline and cancellation; *why starts "<name>: cancelled" when it
  // was cancelled).
  std::optional<SegmentPlan> PlanFree(const std::string& name, const Eigen::VectorXd& q_from,
                                      const Eigen::VectorXd& q_to, const Termination& termination,
                                      std::string* why, const WarmStart* warm = nullptr);
  // A free-space motion that carries a part: as PlanFree, planned again (up to carry_attempts in all, within
  // time_limit_s) while the tool tilts more than max_carry_tilt from down; nullopt with *why otherwise.
  // `warm` seeds the first attempt (as in PlanFree); the up-across-down retries plan cold (their path is
  // empty).
  std::optional<SegmentPlan> PlanCarry(const std::string& name, const Eigen::VectorXd& q_from,
                                       const Eigen::VectorXd& q_to, double time_limit_s, std::string* why,
                                       const WarmStart* warm = nullptr);
  // The same within `termination` (deadline and cancellation, as PlanFree).
  std::optional<SegmentPlan> PlanCarry(const std::string& name, const Eigen::VectorXd& q_from,
                                       const Eigen::VectorXd& q_to, const Termination& termination,
                                       std::string* why, const WarmStart* warm = nullptr);
  // The largest angle (rad, sampled every 10 ms) between the TCP z axis and base −z along a trajectory.
  double MaxToolTilt(const Trajectory& trajectory) const;
  // The planner for motions that carry the part (the transfer, and PlanCarry): one on the robot model with
  // the held part's spheres at the TCP (robot::RobotModel::WithLinkSpheres), with the same world; null (the
  // default) plans carries as free motions of the bare robot. It must outlive its use here.
  void SetCarryPlanner(MotionPlanner* carrying) { carrying_ = carrying; }

 private:
  std::optional<SegmentPlan> PlanFreeWith(MotionPlanner& planner, const std::string& name,
                                          const Eigen::VectorXd& q_from, const Eigen::VectorXd& q_to,
                                          const Termination& termination, std::string* why,
                                          const WarmStart* warm = nullptr);

  MotionPlanner& carry_space() { return carrying_ ? *carrying_ : free_space_; }

  MotionPlanner& free_space_;
  MotionPlanner* carrying_ = nullptr;
  const SphereChecker& line_checker_;
  TcpIk& ik_;
  PickPlaceOptions options_;
};

}  // namespace hcm::planning
