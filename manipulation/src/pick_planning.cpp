#include "pick_planning.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "hcm/interface/subsystem_ids.hpp"
#include "hcm/planning/segment_blend.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {

namespace {

std::string Mm(double metres) {
  std::ostringstream s;
  s.precision(0);
  s << std::fixed << metres * 1e3 << " mm";
  return s.str();
}

std::string Result(size_t i) { return "result " + std::to_string(i); }

// Candidates for a detection without a grasp pose: the known grasps for `kind` placed by the detected pose
// X_W_M, those within max_tilt_deg of straight down, the least tilted first, at most `limit`.
std::vector<Candidate> SynthesiseGrasps(const std::vector<FunctionCell::Grasp>& known, hi::GripperKind kind,
                                        const Candidate& detection, double max_tilt_deg, int limit) {
  std::vector<std::pair<double, Candidate>> scored;
  for (const FunctionCell::Grasp& g : known) {
    if (g.kind != kind) continue;
    const double tilt = TiltDeg(detection.X_W_M * g.X_MG);
    if (tilt > max_tilt_deg) continue;
    Candidate c = detection;
    c.X_MG = g.X_MG;
    c.synthesised = true;
    scored.emplace_back(tilt, c);
  }
  std::stable_sort(scored.begin(), scored.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Candidate> out;
  for (const auto& [tilt, c] : scored) {
    if (static_cast<int>(out.size()) >= limit) break;
    out.push_back(c);
  }
  return out;
}

// The function's own grasps for a detection that gave none, or why there are none.
std::vector<Candidate> OwnGrasps(const FunctionCell& cell, hi::GripperKind gripper,
                                 const PickPlaceConfig& cfg, hi::WorkpieceTypeId type,
                                 const Candidate& detection, std::string* why) {
  const auto it = cell.workpiece_grasps.find(type);
  std::vector<Candidate> own;
  size_t known = 0;
  if (it != cell.workpiece_grasps.end()) {
    own = SynthesiseGrasps(it->second, gripper, detection, cfg.max_grasp_tilt_deg, cfg.grasps_per_detection);
    for (const FunctionCell::Grasp& g : it->second) known += g.kind == gripper;
  }
  if (own.empty())
    *why = "has no grasp pose and none of the function's " + std::to_string(known) + " grasps for type " +
           std::to_string(type) + " approaches within " +
           std::to_string(static_cast<int>(cfg.max_grasp_tilt_deg)) + " deg of straight down";
  return own;
}

}  // namespace

double TiltDeg(const Eigen::Isometry3d& X_W_G) {
  return std::acos(std::clamp(-X_W_G.linear().col(2).z(), -1.0, 1.0)) * 180.0 / M_PI;
}

CandidateList CandidatesFrom(const hi::WorkpieceRecognitionResultList& found, hi::WorkpieceTypeId type,
                             const FunctionCell& cell, hi::GripperKind gripper, const PickPlaceConfig& cfg) {
  CandidateList out;
  // A list with grasp poses comes from a detection with end-effector data: a result without one there is
  // one it judged ungraspable. Only a list without any grasp pose gets the function's own grasps.
  const bool detection_grasps =
      cfg.detection_grasps == PickPlaceConfig::DetectionGrasps::kFromDetection ||
      std::any_of(found.workpieces.begin(), found.workpieces.end(),
                  [](const hi::WorkpieceRecognitionResult& r) { return r.grasp_pose.has_value(); });
  for (size_t i = 0; i < found.workpieces.size(); ++i) {
    const hi::WorkpieceRecognitionResult& r = found.workpieces[i];
    if (r.workpiece_type_id != type) {
      out.rejected.push_back(Result(i) + " is of type " + std::to_string(r.workpiece_type_id));
      continue;
    }
    try {
      Candidate c;
      c.index = static_cast<int>(i);
      const hi::FrameId sensor = cell.frames.Resolve(r.pose.frame_id, hi::FrameKind::kSensor);
      c.X_W_M = cell.frames.WorldFromFrame(sensor) * cell.frames.ToIsometry(r.pose);
      if (r.grasp_pose) c.X_MG = cell.frames.ToIsometry(*r.grasp_pose);
      c.graspability = r.graspability.value_or(0.0);
      if (!c.X_W_M.matrix().allFinite() || !c.X_MG.matrix().allFinite()) {
        out.rejected.push_back(Result(i) + " has a non-finite pose");
      } else if (r.grasp_pose) {
        out.candidates.push_back(c);
      } else if (detection_grasps) {
        out.rejected.push_back(Result(i) + " has no grasp pose");
      } else {
        std::string why;
        const std::vector<Candidate> own = OwnGrasps(cell, gripper, cfg, r.workpiece_type_id, c, &why);
        if (own.empty()) out.rejected.push_back(Result(i) + " " + why);
        out.candidates.insert(out.candidates.end(), own.begin(), own.end());
      }
    } catch (const std::exception& e) {
      out.rejected.push_back(Result(i) + ": " + e.what());
    }
  }
  std::stable_sort(out.candidates.begin(), out.candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.graspability > b.graspability; });
  return out;
}

std::string NoCandidateMessage(const hi::WorkpieceRecognitionResultList& found,
                               const std::string& detection_message, hi::WorkpieceTypeId type,
                               const std::vector<std::string>& rejected) {
  // Two different situations for the upper application: nothing of this type is there (the bin is cleared
  // of it), or parts are there and none can be picked (someone must look); each result's reason.
  const std::string name = std::to_string(type);
  if (found.workpieces.empty())
    return "work detection found no workpiece of type " + name + " in the work area";
  std::string message = "work detection found " + std::to_string(found.workpieces.size()) +
                        " workpiece(s) of type " + name + " in the work area, none graspable (";
  for (size_t i = 0; i < rejected.size(); ++i) message += (i ? "; " : "") + rejected[i];
  message += ")";
  if (!detection_message.empty()) message += ": " + detection_message;
  return message;
}

namespace {

// The discharge detection's pose in the world frame, or the problem with it in *problem.
std::optional<Eigen::Isometry3d> DetectedPlace(const hi::FrameRegistry& frames,
                                               const hi::CallResult<hi::DischargePositionResult>& place,
                                               std::string* problem) {
  if (!place.ok()) {
    *problem = std::string("discharge detection failed (") + std::string(hi::ToString(place.status.code)) +
               "): " + place.status.message;
    return std::nullopt;
  }
  try {
    const hi::FrameId sensor = frames.Resolve(place.value->discharge_pose.frame_id, hi::FrameKind::kSensor);
    const Eigen::Isometry3d X =
        frames.WorldFromFrame(sensor) * frames.ToIsometry(place.value->discharge_pose);
    if (X.matrix().allFinite()) return X;
    *problem = "discharge detection returned a non-finite pose";
  } catch (const std::exception& e) {
    *problem = std::string("discharge detection returned an unusable pose: ") + e.what();
  }
  return std::nullopt;
}

}  // namespace

Destination DestinationFrom(const hi::FrameRegistry& frames, const hi::WorkCommand& cmd,
                            const std::optional<hi::CallResult<hi::DischargePositionResult>>& detected,
                            bool has_discharge_subsystem) {
  Destination out;
  if (detected) {
    std::string problem;
    out.X_W_place = DetectedPlace(frames, *detected, &problem);
    if (out.X_W_place)
      out.source = "discharge detection";
    else
      out.notes.push_back(hi::ErrorInfo{hi::subsystem::kDischargeDetection, problem});
  }
  if (!out.X_W_place && cmd.discharge_pose) {
    try {
      const hi::FrameId id = frames.Resolve(cmd.discharge_pose->frame_id, hi::FrameKind::kWorld);
      out.X_W_place = frames.WorldFromFrame(id) * frames.ToIsometry(*cmd.discharge_pose);
      out.source = "command discharge pose";
    } catch (const std::exception& e) {
      out.errors.push_back(hi::ErrorInfo{hi::subsystem::kUpperApplication,
                                         std::string("the command's discharge pose: ") + e.what()});
      return out;
    }
  }
  if (out.X_W_place) return out;
  // The command must carry a destination the function can use (spec: the candidate area when a discharge
  // detection exists, else the pose): without one it is the upper application's; when the detection failed
  // and the command had no pose to fall back on, the detection is named first.
  out.errors = out.notes;
  out.errors.push_back(hi::ErrorInfo{
      hi::subsystem::kUpperApplication,
      out.notes.empty()
          ? (has_discharge_subsystem ? "no destination: the command has neither a discharge pose nor a "
                                       "discharge candidate area for the discharge detection subsystem"
                                     : "no destination: the command has no discharge pose, and this cell "
                                       "has no discharge detection subsystem for a candidate area")
          : "no destination: discharge detection gave none and the command has no discharge pose"});
  return out;
}

Eigen::Isometry3d ReleasePart(const PickPlaceConfig& cfg, const std::vector<Eigen::Isometry3d>* symmetries,
                              const Eigen::Isometry3d& X_W_place, const Candidate& c) {
  Eigen::Isometry3d X_W_part = X_W_place;
  if (cfg.place_orientation == PickPlaceConfig::PlaceOrientation::kKeepPicked) {
    X_W_part.linear() = c.X_W_M.linear();
  } else if (symmetries) {
    double best = std::numeric_limits<double>::infinity();
    for (const Eigen::Isometry3d& S : *symmetries) {
      const Eigen::Isometry3d X = X_W_place * S;
      const double angle = Eigen::AngleAxisd(c.X_W_M.linear().transpose() * X.linear()).angle();
      if (angle < best - 1e-9) {
        best = angle;
        X_W_part = X;
      }
    }
  }
  X_W_part.translation() += Eigen::Vector3d(0, 0, cfg.release_height);
  return X_W_part;
}

PickPlanning::PickPlanning(const FunctionCell& cell, const PickPlaceConfig& config,
                           const planning::KinematicLimits& limits,
                           const std::vector<robot::LinkPair>& disabled, CellWorld& world,
                           hi::GripperKind gripper)
    : cell_(cell),
      cfg_(config),
      limits_(limits),
      disabled_(disabled),
      world_(world),
      planner_(*cell.model, disabled, limits, config.planner),
      line_checker_(*cell.model, disabled),
      ik_(*cell.model),
      fixed_tool_axis_(planning::FixedToolAxis(*cell.model)),
      pick_place_(planner_, line_checker_, ik_, config.pick_place),
      gripper_kind_(gripper) {
  line_checker_.SetWorld(world.static_world());
  planner_.SetWorld(world.static_world());
}

void PickPlanning::SetWorld(const planning::CollisionWorld& world) {
  planner_.SetWorld(world);
  if (carry_planner_) carry_planner_->SetWorld(world);
}

void PickPlanning::PrepareCarry(hi::WorkpieceTypeId type, const Eigen::Isometry3d& X_MG) {
  pick_place_.SetCarryPlanner(nullptr);
  carry_planner_.reset();
  world_.SetCarried({});
  const auto box = cell_.workpiece_boxes.find(type);
  if (box == cell_.workpiece_boxes.end() || box->second.isEmpty()) return;
  const auto mass = cell_.workpiece_masses.find(type);
  world_.SetCarried(CarriedPartFor(*cell_.model, box->second,
                                   mass == cell_.workpiece_masses.end() ? 0.0 : mass->second, X_MG));
  carry_planner_ =
      std::make_unique<planning::MotionPlanner>(*world_.carried().model, disabled_, limits_, cfg_.planner);
  pick_place_.SetCarryPlanner(carry_planner_.get());
}

std::optional<std::string> PickPlanning::FitToArm(Candidate& c) const {
  if (!fixed_tool_axis_) return std::nullopt;
  const Eigen::Isometry3d X_base_W = cell_.X_W_base.inverse();
  double tilt = 0.0;
  const std::optional<Eigen::Isometry3d> aligned = planning::AlignToolAxis(
      X_base_W * c.X_W_M * c.X_MG, *fixed_tool_axis_, cfg_.fixed_axis_tolerance, &tilt);
  if (!aligned) {
    std::ostringstream os;
    os.precision(0);
    os << std::fixed << "its grasp's tool axis is " << tilt * 180.0 / M_PI
       << " deg from vertical, outside what this arm can do (it turns its tool about the vertical only; "
          "tolerance "
       << cfg_.fixed_axis_tolerance * 180.0 / M_PI << " deg)";
    return os.str();
  }
  c.X_MG = c.X_W_M.inverse() * cell_.X_W_base * *aligned;
  return std::nullopt;
}

namespace {

bool TryAnother(planning::PickPlaceStatus s) {
  return s == planning::PickPlaceStatus::kGraspUnreachable ||
         s == planning::PickPlaceStatus::kApproachBlocked;
}

}  // namespace

// One candidate: a vacuum cup is round, so the grasp turned about the cup axis holds the part as well, and
// the wrist may clear a wall one way and not another (quarter turns, while the approach is blocked or
// unreachable); a steep grasp next to a wall may need a shorter straight approach (100 %, 60 %, 35 %).
planning::PickPlacePlan PickPlanning::PlanCandidate(Candidate& c, hi::WorkpieceTypeId type,
                                                    const Eigen::Isometry3d& X_W_place,
                                                    const Eigen::AlignedBox3d& area,
                                                    const Eigen::VectorXd& q_start,
                                                    const planning::CollisionWorld& world,
                                                    const hi::CancellationToken* cancel) {
  const Eigen::Isometry3d X_base_W = cell_.X_W_base.inverse();
  const auto symmetries = cell_.workpiece_symmetries.find(type);
  const std::vector<Eigen::Isometry3d>* symmetric =
      symmetries == cell_.workpiece_symmetries.end() ? nullptr : &symmetries->second;
  const int turns = gripper_kind_ == hi::GripperKind::kVacuum ? 4 : 1;
  const Eigen::Isometry3d X_MG_detected = c.X_MG;
  planning::PickPlacePlan attempt;
  for (int turn = 0; turn < turns; ++turn) {
    c.X_MG = X_MG_detected * Eigen::AngleAxisd(turn * M_PI / 2, Eigen::Vector3d::UnitZ());
    PrepareCarry(type, c.X_MG);
    SetWorld(world);
    planning::PickPlaceRequest request;
    request.q_start = q_start;
    const Eigen::Isometry3d X_W_grasp = c.X_W_M * c.X_MG;
    request.X_base_grasp = X_base_W * X_W_grasp;
    request.X_base_release = X_base_W * ReleasePart(cfg_, symmetric, X_W_place, c) * c.X_MG;
    request.lift_height =
        std::max(cfg_.lift_height, area.max().z() + cfg_.lift_above_area - X_W_grasp.translation().z());
    request.place_distance = cfg_.place_distance;
    for (const double share : {1.0, 0.6, 0.35}) {
      request.approach_distance = share * cfg_.approach_distance;
      // The command's cancellation stops the planning within milliseconds (planning::Termination).
      attempt = pick_place_.Plan(request, planning::Termination::After(cfg_.planning_time_s, [cancel] {
                                   return cancel != nullptr && cancel->cancelled();
                                 }));
      if (!TryAnother(attempt.status)) break;
    }
    if (!TryAnother(attempt.status)) break;
  }
  return attempt;
}

PickChoice PickPlanning::Plan(const std::vector<Candidate>& candidates, hi::WorkpieceTypeId type,
                              const Eigen::Isometry3d& X_W_place, const Eigen::AlignedBox3d& area,
                              const Eigen::VectorXd& q_start, const planning::CollisionWorld& world,
                              const hi::CancellationToken* cancel) {
  PickChoice out;
  SetWorld(world);
  for (Candidate c : candidates) {
    if (static_cast<int>(out.reasons.size()) >= cfg_.max_candidates) break;
    if (std::optional<std::string> refused = FitToArm(c)) {
      out.reasons.push_back("candidate " + std::to_string(c.index) + ": " + *refused);
      continue;
    }
    planning::PickPlacePlan attempt = PlanCandidate(c, type, X_W_place, area, q_start, world, cancel);
    if (attempt.ok()) {
      out.plan = std::move(attempt);
      out.candidate = c;
      return out;
    }
    const Eigen::Vector3d p = (c.X_W_M * c.X_MG).translation();
    out.reasons.push_back("candidate " + std::to_string(c.index) + " at " + Mm(p.x()) + ", " + Mm(p.y()) +
                          ", " + Mm(p.z()) + ", tilt " +
                          std::to_string(static_cast<int>(std::lround(TiltDeg(c.X_W_M * c.X_MG)))) +
                          (c.synthesised ? " deg (the function's own grasp): " : " deg: ") +
                          planning::ToString(attempt.status) + " (" + attempt.message + ")");
    if (cancel && cancel->cancelled()) {
      out.cancelled = true;
      return out;
    }
  }
  return out;
}

std::vector<planning::SegmentPlan> PickPlanning::ExecutionSegments(const planning::PickPlacePlan& plan) {
  if (!cfg_.blend || plan.segments.size() != 6) return plan.segments;
  using planning::SegmentKind;
  const auto piece = [&](SegmentKind kind) { return *plan.Find(kind); };
  const planning::SegmentPlan to_grasp =
      planning::BlendSegments({piece(SegmentKind::kToPregrasp), piece(SegmentKind::kApproach)}, *cell_.model,
                              planner_.checker(), limits_, {}, cfg_.blending);
  const planning::MotionPlanner& carrying = carry_planner_ ? *carry_planner_ : planner_;
  const auto part_upright = [&](const planning::Trajectory& t) {
    return pick_place_.MaxToolTilt(t) <= cfg_.pick_place.max_carry_tilt;
  };
  const planning::SegmentPlan carry = planning::BlendSegments(
      {piece(SegmentKind::kLift), piece(SegmentKind::kTransfer), piece(SegmentKind::kPlace)}, *cell_.model,
      carrying.checker(), limits_, part_upright, cfg_.blending);
  return {to_grasp, carry, piece(SegmentKind::kRetreat)};
}

}  // namespace hcm::manipulation
