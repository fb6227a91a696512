// PickPlacePlanner on the UR5e with its vacuum tool over a table: the six segments chain exactly, the
// approach and lift follow straight TCP lines, and unreachable or blocked requests say so.
#include "hcm/planning/pick_place.hpp"

#include <gtest/gtest.h>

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

TEST_F(PickPlaceTest, UnreachableAndBlockedAreNamed) {
  PickPlacePlanner pp(planner_, line_checker_, ik_);
  PickPlaceRequest request;
  request.q_start = q_start_;
  request.X_base_grasp = Down(2.0, 0.0, 0.03);  // beyond the UR5e's reach
  request.X_base_release = Down(0.5, -0.2, 0.06);
  PickPlacePlan plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kGraspUnreachable);
  EXPECT_EQ(plan.message, "no IK solution for the pre-grasp pose");
  EXPECT_TRUE(plan.segments.empty());

  request.X_base_grasp = Down(0.5, 0.1, 0.03);
  request.X_base_release = Down(0.5, -2.0, 0.06);
  plan = pp.Plan(request, 2.0);
  EXPECT_EQ(plan.status, PickPlaceStatus::kPlaceUnreachable);
  EXPECT_EQ(plan.message, "no IK solution for the pre-place pose");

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

}  // namespace
}  // namespace hcm::planning
