// Pick planning (internal to manipulation/): the steps of spec §2.3 between the detections and the motion —
// the work detection's results as grasp candidates in the world frame, the destination, and the pick-and-
// place plan of the first candidate that plans (PickPlaceRunner's header gives the rules).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cell_world.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/manipulation/pick_place_runner.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/pick_place.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {

// A candidate from the work detection, in the world frame.
struct Candidate {
  int index = 0;                                            // of the detection in the result list
  Eigen::Isometry3d X_W_M = Eigen::Isometry3d::Identity();  // the workpiece
  Eigen::Isometry3d X_MG = Eigen::Isometry3d::Identity();   // the TCP at the grasp, in the workpiece frame
  double graspability = 0.0;
  bool synthesised = false;  // the grasp is the function's own (the detection gave none)
};

// The angle between the TCP's approach (its z axis) and straight down, deg.
double TiltDeg(const Eigen::Isometry3d& X_W_G);

struct CandidateList {
  std::vector<Candidate> candidates;  // best graspability first
  std::vector<std::string> rejected;  // why each unusable result was left out ("result 2 has ...")
};

// The detections of `type` as candidates: a detection's grasp pose, else (a list without any grasp pose,
// DetectionGrasps::kOptional) up to grasps_per_detection of the cell's own grasps for `gripper`, within
// max_grasp_tilt_deg of straight down, least tilted first.
CandidateList CandidatesFrom(const hi::WorkpieceRecognitionResultList& found, hi::WorkpieceTypeId type,
                             const FunctionCell& cell, hi::GripperKind gripper,
                             const PickPlaceConfig& config);

// The work-detection failure for a list without a usable candidate: nothing of the type there, or parts
// there and none graspable (with each result's reason and the detection's own message).
std::string NoCandidateMessage(const hi::WorkpieceRecognitionResultList& found,
                               const std::string& detection_message, hi::WorkpieceTypeId type,
                               const std::vector<std::string>& rejected);

// Where the part goes: the discharge detection's pose when it gave a usable one, else the command's
// discharge pose; `notes` says what went wrong on the way without failing.
struct Destination {
  std::optional<Eigen::Isometry3d> X_W_place;  // the workpiece's origin, world frame
  std::string source;                          // CommandRecord::destination
  std::vector<hi::ErrorInfo> notes;
  std::vector<hi::ErrorInfo> errors;  // non-empty: the command fails with these (no X_W_place)
};
// `detected` is the discharge detection's answer when it was asked (the cell has the subsystem and the
// command a candidate area).
Destination DestinationFrom(const hi::FrameRegistry& frames, const hi::WorkCommand& command,
                            const std::optional<hi::CallResult<hi::DischargePositionResult>>& detected,
                            bool has_discharge_subsystem);

// Where the part is when let go: its origin release_height above the destination (world z), in the
// destination's orientation, or of its symmetric copies the one nearest the picked orientation
// (PlaceOrientation::kAsCommanded), or in the picked orientation (kKeepPicked).
Eigen::Isometry3d ReleasePart(const PickPlaceConfig& config, const std::vector<Eigen::Isometry3d>* symmetries,
                              const Eigen::Isometry3d& X_W_place, const Candidate& candidate);

// The pick chosen for a command.
struct PickChoice {
  std::optional<planning::PickPlacePlan> plan;
  Candidate candidate;               // the one planned (valid with plan)
  std::vector<std::string> reasons;  // each candidate tried and refused, in words
  bool cancelled = false;
};

// The planners of the function (free space, carrying a part, lines, IK) and the candidate loop.
class PickPlanning {
 public:
  // `cell`, `config` and `world` must outlive the planning.
  PickPlanning(const FunctionCell& cell, const PickPlaceConfig& config,
               const planning::KinematicLimits& limits, const std::vector<robot::LinkPair>& disabled,
               CellWorld& world, hi::GripperKind gripper);

  // The world of the free-space and the carry planner (base frame).
  void SetWorld(const planning::CollisionWorld& world);
  // For a part of `type` held with the TCP at X_MG: the world's carried part and the carry planner on its
  // model (none without a box: carries plan as free motions). Its world is set by the next SetWorld.
  void PrepareCarry(hi::WorkpieceTypeId type, const Eigen::Isometry3d& X_MG);
  // The candidate's grasp as this arm can take it: for an arm with a fixed tool axis, turned onto that axis
  // (yaw kept) when within fixed_axis_tolerance; otherwise why not, in words.
  std::optional<std::string> FitToArm(Candidate& candidate) const;

  // Plans the candidates in order (at most max_candidates) from q_start against `world` (the static cell
  // and what is sensed, base frame): the first that plans. The carry planner is left prepared for it.
  PickChoice Plan(const std::vector<Candidate>& candidates, hi::WorkpieceTypeId type,
                  const Eigen::Isometry3d& X_W_place, const Eigen::AlignedBox3d& work_area,
                  const Eigen::VectorXd& q_start, const planning::CollisionWorld& world,
                  const hi::CancellationToken* cancel);

  // The plan's segments as they are executed (PickPlaceConfig::blend): blended against the world of the
  // last SetWorld, the carry checked with the carry planner's model and the part's tilt limit.
  std::vector<planning::SegmentPlan> ExecutionSegments(const planning::PickPlacePlan& plan);

  planning::PickPlacePlanner& segments() { return pick_place_; }

 private:
  planning::PickPlacePlan PlanCandidate(Candidate& c, hi::WorkpieceTypeId type,
                                        const Eigen::Isometry3d& X_W_place,
                                        const Eigen::AlignedBox3d& work_area, const Eigen::VectorXd& q_start,
                                        const planning::CollisionWorld& world,
                                        const hi::CancellationToken* cancel);

  const FunctionCell& cell_;
  const PickPlaceConfig& cfg_;
  const planning::KinematicLimits& limits_;
  const std::vector<robot::LinkPair>& disabled_;
  CellWorld& world_;
  planning::MotionPlanner planner_;
  std::unique_ptr<planning::MotionPlanner> carry_planner_;  // on world_.carried().model
  planning::SphereChecker line_checker_;
  planning::TcpIk ik_;
  std::optional<Eigen::Vector3d> fixed_tool_axis_;  // base frame; set for an arm like a SCARA
  planning::PickPlacePlanner pick_place_;
  hi::GripperKind gripper_kind_;
};

}  // namespace hcm::manipulation
