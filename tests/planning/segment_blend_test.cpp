// BlendSegments (planning/segment_blend.hpp): consecutive rest-to-rest segments as one motion whose overlap
// windows are checked (collisions, limits, the caller's test); a window that fails stays a stop. Also the
// segment kinds' traits (pick_place.hpp), which decide how the function executes each segment.
#include "hcm/planning/segment_blend.hpp"

#include <gtest/gtest.h>

#include "hcm/planning/validation.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::planning {
namespace {

class SegmentBlendTest : public testing::Test {
 protected:
  SegmentBlendTest()
      : model_(robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) +
                                               "/datasets/robots/ur5e_vacuum.urdf")),
        disabled_(robot::DisabledCollisionPairs(model_, {})),
        limits_(
            LimitsFromModel(model_, Eigen::VectorXd::Constant(6, 3.0), Eigen::VectorXd::Constant(6, 30.0))),
        checker_(model_, disabled_) {
    a_ = (Eigen::VectorXd(6) << 0.0, -1.6, 1.6, -1.57, -1.57, 0.0).finished();
    b_ = a_;
    b_[0] = 0.8;  // a turn of the base ...
    c_ = b_;
    c_[1] = -1.3;  // ... then the shoulder down
  }
  SegmentPlan Piece(const std::string& name, SegmentKind kind, const Eigen::VectorXd& from,
                    const Eigen::VectorXd& to) const {
    SegmentPlan s;
    s.name = name;
    s.kind = kind;
    s.q_start = from;
    s.q_end = to;
    s.trajectory = std::make_shared<PolylineTrajectory>(std::vector<Eigen::VectorXd>{from, to}, limits_);
    return s;
  }

  robot::RobotModel model_;
  std::vector<robot::LinkPair> disabled_;
  KinematicLimits limits_;
  SphereChecker checker_;
  Eigen::VectorXd a_, b_, c_;
};

TEST_F(SegmentBlendTest, OverlapsWithinTheLimitsAndKeepsThePiecesAndTheirEnds) {
  const SegmentPlan first = Piece("transfer", SegmentKind::kTransfer, a_, b_);
  const SegmentPlan second = Piece("place", SegmentKind::kPlace, b_, c_);
  const SegmentPlan blended = BlendSegments({first, second}, model_, checker_, limits_);
  const double T1 = first.trajectory->duration(), T2 = second.trajectory->duration();
  EXPECT_EQ(blended.name, "transfer+place");
  EXPECT_EQ(blended.kind, SegmentKind::kPlace);
  ASSERT_EQ(blended.pieces.size(), 2u);
  ASSERT_EQ(blended.piece_end_s.size(), 2u);
  EXPECT_DOUBLE_EQ(blended.piece_end_s[0], T1);
  EXPECT_DOUBLE_EQ(blended.piece_end_s[1], blended.trajectory->duration());
  // Different joints: the largest overlap (half the shorter piece) is within every limit.
  EXPECT_NEAR(blended.trajectory->duration(), T1 + T2 - 0.5 * std::min(T1, T2), 1e-9);
  const ValidationReport report =
      ValidateTrajectory(*blended.trajectory, checker_, limits_, model_.PositionMin(), model_.PositionMax());
  EXPECT_TRUE(report.valid) << report.message;
  Eigen::VectorXd q(6);
  blended.trajectory->Evaluate(blended.trajectory->duration(), &q, nullptr, nullptr, nullptr);
  EXPECT_LT((q - c_).cwiseAbs().maxCoeff(), 1e-9);
}

TEST_F(SegmentBlendTest, AnOverlapThatExceedsTheLimitsIsShortened) {
  // The same joint on, then back: overlapping sums the decelerations of one and the accelerations of the
  // other, so the largest overlap breaks the acceleration limit and a shorter one is taken.
  Eigen::VectorXd d = a_;
  d[0] = -0.8;
  const SegmentPlan first = Piece("lift", SegmentKind::kLift, a_, b_);
  const SegmentPlan second = Piece("transfer", SegmentKind::kTransfer, b_, d);
  const SegmentPlan blended = BlendSegments({first, second}, model_, checker_, limits_);
  const double T1 = first.trajectory->duration(), T2 = second.trajectory->duration();
  EXPECT_GT(blended.trajectory->duration(), T1 + T2 - 0.5 * std::min(T1, T2) + 1e-6);
  const ValidationReport report =
      ValidateTrajectory(*blended.trajectory, checker_, limits_, model_.PositionMin(), model_.PositionMax());
  EXPECT_TRUE(report.valid) << report.message;
}

TEST_F(SegmentBlendTest, AJunctionWhoseWindowFailsStaysAStop) {
  const SegmentPlan first = Piece("to_pregrasp", SegmentKind::kToPregrasp, a_, b_);
  const SegmentPlan second = Piece("approach", SegmentKind::kApproach, b_, c_);
  const SegmentPlan refused =
      BlendSegments({first, second}, model_, checker_, limits_, [](const Trajectory&) { return false; });
  EXPECT_NEAR(refused.trajectory->duration(), first.trajectory->duration() + second.trajectory->duration(),
              1e-9);
  // An obstacle where the TCP passes during the overlap window: no overlap is collision-free.
  Eigen::VectorXd q(6);
  const double T1 = first.trajectory->duration();
  const SegmentPlan free_blend = BlendSegments({first, second}, model_, checker_, limits_);
  free_blend.trajectory->Evaluate(T1 - 0.1 * std::min(T1, second.trajectory->duration()), &q, nullptr,
                                  nullptr, nullptr);
  robot::RobotData data(model_);
  robot::ForwardKinematics(model_, data, q);
  CollisionWorld world;
  world.Add(Primitive::Sphere("in-the-window", data.X_base_tcp.translation(), 0.08));
  SphereChecker blocked(model_, disabled_);
  blocked.SetWorld(world);
  const SegmentPlan stop = BlendSegments({first, second}, model_, blocked, limits_);
  EXPECT_NEAR(stop.trajectory->duration(), first.trajectory->duration() + second.trajectory->duration(),
              1e-9);
}

TEST_F(SegmentBlendTest, OnePieceIsReturnedAsItIsAndBadInputThrows) {
  const SegmentPlan only = Piece("retreat", SegmentKind::kRetreat, a_, b_);
  const SegmentPlan same = BlendSegments({only}, model_, checker_, limits_);
  EXPECT_EQ(same.trajectory, only.trajectory);
  EXPECT_TRUE(same.pieces.empty());
  EXPECT_THROW(BlendSegments({}, model_, checker_, limits_), std::invalid_argument);
  SegmentBlendOptions bad;
  bad.max_share = 0.0;
  try {
    BlendSegments({only, only}, model_, checker_, limits_, {}, bad);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SegmentBlendOptions: max_share must be in (0, 1]");
  }
}

TEST(SegmentKind, TraitsSayWhereTheArmSettlesAndTheGripperActs) {
  EXPECT_FALSE(TraitsOf(SegmentKind::kToPregrasp).line);
  EXPECT_TRUE(TraitsOf(SegmentKind::kApproach).line);
  EXPECT_TRUE(TraitsOf(SegmentKind::kApproach).settles);
  EXPECT_EQ(TraitsOf(SegmentKind::kApproach).after, GripperAction::kGrip);
  EXPECT_TRUE(TraitsOf(SegmentKind::kLift).carries);
  EXPECT_FALSE(TraitsOf(SegmentKind::kTransfer).line);
  EXPECT_TRUE(TraitsOf(SegmentKind::kTransfer).carries);
  EXPECT_EQ(TraitsOf(SegmentKind::kPlace).after, GripperAction::kRelease);
  EXPECT_TRUE(TraitsOf(SegmentKind::kPlace).settles);
  EXPECT_FALSE(TraitsOf(SegmentKind::kRetreat).settles);
  EXPECT_TRUE(TraitsOf(SegmentKind::kLine).line);
  EXPECT_FALSE(TraitsOf(SegmentKind::kFreeMotion).line);
  EXPECT_STREQ(ToString(SegmentKind::kToPregrasp), "to_pregrasp");
}

}  // namespace
}  // namespace hcm::planning
