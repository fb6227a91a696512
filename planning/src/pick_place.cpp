#include "hcm/planning/pick_place.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>

#include "exact_hook.hpp"
#include "hcm/planning/time_optimal.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::planning {

namespace {

using Clock = std::chrono::steady_clock;

// At least 1 ms for each motion (as much as is left, else the planner would not start).
Termination AtLeastAMillisecond(const Termination& termination) {
  return termination.WithDeadline(Termination::DeadlineAfter(std::max(1e-3, termination.RemainingSeconds())));
}

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

bool FinitePose(const Eigen::Isometry3d& X) { return X.matrix().allFinite(); }

// X shifted by `d` along its own z axis (negative d: back along the approach axis).
Eigen::Isometry3d AlongZ(const Eigen::Isometry3d& X, double d) {
  Eigen::Isometry3d out = X;
  out.translation() += d * X.linear().col(2);
  return out;
}

Eigen::Isometry3d Raised(const Eigen::Isometry3d& X, double h) {
  Eigen::Isometry3d out = X;
  out.translation().z() += h;
  return out;
}

}  // namespace

std::string DescribeCollision(const SphereChecker& checker, const robot::RobotModel& model,
                              const Eigen::VectorXd& q) {
  Contact worst;
  const double d = checker.Clearance(q, &worst);
  if (worst.a < 0) return "";
  const std::string a = model.links()[checker.sphere_link(worst.a)].name;
  // A contact inside the checker's margins only (d >= 0) is "within" the other body, not "into" it.
  const long mm = std::lround(std::abs(d) * 1e3);
  const std::string relation =
      d < 0 ? std::to_string(mm) + " mm into" : "within " + std::to_string(mm) + " mm of";
  if (worst.self)
    return "link '" + a + "' " + relation + " link '" + model.links()[checker.sphere_link(worst.b)].name +
           "'";
  const auto& obstacles = checker.world().primitives();
  const std::string b =
      worst.b >= 0 && worst.b < static_cast<int>(obstacles.size()) ? obstacles[worst.b].name : "?";
  return "link '" + a + "' " + relation + " obstacle '" + b + "'";
}

// ---------------------------------------------------------------------------------------------------------
// TcpIk

struct TcpIk::Impl {
  explicit Impl(const robot::RobotModel& m) : model(m), data(m) {
    const std::string& type = m.analytic_ik().type;
    if (type == "ur6r") {
      ur.emplace(m);
      name = "ur-analytic";
    } else if (type == "scara") {
      scara.emplace(m);
      name = "scara-analytic";
    } else {
      robot::NumericIkOptions o;
      o.max_solutions = 8;
      o.max_seeds = 40;
      o.position_tolerance = 1e-6;
      o.orientation_tolerance = 1e-6;
      numeric.emplace(m, o);
      name = "numeric";
    }
  }
  const robot::RobotModel& model;
  robot::RobotData data;
  std::optional<robot::UrAnalyticIk> ur;
  std::optional<robot::ScaraAnalyticIk> scara;
  std::optional<robot::NumericIk> numeric;
  const char* name = "";
  std::string last_failure;
};

TcpIk::TcpIk(const robot::RobotModel& model) : impl_(std::make_unique<Impl>(model)) {}
TcpIk::~TcpIk() = default;
const char* TcpIk::method() const { return impl_->name; }
const robot::RobotModel& TcpIk::model() const { return impl_->model; }
const std::string& TcpIk::last_failure() const { return impl_->last_failure; }

std::optional<Eigen::Vector3d> FixedToolAxis(const robot::RobotModel& model) {
  if (model.analytic_ik().type != "scara") return std::nullopt;
  robot::RobotData data(model);
  robot::ForwardKinematics(model, data, Eigen::VectorXd::Zero(model.dof()));
  return data.X_base_tcp.linear().col(2);
}

std::optional<Eigen::Isometry3d> AlignToolAxis(const Eigen::Isometry3d& X, const Eigen::Vector3d& axis,
                                               double tolerance, double* tilt) {
  const Eigen::Vector3d z = X.linear().col(2);
  const double angle = std::acos(std::clamp(z.dot(axis), -1.0, 1.0));
  if (tilt) *tilt = angle;
  if (!(angle <= tolerance)) return std::nullopt;
  Eigen::Isometry3d out = X;
  out.linear() = (Eigen::Quaterniond::FromTwoVectors(z, axis) * Eigen::Quaterniond(X.linear()))
                     .normalized()
                     .toRotationMatrix();
  return out;
}

std::vector<Eigen::VectorXd> TcpIk::Solve(const Eigen::Isometry3d& X_base_tcp,
                                          const Eigen::VectorXd& q_reference) {
  robot::IkResult r;
  if (impl_->ur) {
    r = impl_->ur->Solve(X_base_tcp);
  } else if (impl_->scara) {
    r = impl_->scara->Solve(X_base_tcp);
  } else {
    r = impl_->numeric->Solve(X_base_tcp, q_reference);
  }
  if (r.solutions.empty()) {
    impl_->last_failure = "outside what the arm can reach (" + std::string(impl_->name) +
                          " IK: " + (r.message.empty() ? std::string(robot::ToString(r.status)) : r.message) +
                          ")";
  } else {
    impl_->last_failure.clear();
  }
  // Each branch shifted by 2π where the range allows, towards the reference, then sorted by distance.
  std::vector<std::pair<double, Eigen::VectorXd>> ranked;
  for (const Eigen::VectorXd& q : r.solutions) {
    const auto shifted = robot::ChooseSolution(impl_->model, {q}, q_reference);
    if (shifted) ranked.emplace_back((*shifted - q_reference).norm(), *shifted);
  }
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Eigen::VectorXd> out;
  for (auto& [d, q] : ranked) out.push_back(std::move(q));
  return out;
}

std::optional<Eigen::VectorXd> TcpIk::SolveNear(const Eigen::Isometry3d& X_base_tcp,
                                                const Eigen::VectorXd& q_near) {
  std::vector<Eigen::VectorXd> all = Solve(X_base_tcp, q_near);
  if (all.empty()) return std::nullopt;
  return all.front();
}

// ---------------------------------------------------------------------------------------------------------

const char* ToString(PickPlaceStatus status) {
  switch (status) {
    case PickPlaceStatus::kSuccess:
      return "success";
    case PickPlaceStatus::kInvalidRequest:
      return "invalid_request";
    case PickPlaceStatus::kGraspUnreachable:
      return "grasp_unreachable";
    case PickPlaceStatus::kApproachBlocked:
      return "approach_blocked";
    case PickPlaceStatus::kPlaceUnreachable:
      return "place_unreachable";
    case PickPlaceStatus::kTransferFailed:
      return "transfer_failed";
    case PickPlaceStatus::kTimeLimit:
      return "time_limit";
    case PickPlaceStatus::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

bool PickPlaceRequest::IsValid(int dof, std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (q_start.size() != dof)
    return fail("q_start has " + std::to_string(q_start.size()) + " entries, the robot has " +
                std::to_string(dof));
  if (!q_start.allFinite()) return fail("q_start is not finite");
  if (!FinitePose(X_base_grasp)) return fail("the grasp pose is not finite");
  if (!FinitePose(X_base_release)) return fail("the release pose is not finite");
  if (!(approach_distance > 0.0)) return fail("approach_distance must be > 0 m");
  if (!(lift_height > 0.0)) return fail("lift_height must be > 0 m");
  if (!(place_distance > 0.0)) return fail("place_distance must be > 0 m");
  return true;
}

bool PickPlaceOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(max_line_deviation > 0.0)) return fail("max_line_deviation must be > 0 m");
  if (!(line_step > 0.0)) return fail("line_step must be > 0 m");
  if (!(max_joint_jump > 0.0)) return fail("max_joint_jump must be > 0 rad");
  if (!(max_carry_tilt > 0.0)) return fail("max_carry_tilt must be > 0 rad");
  if (carry_attempts < 1) return fail("carry_attempts must be >= 1");
  return true;
}

SegmentTraits TraitsOf(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::kFreeMotion:
    case SegmentKind::kToPregrasp:
      return {};
    case SegmentKind::kLine:
    case SegmentKind::kRetreat:
      return {true, false, GripperAction::kNone, false};
    case SegmentKind::kApproach:
      return {true, true, GripperAction::kGrip, false};
    case SegmentKind::kLift:
      return {true, false, GripperAction::kNone, true};
    case SegmentKind::kTransfer:
      return {false, false, GripperAction::kNone, true};
    case SegmentKind::kPlace:
      return {true, true, GripperAction::kRelease, false};
  }
  return {};
}

const char* ToString(SegmentKind kind) {
  switch (kind) {
    case SegmentKind::kFreeMotion:
      return "free";
    case SegmentKind::kLine:
      return "line";
    case SegmentKind::kToPregrasp:
      return "to_pregrasp";
    case SegmentKind::kApproach:
      return "approach";
    case SegmentKind::kLift:
      return "lift";
    case SegmentKind::kTransfer:
      return "transfer";
    case SegmentKind::kPlace:
      return "place";
    case SegmentKind::kRetreat:
      return "retreat";
  }
  return "unknown";
}

const SegmentPlan* PickPlacePlan::Find(SegmentKind kind) const {
  for (const SegmentPlan& s : segments)
    if (s.kind == kind) return &s;
  return nullptr;
}

const SegmentPlan* PickPlacePlan::Find(const std::string& name) const {
  for (const SegmentPlan& s : segments)
    if (s.name == name) return &s;
  return nullptr;
}

PickPlacePlanner::PickPlacePlanner(MotionPlanner& free_space, const SphereChecker& line_checker, TcpIk& ik,
                                   PickPlaceOptions options)
    : free_space_(free_space), line_checker_(line_checker), ik_(ik), options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("PickPlaceOptions: " + why);
}

std::optional<SegmentPlan> PickPlacePlanner::PlanLine(const std::string& name, const Eigen::VectorXd& q_from,
                                                      const Eigen::Isometry3d& X_from,
                                                      const Eigen::Isometry3d& X_to, std::string* why) {
  const auto t0 = Clock::now();
  auto t_stage = t0;
  std::vector<StageTiming> timings;
  auto stage = [&](const char* stage_name) {
    const auto now = Clock::now();
    timings.push_back({stage_name, std::chrono::duration<double>(now - t_stage).count()});
    t_stage = now;
  };
  const robot::RobotModel& model = ik_.model();
  robot::RobotData data(model);
  const double length = (X_to.translation() - X_from.translation()).norm();
  const Eigen::Quaterniond r_from(X_from.linear()), r_to(X_to.linear());
  auto on_line = [&](double s) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = r_from.slerp(s, r_to).toRotationMatrix();
    X.translation() = (1.0 - s) * X_from.translation() + s * X_to.translation();
    return X;
  };
  // Dense waypoints on the branch of q_from.
  const int n = std::max(1, static_cast<int>(std::ceil(length / options_.line_step)));
  std::vector<Eigen::VectorXd> waypoints{q_from};
  for (int i = 1; i <= n; ++i) {
    const auto q = ik_.SolveNear(on_line(static_cast<double>(i) / n), waypoints.back());
    if (!q) {
      if (why)
        *why = name + ": the line leaves what the arm can reach " +
               std::to_string(static_cast<int>(std::lround(1e3 * length * i / n))) + " mm along it (" +
               ik_.last_failure() + ")";
      return std::nullopt;
    }
    if ((*q - waypoints.back()).cwiseAbs().maxCoeff() > options_.max_joint_jump) {
      if (why) *why = name + ": the IK branch changes along the line (a singularity or joint limit)";
      return std::nullopt;
    }
    waypoints.push_back(*q);
  }
  stage("ik");
  // The fewest waypoints whose joint-space lines keep the TCP on the Cartesian line: from each kept waypoint,
  // the farthest dense waypoint that the plain joint line reaches within max_line_deviation (1 mm checks).
  const Eigen::Vector3d a = X_from.translation(), ab = X_to.translation() - X_from.translation();
  // Whether the joint line from qa to qb keeps the TCP within max_line_deviation (stops at the first sample
  // that does not).
  auto within_deviation = [&](const Eigen::VectorXd& qa, const Eigen::VectorXd& qb, double span) {
    const int checks = std::max(2, static_cast<int>(std::ceil(span / 0.001)));
    for (int i = 0; i <= checks; ++i) {
      const double s = static_cast<double>(i) / checks;
      robot::ForwardKinematics(model, data, (1.0 - s) * qa + s * qb);
      const Eigen::Vector3d p = data.X_base_tcp.translation();
      const double u = ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
      if ((p - (a + u * ab)).norm() > options_.max_line_deviation) return false;
    }
    return true;
  };
  const Eigen::VectorXd q_end = waypoints.back();
  std::vector<Eigen::VectorXd> path{q_from};
  for (size_t i = 0; i + 1 < waypoints.size();) {
    size_t j = i + 1;
    while (j + 1 < waypoints.size() &&
           within_deviation(waypoints[i], waypoints[j + 1], length * static_cast<double>(j + 1 - i) / n))
      ++j;
    path.push_back(waypoints[j]);
    i = j;
  }
  stage("reduce");
  SegmentPlan seg;
  seg.name = name;
  seg.kind = SegmentKind::kLine;
  seg.q_start = q_from;
  seg.q_end = q_end;
  seg.method = path.size() == 2 ? "joint-line" : "ik-waypoints(" + std::to_string(path.size()) + ")";
  // Collision along the path at the planner's edge resolution.
  const double resolution = free_space_.config().edge_resolution;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const int steps =
        std::max(1, static_cast<int>(std::ceil((path[i + 1] - path[i]).cwiseAbs().maxCoeff() / resolution)));
    for (int k = 0; k <= steps; ++k) {
      const double s = static_cast<double>(k) / steps;
      const Eigen::VectorXd q = (1.0 - s) * path[i] + s * path[i + 1];
      if (!line_checker_.IsValid(q)) {
        if (why)
          *why = name +
                 ": the straight line collides with the cell: " + DescribeCollision(line_checker_, model, q);
        return std::nullopt;
      }
    }
  }
  stage("check");
  // Timed without stopping at the interior waypoints when the blended path that is executed keeps the TCP
  // within max_line_deviation of the line, is collision-free and passes the 1 kHz validation (limits and
  // collisions), else the polyline, resting at each.
  TimeOptimalOptions timing;
  timing.blend.max_deviation = 0.01;  // rad, halved while the blended path is rejected
  const BlendedTimingResult timed =
      ChooseBlendedTiming(path, free_space_.limits(), timing, [&](const TimeOptimalTrajectory& t) {
        const std::vector<Eigen::VectorXd> samples = t.SamplePath(std::min(resolution, 0.001));
        Eigen::MatrixXd states(model.dof(), static_cast<Eigen::Index>(samples.size()));
        for (size_t k = 0; k < samples.size(); ++k) {
          robot::ForwardKinematics(model, data, samples[k]);
          const Eigen::Vector3d p = data.X_base_tcp.translation();
          const double u =
              ab.squaredNorm() > 0 ? std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
          if ((p - (a + u * ab)).norm() > options_.max_line_deviation) return false;
          states.col(static_cast<Eigen::Index>(k)) = samples[k];
        }
        if (!line_checker_.AllValid(states)) return false;  // the same verdicts as IsValid, in SIMD lanes
        return ValidateTrajectory(t, line_checker_, free_space_.limits(), model.PositionMin(),
                                  model.PositionMax())
            .valid;
      });
  seg.trajectory = timed.trajectory;
  if (timed.blended) seg.method += "+blended";
  stage("timing");
  // The exact geometry (FCL) at 1 kHz against the line checker's world, as the MotionPlanner does.
  std::string exact_why;
  if (free_space_.config().exact_validation &&
      !ExactCheckAgainst(model, line_checker_.world(), *seg.trajectory, line_checker_.options().world_margin,
                         free_space_.limits(), &exact_why)) {
    if (why) *why = name + ": the straight line " + exact_why;
    return std::nullopt;
  }
  stage("exact");
  seg.timings = std::move(timings);
  seg.planning_seconds = Seconds(t0);
  return seg;
}

std::optional<SegmentPlan> PickPlacePlanner::PlanCarry(const std::string& name, const Eigen::VectorXd& q_from,
                                                       const Eigen::VectorXd& q_to, double time_limit_s,
                                                       std::string* why, const WarmStart* warm) {
  if (!(time_limit_s > 0.0)) {
    if (why) *why = name + ": time_limit_s must be > 0";
    return std::nullopt;
  }
  return PlanCarry(name, q_from, q_to, Termination::After(time_limit_s), why, warm);
}

std::optional<SegmentPlan> PickPlacePlanner::PlanCarry(const std::string& name, const Eigen::VectorXd& q_from,
                                                       const Eigen::VectorXd& q_to,
                                                       const Termination& termination, std::string* why,
                                                       const WarmStart* warm) {
  const auto remaining = [&] { return termination.Cancelled() ? 0.0 : termination.RemainingSeconds(); };
  const auto tilt_ok = [&](const SegmentPlan& seg) {
    const double tilt = MaxToolTilt(*seg.trajectory);
    if (tilt <= options_.max_carry_tilt) return true;
    if (why)
      *why = name + ": the tool tilts " + std::to_string(static_cast<int>(std::lround(tilt * 180.0 / M_PI))) +
             " deg from down while carrying (limit " +
             std::to_string(static_cast<int>(std::lround(options_.max_carry_tilt * 180.0 / M_PI))) + " deg)";
    return false;
  };
  for (int attempt = 0; attempt < options_.carry_attempts && remaining() > 0.0; ++attempt) {
    std::optional<SegmentPlan> carry;
    if (attempt == 0) {
      carry = PlanFreeWith(carry_space(), name, q_from, q_to, AtLeastAMillisecond(termination), why, warm);
      if (!carry) return std::nullopt;
      if (tilt_ok(*carry)) return carry;
      continue;
    }
    // Tipping the part: up in a straight TCP line, across at a height (15 cm more each attempt above the
    // higher end), down in a straight line onto the goal; the lines keep the tool's orientation.
    const robot::RobotModel& model = ik_.model();
    robot::RobotData data(model);
    robot::ForwardKinematics(model, data, q_from);
    const Eigen::Isometry3d X_from = data.X_base_tcp;
    robot::ForwardKinematics(model, data, q_to);
    const Eigen::Isometry3d X_to = data.X_base_tcp;
    const double height = std::max(X_from.translation().z(), X_to.translation().z()) + 0.15 * attempt;
    Eigen::Isometry3d X_up = X_from, X_over = X_to;
    X_up.translation().z() = height;
    X_over.translation().z() = height;
    std::optional<SegmentPlan> up = PlanLine(name, q_from, X_from, X_up, why);
    if (!up) continue;
    const std::optional<Eigen::VectorXd> q_over = ik_.SolveNear(X_over, q_to);
    if (!q_over) continue;
    std::optional<SegmentPlan> down = PlanLine(name, *q_over, X_over, X_to, why);
    if (!down || (down->q_end - q_to).cwiseAbs().maxCoeff() > 1e-6) continue;
    std::optional<SegmentPlan> across =
        PlanFreeWith(carry_space(), name, up->q_end, *q_over, AtLeastAMillisecond(termination), why);
    if (!across || !tilt_ok(*across)) continue;
    SegmentPlan seg = *across;
    seg.path.clear();  // three motions, not one planner path
    seg.q_start = q_from;
    seg.q_end = q_to;
    seg.trajectory = std::make_shared<SequenceTrajectory>(
        std::vector<std::shared_ptr<const Trajectory>>{up->trajectory, across->trajectory, down->trajectory});
    // The lines were checked against the static cell only: the whole motion against everything the carry
    // planner knows (sensed obstacles, the held part), every 10 ms.
    bool clear = true;
    Eigen::VectorXd q(model.dof());
    for (double t = 0.0; clear && t <= seg.trajectory->duration() + 1e-9; t += 0.01) {
      seg.trajectory->Evaluate(t, &q, nullptr, nullptr, nullptr);
      clear = carry_space().checker().IsValid(q);
    }
    if (!clear) {
      if (why) *why = name + ": the way up, across and down collides with a sensed obstacle";
      continue;
    }
    seg.method = "up " + up->method + ", across " + across->method + " " +
                 std::to_string(static_cast<int>(std::lround(100 * (height - X_from.translation().z())))) +
                 " cm up, down " + down->method;
    seg.planning_seconds = up->planning_seconds + across->planning_seconds + down->planning_seconds;
    return seg;
  }
  return std::nullopt;
}

double PickPlacePlanner::MaxToolTilt(const Trajectory& trajectory) const {
  const robot::RobotModel& model = ik_.model();
  robot::RobotData data(model);
  Eigen::VectorXd q(model.dof());
  double worst = 0.0;
  for (double t = 0.0;; t += 0.01) {
    trajectory.Evaluate(std::min(t, trajectory.duration()), &q, nullptr, nullptr, nullptr);
    robot::ForwardKinematics(model, data, q);
    worst = std::max(worst, std::acos(std::clamp(-data.X_base_tcp.linear()(2, 2), -1.0, 1.0)));
    if (t >= trajectory.duration()) break;
  }
  return worst;
}

std::optional<SegmentPlan> PickPlacePlanner::PlanFree(const std::string& name, const Eigen::VectorXd& q_from,
                                                      const Eigen::VectorXd& q_to, double time_limit_s,
                                                      std::string* why, const WarmStart* warm) {
  if (!(time_limit_s > 0.0)) {
    if (why) *why = name + ": time_limit_s must be > 0";
    return std::nullopt;
  }
  return PlanFreeWith(free_space_, name, q_from, q_to, Termination::After(time_limit_s), why, warm);
}

std::optional<SegmentPlan> PickPlacePlanner::PlanFree(const std::string& name, const Eigen::VectorXd& q_from,
                                                      const Eigen::VectorXd& q_to,
                                                      const Termination& termination, std::string* why,
                                                      const WarmStart* warm) {
  return PlanFreeWith(free_space_, name, q_from, q_to, termination, why, warm);
}

std::optional<SegmentPlan> PickPlacePlanner::PlanFreeWith(MotionPlanner& planner, const std::string& name,
                                                          const Eigen::VectorXd& q_from,
                                                          const Eigen::VectorXd& q_to,
                                                          const Termination& termination, std::string* why,
                                                          const WarmStart* warm) {
  const Eigen::VectorXd rest = Eigen::VectorXd::Zero(q_from.size());
  const PlanOutcome plan =
      warm ? planner.PlanFromState(q_from, rest, rest, q_to, options_.method, termination, warm)
           : planner.Plan(q_from, q_to, options_.method, termination);
  if (!plan.ok()) {
    if (why)
      *why = name + ": " + ToString(plan.status) + (plan.message.empty() ? "" : " (" + plan.message + ")");
    return std::nullopt;
  }
  SegmentPlan seg;
  seg.name = name;
  seg.trajectory = plan.trajectory;
  seg.q_start = q_from;
  seg.q_end = q_to;
  seg.method = plan.method;
  seg.planning_seconds = plan.total_seconds;
  seg.path = plan.path;
  seg.timings = plan.timings;
  return seg;
}

PickPlacePlan PickPlacePlanner::Plan(const PickPlaceRequest& request, double time_limit_s) {
  if (!(time_limit_s > 0.0)) {
    PickPlacePlan out;
    out.status = PickPlaceStatus::kInvalidRequest;
    out.message = "time_limit_s must be > 0";
    return out;
  }
  return Plan(request, Termination::After(time_limit_s));
}

PickPlacePlan PickPlacePlanner::Plan(const PickPlaceRequest& request, const Termination& termination) {
  const auto t0 = Clock::now();
  PickPlacePlan out;
  auto finish = [&](PickPlaceStatus status, std::string message) {
    out.status = status;
    out.message = std::move(message);
    out.total_seconds = Seconds(t0);
    if (status != PickPlaceStatus::kSuccess) out.segments.clear();
    return out;
  };
  std::string why;
  if (!request.IsValid(ik_.model().dof(), &why)) return finish(PickPlaceStatus::kInvalidRequest, why);
  if (termination.deadline() == Termination::Clock::time_point::max())
    return finish(PickPlaceStatus::kInvalidRequest, "the termination has no deadline");
  auto remaining = [&] { return termination.RemainingSeconds(); };
  auto stopped = [&]() -> std::optional<PickPlacePlan> {
    if (termination.Cancelled())
      return finish(PickPlaceStatus::kCancelled, "cancelled by the caller while planning");
    if (remaining() <= 0.0) return finish(PickPlaceStatus::kTimeLimit, "time limit reached while planning");
    return std::nullopt;
  };

  const Eigen::Isometry3d X_pregrasp = AlongZ(request.X_base_grasp, -request.approach_distance);
  const Eigen::Isometry3d X_lift = Raised(request.X_base_grasp, request.lift_height);
  const Eigen::Isometry3d X_preplace = AlongZ(request.X_base_release, -request.place_distance);

  // The furthest stage any branch combination reached decides the status, with that stage's last failure.
  enum Stage { kNoFreePregrasp = 0, kPickLinesFailed, kPlaceFailed, kFreeSpaceFailed };
  int reached = kNoFreePregrasp;
  std::string failure[4] = {"the pre-grasp configuration collides on every IK branch", "", "", ""};
  auto note = [&](int stage, const std::string& why_here) {
    reached = std::max(reached, stage);
    failure[stage] = why_here;
  };

  const std::vector<Eigen::VectorXd> pre = ik_.Solve(X_pregrasp, request.q_start);
  if (pre.empty())
    return finish(PickPlaceStatus::kGraspUnreachable, "the pre-grasp pose is " + ik_.last_failure());
  for (const Eigen::VectorXd& q_pre : pre) {
    if (auto stop = stopped()) return *stop;
    if (!free_space_.checker().IsValid(q_pre)) {
      if (reached == kNoFreePregrasp && failure[0].find('(') == std::string::npos)
        failure[0] +=
            " (nearest branch: " + DescribeCollision(free_space_.checker(), ik_.model(), q_pre) + ")";
      continue;
    }
    auto approach = PlanLine("approach", q_pre, X_pregrasp, request.X_base_grasp, &why);
    std::optional<SegmentPlan> lift;
    if (approach) lift = PlanLine("lift", approach->q_end, request.X_base_grasp, X_lift, &why);
    if (!lift) {
      note(kPickLinesFailed, why);
      continue;
    }
    const std::vector<Eigen::VectorXd> pre_place = ik_.Solve(X_preplace, lift->q_end);
    if (pre_place.empty())
      return finish(PickPlaceStatus::kPlaceUnreachable, "the pre-place pose is " + ik_.last_failure());
    note(kPlaceFailed, "the pre-place configuration collides on every IK branch");
    for (const Eigen::VectorXd& q_pp : pre_place) {
      if (auto stop = stopped()) return *stop;
      if (!carry_space().checker().IsValid(q_pp)) {
        if (failure[kPlaceFailed].find('(') == std::string::npos)
          failure[kPlaceFailed] +=
              " (nearest branch: " + DescribeCollision(carry_space().checker(), ik_.model(), q_pp) + ")";
        continue;
      }
      auto place = PlanLine("place", q_pp, X_preplace, request.X_base_release, &why);
      std::optional<SegmentPlan> retreat;
      if (place) retreat = PlanLine("retreat", place->q_end, request.X_base_release, X_preplace, &why);
      if (!retreat) {
        note(kPlaceFailed, why);
        continue;
      }
      ++out.branch_combinations_tried;
      // Up to this branch's lift configuration and down: out of the container and back in (options).
      WarmStart via;
      via.path = {request.q_start, lift->q_end, q_pre};
      auto to_pre = PlanFreeWith(
          free_space_, "to_pregrasp", request.q_start, q_pre,
          termination.WithDeadline(Termination::DeadlineAfter(std::max(1e-3, 0.5 * remaining()))), &why,
          options_.seed_through_lift ? &via : nullptr);
      if (to_pre && options_.seed_through_lift && to_pre->method.rfind("straight-line", 0) != 0)
        to_pre->method = "via lift: " + to_pre->method;
      if (!to_pre) {  // independent of the place branch: try the next pick branch
        if (termination.Cancelled()) return *stopped();
        note(kFreeSpaceFailed, why);
        break;
      }
      const std::optional<SegmentPlan> transfer =
          PlanCarry("transfer", lift->q_end, q_pp, AtLeastAMillisecond(termination), &why);
      if (!transfer) {
        if (termination.Cancelled()) return *stopped();
        note(kFreeSpaceFailed, why);
        continue;
      }
      out.segments = {*to_pre, *approach, *lift, *transfer, *place, *retreat};
      constexpr SegmentKind kRoles[] = {SegmentKind::kToPregrasp, SegmentKind::kApproach,
                                        SegmentKind::kLift,       SegmentKind::kTransfer,
                                        SegmentKind::kPlace,      SegmentKind::kRetreat};
      for (size_t i = 0; i < out.segments.size(); ++i) out.segments[i].kind = kRoles[i];
      return finish(PickPlaceStatus::kSuccess, "");
    }
  }
  static constexpr PickPlaceStatus kByStage[4] = {
      PickPlaceStatus::kGraspUnreachable, PickPlaceStatus::kApproachBlocked,
      PickPlaceStatus::kPlaceUnreachable, PickPlaceStatus::kTransferFailed};
  return finish(kByStage[reached], failure[reached]);
}

}  // namespace hcm::planning
