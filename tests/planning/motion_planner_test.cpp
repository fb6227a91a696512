// MotionPlanner: request errors and collision statuses reported as such, a narrow-passage (cage) problem
// solved by both methods with densely validated trajectories.
#include "hcm/planning/motion_planner.hpp"

#include <gtest/gtest.h>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/validation.hpp"

namespace hcm::planning {
namespace {

const std::string kMbm = std::string(HCM_SHARED_DIR) + "/benchmarks/mbm";

KinematicLimits PandaLimits(const robot::RobotModel& model) {
  Eigen::VectorXd acc(7), jerk(7);
  acc << 15, 7.5, 10, 12.5, 15, 20, 20;
  jerk << 7500, 3750, 5000, 6250, 7500, 10000, 10000;
  return LimitsFromModel(model, acc, jerk);
}

class MotionPlannerTest : public testing::Test {
 protected:
  MotionPlannerTest()
      : robot_(LoadMbmRobot(kMbm, "panda")),
        planner_(robot_.model, robot_.disabled_pairs, PandaLimits(robot_.model)) {}
  MbmRobot robot_;
  MotionPlanner planner_;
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
  ASSERT_TRUE(re.ok()) << re.message;
  Eigen::VectorXd x, v, a;
  re.trajectory->Evaluate(0.0, &x, &v, &a, nullptr);
  EXPECT_LT((x - q).norm(), 1e-9);
  EXPECT_LT((v - qd).norm(), 1e-9);
  EXPECT_LT((a - qdd).norm(), 1e-9);
  re.trajectory->Evaluate(re.trajectory->duration(), &x, &v, nullptr, nullptr);
  EXPECT_LT((x - p.start).norm(), 1e-9);
  EXPECT_LT(v.norm(), 1e-9);
  const ValidationReport r =
      ValidateTrajectory(*re.trajectory, planner_.validation_checker(), planner_.limits(),
                         robot_.model.PositionMin(), robot_.model.PositionMax());
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_LE(r.max_jerk_ratio, PlannerConfig{}.jerk_fraction * 1.01);
  EXPECT_EQ(re.timings.front().stage, "stop");
  EXPECT_EQ(re.method.rfind("stop+", 0), 0u) << re.method;
  // Caller mistakes are named.
  EXPECT_EQ(planner_.PlanFromState(q, qd.head(3), qdd, p.goal, PlanMethod::kHcm, 1.0).status,
            PlanStatus::kInvalidRequest);
}

}  // namespace
}  // namespace hcm::planning
