#include "hcm/manipulation/pick_place_runner.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <sstream>

#include "hcm/interface/subsystem_ids.hpp"
#include "hcm/planning/sensed_occupancy.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::manipulation {

namespace {

using WallClock = std::chrono::steady_clock;

double WallSeconds(WallClock::time_point since) {
  return std::chrono::duration<double>(WallClock::now() - since).count();
}

std::string Text(std::string_view v) { return std::string(v); }

hi::ErrorInfo Error(hi::SubsystemId id, std::string message) { return hi::ErrorInfo{id, std::move(message)}; }

WorkOutcome Failure(hi::SubsystemId id, std::string message, bool fatal = false) {
  WorkOutcome out;
  out.success = false;
  out.fatal = fatal;
  out.errors.push_back(Error(id, std::move(message)));
  return out;
}

std::string Mm(double metres) {
  std::ostringstream s;
  s.precision(0);
  s << std::fixed << metres * 1e3 << " mm";
  return s.str();
}

// A candidate from the work detection, in the world frame.
struct Candidate {
  int index = 0;
  Eigen::Isometry3d X_W_M = Eigen::Isometry3d::Identity();  // the workpiece
  Eigen::Isometry3d X_M_G = Eigen::Isometry3d::Identity();  // the TCP at the grasp, in the workpiece frame
  double graspability = 0.0;
  bool synthesised = false;  // the grasp is the function's own (the detection gave none)
};

// The angle between the TCP's approach (its z axis) and straight down, deg.
double TiltDeg(const Eigen::Isometry3d& X_W_G) {
  return std::acos(std::clamp(-X_W_G.linear().col(2).z(), -1.0, 1.0)) * 180.0 / M_PI;
}

// Candidates for a detection without a grasp pose: the known grasps for `kind` placed by the detected pose
// X_W_M, those within max_tilt_deg of straight down, the least tilted first, at most `limit`.
std::vector<Candidate> SynthesiseGrasps(const std::vector<FunctionCell::Grasp>& known, hi::GripperKind kind,
                                        const Candidate& detection, double max_tilt_deg, int limit) {
  std::vector<std::pair<double, Candidate>> scored;
  for (const FunctionCell::Grasp& g : known) {
    if (g.kind != kind) continue;
    const double tilt = TiltDeg(detection.X_W_M * g.X_M_G);
    if (tilt > max_tilt_deg) continue;
    Candidate c = detection;
    c.X_M_G = g.X_M_G;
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

}  // namespace

std::string PickPlacePorts::IsValid() const {
  if (!work_detection) return "the work detection port is required (it is the one mandatory subsystem)";
  if (!arm) return "the arm hardware port is required";
  if (!gripper) return "the gripper port is required";
  if (!clock) return "a clock is required";
  return "";
}

bool PickPlaceConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(approach_distance > 0)) return fail("approach_distance must be > 0 m");
  if (!(lift_height > 0)) return fail("lift_height must be > 0 m");
  if (!(lift_above_area >= 0)) return fail("lift_above_area must be >= 0 m");
  if (!(place_distance > 0)) return fail("place_distance must be > 0 m");
  if (!(release_height >= 0)) return fail("release_height must be >= 0 m");
  if (max_candidates < 1) return fail("max_candidates must be >= 1");
  if (!(fixed_axis_tolerance >= 0 && fixed_axis_tolerance < M_PI / 2))
    return fail("fixed_axis_tolerance must be in [0, pi/2) rad");
  if (grasps_per_detection < 1) return fail("grasps_per_detection must be >= 1");
  if (!(max_grasp_tilt_deg >= 0 && max_grasp_tilt_deg <= 180))
    return fail("max_grasp_tilt_deg must be in [0, 180] deg");
  if (!(planning_time_s > 0)) return fail("planning_time_s must be > 0 s");
  if (!(detection_timeout_s > 0) || !(discharge_timeout_s > 0) || !(areas_timeout_s > 0))
    return fail("the subsystem timeouts must be > 0 s");
  if (!(grip_timeout_s > 0)) return fail("grip_timeout_s must be > 0 s");
  if (max_replans < 0) return fail("max_replans must be >= 0");
  if (!(replan_wait_s >= 0)) return fail("replan_wait_s must be >= 0 s");
  if (!(segment_timeout_s > 0)) return fail("segment_timeout_s must be > 0 s");
  if (!(safety_wait_timeout_s > 0)) return fail("safety_wait_timeout_s must be > 0 s");
  if (areas_refused == AreasRefusedPolicy::kProceedAtFloor &&
      areas_refused_floor == hi::AreaCategory::kDanger)
    return fail("areas_refused_floor must not be danger (the arm would never move): use kFailCommand");
  if (!(view_margin >= 0)) return fail("view_margin must be >= 0 m");
  for (double q : observe_q)
    if (!std::isfinite(q)) return fail("observe_q must hold finite joint positions");
  if (!(ws_voxel > 0)) return fail("ws_voxel must be > 0 m");
  if (!(ws_memory_s > 0)) return fail("ws_memory_s must be > 0 s");
  if (!(acceleration_limit > 0) || !(jerk_limit > 0))
    return fail("acceleration_limit and jerk_limit must be > 0");
  std::string inner;
  if (!torque_budget.IsValid(&inner)) return fail("torque_budget: " + inner);
  if (!pick_place.IsValid(&inner)) return fail("pick_place: " + inner);
  if (!planner.IsValid(&inner)) return fail("planner: " + inner);
  return true;
}

SweptBox SweptVolume(const robot::RobotModel& model, const planning::Trajectory& trajectory,
                     const Eigen::Isometry3d& X_W_base, double step, SweptBox box) {
  robot::RobotData data(model);
  Eigen::VectorXd q(model.dof());
  const double duration = trajectory.duration();
  for (double t = 0.0;; t += step) {
    trajectory.Evaluate(std::min(t, duration), &q, nullptr, nullptr, nullptr);
    robot::ForwardKinematics(model, data, q);
    robot::UpdateLinkPoses(model, data);
    for (size_t i = 0; i < model.links().size(); ++i)
      for (const robot::Sphere& s : model.links()[i].spheres)
        box.Add(X_W_base * (data.X_base_link[i] * s.centre_in_link), s.radius);
    if (t >= duration) break;
  }
  return box;
}

namespace {

// The heaviest workpiece type as a point mass at the TCP (for the planner's limits).
robot::Payload HeaviestPart(const FunctionCell& cell) {
  robot::Payload p;
  for (const auto& [type, mass] : cell.workpiece_masses) p.mass = std::max(p.mass, mass);
  return p;
}

}  // namespace

struct PickPlaceRunner::Impl {
  Impl(FunctionCell c, PickPlacePorts p, const PickPlaceConfig& config)
      : cell(std::move(c)),
        ports(p),
        cfg(config),
        model(*cell.model),
        data(model),
        disabled(robot::DisabledCollisionPairs(model, {})),
        limits(planning::DynamicKinematicLimits(
            model, HeaviestPart(cell),
            planning::LimitsFromModel(model, Eigen::VectorXd::Constant(model.dof(), cfg.acceleration_limit),
                                      Eigen::VectorXd::Constant(model.dof(), cfg.jerk_limit)),
            cfg.torque_budget)),
        planner(model, disabled, limits, cfg.planner),
        line_checker(model, disabled),
        obstacle_checker(model, disabled),
        watch_checker(model, disabled),
        ik(model),
        fixed_tool_axis(planning::FixedToolAxis(model)),
        pick_place(planner, line_checker, ik, cfg.pick_place),
        controller(model, cell.controller),
        latch(cell.controller.arbiter.liveness_timeout),
        occupancy(planning::SensedOccupancyOptions{cfg.ws_voxel, cfg.ws_memory_s}) {
    line_checker.SetWorld(cell.static_world_base);
    planner.SetWorld(cell.static_world_base);
    state.position.setZero(model.dof());
    state.velocity.setZero(model.dof());
    state.effort.setZero(model.dof());
    if (ports.surrounding)
      surrounding_sub =
          ports.surrounding->Subscribe([this](const hi::SurroundingRecognitionResult& r, double t) {
            latch.OnResult(r, t, ports.clock->Now());
          });
    if (ports.ws)
      ws_sub = ports.ws->Subscribe([this](const hi::WsRecognitionResult& r, double t) { OnWs(r, t); });
  }

  // Unsubscribe first: a message delivered during destruction must not find its members gone.
  ~Impl() {
    ws_sub.Reset();
    surrounding_sub.Reset();
  }

  // WS points → world, one scan per sensor frame (its origin is the sensor's position) into the occupancy
  // octree at the message's arrival on the function's clock (planning::SensedOccupancy: rays clear, cells
  // expire after ws_memory_s; the sender's stamp is on its own clock). PresenceInfo areas → OnPresence.
  void OnWs(const hi::WsRecognitionResult& result, double /*sender_stamp*/) {
    const double stamp = ports.clock->Now();
    std::map<hi::FrameId, std::vector<Eigen::Vector3d>> scans;
    for (const hi::HumanObstacleInfo& item : result.items) {
      if (const auto* presence = std::get_if<hi::PresenceInfo>(&item)) {
        OnPresence(*presence, stamp);
        continue;
      }
      const auto* point = std::get_if<hi::PointInfo>(&item);
      if (!point) continue;
      try {
        const hi::FrameId id = cell.frames.Resolve(point->position.frame_id, hi::FrameKind::kSensor);
        const Eigen::Vector3d p =
            cell.frames.WorldFromFrame(id) * cell.frames.ToVector(id, point->position.position);
        if (p.allFinite()) scans[id].push_back(p);
      } catch (const std::exception&) {
        ++ws_rejected;  // a point in an unknown frame: ignored, counted
      }
    }
    {
      std::lock_guard<std::mutex> lock(ws_mutex);
      for (const auto& [id, points] : scans)
        occupancy.Insert(points, cell.frames.WorldFromFrame(id).translation(), stamp);
    }
    CheckWatchedPath();
  }

  // Where the part is when let go: its origin release_height above the destination (world z), in the
  // destination's orientation, or of its symmetric copies the one nearest the picked orientation
  // (PlaceOrientation::kAsCommanded), or in the picked orientation (kKeepPicked).
  Eigen::Isometry3d ReleasePart(hi::WorkpieceTypeId type, const Eigen::Isometry3d& X_W_place,
                                const Candidate& c) const {
    Eigen::Isometry3d X_W_part = X_W_place;
    if (cfg.place_orientation == PickPlaceConfig::PlaceOrientation::kKeepPicked) {
      X_W_part.linear() = c.X_W_M.linear();
    } else if (const auto it = cell.workpiece_symmetries.find(type); it != cell.workpiece_symmetries.end()) {
      double best = std::numeric_limits<double>::infinity();
      for (const Eigen::Isometry3d& S : it->second) {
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

  // The function's own grasps (cell.workpiece_grasps) for a detection that gave none.
  std::vector<Candidate> OwnGrasps(hi::WorkpieceTypeId type, const Candidate& detection) const {
    const auto it = cell.workpiece_grasps.find(type);
    if (it == cell.workpiece_grasps.end()) return {};
    return SynthesiseGrasps(it->second, ports.gripper->kind(), detection, cfg.max_grasp_tilt_deg,
                            cfg.grasps_per_detection);
  }
  size_t KnownGraspCount(hi::WorkpieceTypeId type) const {
    const auto it = cell.workpiece_grasps.find(type);
    size_t n = 0;
    if (it != cell.workpiece_grasps.end())
      for (const FunctionCell::Grasp& g : it->second) n += g.kind == ports.gripper->kind();
    return n;
  }

  // A PresenceInfo (spec §2.4.2): a present area is an occupied volume of the world model (its world box)
  // until the same area is reported free or ws_memory_s passes without it being reported present again.
  void OnPresence(const hi::PresenceInfo& presence, double stamp) {
    Eigen::AlignedBox3d box;
    try {
      box = hi::AreaWorldBox(cell.frames, presence.area);
    } catch (const std::exception&) {
      ++ws_rejected;  // an area in an unknown frame: ignored, counted
      return;
    }
    if (!box.min().allFinite() || !box.max().allFinite() || !(box.sizes().minCoeff() > 0)) {
      ++ws_rejected;
      return;
    }
    const std::array<double, 6> key = {box.min().x(), box.min().y(), box.min().z(),
                                       box.max().x(), box.max().y(), box.max().z()};
    std::lock_guard<std::mutex> lock(ws_mutex);
    if (presence.present)
      presence_areas[key] = {box, stamp};
    else
      presence_areas.erase(key);
  }

  // The remaining path of the segment being executed against the newest WS data, on the thread that
  // delivers WS messages: the 1 kHz loop only reads watch_blocked (and moves watch_progress), so building
  // the sensed world and checking the path never allocate or block inside it.
  void CheckWatchedPath() {
    std::lock_guard<std::mutex> lock(watch_mutex);
    if (watch_samples.empty() || watch_blocked.load(std::memory_order_acquire)) return;
    planning::SphereChecker& checker = *watch_with;
    const planning::CollisionWorld sensed = SensedWorldClearOf(watch_samples.front(), checker);
    if (sensed.primitives().empty()) return;
    checker.SetWorld(sensed);
    for (size_t i = watch_progress.load(std::memory_order_acquire); i < watch_samples.size(); ++i) {
      if (!checker.IsValid(watch_samples[i])) {
        watch_blocked.store(true, std::memory_order_release);
        return;
      }
    }
  }

  // Watches `samples` (none: stops watching) with the arm as it is now: holding a part, the part's box is
  // checked with the arm, as the carry planner plans it.
  void WatchPath(std::vector<Eigen::VectorXd> samples) {
    std::lock_guard<std::mutex> lock(watch_mutex);
    watch_with = Holding() && carry_watch_checker ? carry_watch_checker.get() : &watch_checker;
    watch_samples = std::move(samples);
    watch_progress.store(0, std::memory_order_release);
    watch_blocked.store(false, std::memory_order_release);
  }

  // The sensed obstacles now: one box per occupied octree cell (edge ws_voxel, or a multiple where
  // OctoMap merged eight equal cells), in the base frame.
  planning::CollisionWorld SensedWorld() {
    const double now = ports.clock->Now();
    const Eigen::Isometry3d X_base_W = cell.X_W_base.inverse();
    std::lock_guard<std::mutex> lock(ws_mutex);
    planning::CollisionWorld world = occupancy.Obstacles(now, X_base_W);
    std::erase_if(presence_areas,
                  [&](const auto& entry) { return now - entry.second.second > cfg.ws_memory_s; });
    int n = 0;
    for (const auto& [key, area] : presence_areas) {
      Eigen::Isometry3d X_W_box = Eigen::Isometry3d::Identity();
      X_W_box.translation() = area.first.center();
      world.Add(planning::Primitive::Box("ws-presence" + std::to_string(++n), X_base_W * X_W_box,
                                         area.first.sizes()));
    }
    return world;
  }

  bool Holding() const { return ports.gripper->state().holding; }

  // The arm against sensed obstacles as it is now: with the held part's box (PrepareCarry) while holding.
  planning::SphereChecker& ObstacleChecker() {
    return Holding() && carry_checker ? *carry_checker : obstacle_checker;
  }

  // The sensed obstacles without the cells that the arm (and a held part) at q already touches: a cell is an
  // edge-ws_voxel box around a few points, so an arm stopped next to an obstacle can be "inside" one while
  // clear of the obstacle itself; keeping it would leave no motion that starts there. `checker` is used as
  // scratch.
  planning::CollisionWorld SensedWorldClearOf(const Eigen::VectorXd& q, planning::SphereChecker& checker) {
    const planning::CollisionWorld all = SensedWorld();
    planning::CollisionWorld out;
    for (const planning::Primitive& p : all.primitives()) {
      planning::CollisionWorld one;
      one.Add(p);
      checker.SetWorld(one);
      if (checker.IsValid(q)) out.Add(p);
    }
    return out;
  }

  // The world of the free-space and the carry planner.
  void SetPlanningWorld(const planning::CollisionWorld& world) {
    planner.SetWorld(world);
    if (carry_planner) carry_planner->SetWorld(world);
  }

  // The carry planner for a part of `type` held with the TCP at X_M_G (grasp in the part's model frame): the
  // robot with the spheres of the type's bounding box at the TCP (none without a box: carries plan as free
  // motions). Its world is set by the next SetPlanningWorld.
  void PrepareCarry(hi::WorkpieceTypeId type, const Eigen::Isometry3d& X_M_G) {
    pick_place.SetCarryPlanner(nullptr);
    {
      std::lock_guard<std::mutex> lock(watch_mutex);
      watch_with = &watch_checker;
      carry_watch_checker.reset();
    }
    carry_checker.reset();
    carry_planner.reset();
    carry_model.reset();
    carry_payload = robot::Payload{};
    const auto it = cell.workpiece_boxes.find(type);
    if (it == cell.workpiece_boxes.end() || it->second.isEmpty()) return;
    if (const auto m = cell.workpiece_masses.find(type); m != cell.workpiece_masses.end() && m->second > 0) {
      // A uniform box of the part's bounding box, its centre where the grasp puts it.
      const Eigen::Isometry3d X_tcp_M = X_M_G.inverse();
      const Eigen::Vector3d e = it->second.sizes();
      const Eigen::Vector3d diagonal =
          m->second / 12.0 *
          Eigen::Vector3d(e.y() * e.y() + e.z() * e.z(), e.x() * e.x() + e.z() * e.z(),
                          e.x() * e.x() + e.y() * e.y());
      carry_payload.mass = m->second;
      carry_payload.com_in_tcp = X_tcp_M * it->second.center();
      carry_payload.inertia_about_com =
          X_tcp_M.linear() * diagonal.asDiagonal() * X_tcp_M.linear().transpose();
    }
    robot::CollisionShape box;
    box.type = robot::ShapeType::kBox;
    box.box_size = it->second.sizes();
    box.X_link_shape = model.X_tip_tcp() * X_M_G.inverse() * Eigen::Translation3d(it->second.center());
    carry_model = std::make_unique<robot::RobotModel>(
        model.WithLinkSpheres(model.tip_link_index(), robot::SpheresCovering(box)));
    carry_planner = std::make_unique<planning::MotionPlanner>(*carry_model, disabled, limits, cfg.planner);
    pick_place.SetCarryPlanner(carry_planner.get());
    carry_checker = std::make_unique<planning::SphereChecker>(*carry_model, disabled);
    std::lock_guard<std::mutex> lock(watch_mutex);
    carry_watch_checker = std::make_unique<planning::SphereChecker>(*carry_model, disabled);
  }

  planning::CollisionWorld PlanningWorld(const planning::CollisionWorld& sensed) const {
    planning::CollisionWorld world = cell.static_world_base;
    for (const planning::Primitive& p : sensed.primitives()) world.Add(p);
    return world;
  }

  // The arm's configuration to plan from: the controller's reference once it has one, else the measured.
  Eigen::VectorXd CurrentQ() {
    if (has_reference) return controller.reference().q;
    ports.arm->Read(state);
    return state.position;
  }

  // Holds the arm still for `seconds` on the clock (at least one control cycle), or until `until` is true.
  // The hold is a standing trajectory ended by ExecutionOptions::finish_when, so a person in the danger area
  // (override 0) does not stretch it.
  ExecutionOutcome Hold(double seconds, const std::function<bool()>& until = {}) {
    const Eigen::VectorXd q = CurrentQ();
    const double dt = ports.arm->period_s();
    const int n = std::max(2, static_cast<int>(std::ceil(seconds / dt)) + 2);
    control::JointTrajectory hold;
    hold.dt = dt;
    hold.positions = q.replicate(1, n);
    hold.velocities.setZero(q.size(), n);
    hold.accelerations.setZero(q.size(), n);
    ExecutionOptions options = BaseOptions();
    const double deadline = ports.clock->Now() + std::max(seconds, dt);
    options.finish_when = [&] { return ports.clock->Now() >= deadline - 1e-9 || (until && until()); };
    return Run(std::move(hold), options);
  }

  ExecutionOptions BaseOptions() const {
    ExecutionOptions o;
    o.timeout_s = cfg.segment_timeout_s;
    o.safety_wait_timeout_s = cfg.safety_wait_timeout_s;
    o.cancel = cancel;
    o.category_without_monitor = cfg.category_without_monitor;
    o.category_floor = areas_floor;
    return o;
  }

  ExecutionOutcome Run(control::JointTrajectory trajectory, const ExecutionOptions& options) {
    if (trajectory_observer) trajectory_observer(trajectory);
    ExecutionOutcome out =
        ExecuteTrajectory(*ports.arm, controller, ports.surrounding ? &latch : nullptr, *ports.clock,
                          std::move(trajectory), state, data, options, observer);
    has_reference = true;
    record.motion_s += out.duration_s;
    for (int c = 0; c < 4; ++c) record.time_per_category[c] += out.time_per_category[c];
    record.warning_overspeed_s += out.warning_overspeed_s;
    record.max_tcp_speed = std::max(record.max_tcp_speed, out.max_tcp_speed);
    return out;
  }

  // Spends the wall time since `since` holding still (see charge_compute_time).
  std::optional<WorkOutcome> Charge(WallClock::time_point since) {
    if (!cfg.charge_compute_time) return std::nullopt;
    return CheckedHold(WallSeconds(since));
  }

  // Hold + turn a hardware stop / fault into the command's outcome.
  std::optional<WorkOutcome> CheckedHold(double seconds, const std::function<bool()>& until = {},
                                         const char* label = "hold:compute") {
    const ExecutionOutcome out = Hold(seconds, until);
    record.steps_s.emplace_back(label, out.duration_s);
    return MotionFailure(out, "holding still");
  }

  std::optional<WorkOutcome> MotionFailure(const ExecutionOutcome& out, const std::string& what) {
    switch (out.status) {
      case ExecutionStatus::kCompleted:
        return std::nullopt;
      case ExecutionStatus::kHardwareStop:
        return Failure(hi::subsystem::kArm,
                       what + ": " + out.message + "; the function needs a recovery call", true);
      case ExecutionStatus::kControlFault:
        record.control_fault = true;
        return Failure(
            hi::subsystem::kManipulationFunction,
            what + ": " + out.message + "; the arm was stopped; the function needs a recovery call", true);
      case ExecutionStatus::kCancelled:
        if (cancel && cancel->cancelled())
          return Failure(hi::subsystem::kManipulationFunction, what + ": cancelled");
        return std::nullopt;  // a stop on request: the caller decides
      case ExecutionStatus::kTimeout:
        return Failure(hi::subsystem::kManipulationFunction, what + ": " + out.message);
      case ExecutionStatus::kSafetyHoldTimeout:
        // An intrusion or a silent stream is the surrounding subsystem's report (or its absence of one);
        // the no-monitor category is the function's own configuration.
        return Failure(out.hold_cause == ExecutionOutcome::HoldCause::kNoMonitor
                           ? hi::subsystem::kManipulationFunction
                           : hi::subsystem::kSurroundingRecognition,
                       what + ": " + out.message);
      case ExecutionStatus::kInvalidTrajectory:
        return Failure(hi::subsystem::kManipulationFunction, what + ": " + out.message);
    }
    return Failure(hi::subsystem::kManipulationFunction, what + ": unknown execution status");
  }

  // Runs a watched segment; the outcome when it is over (nullopt inside: completed), nullopt when it stopped
  // on its path for an obstacle (the caller replans).
  std::optional<std::optional<WorkOutcome>> RunWatched(const planning::SegmentPlan& segment,
                                                       const std::vector<Eigen::VectorXd>& samples) {
    ExecutionOptions options = BaseOptions();
    // The arm must be still where the gripper acts (grip after the approach, release after the place);
    // elsewhere the next motion continues from the reference at once.
    options.settle = segment.name == "approach" || segment.name == "place";
    options.stop_request = [&] {
      if (watch_blocked.load(std::memory_order_acquire)) return true;
      // Where along the segment the reference is (monotonic search forward; no allocation).
      const Eigen::VectorXd& q_ref = controller.reference().q;
      size_t progress = watch_progress.load(std::memory_order_relaxed);
      double best = (samples[progress] - q_ref).squaredNorm();
      for (size_t i = progress + 1; i < samples.size(); ++i) {
        const double d = (samples[i] - q_ref).squaredNorm();
        if (d > best) break;
        best = d;
        progress = i;
      }
      watch_progress.store(progress, std::memory_order_release);
      return false;
    };
    const ExecutionOutcome out = Run(SampleForControl(*segment.trajectory, ports.arm->period_s()), options);
    WatchPath({});
    record.steps_s.emplace_back(segment.name, out.duration_s);
    if (auto failure = MotionFailure(out, segment.name)) return failure;
    if (out.status == ExecutionStatus::kCompleted) return std::optional<WorkOutcome>{};
    return std::nullopt;  // stopped on the path for an obstacle
  }

  // The reference is at rest (no motion to stop before replanning from it).
  bool CurrentQAtRest() const {
    return !has_reference || controller.reference().qd.cwiseAbs().maxCoeff() == 0.0;
  }

  // Executes one planned segment; replans its remainder when new WS data blocks it.
  std::optional<WorkOutcome> ExecuteSegment(planning::SegmentPlan segment, bool line) {
    const Eigen::Isometry3d X_end = [&] {
      robot::RobotData d(model);
      robot::ForwardKinematics(model, d, segment.q_end);
      return d.X_base_tcp;
    }();
    while (true) {
      // The timing within the torque budget, with the part when one is held.
      const planning::TorqueTiming timing = planning::TorqueFeasibleTiming(
          model, ports.gripper->state().holding ? carry_payload : robot::Payload{}, segment.trajectory,
          cfg.torque_budget);
      if (timing.status == planning::TorqueTimingStatus::kInfeasible)
        return Failure(hi::subsystem::kManipulationFunction, segment.name + ": " + timing.message);
      segment.trajectory = timing.trajectory;
      // Samples of the segment for the obstacle check, every 20 ms.
      std::vector<Eigen::VectorXd> samples;
      {
        Eigen::VectorXd q(model.dof());
        const double T = segment.trajectory->duration();
        for (double t = 0.0;; t += 0.02) {
          segment.trajectory->Evaluate(std::min(t, T), &q, nullptr, nullptr, nullptr);
          samples.push_back(q);
          if (t >= T) break;
        }
      }
      WatchPath(samples);
      // What is sensed already: a segment that is blocked before it starts is replanned before the arm moves
      // into it (a fast arm covers much of a short segment while it stops).
      CheckWatchedPath();
      if (watch_blocked.load(std::memory_order_acquire) && CurrentQAtRest()) {
        WatchPath({});
      } else if (auto done = RunWatched(segment, samples)) {
        return *done;
      }
      // Stopped on the path (or not started) because of an obstacle: replan the rest of this segment.
      while (true) {
        if (record.replans >= cfg.max_replans)
          return Failure(hi::subsystem::kWsRecognition,
                         segment.name + ": an obstacle blocks the path and " +
                             std::to_string(cfg.max_replans) + " replanning attempts did not get around it" +
                             (last_replan_failure.empty() ? "" : " (last: " + last_replan_failure + ")"));
        ++record.replans;
        const auto t0 = WallClock::now();
        const Eigen::VectorXd q_now = CurrentQ();
        const planning::CollisionWorld sensed = SensedWorldClearOf(q_now, ObstacleChecker());
        SetPlanningWorld(PlanningWorld(sensed));
        std::string why;
        std::optional<planning::SegmentPlan> again;
        if (line) {
          robot::RobotData d(model);
          robot::ForwardKinematics(model, d, q_now);
          again = pick_place.PlanLine(segment.name, q_now, d.X_base_tcp, X_end, &why);
          // A line is only retried once nothing sensed is on it.
          if (again) {
            planning::SphereChecker& checker = ObstacleChecker();
            checker.SetWorld(sensed);
            Eigen::VectorXd q(model.dof());
            for (double t = 0.0; t <= again->trajectory->duration(); t += 0.02) {
              again->trajectory->Evaluate(t, &q, nullptr, nullptr, nullptr);
              if (!checker.IsValid(q)) {
                again.reset();
                why = segment.name + ": the obstacle is still on the line";
                break;
              }
            }
          }
        } else {
          // Warm start: the interrupted motion's path, only its blocked stretch replanned
          // (MotionPlanner::PlanFromState); none when the segment was not one planner path.
          planning::WarmStart warm;
          warm.path = segment.path;
          const planning::WarmStart* warm_start = warm.path.size() >= 2 ? &warm : nullptr;
          // Carrying a part (the transfer): the tool must not tip it out of the cup.
          again = Holding() ? pick_place.PlanCarry(segment.name, q_now, segment.q_end, cfg.planning_time_s,
                                                   &why, warm_start)
                            : pick_place.PlanFree(segment.name, q_now, segment.q_end, cfg.planning_time_s,
                                                  &why, warm_start);
        }
        record.planning_s += WallSeconds(t0);
        if (auto failure = Charge(t0)) return failure;
        if (again) {
          segment = *again;
          // Spec §2.4.3: the areas follow the planned trajectory; a detour gets areas of its own.
          std::vector<const planning::Trajectory*> motions = {segment.trajectory.get()};
          motions.insert(motions.end(), rest_of_plan.begin(), rest_of_plan.end());
          if (auto failure = SetMonitoringAreasFor(motions)) return failure;
          break;
        }
        last_replan_failure = why;
        if (auto failure = CheckedHold(cfg.replan_wait_s, {}, "hold:replan")) return failure;
      }
    }
  }

  std::optional<WorkOutcome> WaitGripper(bool want_holding, const char* what) {
    const auto done = [&] { return ports.gripper->state().holding == want_holding; };
    if (auto failure = CheckedHold(cfg.grip_timeout_s, done, want_holding ? "hold:grip" : "hold:release"))
      return failure;
    const hi::GripperState s = ports.gripper->state();
    if (s.status != hi::HardwareStatus::kOk)
      return Failure(hi::subsystem::kEndEffector,
                     std::string(what) + ": the end-effector reported " + Text(hi::ToString(s.status)), true);
    if (s.holding != want_holding) {
      const bool vacuum = ports.gripper->kind() == hi::GripperKind::kVacuum;
      std::ostringstream os;
      os << "grip: no part held after " << cfg.grip_timeout_s << " s ("
         << (vacuum ? "the vacuum cup did not seal" : "the parallel jaw closed on nothing") << ")";
      return Failure(hi::subsystem::kEndEffector,
                     want_holding ? os.str() : "release: the part is still held");
    }
    return std::nullopt;
  }

  // Asks the surrounding recognition subsystem to monitor the areas around the volume the motions sweep
  // (nothing to do without one). A failure says the arm did not move.
  std::optional<WorkOutcome> SetMonitoringAreasFor(const std::vector<const planning::Trajectory*>& motions) {
    if (!ports.surrounding) return std::nullopt;
    SweptBox swept;
    for (const planning::Trajectory* t : motions) swept = SweptVolume(model, *t, cell.X_W_base, 0.02, swept);
    const control::ShaperLimits& shaper = cell.controller.follower.shaper;
    StoppingBehaviour stopping;
    stopping.stop_time_full = control::TransitionTime(1.0, 0.0, shaper);
    stopping.stop_time_warning = control::TransitionTime(0.25, 0.0, shaper);
    stopping.transition_full_to_caution = control::TransitionTime(1.0, 0.5, shaper);
    stopping.transition_caution_to_warning = control::TransitionTime(0.5, 0.25, shaper);
    hi::CallResult<hi::SetResult> set;
    ++record.areas_set;
    try {
      const hi::AreaSettingList areas = MonitoringAreas(swept, cfg.separation, stopping, cell.frames, 0);
      set = ports.surrounding->SetMonitoringAreas(areas, hi::CallOptions{cfg.areas_timeout_s, *cancel});
    } catch (const std::exception& e) {
      return Failure(hi::subsystem::kManipulationFunction, std::string("monitoring areas: ") + e.what());
    }
    areas_floor = hi::AreaCategory::kSafe;
    if (set.ok() && *set.value == hi::SetResult::kSucceeded) return std::nullopt;
    const std::string refusal = "the surrounding recognition subsystem did not take the monitoring areas (" +
                                std::string(set.ok() ? "failed" : Text(hi::ToString(set.status.code))) +
                                (set.status.message.empty() ? "" : ": " + set.status.message) + ")";
    if (cfg.areas_refused == PickPlaceConfig::AreasRefusedPolicy::kFailCommand)
      return Failure(hi::subsystem::kSurroundingRecognition, refusal + "; the arm did not move");
    areas_floor = cfg.areas_refused_floor;
    record.notes.push_back(refusal + "; moving at " + Text(hi::ToString(areas_floor)) + " speed at most");
    return std::nullopt;
  }

  // True when a collision sphere of the arm at q is inside the column above `area` (world box), widened by
  // cfg.view_margin: there the arm hides the area from a camera looking down on it.
  bool ArmOverArea(const Eigen::VectorXd& q, const Eigen::AlignedBox3d& area) {
    robot::ForwardKinematics(model, data, q);
    robot::UpdateLinkPoses(model, data);
    for (size_t i = 0; i < model.links().size(); ++i)
      for (const robot::Sphere& s : model.links()[i].spheres) {
        const Eigen::Vector3d c = cell.X_W_base * (data.X_base_link[i] * s.centre_in_link);
        const double r = s.radius + cfg.view_margin;
        if (c.x() + r > area.min().x() && c.x() - r < area.max().x() && c.y() + r > area.min().y() &&
            c.y() - r < area.max().y() && c.z() + r > area.min().z())
          return true;
      }
    return false;
  }

  // Before recognising: moves the arm out of the work area's view (to cfg.observe_q) when it is over it.
  std::optional<WorkOutcome> ClearView(const hi::Area3D& work_area) {
    if (cfg.observe_q.empty()) return std::nullopt;
    Eigen::AlignedBox3d area;
    try {
      area = hi::AreaWorldBox(cell.frames, work_area);
    } catch (const std::exception&) {
      return std::nullopt;  // the detection subsystem names a bad area
    }
    const Eigen::VectorXd q = CurrentQ();
    if (!ArmOverArea(q, area)) return std::nullopt;
    const Eigen::VectorXd q_observe = Eigen::Map<const Eigen::VectorXd>(cfg.observe_q.data(), model.dof());
    const auto t0 = WallClock::now();
    SetPlanningWorld(PlanningWorld(SensedWorldClearOf(q, ObstacleChecker())));
    std::string why;
    std::optional<planning::SegmentPlan> segment =
        pick_place.PlanFree("to_observe", q, q_observe, cfg.planning_time_s, &why);
    record.planning_s += WallSeconds(t0);
    if (auto failure = Charge(t0)) return failure;
    if (!segment)
      return Failure(hi::subsystem::kManipulationFunction,
                     "the arm is over the work area, where it hides the parts from the camera, and no motion "
                     "to the observe configuration was found: " +
                         why);
    if (auto failure = SetMonitoringAreasFor({segment->trajectory.get()})) return failure;
    rest_of_plan.clear();
    return ExecuteSegment(*segment, false);
  }

  // The candidate's grasp as this arm can take it: for an arm with a fixed tool axis, turned onto that axis
  // (yaw kept) when within cfg.fixed_axis_tolerance; otherwise why not, in words.
  std::optional<std::string> FitToArm(Candidate& c) const {
    if (!fixed_tool_axis) return std::nullopt;
    const Eigen::Isometry3d X_base_W = cell.X_W_base.inverse();
    double tilt = 0.0;
    const std::optional<Eigen::Isometry3d> aligned = planning::AlignToolAxis(
        X_base_W * c.X_W_M * c.X_M_G, *fixed_tool_axis, cfg.fixed_axis_tolerance, &tilt);
    if (!aligned) {
      std::ostringstream os;
      os.precision(0);
      os << std::fixed << "its grasp's tool axis is " << tilt * 180.0 / M_PI
         << " deg from vertical, outside what this arm can do (it turns its tool about the vertical only; "
            "tolerance "
         << cfg.fixed_axis_tolerance * 180.0 / M_PI << " deg)";
      return os.str();
    }
    c.X_M_G = c.X_W_M.inverse() * cell.X_W_base * *aligned;
    return std::nullopt;
  }

  WorkOutcome RunCommand(const AcceptedCommand& accepted);

  FunctionCell cell;
  PickPlacePorts ports;
  const PickPlaceConfig& cfg;
  const robot::RobotModel& model;
  robot::RobotData data;
  std::vector<robot::LinkPair> disabled;
  planning::KinematicLimits limits;
  planning::MotionPlanner planner;
  std::unique_ptr<robot::RobotModel> carry_model;  // the robot holding the current part (PrepareCarry)
  std::unique_ptr<planning::MotionPlanner> carry_planner;  // on carry_model
  robot::Payload carry_payload;  // the current part as the dynamics see it (PrepareCarry)
  planning::SphereChecker line_checker;
  planning::SphereChecker obstacle_checker;
  std::mutex watch_mutex;                      // guards watch_samples and watch_checker
  std::vector<Eigen::VectorXd> watch_samples;  // the executing segment every 20 ms; empty: no watch
  std::atomic<size_t> watch_progress{0};       // index of the sample nearest the reference
  std::atomic<bool> watch_blocked{false};      // new WS data blocks the rest of the watched segment
  planning::SphereChecker watch_checker;
  planning::SphereChecker* watch_with = &watch_checker;  // watch_checker or carry_watch_checker; watch_mutex
  std::unique_ptr<planning::SphereChecker> carry_checker;        // on carry_model, as obstacle_checker
  std::unique_ptr<planning::SphereChecker> carry_watch_checker;  // on carry_model, as watch_checker
  planning::TcpIk ik;
  std::optional<Eigen::Vector3d> fixed_tool_axis;  // base frame; set for an arm like a SCARA
  planning::PickPlacePlanner pick_place;
  control::ArmController controller;
  bool has_reference = false;
  hi::JointState state;
  SurroundingLatch latch;
  // The least risky category motions run at: caution-like while the surrounding subsystem has not taken
  // the areas of the motion (PickPlaceConfig::areas_refused).
  hi::AreaCategory areas_floor = hi::AreaCategory::kSafe;
  hi::Subscription surrounding_sub, ws_sub;
  std::mutex ws_mutex;
  planning::SensedOccupancy occupancy;  // guarded by ws_mutex
  // Present PresenceInfo areas (world boxes, by their corners) with the time last reported present; guarded
  // by ws_mutex.
  std::map<std::array<double, 6>, std::pair<Eigen::AlignedBox3d, double>> presence_areas;
  std::atomic<std::uint64_t> ws_rejected{0};
  TickObserver observer;
  std::function<void(const control::JointTrajectory&)> trajectory_observer;
  const hi::CancellationToken* cancel = nullptr;
  CommandRecord record;
  // The planned segments after the one executing: with a replanned segment, they make its monitoring areas.
  std::vector<const planning::Trajectory*> rest_of_plan;
  std::string last_replan_failure;
  mutable std::mutex records_mutex;
  std::vector<CommandRecord> records;
};

WorkOutcome PickPlaceRunner::Impl::RunCommand(const AcceptedCommand& accepted) {
  const hi::WorkCommand& cmd = accepted.command;
  const hi::CallOptions detection_options{cfg.detection_timeout_s, *cancel};

  if (ports.arm->status() != hi::HardwareStatus::kOk)
    return Failure(hi::subsystem::kArm,
                   std::string("the arm reports ") + Text(hi::ToString(ports.arm->status())) +
                       "; the function needs a recovery call",
                   true);

  // The command's properties: its grasp must be the cell's end-effector; its speed caps the override.
  const CommandProperties& props = accepted.properties;
  if (props.grasp_given && props.grasp != ports.gripper->kind()) {
    const auto name = [](hi::GripperKind k) {
      return k == hi::GripperKind::kVacuum ? std::string("a vacuum cup") : std::string("a parallel jaw");
    };
    return Failure(hi::subsystem::kManipulationFunction, "the command asks for " + name(props.grasp) +
                                                             " grasp, but this cell's end-effector is " +
                                                             name(ports.gripper->kind()));
  }
  controller.SetMaxOverride(props.speed);
  if (!ports.gripper->state().holding) controller.DetachPayload();  // e.g. after a part was lost

  // 1. Recognise (with the arm out of the way of the camera).
  if (auto failure = ClearView(cmd.work_area)) return *failure;
  auto t0 = WallClock::now();
  hi::CallResult<hi::WorkpieceRecognitionResultList> found =
      ports.work_detection->RecognizeWorkpieces(cmd.workpiece_type_id, cmd.work_area, detection_options);
  record.recognise_s = WallSeconds(t0);
  if (auto failure = Charge(t0)) return *failure;
  if (!found.ok())
    return Failure(hi::subsystem::kWorkDetection, std::string("work detection failed (") +
                                                      Text(hi::ToString(found.status.code)) +
                                                      "): " + found.status.message);
  std::vector<Candidate> candidates;
  std::vector<std::string> rejected;
  // A list with grasp poses comes from a detection with end-effector data: a result without one there is
  // one it judged ungraspable. Only a list without any grasp pose gets the function's own grasps.
  const bool detection_grasps =
      cfg.detection_grasps == PickPlaceConfig::DetectionGrasps::kFromDetection ||
      std::any_of(found.value->workpieces.begin(), found.value->workpieces.end(),
                  [](const hi::WorkpieceRecognitionResult& r) { return r.grasp_pose.has_value(); });
  for (size_t i = 0; i < found.value->workpieces.size(); ++i) {
    const hi::WorkpieceRecognitionResult& r = found.value->workpieces[i];
    if (r.workpiece_type_id != cmd.workpiece_type_id) {
      rejected.push_back("result " + std::to_string(i) + " is of type " +
                         std::to_string(r.workpiece_type_id));
      continue;
    }
    try {
      Candidate c;
      c.index = static_cast<int>(i);
      const hi::FrameId sensor = cell.frames.Resolve(r.pose.frame_id, hi::FrameKind::kSensor);
      c.X_W_M = cell.frames.WorldFromFrame(sensor) * cell.frames.ToIsometry(r.pose);
      if (r.grasp_pose) c.X_M_G = cell.frames.ToIsometry(*r.grasp_pose);
      c.graspability = r.graspability.value_or(0.0);
      if (!c.X_W_M.matrix().allFinite() || !c.X_M_G.matrix().allFinite()) {
        rejected.push_back("result " + std::to_string(i) + " has a non-finite pose");
        continue;
      }
      if (r.grasp_pose) {
        candidates.push_back(c);
        continue;
      }
      if (detection_grasps) {
        rejected.push_back("result " + std::to_string(i) + " has no grasp pose");
        continue;
      }
      const std::vector<Candidate> own = OwnGrasps(r.workpiece_type_id, c);
      if (own.empty())
        rejected.push_back("result " + std::to_string(i) + " has no grasp pose and none of the function's " +
                           std::to_string(KnownGraspCount(r.workpiece_type_id)) + " grasps for type " +
                           std::to_string(r.workpiece_type_id) + " approaches within " +
                           std::to_string(static_cast<int>(cfg.max_grasp_tilt_deg)) +
                           " deg of straight down");
      candidates.insert(candidates.end(), own.begin(), own.end());
    } catch (const std::exception& e) {
      rejected.push_back("result " + std::to_string(i) + ": " + e.what());
    }
  }
  record.candidates = static_cast<int>(found.value->workpieces.size());
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const Candidate& a, const Candidate& b) { return a.graspability > b.graspability; });
  if (candidates.empty()) {
    // Two different situations for the upper application: nothing of this type is there (the bin is
    // cleared of it), or parts are there and none can be picked (someone must look); each result's reason.
    const std::string type = std::to_string(cmd.workpiece_type_id);
    if (found.value->workpieces.empty())
      return Failure(hi::subsystem::kWorkDetection,
                     "work detection found no workpiece of type " + type + " in the work area");
    std::string message = "work detection found " + std::to_string(found.value->workpieces.size()) +
                          " workpiece(s) of type " + type + " in the work area, none graspable (";
    for (size_t i = 0; i < rejected.size(); ++i) message += (i ? "; " : "") + rejected[i];
    message += ")";
    if (!found.status.message.empty()) message += ": " + found.status.message;
    return Failure(hi::subsystem::kWorkDetection, message);
  }

  // 2. Destination: where the workpiece's origin goes (world frame).
  std::optional<Eigen::Isometry3d> X_W_place;
  std::vector<hi::ErrorInfo> notes;
  if (ports.discharge_detection && cmd.discharge_candidate_area) {
    t0 = WallClock::now();
    const auto place = ports.discharge_detection->DetectDischargePosition(
        *cmd.discharge_candidate_area, cmd.workpiece_type_id,
        hi::CallOptions{cfg.discharge_timeout_s, *cancel});
    record.discharge_s = WallSeconds(t0);
    if (auto failure = Charge(t0)) return *failure;
    std::string problem;
    if (place.ok()) {
      try {
        const hi::FrameId sensor =
            cell.frames.Resolve(place.value->discharge_pose.frame_id, hi::FrameKind::kSensor);
        const Eigen::Isometry3d X =
            cell.frames.WorldFromFrame(sensor) * cell.frames.ToIsometry(place.value->discharge_pose);
        if (X.matrix().allFinite()) {
          X_W_place = X;
          record.destination = "discharge detection";
        } else {
          problem = "discharge detection returned a non-finite pose";
        }
      } catch (const std::exception& e) {
        problem = std::string("discharge detection returned an unusable pose: ") + e.what();
      }
    } else {
      problem = std::string("discharge detection failed (") + Text(hi::ToString(place.status.code)) +
                "): " + place.status.message;
    }
    if (!X_W_place) notes.push_back(Error(hi::subsystem::kDischargeDetection, problem));
  }
  if (!X_W_place && cmd.discharge_pose) {
    try {
      const hi::FrameId id = cell.frames.Resolve(cmd.discharge_pose->frame_id, hi::FrameKind::kWorld);
      X_W_place = cell.frames.WorldFromFrame(id) * cell.frames.ToIsometry(*cmd.discharge_pose);
      record.destination = "command discharge pose";
    } catch (const std::exception& e) {
      return Failure(hi::subsystem::kUpperApplication,
                     std::string("the command's discharge pose: ") + e.what());
    }
  }
  if (!X_W_place) {
    // The command must carry a destination the function can use (spec: the candidate area when a discharge
    // detection exists, else the pose): without one it is the upper application's; when the detection
    // failed and the command had no pose to fall back on, the detection is named first.
    WorkOutcome out;
    out.errors = notes;
    out.errors.push_back(Error(
        hi::subsystem::kUpperApplication,
        notes.empty() ? (ports.discharge_detection
                             ? "no destination: the command has neither a discharge pose nor a "
                               "discharge candidate area for the discharge detection subsystem"
                             : "no destination: the command has no discharge pose, and this cell has no "
                               "discharge detection subsystem for a candidate area")
                      : "no destination: discharge detection gave none and the command has no "
                        "discharge pose"));
    return out;
  }

  // 3. Plan, candidate by candidate.
  t0 = WallClock::now();
  const Eigen::Isometry3d X_base_W = cell.X_W_base.inverse();
  const Eigen::VectorXd q_start = CurrentQ();
  const planning::CollisionWorld planning_world =
      PlanningWorld(SensedWorldClearOf(q_start, ObstacleChecker()));
  SetPlanningWorld(planning_world);
  const Eigen::AlignedBox3d area = hi::AreaWorldBox(cell.frames, cmd.work_area);
  std::optional<planning::PickPlacePlan> plan;
  std::vector<std::string> reasons;
  for (Candidate c : candidates) {
    if (static_cast<int>(reasons.size()) >= cfg.max_candidates) break;
    if (std::optional<std::string> refused = FitToArm(c)) {
      reasons.push_back("candidate " + std::to_string(c.index) + ": " + *refused);
      continue;
    }
    // A vacuum cup is round: the grasp turned about the cup axis holds the part as well, and the wrist may
    // clear a wall one way and not another (quarter turns, while the approach is blocked or unreachable).
    const int turns = ports.gripper->kind() == hi::GripperKind::kVacuum ? 4 : 1;
    const Eigen::Isometry3d X_M_G_detected = c.X_M_G;
    Eigen::Isometry3d X_W_grasp;
    planning::PickPlacePlan attempt;
    for (int turn = 0; turn < turns; ++turn) {
      c.X_M_G = X_M_G_detected * Eigen::AngleAxisd(turn * M_PI / 2, Eigen::Vector3d::UnitZ());
      PrepareCarry(cmd.workpiece_type_id, c.X_M_G);
      SetPlanningWorld(planning_world);
      planning::PickPlaceRequest request;
      request.q_start = q_start;
      X_W_grasp = c.X_W_M * c.X_M_G;
      request.X_base_grasp = X_base_W * X_W_grasp;
      request.X_base_release = X_base_W * ReleasePart(cmd.workpiece_type_id, *X_W_place, c) * c.X_M_G;
      request.lift_height =
          std::max(cfg.lift_height, area.max().z() + cfg.lift_above_area - X_W_grasp.translation().z());
      request.place_distance = cfg.place_distance;
      // A steep grasp next to a wall may need a shorter straight approach: 100 %, 60 %, 35 % of the distance.
      for (const double share : {1.0, 0.6, 0.35}) {
        request.approach_distance = share * cfg.approach_distance;
        attempt = pick_place.Plan(
            request, planning::Termination::After(cfg.planning_time_s,
                                                  [token = *cancel] { return token.cancelled(); }));
        if (attempt.status != planning::PickPlaceStatus::kGraspUnreachable &&
            attempt.status != planning::PickPlaceStatus::kApproachBlocked)
          break;
      }
      if (attempt.status != planning::PickPlaceStatus::kGraspUnreachable &&
          attempt.status != planning::PickPlaceStatus::kApproachBlocked)
        break;
    }
    if (attempt.ok()) {
      plan = std::move(attempt);
      record.candidate_used = c.index;
      record.own_grasp = c.synthesised;
      break;
    }
    reasons.push_back("candidate " + std::to_string(c.index) + " at " + Mm(X_W_grasp.translation().x()) +
                      ", " + Mm(X_W_grasp.translation().y()) + ", " + Mm(X_W_grasp.translation().z()) +
                      ", tilt " + std::to_string(static_cast<int>(std::lround(TiltDeg(X_W_grasp)))) +
                      (c.synthesised ? " deg (the function's own grasp): " : " deg: ") +
                      planning::ToString(attempt.status) + " (" + attempt.message + ")");
    if (cancel && cancel->cancelled())
      return Failure(hi::subsystem::kManipulationFunction, "cancelled while planning");
  }
  record.planning_s += WallSeconds(t0);
  if (auto failure = Charge(t0)) return *failure;
  if (!plan) {
    std::string message =
        "none of the " + std::to_string(reasons.size()) + " best candidates can be picked and placed: ";
    for (size_t i = 0; i < reasons.size(); ++i) message += (i ? "; " : "") + reasons[i];
    WorkOutcome out = Failure(hi::subsystem::kManipulationFunction, message);
    out.errors.insert(out.errors.begin(), notes.begin(), notes.end());
    return out;
  }

  // 4. Monitoring areas from the swept volume of the whole plan.
  {
    std::vector<const planning::Trajectory*> motions;
    for (const planning::SegmentPlan& s : plan->segments) motions.push_back(s.trajectory.get());
    if (auto failure = SetMonitoringAreasFor(motions)) {
      failure->errors.insert(failure->errors.begin(), notes.begin(), notes.end());
      return *failure;
    }
  }

  // 5. Execute.
  for (size_t i = 0; i < plan->segments.size(); ++i) {
    const planning::SegmentPlan& segment = plan->segments[i];
    rest_of_plan.clear();
    for (size_t j = i + 1; j < plan->segments.size(); ++j)
      rest_of_plan.push_back(plan->segments[j].trajectory.get());
    const bool line = segment.name != "to_pregrasp" && segment.name != "transfer";
    if (auto failure = ExecuteSegment(segment, line)) {
      failure->errors.insert(failure->errors.begin(), notes.begin(), notes.end());
      return *failure;
    }
    if (segment.name == "approach") {
      const hi::HardwareStatus s = ports.gripper->Grip();
      if (s != hi::HardwareStatus::kOk)
        return Failure(hi::subsystem::kEndEffector,
                       std::string("grip: the end-effector reported ") + Text(hi::ToString(s)), true);
      if (auto failure = WaitGripper(true, "grip")) {
        // Leave the bin before reporting (the lift line is free: it was planned).
        ports.gripper->Release();
        if (!failure->fatal) ExecuteSegment(*plan->Find("lift"), true);
        return *failure;
      }
      record.gripped = true;
      if (carry_payload.mass > 0) controller.AttachPayload(carry_payload);
    } else if (segment.name == "place") {
      const hi::HardwareStatus s = ports.gripper->Release();
      controller.DetachPayload();
      if (s != hi::HardwareStatus::kOk)
        return Failure(hi::subsystem::kEndEffector,
                       std::string("release: the end-effector reported ") + Text(hi::ToString(s)), true);
      if (auto failure = WaitGripper(false, "release")) return *failure;
      record.released = true;
    } else if (segment.name == "lift" || segment.name == "transfer") {
      if (!ports.gripper->state().holding)
        return Failure(hi::subsystem::kEndEffector, "the part was lost during the " + segment.name);
    }
  }
  // Spec §2.4.1: errors say why the work failed; a success carries none. A discharge detection failure
  // that the command's pose made up for stays in the command's record.
  for (const hi::ErrorInfo& note : notes) record.notes.push_back(note.message);
  WorkOutcome out;
  out.success = true;
  return out;
}

PickPlaceRunner::PickPlaceRunner(FunctionCell cell, PickPlacePorts ports, PickPlaceConfig config)
    : config_(std::move(config)) {
  const std::string missing = ports.IsValid();
  if (!missing.empty()) throw std::invalid_argument("PickPlaceRunner: " + missing);
  if (!cell.model) throw std::invalid_argument("PickPlaceRunner: FunctionCell::model is required");
  std::string why;
  if (!config_.IsValid(&why)) throw std::invalid_argument("PickPlaceConfig: " + why);
  if (!config_.observe_q.empty() && static_cast<int>(config_.observe_q.size()) != cell.model->dof())
    throw std::invalid_argument("PickPlaceConfig: observe_q has " + std::to_string(config_.observe_q.size()) +
                                " joint positions, the robot has " + std::to_string(cell.model->dof()) +
                                " joints");
  impl_ = std::make_unique<Impl>(std::move(cell), ports, config_);
}

PickPlaceRunner::~PickPlaceRunner() = default;

WorkOutcome PickPlaceRunner::Run(const AcceptedCommand& command, const hi::CancellationToken& cancel) {
  impl_->cancel = &cancel;
  impl_->record = CommandRecord{};
  impl_->last_replan_failure.clear();
  impl_->record.command_id = command.command.command_id;
  WorkOutcome out;
  try {
    out = impl_->RunCommand(command);
  } catch (const std::exception& e) {
    out = Failure(hi::subsystem::kManipulationFunction, std::string("internal error: ") + e.what());
  }
  impl_->record.success = out.success;
  if (!out.errors.empty()) impl_->record.failure = out.errors.back().message;
  std::lock_guard<std::mutex> lock(impl_->records_mutex);
  impl_->records.push_back(impl_->record);
  impl_->cancel = nullptr;
  return out;
}

bool PickPlaceRunner::Recover(std::string* why) {
  // The arm may still be braking after the stop: give it up to 2 s of cycles to come to rest.
  hi::ArmHardware& arm = *impl_->ports.arm;
  hi::HardwareStatus s = arm.Recover();
  for (int i = 0; s != hi::HardwareStatus::kOk && i < static_cast<int>(2.0 / arm.period_s()); ++i) {
    arm.AwaitNextCycle();
    s = arm.Recover();
  }
  if (s != hi::HardwareStatus::kOk) {
    if (why) *why = std::string("the arm still reports ") + Text(hi::ToString(s));
    return false;
  }
  // The stop left the arm away from the reference: hold where it is now.
  impl_->ports.arm->Read(impl_->state);
  impl_->controller.HoldAt(impl_->state.position);
  impl_->controller.ClearFault();
  impl_->has_reference = true;
  return true;
}

std::optional<std::string> PickPlaceRunner::HardwareFault() {
  const hi::HardwareStatus arm = impl_->ports.arm->status();
  if (arm != hi::HardwareStatus::kOk) return "the arm reports " + Text(hi::ToString(arm));
  const hi::HardwareStatus tool = impl_->ports.gripper->state().status;
  if (tool != hi::HardwareStatus::kOk) return "the end-effector reports " + Text(hi::ToString(tool));
  return std::nullopt;
}

void PickPlaceRunner::SetTickObserver(TickObserver observer) { impl_->observer = std::move(observer); }
void PickPlaceRunner::SetTrajectoryObserver(std::function<void(const control::JointTrajectory&)> observer) {
  impl_->trajectory_observer = std::move(observer);
}

std::vector<CommandRecord> PickPlaceRunner::records() const {
  std::lock_guard<std::mutex> lock(impl_->records_mutex);
  return impl_->records;
}

}  // namespace hcm::manipulation
