// MotionPlanner: request errors and collision statuses reported as such, a narrow-passage (cage) problem
// solved by both methods with densely validated trajectories.
#include "hcm/planning/motion_planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <thread>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/time_optimal.hpp"
#include "hcm/planning/validation.hpp"
#include "panda_limits.hpp"

namespace hcm::planning {
namespace {

using test::kMbm;
using test::PandaLimits;

class MotionPlannerTest : public testing::Test {
 public:
  MotionPlanner& planner() const { return planner_; }
  const robot::RobotModel& model() const { return robot_.model; }
  const std::vector<robot::LinkPair>& disabled_pairs() const { return robot_.disabled_pairs; }

 protected:
  MotionPlannerTest()
      : robot_(LoadMbmRobot(kMbm, "panda")),
        planner_(robot_.model, robot_.disabled_pairs, PandaLimits(robot_.model)) {}
  MbmRobot robot_;
  mutable MotionPlanner planner_;
};

TEST_F(MotionPlannerTest, GoalInCollisionIsReportedAsSuch) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot_.model);
  CollisionWorld world = p.world;
  planner_.checker().PlaceAll(p.goal);
  world.Add(Primitive::Sphere("intruder",
                              planner_.checker().SphereCentre(planner_.checker().num_spheres() - 1), 0.03));
  planner_.SetWorld(world);
  const PlanOutcome out = planner_.Plan(p.start, p.goal, PlanMethod::kHcm, 1.0);
  EXPECT_EQ(out.status, PlanStatus::kGoalInCollision);
  EXPECT_NE(out.message.find("goal state in collision"), std::string::npos) << out.message;
  EXPECT_NE(out.message.find("obstacle 'intruder'"), std::string::npos) << out.message;
  EXPECT_EQ(std::string(ToString(out.status)), "goal_in_collision");
  const PlanOutcome swapped = planner_.Plan(p.goal, p.start, PlanMethod::kOmplRrtConnect, 1.0);
  EXPECT_EQ(swapped.status, PlanStatus::kStartInCollision);
}

TEST_F(MotionPlannerTest, RequestMistakesAreNamed) {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  EXPECT_EQ(planner_.Plan(Eigen::VectorXd::Zero(6), q, PlanMethod::kHcm, 1.0).status,
            PlanStatus::kInvalidRequest);
  Eigen::VectorXd far = q;
  far[3] = 5.0;
  const PlanOutcome out = planner_.Plan(q, far, PlanMethod::kHcm, 1.0);
  EXPECT_EQ(out.status, PlanStatus::kGoalOutOfLimits);
  EXPECT_NE(out.message.find("goal joint 'panda_joint4' = 5"), std::string::npos) << out.message;
  PlannerConfig bad;
  bad.validation_margin = 1.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("validation_margin"), std::string::npos);
  bad = {};
  bad.partial_shortcut_attempts = -1;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_NE(why.find("partial_shortcut_attempts must be >= 0"), std::string::npos) << why;
  bad = {};
  bad.moving_start_cpu_time_limit_s = 0.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "PlannerConfig.moving_start_cpu_time_limit_s must be > 0");
  bad = {};
  bad.moving_start_optimiser = static_cast<PlannerConfig::MovingStartOptimiser>(3);
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "PlannerConfig.moving_start_optimiser must be kNever, kWhenStopFails or kFirst");
}

// A goal nearer to an obstacle than the clearance margin is not "in collision": the margin is reduced to what
// the goal has, and the message says so.
TEST_F(MotionPlannerTest, MarginIsReducedToTheEndpointsClearance) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot_.model);
  CollisionWorld world = p.world;
  const SphereChecker& checker = planner_.validation_checker();
  checker.PlaceAll(p.goal);
  const int hand = checker.num_spheres() - 1;
  // A small sphere 2 mm from the hand's last sphere, on the side away from the base.
  const Eigen::Vector3d c = checker.SphereCentre(hand);
  const Eigen::Vector3d dir = Eigen::Vector3d(c.x(), c.y(), 0.0).normalized();
  world.Add(Primitive::Sphere("near", c + dir * (checker.sphere_radius(hand) + 0.002 + 0.01), 0.01));
  planner_.SetWorld(world);
  const double goal_clearance = checker.WorldClearance(p.goal);
  ASSERT_GT(goal_clearance, 0.0);
  ASSERT_LT(goal_clearance, 0.005);
  const PlanOutcome out = planner_.Plan(p.start, p.goal, PlanMethod::kHcm, 10.0);
  ASSERT_TRUE(out.ok()) << out.message;
  EXPECT_NEAR(out.clearance_margin, goal_clearance - 0.0005, 1e-4);  // 0.5 mm kept as the search buffer
  EXPECT_NE(out.message.find("clearance margin reduced to"), std::string::npos) << out.message;
  EXPECT_DOUBLE_EQ(planner_.validation_checker().options().world_margin, PlannerConfig{}.validation_margin)
      << "the margin is restored after the call";
}

// The cage family is MotionBenchMaker's narrow-passage one: the arm reaches into a cage through its opening.
TEST_F(MotionPlannerTest, SolvesANarrowPassageProblem) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                      kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
  planner_.SetWorld(p.world);
  bool straight_line_collides = false;
  for (int k = 0; k <= 200; ++k)
    straight_line_collides |= !planner_.checker().IsValid(p.start + (p.goal - p.start) * (k / 200.0));
  ASSERT_TRUE(straight_line_collides);
  for (PlanMethod method : {PlanMethod::kOmplRrtConnect, PlanMethod::kHcm}) {
    const PlanOutcome out = planner_.Plan(p.start, p.goal, method, 30.0);
    // The OMPL baseline has no re-seed: its polyline, checked only at edge_resolution, can cut a bar between
    // two checked states, which the 1 kHz validation then reports (whether it does depends on OMPL's
    // process-wide random stream, i.e. on the tests run before this one in the same process).
    if (method == PlanMethod::kOmplRrtConnect && out.status == PlanStatus::kValidationFailed) {
      EXPECT_NE(out.message.find("polyline: collision at t = "), std::string::npos) << out.message;
      continue;
    }
    ASSERT_TRUE(out.ok()) << ToString(method) << ": " << out.message;
    ASSERT_TRUE(out.trajectory);
    ValidationOptions vopt;
    vopt.compute_min_clearance = true;
    const ValidationReport r =
        ValidateTrajectory(*out.trajectory, planner_.validation_checker(), planner_.limits(),
                           robot_.model.PositionMin(), robot_.model.PositionMax(), vopt);
    EXPECT_TRUE(r.valid) << r.message;
    EXPECT_GT(r.min_clearance, 0.0);
    // The default clearance margin (5 mm to obstacles) holds at every 1 kHz sample; this problem's start
    // and goal have more than that.
    EXPECT_DOUBLE_EQ(out.clearance_margin, PlannerConfig{}.validation_margin);
    EXPECT_GE(r.min_world_clearance, 0.005);
    EXPECT_GE(r.min_self_clearance, 0.0);
    Eigen::VectorXd q;
    out.trajectory->Evaluate(out.trajectory->duration(), &q, nullptr, nullptr, nullptr);
    EXPECT_LT((q - p.goal).norm(), 1e-9);
    EXPECT_FALSE(out.timings.empty());
  }
}

// Cancelling from another thread stops a long plan within a few ms: the cage problem with edges checked at
// 0.3 mrad (70 x finer than the default, so that RRTConnect runs for seconds) is cancelled 20 ms in; the call
// returns kCancelled, soon after. The bound asserted here is loose (a shared, loaded machine); the latency
// is printed.
TEST_F(MotionPlannerTest, CancellingFromAnotherThreadStopsALongPlan) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                      kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
  PlannerConfig config;
  config.edge_resolution = 3e-4;
  MotionPlanner slow(robot_.model, robot_.disabled_pairs, PandaLimits(robot_.model), config);
  slow.SetWorld(p.world);
  using Clock = std::chrono::steady_clock;
  for (PlanMethod method : {PlanMethod::kHcm, PlanMethod::kOmplRrtConnect}) {
    std::atomic<bool> cancel{false};
    Clock::time_point cancelled_at;
    std::thread canceller([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      cancelled_at = Clock::now();
      cancel = true;
    });
    const auto t0 = Clock::now();
    const PlanOutcome out =
        slow.Plan(p.start, p.goal, method, Termination::After(60.0, [&cancel] { return cancel.load(); }));
    const auto returned = Clock::now();
    canceller.join();
    ASSERT_EQ(out.status, PlanStatus::kCancelled) << ToString(method) << ": " << out.message;
    EXPECT_NE(out.message.find("cancelled by the caller after"), std::string::npos) << out.message;
    EXPECT_FALSE(out.trajectory);
    const double latency_ms = std::chrono::duration<double, std::milli>(returned - cancelled_at).count();
    std::printf("%s: cancelled after %.1f ms, returned %.2f ms later\n", ToString(method),
                std::chrono::duration<double, std::milli>(cancelled_at - t0).count(), latency_ms);
    EXPECT_LT(latency_ms, 100.0);
  }
  // A termination without a deadline is refused; an uncancelled one with a deadline plans as before.
  EXPECT_EQ(planner_.Plan(p.start, p.goal, PlanMethod::kHcm, Termination()).message,
            "the termination has no deadline");
  planner_.SetWorld(p.world);
  const PlanOutcome ok =
      planner_.Plan(p.start, p.goal, PlanMethod::kHcm, Termination::After(30.0, [] { return false; }));
  EXPECT_TRUE(ok.ok()) << ok.message;
}

// The replanned trajectory starts exactly at the moving state, ends at rest at the goal, passes the 1 kHz
// validation (its report into *report) and has no jump in q, qd, qdd.
void ExpectValidFrom(const MotionPlannerTest& t, const PlanOutcome& out, const Eigen::VectorXd& q,
                     const Eigen::VectorXd& qd, const Eigen::VectorXd& qdd, const Eigen::VectorXd& goal,
                     ValidationReport* report = nullptr) {
  ASSERT_TRUE(out.ok()) << out.message;
  Eigen::VectorXd x, v, a;
  out.trajectory->Evaluate(0.0, &x, &v, &a, nullptr);
  EXPECT_LT((x - q).norm(), 1e-9);
  EXPECT_LT((v - qd).norm(), 1e-9);
  EXPECT_LT((a - qdd).norm(), 1e-9);
  out.trajectory->Evaluate(out.trajectory->duration(), &x, &v, &a, nullptr);
  EXPECT_LT((x - goal).norm(), 1e-9);
  EXPECT_LT(v.norm(), 1e-9);
  // At the clearance the query enforced (reduced when the stop ends within the margin of an obstacle).
  SphereChecker checker(t.model(), t.disabled_pairs(), CheckerOptions{out.clearance_margin, 0.0, true});
  checker.SetWorld(t.planner().validation_checker().world());
  const ValidationReport r = ValidateTrajectory(*out.trajectory, checker, t.planner().limits(),
                                                t.model().PositionMin(), t.model().PositionMax());
  EXPECT_TRUE(r.valid) << r.message;
  if (report) *report = r;
  EXPECT_GE(out.clearance_margin, 0.004);
  // No jump in the acceleration between 0.1 ms samples (q and qd are its integrals): the jerk is bounded.
  Eigen::VectorXd a0;
  out.trajectory->Evaluate(0.0, nullptr, nullptr, &a0, nullptr);
  double worst = 0.0;
  for (double time = 1e-4; time <= out.trajectory->duration(); time += 1e-4) {
    out.trajectory->Evaluate(time, nullptr, nullptr, &a, nullptr);
    worst = std::max(worst, (a - a0).cwiseQuotient(t.planner().limits().jerk).cwiseAbs().maxCoeff() / 1e-4);
    a0 = a;
  }
  EXPECT_LE(worst, 2.05) << "acceleration jumps (in jerk-limit units per sample)";
}

// Replanning from a moving state: the trajectory starts exactly at (q, qd, qdd) taken while accelerating, is
// valid at 1 kHz and ends at the new goal; kHcm keeps the jerk within jerk_fraction of the limits. (No
// obstacles: the stop leaves the interrupted path, and whether it clears a cage bar would depend on the
// planner's load-dependent seed; the cage itself is the next test's.)
TEST_F(MotionPlannerTest, ReplansFromAMovingState) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                      kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
  planner_.SetWorld(CollisionWorld{});
  const PlanOutcome first = planner_.Plan(p.start, p.goal, PlanMethod::kHcm, 30.0);
  ASSERT_TRUE(first.ok()) << first.message;
  Eigen::VectorXd q, qd, qdd;
  first.trajectory->Evaluate(0.05 * first.trajectory->duration(), &q, &qd, &qdd, nullptr);
  ASSERT_GT(qd.norm(), 0.1);
  ASSERT_GT(qdd.norm(), 0.0);
  const PlanOutcome re = planner_.PlanFromState(q, qd, qdd, p.start, PlanMethod::kHcm, 30.0);
  ValidationReport r;
  ExpectValidFrom(*this, re, q, qd, qdd, p.start, &r);
  ASSERT_TRUE(re.ok());
  EXPECT_DOUBLE_EQ(re.clearance_margin, PlannerConfig{}.validation_margin);  // no obstacles: the full margin
  EXPECT_LE(r.max_jerk_ratio, PlannerConfig{}.jerk_fraction * 1.01);
  EXPECT_EQ(re.timings.front().stage, "stop");
  EXPECT_EQ(re.method.rfind("stop+", 0), 0u) << re.method;
  // Caller mistakes are named.
  EXPECT_EQ(planner_.PlanFromState(q, qd.head(3), qdd, p.goal, PlanMethod::kHcm, 1.0).status,
            PlanStatus::kInvalidRequest);
}

// Warm start (PlanFromState with the previous path). The set-up: the cage problem's start with the base joint
// at -1.2 rad and at +1.2 rad (the hand sweeps an arc) in an otherwise free world; obstacle `line` (at the
// hand halfway) blocks the straight line between them; the previous path bows around it (five waypoints,
// shoulder and elbow raised in the middle); obstacle `new` then appears at the hand on the previous path's
// second edge.
class WarmStartTest : public MotionPlannerTest {
 protected:
  WarmStartTest() {
    const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                        kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
    start_ = p.start;
    start_[0] = -1.2;
    goal_ = p.start;
    goal_[0] = 1.2;
    goal_[5] = 2.2;
    Eigen::VectorXd bow = Eigen::VectorXd::Zero(7);
    bow[1] = 0.3;
    bow[3] = 0.6;
    for (double f : {0.0, 0.25, 0.5, 0.75, 1.0})
      previous_.push_back(start_ + f * (goal_ - start_) + std::sin(M_PI * f) * bow);
    const SphereChecker& c = planner_.checker();
    const int hand = c.num_spheres() - 1;
    c.PlaceAll(0.5 * (start_ + goal_));
    line_ = Primitive::Sphere("line", c.SphereCentre(hand), 0.06);
    c.PlaceAll(0.6 * previous_[1] + 0.4 * previous_[2]);
    new_ = Primitive::Sphere("new", c.SphereCentre(hand), 0.03);
  }
  // Every edge of `path` free at the planner's edge resolution under the present world.
  bool Free(const std::vector<Eigen::VectorXd>& path, size_t from, size_t to) const {
    for (size_t k = from; k < to; ++k)
      for (int i = 0; i <= 400; ++i)
        if (!planner_.checker().IsValid(path[k] + (path[k + 1] - path[k]) * (i / 400.0))) return false;
    return true;
  }
  // The previous motion: the bowed path timed without stops; the moving state at 12 % of it.
  void MovingState(Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd) const {
    const TimeOptimalTrajectory previous(previous_, planner_.limits());
    previous.Evaluate(0.12 * previous.duration(), q, qd, qdd, nullptr);
  }
  Eigen::VectorXd start_, goal_;
  std::vector<Eigen::VectorXd> previous_;
  Primitive line_, new_;
};

// An obstacle appears on the previous path: in the cage (MotionBenchMaker's narrow passage), the previous
// plan's path (whatever RRTConnect found) is interrupted early and a 1.5 cm sphere appears at the hand on its
// first edge (or a later one), as far along it as leaves the stop, the goal and the other edges free. The
// warm start replaces only the blocked stretch (the waypoints from two after the last blocked edge on are the
// previous path's, unchanged: the way into the cage is kept) and the trajectory starts at the moving state,
// densely valid; the cold start (stop, then RRTConnect through the cage again) on the same problems needs
// more of the planning checker's calls.
TEST_F(MotionPlannerTest, WarmStartRepairsOnlyTheBlockedStretch) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                      kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
  const SphereChecker& c = planner_.checker();
  KinematicLimits stop_limits = planner_.limits();
  stop_limits.jerk *= PlannerConfig{}.jerk_fraction;
  // A previous plan (a new RRTConnect path on each attempt) with a place for the sphere.
  std::vector<Eigen::VectorXd> previous;
  Eigen::VectorXd q, qd, qdd;
  size_t edge = 0, last = 0;
  bool placed = false;
  for (int attempt = 0; attempt < 5 && !placed; ++attempt) {
    planner_.SetWorld(p.world);
    const PlanOutcome first = planner_.Plan(p.start, p.goal, PlanMethod::kHcm, 30.0);
    ASSERT_TRUE(first.ok()) << first.message;
    previous = first.path;
    ASSERT_GE(previous.size(), 3u);
    first.trajectory->Evaluate(0.03 * first.trajectory->duration(), &q, &qd, &qdd, nullptr);
    ASSERT_GT(qd.norm(), 0.1);
    const JerkLimitedStop stop(q, qd, qdd, stop_limits);
    auto edge_free = [&](size_t k) {
      for (int i = 0; i <= 400; ++i)
        if (!c.IsValid(previous[k] + (previous[k + 1] - previous[k]) * (i / 400.0))) return false;
      return true;
    };
    // The blocked edges are one run [blocked, last], short of the goal's edge.
    auto one_run = [&](size_t blocked) {
      last = blocked;
      bool ended = false;
      for (size_t k = 0; k + 1 < previous.size(); ++k) {
        const bool free = edge_free(k);
        if ((k < blocked && !free) || (k == blocked && free) || (k > blocked && !free && ended)) return false;
        if (k > blocked && !free) last = k;
        ended = ended || (k > blocked && free);
      }
      return last + 2 < previous.size();
    };
    // On the first half of the path when there is such a place (outside the cage), else anywhere.
    for (const size_t end : {previous.size() / 2, previous.size() - 2}) {
      for (edge = 0; edge < end && !placed; ++edge) {
        for (double f = 0.9; f > 0.05 && !placed; f -= 0.1) {
          c.PlaceAll(previous[edge] + f * (previous[edge + 1] - previous[edge]));
          CollisionWorld world = p.world;
          world.Add(Primitive::Sphere("new", c.SphereCentre(c.num_spheres() - 1), 0.015));
          planner_.SetWorld(world);
          placed = c.IsValid(p.goal) && one_run(edge) &&
                   ValidateTrajectory(stop, planner_.validation_checker(), planner_.limits(),
                                      robot_.model.PositionMin(), robot_.model.PositionMax())
                       .valid;
        }
        if (placed) break;
      }
      if (placed) break;
    }
  }
  ASSERT_TRUE(placed);
  WarmStart warm;
  warm.path = previous;
  std::uint64_t warm_checks = 0, cold_checks = 0;
  for (int round = 0; round < 3; ++round) {
    c.ResetCount();
    const PlanOutcome re = planner_.PlanFromState(q, qd, qdd, p.goal, PlanMethod::kHcm, 30.0, &warm);
    warm_checks += c.checks();
    ExpectValidFrom(*this, re, q, qd, qdd, p.goal);
    // Repaired, or kept whole when the stop's rest point or the join lies beyond the blocked edges.
    EXPECT_NE(re.method.find("+warm-"), std::string::npos) << re.method;
    // The previous waypoints after the blocked stretch (those after the join) end the new path, in order.
    size_t from = last + 1;
    while (from < previous.size() &&
           std::find(re.path.begin(), re.path.end(), previous[from]) == re.path.end())
      ++from;
    EXPECT_LE(from, previous.size() - 1);
    const size_t tail = previous.size() - from;
    ASSERT_GE(re.path.size(), tail);
    EXPECT_TRUE(std::equal(previous.begin() + from, previous.end(), re.path.end() - tail))
        << "the previous path from waypoint " << from << " is kept";
    c.ResetCount();
    const PlanOutcome cold = planner_.PlanFromState(q, qd, qdd, p.goal, PlanMethod::kHcm, 30.0);
    cold_checks += c.checks();
    ExpectValidFrom(*this, cold, q, qd, qdd, p.goal);
    EXPECT_EQ(cold.method.rfind("stop+rrtconnect", 0), 0u) << cold.method;
  }
  // Not asserted: over 40 runs of this test the warm start's share of the cold start's checks had a median
  // of 2.5 % but a p90 of 89 % (a bridge into the cage can be as hard a search as the whole problem).
  std::cerr << "warm start: " << warm_checks << " planning checks, cold start: " << cold_checks << "\n";
}

// The world changed but not on the previous path (a sphere 4 m away): the warm start keeps the path
// whole after checking it, where the cold start searches through the cage again: in every round it needs a
// quarter of the cold start's planning checks or less.
TEST_F(MotionPlannerTest, WarmStartKeepsAFreePathWithLittleWork) {
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/cage_panda/request0002.yaml",
                                      kMbm + "/panda/cage_panda/scene0002.yaml", robot_.model);
  planner_.SetWorld(p.world);
  const PlanOutcome first = planner_.Plan(p.start, p.goal, PlanMethod::kHcm, 30.0);
  ASSERT_TRUE(first.ok()) << first.message;
  CollisionWorld world = p.world;
  world.Add(Primitive::Sphere("away", Eigen::Vector3d(3.0, 3.0, 3.0), 0.1));
  planner_.SetWorld(world);
  Eigen::VectorXd q, qd, qdd;
  first.trajectory->Evaluate(0.03 * first.trajectory->duration(), &q, &qd, &qdd, nullptr);
  WarmStart warm;
  warm.path = first.path;
  const SphereChecker& c = planner_.checker();
  for (int round = 0; round < 3; ++round) {
    c.ResetCount();
    const PlanOutcome re = planner_.PlanFromState(q, qd, qdd, p.goal, PlanMethod::kHcm, 30.0, &warm);
    const std::uint64_t warm_checks = c.checks();
    ExpectValidFrom(*this, re, q, qd, qdd, p.goal);
    EXPECT_NE(re.method.find("warm-kept("), std::string::npos) << re.method;
    EXPECT_EQ(re.path.back(), first.path.back());
    c.ResetCount();
    const PlanOutcome cold = planner_.PlanFromState(q, qd, qdd, p.goal, PlanMethod::kHcm, 30.0);
    ExpectValidFrom(*this, cold, q, qd, qdd, p.goal);
    EXPECT_LE(4 * warm_checks, c.checks()) << "warm " << warm_checks << " vs cold " << c.checks();
  }
}

// The previous path still free (only the straight line blocked): kept whole; from the moving state the new
// motion overlaps the stop, which is faster than stopping first and satisfies the same contract.
TEST_F(WarmStartTest, OverlapsTheStopWithTheKeptPath) {
  CollisionWorld world;
  world.Add(line_);
  planner_.SetWorld(world);
  Eigen::VectorXd q, qd, qdd;
  MovingState(&q, &qd, &qdd);
  WarmStart warm;
  warm.path = previous_;
  const PlanOutcome overlapped = planner_.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, overlapped, q, qd, qdd, goal_);
  EXPECT_EQ(overlapped.method.rfind("overlap+warm-kept(", 0), 0u) << overlapped.method;
  EXPECT_EQ(overlapped.path.back(), previous_.back());
  warm.overlap = false;
  const PlanOutcome stopped = planner_.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, stopped, q, qd, qdd, goal_);
  EXPECT_EQ(stopped.method.rfind("stop+warm-kept(", 0), 0u) << stopped.method;
  EXPECT_LT(overlapped.trajectory->duration(), stopped.trajectory->duration() - 0.05);
  // From rest there is no stop: the kept path from q.
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(7);
  const PlanOutcome rest = planner_.PlanFromState(q, zero, zero, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, rest, q, zero, zero, goal_);
  EXPECT_EQ(rest.method.rfind("warm-kept(", 0), 0u) << rest.method;
}

TEST_F(WarmStartTest, BadWarmStartsAreNamed) {
  Eigen::VectorXd q, qd, qdd;
  MovingState(&q, &qd, &qdd);
  auto message = [&](const WarmStart& warm) {
    const PlanOutcome out = planner_.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 1.0, &warm);
    EXPECT_EQ(out.status, PlanStatus::kInvalidRequest);
    return out.message;
  };
  WarmStart warm;
  warm.path = {start_};
  EXPECT_EQ(message(warm), "warm start: the path has 1 waypoint(s), needs >= 2");
  warm.path = previous_;
  warm.path[2] = Eigen::VectorXd::Zero(6);
  EXPECT_EQ(message(warm), "warm start: waypoint 2 has 6 values, the robot has 7 joints");
  warm.path = previous_;
  warm.path[3][4] = std::nan("");
  EXPECT_EQ(message(warm), "warm start: waypoint 3 has a non-finite value");
}

// An obstacle appears where the moving robot's stop would end (a 3 cm sphere 2 mm beyond the hand's rest
// point, away from the previous motion; the straight line to the goal is blocked by `line`): the stop route
// (no overlap) fails, so the moving-start optimiser plans from the moving state itself
// (PlannerConfig::kWhenStopFails, the default) around both; with kNever the request fails as the stop's
// collision, and with an optimiser out of CPU time too, its reason appended. With kFirst and no new obstacle
// the optimiser's motion, which does not stop, is faster than stopping first; when it fails the stop route
// runs and its message starts with the optimiser's reason.
TEST_F(WarmStartTest, MovingStartOptimiserAvoidsAnObstacleTheStopWouldHit) {
  Eigen::VectorXd q, qd, qdd;
  MovingState(&q, &qd, &qdd);
  KinematicLimits stop_limits = planner_.limits();
  stop_limits.jerk *= PlannerConfig{}.jerk_fraction;
  const JerkLimitedStop stop(q, qd, qdd, stop_limits);
  // The sphere just beyond the hand's rest point, on the side away from where the previous motion would have
  // taken the hand (the hand at rest 2 mm from it, within the validation margin; the previous motion's hand
  // passes it at a few cm).
  const SphereChecker& c = planner_.checker();
  const int hand = c.num_spheres() - 1;
  c.PlaceAll(stop.RestPosition());
  const Eigen::Vector3d rest = c.SphereCentre(hand);
  const TimeOptimalTrajectory previous(previous_, planner_.limits());
  Eigen::Vector3d passing = rest;
  double passing_distance = std::numeric_limits<double>::infinity();
  for (double t = 0.12 * previous.duration(); t <= previous.duration(); t += 1e-3) {
    Eigen::VectorXd x;
    previous.Evaluate(t, &x, nullptr, nullptr, nullptr);
    c.PlaceAll(x);
    if ((c.SphereCentre(hand) - rest).norm() < passing_distance) {
      passing = c.SphereCentre(hand);
      passing_distance = (passing - rest).norm();
    }
  }
  const double radius = 0.03;
  CollisionWorld world;
  world.Add(line_);
  world.Add(Primitive::Sphere("on-the-stop",
                              rest + (rest - passing).normalized() * (radius + c.sphere_radius(hand) + 0.002),
                              radius));
  planner_.SetWorld(world);
  ASSERT_TRUE(planner_.checker().IsValid(q));
  ASSERT_TRUE(planner_.validation_checker().IsValid(goal_));
  ASSERT_FALSE(ValidateTrajectory(stop, planner_.validation_checker(), planner_.limits(),
                                  model().PositionMin(), model().PositionMax())
                   .valid);
  WarmStart warm;
  warm.path = previous_;
  warm.overlap = false;
  const PlanOutcome re = planner_.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, re, q, qd, qdd, goal_);
  EXPECT_EQ(re.method, "moving-start-optimiser");
  EXPECT_EQ(re.message.rfind("the stop route failed (", 0), 0u) << re.message;
  EXPECT_NE(re.message.find("); moving-start optimiser: "), std::string::npos) << re.message;
  EXPECT_NE(re.message.find(" rounds, "), std::string::npos) << re.message;
  EXPECT_GT(re.iterations, 0);
  EXPECT_FALSE(std::isnan(re.exact_min_clearance));  // the exact validation ran
  for (const char* stage : {"optimise_moving", "validate", "exact_validate"})
    EXPECT_TRUE(std::any_of(re.timings.begin(), re.timings.end(), [&](const StageTiming& t) {
      return t.stage == stage;
    })) << stage;

  PlannerConfig never;
  never.moving_start_optimiser = PlannerConfig::MovingStartOptimiser::kNever;
  MotionPlanner without(model(), disabled_pairs(), planner_.limits(), never);
  without.SetWorld(world);
  const PlanOutcome stopped = without.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  EXPECT_EQ(stopped.status, PlanStatus::kStartInCollision) << stopped.message;
  EXPECT_EQ(stopped.message.find("moving-start optimiser"), std::string::npos) << stopped.message;
  // The optimiser out of CPU time: the stop route's failure, the optimiser's reason appended.
  PlannerConfig starved;
  starved.moving_start_cpu_time_limit_s = 1e-9;
  MotionPlanner hungry(model(), disabled_pairs(), planner_.limits(), starved);
  hungry.SetWorld(world);
  const PlanOutcome failed = hungry.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  EXPECT_EQ(failed.status, PlanStatus::kStartInCollision);
  EXPECT_EQ(failed.message.rfind("the stop from the moving state (", 0), 0u) << failed.message;
  EXPECT_NE(failed.message.find("; moving-start optimiser: deadline reached after 0 rounds"),
            std::string::npos)
      << failed.message;

  // No new obstacle: kFirst's motion, which does not stop, is faster than stopping first.
  world = CollisionWorld{};
  world.Add(line_);
  PlannerConfig first;
  first.moving_start_optimiser = PlannerConfig::MovingStartOptimiser::kFirst;
  MotionPlanner optimiser_first(model(), disabled_pairs(), planner_.limits(), first);
  optimiser_first.SetWorld(world);
  without.SetWorld(world);
  planner_.SetWorld(world);  // ExpectValidFrom validates in the fixture planner's world
  const PlanOutcome a = optimiser_first.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, a, q, qd, qdd, goal_);
  EXPECT_EQ(a.method, "moving-start-optimiser");
  const PlanOutcome b = without.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, b, q, qd, qdd, goal_);
  EXPECT_EQ(b.method.rfind("stop+", 0), 0u) << b.method;
  EXPECT_LT(a.trajectory->duration(), b.trajectory->duration());
  // kFirst when the optimiser fails: the stop route, the optimiser's reason in front of its message.
  PlannerConfig first_starved = first;
  first_starved.moving_start_cpu_time_limit_s = 1e-9;
  MotionPlanner first_hungry(model(), disabled_pairs(), planner_.limits(), first_starved);
  first_hungry.SetWorld(world);
  const PlanOutcome fallback = first_hungry.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  ExpectValidFrom(*this, fallback, q, qd, qdd, goal_);
  EXPECT_EQ(fallback.method.rfind("stop+", 0), 0u) << fallback.method;
  EXPECT_EQ(
      fallback.message.rfind(
          "the moving-start optimiser failed (moving-start optimiser: deadline reached after 0 rounds); ", 0),
      0u)
      << fallback.message;
  // ... and when it has no seed path (the goal in collision), the stop route's failure after that.
  c.PlaceAll(goal_);
  CollisionWorld goal_blocked = world;
  goal_blocked.Add(Primitive::Sphere("on-the-goal", c.SphereCentre(hand), 0.05));
  first_hungry.SetWorld(goal_blocked);
  const PlanOutcome no_seed = first_hungry.PlanFromState(q, qd, qdd, goal_, PlanMethod::kHcm, 30.0, &warm);
  EXPECT_EQ(no_seed.status, PlanStatus::kGoalInCollision);
  EXPECT_EQ(no_seed.message.rfind("the moving-start optimiser failed (moving-start optimiser: no seed path "
                                  "(goal state in collision: ",
                                  0),
            0u)
      << no_seed.message;
}

}  // namespace
}  // namespace hcm::planning
