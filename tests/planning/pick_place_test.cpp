// PickPlacePlanner on the UR5e with its vacuum tool over a table: the six segments chain exactly, the
// approach and lift follow straight TCP lines, and unreachable or blocked requests say so.
#include "hcm/planning/pick_place.hpp"

#include <gtest/gtest.h>

#include "hcm/geometry/primitives.hpp"
#include "hcm/planning/time_optimal.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::planning {
namespace {

class PickPlaceTest : public testing::Test {
 protected:
  PickPlaceTest()
      : model_(robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) +
                                               "/datasets/robots/ur5e_vacuum.urdf")),
        disabled_(robot::DisabledCollisionPairs(model_, {})),
        limits_(
            LimitsFromModel(model_, Eigen::VectorXd::Constant(6, 3.0), Eigen::VectorXd::Constant(6, 30.0))),
        planner_(model_, disabled_, limits_),
        line_checker_(model_, disabled_),
        ik_(model_) {
    // A table top at z = -0.02 (the base stands on it through a hole) and a post between pick and place.
    world_.Add(Primitive::Box("table", Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.0, -0.045)),
                              Eigen::Vector3d(0.4, 0.8, 0.05)));
    planner_.SetWorld(world_);
    line_checker_.SetWorld(world_);
    q_start_.resize(6);
    q_start_ << 0.0, -1.4, 1.6, -1.77, -1.5708, 0.0;
  }
  // TCP pointing straight down at (x, y, z).
  static Eigen::Isometry3d Down(double x, double y, double z) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    X.translation() = Eigen::Vector3d(x, y, z);
    return X;
  }
  // From q_start_, grasping and releasing with the TCP straight down at the given points.
  PickPlaceRequest DownRequest(const Eigen::Vector3d& grasp, const Eigen::Vector3d& release) const {
    PickPlaceRequest request;
    request.q_start = q_start_;
    request.X_base_grasp = Down(grasp.x(), grasp.y(), grasp.z());
    request.X_base_release = Down(release.x(), release.y(), release.z());
    return request;
  }
  Eigen::Vector3d Tcp(const Eigen::VectorXd& q) {
    robot::RobotData data(model_);
    robot::ForwardKinematics(model_, data, q);
    return data.X_base_tcp.translation();
  }

  robot::RobotModel model_;
  std::vector<robot::LinkPair> disabled_;
  KinematicLimits limits_;
  CollisionWorld world_;
  MotionPlanner planner_;
  SphereChecker line_checker_;
  TcpIk ik_;
  Eigen::VectorXd q_start_;
};

TEST_F(PickPlaceTest, SixSegmentsChainAndTheLinesAreStraight) {
  EXPECT_STREQ(ik_.method(), "ur-analytic");
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  PickPlaceRequest request;
  request.q_start = q_start_;
  request.X_base_grasp = Down(0.5, 0.1, 0.03);
  request.X_base_release = Down(0.5, -0.2, 0.06);
  const PickPlacePlan plan = pp.Plan(request, 5.0);
  ASSERT_TRUE(plan.ok()) << ToString(plan.status) << ": " << plan.message;
  ASSERT_EQ(plan.segments.size(), 6u);
  const std::vector<std::string> names = {"to_pregrasp", "approach", "lift", "transfer", "place", "retreat"};
  Eigen::VectorXd q = q_start_;
  for (size_t i = 0; i < names.size(); ++i) {
    const SegmentPlan& s = plan.segments[i];
    EXPECT_EQ(s.name, names[i]);
    ASSERT_TRUE(s.trajectory);
    Eigen::VectorXd a(6), b(6);
    s.trajectory->Evaluate(0.0, &a, nullptr, nullptr, nullptr);
    s.trajectory->Evaluate(s.trajectory->duration(), &b, nullptr, nullptr, nullptr);
    EXPECT_LT((a - q).cwiseAbs().maxCoeff(), 1e-9) << s.name << " does not start where the last one ended";
    EXPECT_LT((b - s.q_end).cwiseAbs().maxCoeff(), 1e-9) << s.name;
    q = b;
  }
  EXPECT_NE(plan.Find("approach"), nullptr);
  EXPECT_EQ(plan.Find("nope"), nullptr);
  // The grasp and release are reached exactly; the approach stays within 2 mm of its line.
  EXPECT_LT((Tcp(plan.Find("approach")->q_end) - request.X_base_grasp.translation()).norm(), 1e-6);
  EXPECT_LT((Tcp(plan.Find("place")->q_end) - request.X_base_release.translation()).norm(), 1e-6);
  const SegmentPlan& approach = *plan.Find("approach");
  const Eigen::Vector3d top = request.X_base_grasp.translation() + Eigen::Vector3d(0, 0, 0.08);
  for (int i = 0; i <= 50; ++i) {
    Eigen::VectorXd qi(6);
    approach.trajectory->Evaluate(approach.trajectory->duration() * i / 50.0, &qi, nullptr, nullptr, nullptr);
    const Eigen::Vector3d p = Tcp(qi);
    EXPECT_LT(std::hypot(p.x() - top.x(), p.y() - top.y()), 0.002 + 1e-9) << "sample " << i;
    EXPECT_GE(p.z(), request.X_base_grasp.translation().z() - 1e-6);
    EXPECT_LE(p.z(), top.z() + 1e-6);
  }
  // The lift goes straight up by lift_height.
  EXPECT_NEAR(Tcp(plan.Find("lift")->q_end).z(), 0.03 + request.lift_height, 1e-6);
}

// The caller's cancellation stops the planning: at once when it is set before the call, and partway (here
// after its 40th poll, inside a free-space motion) with kCancelled and no segments; PlanFree says so too.
TEST_F(PickPlaceTest, CancellationStopsThePlanning) {
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  const PickPlaceRequest request = DownRequest({0.5, 0.1, 0.03}, {0.5, -0.2, 0.06});
  PickPlacePlan plan = pp.Plan(request, Termination::After(5.0, [] { return true; }));
  EXPECT_EQ(plan.status, PickPlaceStatus::kCancelled);
  EXPECT_EQ(plan.message, "cancelled by the caller while planning");
  EXPECT_STREQ(ToString(plan.status), "cancelled");
  int polls = 0;
  plan = pp.Plan(request, Termination::After(5.0, [&polls] { return ++polls > 40; }));
  EXPECT_EQ(plan.status, PickPlaceStatus::kCancelled) << plan.message;
  EXPECT_TRUE(plan.segments.empty());
  std::string why;
  EXPECT_FALSE(pp.PlanFree("to_observe", q_start_, q_start_ + Eigen::VectorXd::Constant(6, 0.3),
                           Termination::After(5.0, [] { return true; }), &why));
  EXPECT_EQ(why.rfind("to_observe: cancelled", 0), 0u) << why;
  EXPECT_TRUE(pp.Plan(request, Termination::After(5.0, [] { return false; })).ok());
}

TEST_F(PickPlaceTest, UnreachableAndBlockedAreNamed) {
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  PickPlaceRequest request;
  request.q_start = q_start_;
  request.X_base_grasp = Down(2.0, 0.0, 0.03);  // beyond the UR5e's reach
  request.X_base_release = Down(0.5, -0.2, 0.06);
  PickPlacePlan plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kGraspUnreachable);
  EXPECT_EQ(
      plan.message,
      "the pre-grasp pose is outside what the arm can reach (ur-analytic IK: pose outside the UR workspace)");
  EXPECT_TRUE(plan.segments.empty());

  request.X_base_grasp = Down(0.5, 0.1, 0.03);
  request.X_base_release = Down(0.5, -2.0, 0.06);
  plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kPlaceUnreachable);
  EXPECT_EQ(
      plan.message,
      "the pre-place pose is outside what the arm can reach (ur-analytic IK: pose outside the UR workspace)");

  // A grasp whose approach line goes through the table.
  request.X_base_release = Down(0.5, -0.2, 0.06);
  request.X_base_grasp = Down(0.5, 0.1, -0.03);
  plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kApproachBlocked) << plan.message;
  EXPECT_NE(plan.message.find("collides with the cell"), std::string::npos) << plan.message;
  EXPECT_STREQ(ToString(plan.status), "approach_blocked");

  request.X_base_grasp = Down(0.5, 0.1, -0.08);
  request.approach_distance = 0.03;  // now the pre-grasp pose itself is in the table
  plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kGraspUnreachable);
  EXPECT_EQ(plan.message.rfind(
                "the pre-grasp configuration collides on every IK branch (nearest branch: link '", 0),
            0u)
      << plan.message;
  EXPECT_NE(plan.message.find("into obstacle 'table'"), std::string::npos) << plan.message;

  request.approach_distance = -1;
  plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kInvalidRequest);
  EXPECT_EQ(plan.message, "approach_distance must be > 0 m");
  request.approach_distance = 0.08;
  request.q_start = Eigen::VectorXd::Zero(5);
  EXPECT_EQ(pp.Plan(request, 2.0).message, "q_start has 5 entries, the robot has 6");
}

// A carry tilt limit the transfer cannot keep: every attempt is rejected and the failure says why.
TEST_F(PickPlaceTest, TransferThatTiltsTheToolTooFarFails) {
  PickPlaceOptions options;
  options.max_carry_tilt = 1e-4;
  options.carry_attempts = 2;
  PickPlacePlanner pp(planner_, line_checker_, ik_, options);
  PickPlaceRequest request;
  request.q_start = q_start_;
  // A grasp 0.5 rad off vertical: the part is carried tilted at least that much.
  request.X_base_grasp = Down(0.5, 0.1, 0.06);
  request.X_base_grasp.linear() =
      request.X_base_grasp.linear() * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX());
  request.X_base_release = Down(0.2, -0.45, 0.06);
  const PickPlacePlan plan = pp.Plan(request, 5.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kTransferFailed) << plan.message;
  EXPECT_NE(plan.message.find("transfer: the tool tilts"), std::string::npos) << plan.message;
  EXPECT_NE(plan.message.find("(limit 0 deg)"), std::string::npos) << plan.message;
  // With the default limit (80 deg) the same request plans, and its transfer keeps within it.
  PickPlacePlanner relaxed(planner_, line_checker_, ik_);
  const PickPlacePlan ok = relaxed.Plan(request, 5.0);
  ASSERT_TRUE(ok.ok()) << ok.message;
  EXPECT_LE(relaxed.MaxToolTilt(*ok.Find("transfer")->trajectory), PickPlaceOptions{}.max_carry_tilt);
  EXPECT_NEAR(relaxed.MaxToolTilt(*ok.Find("approach")->trajectory), 0.5, 0.01);
}

// The straight lines through several IK waypoints are timed without stopping at them (blended corners):
// at 1 kHz the TCP stays within max_line_deviation of the line, the arm within the limits and collision-free,
// and each such line is faster than the polyline resting at every waypoint.
TEST_F(PickPlaceTest, BlendedLinesStayOnTheLineWithinTheLimits) {
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  PickPlaceRequest request = DownRequest({0.45, 0.25, 0.03}, {0.35, -0.35, 0.06});
  request.lift_height = 0.25;
  request.place_distance = 0.2;
  const PickPlacePlan plan = pp.Plan(request, 5.0);
  ASSERT_TRUE(plan.ok()) << ToString(plan.status) << ": " << plan.message;
  int blended = 0;
  for (const char* name : {"approach", "lift", "place", "retreat"}) {
    const SegmentPlan& s = *plan.Find(name);
    SCOPED_TRACE(std::string(name) + " " + s.method);
    robot::RobotData data(model_);
    robot::ForwardKinematics(model_, data, s.q_start);
    const Eigen::Vector3d a = data.X_base_tcp.translation(), b = Tcp(s.q_end);
    const ValidationReport r =
        ValidateTrajectory(*s.trajectory, line_checker_, limits_, model_.PositionMin(), model_.PositionMax());
    EXPECT_TRUE(r.valid) << r.message;
    Eigen::VectorXd q(6);
    double worst = 0.0;
    for (double t = 0.0; t <= s.trajectory->duration(); t += 1e-3) {
      s.trajectory->Evaluate(t, &q, nullptr, nullptr, nullptr);
      const Eigen::Vector3d p = Tcp(q);
      const double u = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
      worst = std::max(worst, (p - (a + u * (b - a))).norm());
    }
    EXPECT_LE(worst, PickPlaceOptions{}.max_line_deviation + 1e-6);
    if (s.method.find("+blended") == std::string::npos) continue;
    ++blended;
    // Faster than the polyline through the same waypoints.
    const auto* timed = dynamic_cast<const TimeOptimalTrajectory*>(s.trajectory.get());
    ASSERT_NE(timed, nullptr);
    std::vector<Eigen::VectorXd> waypoints;
    for (const BlendedPath& path : timed->paths())
      for (const Eigen::VectorXd& w : path.waypoints())
        if (waypoints.empty() || (w - waypoints.back()).norm() > 0) waypoints.push_back(w);
    EXPECT_GT(waypoints.size(), 2u);
    EXPECT_LT(s.trajectory->duration(), PolylineTrajectory(waypoints, limits_).duration());
  }
  EXPECT_GE(blended, 1);
}

// A grasp inside a bin whose walls block the straight joint line to the pre-grasp: the way there is seeded
// through the pick branch's lift configuration (up out of the bin and down, PickPlaceOptions::
// seed_through_lift) and is valid at the planner's margin from rest to rest; without that seed RRTConnect
// plans it, also valid.
TEST_F(PickPlaceTest, ToPregraspInABinIsSeededThroughTheLift) {
  const double top = 0.14;  // above the pre-grasp (z = 0.11), below the lift's end (z = 0.15)
  for (const auto& [name, x, y, sx, sy] :
       {std::tuple{"bin/x-", 0.38, 0.1, 0.01, 0.26}, std::tuple{"bin/x+", 0.62, 0.1, 0.01, 0.26},
        std::tuple{"bin/y-", 0.5, -0.03, 0.24, 0.01}, std::tuple{"bin/y+", 0.5, 0.23, 0.24, 0.01}})
    world_.Add(Primitive::Box(name, Eigen::Isometry3d(Eigen::Translation3d(x, y, 0.5 * top - 0.02)),
                              Eigen::Vector3d(sx, sy, top + 0.02)));
  planner_.SetWorld(world_);
  line_checker_.SetWorld(world_);
  PickPlaceRequest request;
  request.q_start = q_start_;
  request.X_base_grasp = Down(0.5, 0.1, 0.03);
  request.X_base_release = Down(0.45, -0.3, 0.06);
  // The walls block the straight joint line from the start to the pre-grasp.
  {
    const PickPlacePlan plan = PickPlacePlanner(planner_, line_checker_, ik_).Plan(request, 5.0);
    ASSERT_TRUE(plan.ok()) << plan.message;
    const SegmentPlan& s = *plan.Find("to_pregrasp");
    EXPECT_NE(planner_.Plan(s.q_start, s.q_end, PlanMethod::kHcm, 5.0).method.rfind("straight-line", 0), 0u)
        << "the bin does not block the straight line; the test needs it blocked";
  }
  for (const bool through_lift : {true, false}) {
    PickPlaceOptions options;
    options.seed_through_lift = through_lift;
    const PickPlacePlan plan = PickPlacePlanner(planner_, line_checker_, ik_, options).Plan(request, 5.0);
    ASSERT_TRUE(plan.ok()) << plan.message;
    const SegmentPlan& s = *plan.Find("to_pregrasp");
    SCOPED_TRACE(s.method);
    if (through_lift) {
      EXPECT_EQ(s.method.rfind("via lift: warm-", 0), 0u);
      ASSERT_GE(s.path.size(), 3u);
      EXPECT_EQ(s.path.front(), request.q_start);
      EXPECT_EQ(s.path.back(), plan.Find("approach")->q_start);
    } else {
      EXPECT_EQ(s.method.rfind("rrtconnect", 0), 0u);
    }
    const ValidationReport r = ValidateTrajectory(*s.trajectory, planner_.validation_checker(), limits_,
                                                  model_.PositionMin(), model_.PositionMax());
    EXPECT_TRUE(r.valid) << r.message;
    Eigen::VectorXd q0, qd0, q1, qd1;
    s.trajectory->Evaluate(0.0, &q0, &qd0, nullptr, nullptr);
    s.trajectory->Evaluate(s.trajectory->duration(), &q1, &qd1, nullptr, nullptr);
    EXPECT_LT((q0 - request.q_start).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((q1 - plan.Find("approach")->q_start).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(qd0.norm() + qd1.norm(), 1e-9);
  }
}

// The held part is part of the robot while carried: a 10 cm bar hanging below the cup would hit a wall that
// the bare tool clears at the lift height. With the carry planner (the bar's spheres at the TCP) the transfer
// keeps the bar clear of it; the bare robot's transfer does not.
TEST_F(PickPlaceTest, CarryPlannerKeepsTheHeldPartClear) {
  world_.Add(Primitive::Box("wall", Eigen::Isometry3d(Eigen::Translation3d(0.5, -0.05, 0.04)),
                            Eigen::Vector3d(0.4, 0.01, 0.12)));  // top at z = 0.10
  planner_.SetWorld(world_);
  line_checker_.SetWorld(world_);
  std::vector<robot::Sphere> bar;
  for (double z = 0.02; z <= 0.1001; z += 0.02)  // TCP z points into the part: down while carried
    bar.push_back({model_.X_tip_tcp() * Eigen::Vector3d(0, 0, z), 0.02});
  const robot::RobotModel held = model_.WithLinkSpheres(model_.tip_link_index(), bar);
  MotionPlanner carrying(held, disabled_, limits_);
  carrying.SetWorld(world_);
  PickPlaceRequest request;
  request.q_start = q_start_;
  request.X_base_grasp = Down(0.5, 0.1, 0.03);
  request.X_base_release = Down(0.5, -0.2, 0.06);
  const auto transfer_clear = [&](const PickPlacePlan& plan) {
    const SegmentPlan* transfer = plan.Find("transfer");
    if (!transfer) return false;
    Eigen::VectorXd q(6);
    for (double t = 0.0; t <= transfer->trajectory->duration(); t += 0.002) {
      transfer->trajectory->Evaluate(t, &q, nullptr, nullptr, nullptr);
      if (!carrying.checker().IsValid(q)) return false;
    }
    return true;
  };
  PickPlacePlanner bare(planner_, line_checker_, ik_);
  const PickPlacePlan without = bare.Plan(request, 5.0);
  ASSERT_TRUE(without.ok()) << without.message;
  EXPECT_FALSE(transfer_clear(without)) << "the bare transfer already avoids the bar's collision";
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  pp.SetCarryPlanner(&carrying);
  const PickPlacePlan with = pp.Plan(request, 5.0);
  ASSERT_TRUE(with.ok()) << with.message;
  EXPECT_TRUE(transfer_clear(with));
}

}  // namespace
}  // namespace hcm::planning

namespace hcm::planning {
namespace {

// A straight line that the sphere model accepts but that crosses a mesh the sphere world does not hold (no
// proxy) is refused by the exact-geometry check, naming the mesh; without the mesh the same line plans.
TEST_F(PickPlaceTest, LineThroughAMeshTheSpheresDoNotSeeIsRefusedByTheExactCheck) {
  CollisionWorld lines = world_;
  lines.AddMesh(
      {"plate", Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.1, 0.12)),
       std::make_shared<geometry::TriangleMesh>(geometry::MakeBox(Eigen::Vector3d(0.1, 0.1, 0.005)))},
      MeshProxy::kNone);
  SphereChecker checker(model_, disabled_);
  checker.SetWorld(lines);
  PickPlacePlanner pp(planner_, checker, ik_);
  const Eigen::Isometry3d X_a = Down(0.5, 0.1, 0.2), X_b = Down(0.5, 0.1, 0.05);
  const std::optional<Eigen::VectorXd> q_a = ik_.SolveNear(X_a, q_start_);
  ASSERT_TRUE(q_a);
  std::string why;
  EXPECT_FALSE(pp.PlanLine("approach", *q_a, X_a, X_b, &why));
  EXPECT_NE(why.find("approach: the straight line exact-geometry validation (FCL) rejected it"),
            std::string::npos)
      << why;
  EXPECT_NE(why.find("obstacle 'plate'"), std::string::npos) << why;
  PickPlacePlanner plain(planner_, line_checker_, ik_);
  EXPECT_TRUE(plain.PlanLine("approach", *q_a, X_a, X_b, &why)) << why;
}

// A free-space segment keeps the planner's waypoint path; replanning it with that path as the warm start
// (from rest where it was stopped, a box now on its way) starts there, ends at its goal, passes the dense
// validation and is seeded from the previous path.
TEST_F(PickPlaceTest, AFreeSegmentIsReplannedWarmFromItsPath) {
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  Eigen::VectorXd goal = q_start_;
  goal[0] = 1.5;
  std::string why;
  const std::optional<SegmentPlan> first = pp.PlanFree("transfer", q_start_, goal, 5.0, &why);
  ASSERT_TRUE(first) << why;
  ASSERT_EQ(first->path.size(), 2u) << "a free straight line";
  EXPECT_EQ(first->path.front(), q_start_);
  EXPECT_EQ(first->path.back(), goal);
  Eigen::VectorXd stopped, q_block;
  first->trajectory->Evaluate(0.2 * first->trajectory->duration(), &stopped, nullptr, nullptr, nullptr);
  first->trajectory->Evaluate(0.6 * first->trajectory->duration(), &q_block, nullptr, nullptr, nullptr);
  CollisionWorld world = world_;
  world.Add(Primitive::Sphere("appeared", Tcp(q_block), 0.05));
  planner_.SetWorld(world);
  WarmStart warm;
  warm.path = first->path;
  const std::optional<SegmentPlan> again = pp.PlanFree("transfer", stopped, goal, 5.0, &why, &warm);
  ASSERT_TRUE(again) << why;
  EXPECT_EQ(again->method.rfind("warm-repaired(", 0), 0u) << again->method;
  Eigen::VectorXd q;
  again->trajectory->Evaluate(0.0, &q, nullptr, nullptr, nullptr);
  EXPECT_LT((q - stopped).norm(), 1e-9);
  again->trajectory->Evaluate(again->trajectory->duration(), &q, nullptr, nullptr, nullptr);
  EXPECT_LT((q - goal).norm(), 1e-9);
  const ValidationReport r = ValidateTrajectory(*again->trajectory, planner_.validation_checker(), limits_,
                                                model_.PositionMin(), model_.PositionMax());
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_EQ(again->path.back(), goal);
}

}  // namespace
}  // namespace hcm::planning
