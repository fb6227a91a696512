// Jerk-limited rest-to-rest profiles, the per-joint lower bound, the polyline parameterisation, and dense
// validation catching a collision between knots.
#include "hcm/planning/trajectory.hpp"

#include <gtest/gtest.h>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/validation.hpp"

namespace hcm::planning {
namespace {

const std::string kMbm = std::string(HCM_SOURCE_DIR) + "/datasets/benchmarks/mbm";

// Integrates the profile numerically and checks bounds, continuity and the end state.
void CheckProfile(double d, double v, double a, double j) {
  const RestToRestProfile p(d, v, a, j);
  const double T = p.duration();
  double s_prev = 0, sd_prev = 0;
  const int n = 20000;
  for (int k = 0; k <= n; ++k) {
    const double t = T * k / n;
    double s, sd, sdd, sddd;
    p.Evaluate(t, &s, &sd, &sdd, &sddd);
    EXPECT_LE(std::abs(sd), v * (1 + 1e-9) + 1e-12);
    EXPECT_LE(std::abs(sdd), a * (1 + 1e-9) + 1e-12);
    EXPECT_LE(std::abs(sddd), j * (1 + 1e-9));
    if (k > 0) {
      EXPECT_NEAR(s - s_prev, 0.5 * (sd + sd_prev) * T / n, 1e-6 * std::max(1.0, d));
    }
    s_prev = s;
    sd_prev = sd;
  }
  double s, sd, sdd;
  p.Evaluate(T, &s, &sd, &sdd, nullptr);
  EXPECT_NEAR(s, d, 1e-9 * std::max(1.0, d));
  EXPECT_NEAR(sd, 0.0, 1e-9);
  EXPECT_NEAR(sdd, 0.0, 1e-9);
}

TEST(TrajectoryTest, RestToRestProfileRespectsLimitsInEveryCase) {
  CheckProfile(2.0, 2.0, 10.0, 5000.0);   // cruise phase, acceleration reached
  CheckProfile(0.05, 2.0, 10.0, 5000.0);  // velocity not reached, acceleration reached
  CheckProfile(2e-5, 2.0, 10.0, 5000.0);  // neither reached
  CheckProfile(3.0, 2.0, 10.0, 20.0);     // velocity reached without reaching acceleration
  EXPECT_DOUBLE_EQ(RestToRestProfile(0.0, 1, 1, 1).duration(), 0.0);
}

TEST(TrajectoryTest, MinimumTimeMatchesClosedFormCases) {
  // Long move: T = d/v + v/a + a/j.
  EXPECT_NEAR(MinimumRestToRestTime(2.0, 2.0, 10.0, 5000.0), 2.0 / 2.0 + 2.0 / 10.0 + 10.0 / 5000.0, 1e-12);
  // Tiny move (jerk only): T = 4 (d / 2j)^(1/3).
  EXPECT_NEAR(MinimumRestToRestTime(2e-5, 2.0, 10.0, 5000.0), 4.0 * std::cbrt(2e-5 / 10000.0), 1e-12);
}

TEST(TrajectoryTest, LowerBoundIsTheSlowestJoint) {
  KinematicLimits l{Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(10.0, 10.0), Eigen::Vector2d(1000.0, 1000.0)};
  const double t = JerkLimitedLowerBound(Eigen::Vector2d(0, 0), Eigen::Vector2d(1.0, -1.0), l);
  EXPECT_NEAR(t, MinimumRestToRestTime(1.0, 1.0, 10.0, 1000.0), 1e-12);
}

TEST(TrajectoryTest, PolylineStopsAtWaypointsWithinLimits) {
  KinematicLimits l{Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(10.0, 5.0), Eigen::Vector2d(1000.0, 300.0)};
  PolylineTrajectory traj({Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0.5), Eigen::Vector2d(-0.5, 1)}, l);
  Eigen::VectorXd q, qd, qdd, qddd;
  for (double t = 0; t <= traj.duration(); t += 1e-3) {
    traj.Evaluate(t, &q, &qd, &qdd, &qddd);
    for (int i = 0; i < 2; ++i) {
      EXPECT_LE(std::abs(qd[i]), l.velocity[i] * (1 + 1e-9));
      EXPECT_LE(std::abs(qdd[i]), l.acceleration[i] * (1 + 1e-9));
      EXPECT_LE(std::abs(qddd[i]), l.jerk[i] * (1 + 1e-9));
    }
  }
  traj.Evaluate(traj.duration(), &q, &qd, nullptr, nullptr);
  EXPECT_TRUE(q.isApprox(Eigen::Vector2d(-0.5, 1)));
  EXPECT_LT(qd.norm(), 1e-12);
  try {
    PolylineTrajectory bad({Eigen::Vector2d(0, 0)},
                           KinematicLimits{Eigen::Vector2d(1, 0), l.acceleration, l.jerk});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("KinematicLimits.velocity[1] must be > 0"), std::string::npos)
        << e.what();
  }
}

// Two planar polyline pieces a -> b -> c (2 joints, 1 rad/s, 2 rad/s², 20 rad/s³) for the composite
// trajectories below.
struct TwoPieces {
  KinematicLimits limits = [] {
    KinematicLimits l;
    l.velocity = Eigen::VectorXd::Constant(2, 1.0);
    l.acceleration = Eigen::VectorXd::Constant(2, 2.0);
    l.jerk = Eigen::VectorXd::Constant(2, 20.0);
    return l;
  }();
  Eigen::Vector2d a{0, 0}, b{0.5, 0.2}, c{0.1, 0.9};
  std::shared_ptr<PolylineTrajectory> first =
      std::make_shared<PolylineTrajectory>(std::vector<Eigen::VectorXd>{a, b}, limits);
  std::shared_ptr<PolylineTrajectory> second =
      std::make_shared<PolylineTrajectory>(std::vector<Eigen::VectorXd>{b, c}, limits);
};

// The overlap adds the two displacements: before the offset it is the first piece, after the first's end the
// second piece shifted by the offset, in between the sum; q, qd, qdd continuous (finite differences at the
// offset and the first's end); offset = T1 is the sequence; mistakes are named.
TEST(TrajectoryTest, OverlapAddsTheTwoMotions) {
  const TwoPieces pieces;
  const KinematicLimits& limits = pieces.limits;
  const Eigen::Vector2d &a = pieces.a, &b = pieces.b, &c = pieces.c;
  const auto &first = pieces.first, &second = pieces.second;
  const double T1 = first->duration(), offset = 0.6 * T1;
  const OverlapTrajectory x(first, second, offset);
  EXPECT_DOUBLE_EQ(x.duration(), offset + second->duration());
  Eigen::VectorXd q(2), qd(2), qdd(2), e1(2), e2(2), v1(2), v2(2);
  for (double t : {0.0, 0.5 * offset, offset, 0.5 * (offset + T1), T1, T1 + 0.3, x.duration()}) {
    x.Evaluate(t, &q, &qd, nullptr, nullptr);
    first->Evaluate(std::min(t, T1), &e1, &v1, nullptr, nullptr);
    if (t > T1) v1.setZero();
    Eigen::VectorXd expected = e1, velocity = v1;
    if (t >= offset) {
      second->Evaluate(t - offset, &e2, &v2, nullptr, nullptr);
      expected += e2 - b;
      velocity += v2;
    }
    EXPECT_LT((q - expected).norm(), 1e-12) << "t = " << t;
    EXPECT_LT((qd - velocity).norm(), 1e-12) << "t = " << t;
  }
  x.Evaluate(x.duration(), &q, &qd, nullptr, nullptr);
  EXPECT_LT((q - c).norm(), 1e-12);
  EXPECT_LT(qd.norm(), 1e-12);
  // Continuity across the offset and the first piece's end: q, qd, qdd change by O(dt).
  Eigen::VectorXd q0(2), qd0(2), qdd0(2);
  for (double t : {offset, T1}) {
    x.Evaluate(t - 1e-7, &q0, &qd0, &qdd0, nullptr);
    x.Evaluate(t + 1e-7, &q, &qd, &qdd, nullptr);
    EXPECT_LT((q - q0).norm(), 1e-6) << t;
    EXPECT_LT((qd - qd0).norm(), 1e-5) << t;
    EXPECT_LT((qdd - qdd0).norm(), 1e-4) << t;
  }
  const OverlapTrajectory sequence(first, second, T1);
  const SequenceTrajectory seq({first, second});
  for (double t = 0.0; t <= seq.duration(); t += 0.01) {
    sequence.Evaluate(t, &q, nullptr, nullptr, nullptr);
    seq.Evaluate(t, &e1, nullptr, nullptr, nullptr);
    EXPECT_LT((q - e1).norm(), 1e-12) << t;
  }
  try {
    OverlapTrajectory late(first, second, T1 + 0.1);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("OverlapTrajectory: offset"), std::string::npos) << e.what();
  }
  auto elsewhere = std::make_shared<PolylineTrajectory>(std::vector<Eigen::VectorXd>{c, a}, limits);
  try {
    OverlapTrajectory broken(first, elsewhere, 0.0);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "OverlapTrajectory: the second piece does not start where the first ends");
  }
  auto message = [](auto make) {
    try {
      make();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("nothing thrown");
  };
  EXPECT_EQ(message([&] { OverlapTrajectory(first, nullptr, 0.0); }), "OverlapTrajectory: a piece is null");
  KinematicLimits limits3;
  limits3.velocity = limits3.acceleration = limits3.jerk = Eigen::VectorXd::Ones(3);
  auto three = std::make_shared<PolylineTrajectory>(
      std::vector<Eigen::VectorXd>{Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)}, limits3);
  EXPECT_EQ(message([&] { OverlapTrajectory(first, three, 0.0); }),
            "OverlapTrajectory: the pieces' dof differ");
}

// Both knots are collision-free, the straight motion between them sweeps the arm through a pillar: the dense
// 1 kHz validation reports the collision and when it happens.
TEST(TrajectoryTest, SequencePlaysItsPiecesOneAfterTheOther) {
  const TwoPieces pieces;
  const KinematicLimits& limits = pieces.limits;
  const Eigen::Vector2d &a = pieces.a, &c = pieces.c;
  const auto &first = pieces.first, &second = pieces.second;
  const SequenceTrajectory seq({first, second});
  EXPECT_DOUBLE_EQ(seq.duration(), first->duration() + second->duration());
  Eigen::VectorXd q(2), qd(2), expected(2);
  for (double t :
       {0.0, 0.3 * first->duration(), first->duration(), first->duration() + 0.4, seq.duration()}) {
    seq.Evaluate(t, &q, &qd, nullptr, nullptr);
    if (t < first->duration())
      first->Evaluate(t, &expected, nullptr, nullptr, nullptr);
    else
      second->Evaluate(t - first->duration(), &expected, nullptr, nullptr, nullptr);
    EXPECT_LT((q - expected).norm(), 1e-12) << "t = " << t;
  }
  seq.Evaluate(seq.duration() + 1.0, &q, nullptr, nullptr, nullptr);  // clamped
  EXPECT_LT((q - c).norm(), 1e-12);
  auto elsewhere = std::make_shared<PolylineTrajectory>(std::vector<Eigen::VectorXd>{c, a}, limits);
  try {
    SequenceTrajectory broken({first, elsewhere});
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "SequenceTrajectory: piece 1 does not start where the previous one ends");
  }
  EXPECT_THROW(SequenceTrajectory({}), std::invalid_argument);
}

TEST(TrajectoryTest, ValidationCatchesACollisionBetweenKnots) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  SphereChecker checker(robot.model, robot.disabled_pairs);
  Eigen::VectorXd a(7), b(7);
  a << -1.2, 0.3, 0, -1.8, 0, 2.0, 0.8;
  b = a;
  b[0] = 1.2;
  // Pillar where the arm passes at joint 1 = 0 (the hand is at about x = 0.5 m there).
  checker.PlaceAll((a + b) / 2);
  const Eigen::Vector3d hand = checker.SphereCentre(checker.num_spheres() - 1);
  CollisionWorld world;
  world.Add(Primitive::Cylinder(
      "pillar", Eigen::Isometry3d(Eigen::Translation3d(hand.x(), hand.y(), hand.z())), 0.05, 0.3));
  checker.SetWorld(world);
  ASSERT_TRUE(checker.IsValid(a));
  ASSERT_TRUE(checker.IsValid(b));
  ASSERT_FALSE(checker.IsValid((a + b) / 2));
  KinematicLimits l =
      LimitsFromModel(robot.model, Eigen::VectorXd::Constant(7, 10.0), Eigen::VectorXd::Constant(7, 5000.0));
  PolylineTrajectory traj({a, b}, l);
  const ValidationReport r =
      ValidateTrajectory(traj, checker, l, robot.model.PositionMin(), robot.model.PositionMax());
  EXPECT_FALSE(r.valid);
  EXPECT_GT(r.first_collision_s, 0.0);
  EXPECT_LT(r.first_collision_s, traj.duration() / 2 + 1e-3);
  EXPECT_NE(r.message.find("collision at t = "), std::string::npos) << r.message;
}

}  // namespace
}  // namespace hcm::planning
