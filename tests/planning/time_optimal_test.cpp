// TimeOptimalTrajectory and BlendedPath against independent references: finite differences of q for the
// limits and the path derivatives, an N-D point-to-segment distance for the blend deviation, the closed-form
// trapezoid and the double-S profile (RestToRestProfile) for a straight segment, and PolylineTrajectory's
// duration on the same waypoints.
#include "hcm/planning/time_optimal.hpp"

#include <gtest/gtest.h>

#include <random>

namespace hcm::planning {
namespace {

KinematicLimits Ur5eLike() {
  const int n = 6;
  return KinematicLimits{Eigen::VectorXd::Constant(n, M_PI), Eigen::VectorXd::Constant(n, M_PI),
                         Eigen::VectorXd::Constant(n, 10 * M_PI)};
}

// Distance from p to the polyline through `w` (independent of BlendedPath's own 2-D measurement).
double DistanceToPolyline(const std::vector<Eigen::VectorXd>& w, const Eigen::VectorXd& p) {
  double best = 1e300;
  for (size_t i = 0; i + 1 < w.size(); ++i) {
    const Eigen::VectorXd d = w[i + 1] - w[i];
    const double t = std::clamp((p - w[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (p - (w[i] + t * d)).norm());
  }
  return best;
}

std::vector<Eigen::VectorXd> RandomPath(std::mt19937& rng, int dof, int points, double step) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<Eigen::VectorXd> w{Eigen::VectorXd::Zero(dof)};
  for (int k = 1; k < points; ++k) {
    Eigen::VectorXd d(dof);
    for (int i = 0; i < dof; ++i) d[i] = n(rng);
    w.push_back(w.back() + step * d.normalized());
  }
  return w;
}

// Finite differences of q at step h against the limits (relative slack `tol`) and against the trajectory's
// own derivatives; rest and the end points.
void CheckTrajectory(const Trajectory& traj, const std::vector<Eigen::VectorXd>& w, const KinematicLimits& l,
                     bool jerk, double tol = 2e-3) {
  const double T = traj.duration();
  ASSERT_GT(T, 0.0);
  const double h = 1e-4;
  Eigen::VectorXd q0, q1, q2, q3, qd, qdd, qddd;
  double worst_v = 0, worst_a = 0, worst_j = 0, worst_vd = 0, worst_ad = 0;
  for (double t = 0.0; t + 3 * h <= T; t += h) {
    traj.Evaluate(t, &q0, nullptr, nullptr, nullptr);
    traj.Evaluate(t + h, &q1, &qd, &qdd, &qddd);
    traj.Evaluate(t + 2 * h, &q2, nullptr, nullptr, nullptr);
    traj.Evaluate(t + 3 * h, &q3, nullptr, nullptr, nullptr);
    const Eigen::VectorXd v = (q2 - q0) / (2 * h);
    const Eigen::VectorXd a = (q2 - 2 * q1 + q0) / (h * h);
    const Eigen::VectorXd j = (q3 - 3 * q2 + 3 * q1 - q0) / (h * h * h);
    for (int i = 0; i < traj.dof(); ++i) {
      worst_v = std::max(worst_v, std::abs(v[i]) / l.velocity[i]);
      worst_a = std::max(worst_a, std::abs(a[i]) / l.acceleration[i]);
      if (jerk) worst_j = std::max(worst_j, std::abs(j[i]) / l.jerk[i]);
      worst_vd = std::max(worst_vd, std::abs(v[i] - qd[i]));
      worst_ad = std::max(worst_ad, std::abs(a[i] - qdd[i]) / l.acceleration[i]);
    }
  }
  EXPECT_LE(worst_v, 1.0 + tol);
  EXPECT_LE(worst_a, 1.0 + tol);
  if (jerk) {
    EXPECT_LE(worst_j, 1.0 + tol);
  }
  EXPECT_LT(worst_vd, 1e-3);  // the returned velocity is the derivative of q
  if (jerk) {
    EXPECT_LT(worst_ad, 1e-2);  // ... and the acceleration (continuous with jerk limits)
  }
  traj.Evaluate(0.0, &q0, &qd, &qdd, nullptr);
  EXPECT_LT((q0 - w.front()).norm(), 1e-12);
  EXPECT_LT(qd.norm(), 1e-9);
  EXPECT_LT(qdd.norm(), jerk ? 1e-9 : 1e300);
  traj.Evaluate(T, &q0, &qd, &qdd, nullptr);
  EXPECT_LT((q0 - w.back()).norm(), 1e-9);
  EXPECT_LT(qd.norm(), 1e-9);
  if (jerk) {
    EXPECT_LT(qdd.norm(), 1e-9);
  }
}

TEST(BlendedPathTest, IsC2AndWithinTheDeviation) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const auto w = RandomPath(rng, 6, 5, 0.6);
    BlendOptions o;
    o.max_deviation = 0.05;
    o.max_turn_angle = M_PI;
    const BlendedPath path(w, o);
    EXPECT_EQ(path.blends(), 3);
    EXPECT_LE(path.deviation(), o.max_deviation + 1e-12);
    Eigen::VectorXd q, dq, ddq, dddq, qa, qb, dqa, dqb, ddqa, ddqb;
    double worst_dev = 0.0, worst_d1 = 0.0, worst_d2 = 0.0, worst_d3 = 0.0;
    const double h = 1e-5;
    for (double s = h; s + h <= path.length(); s += 1e-3) {
      path.Evaluate(s, &q, &dq, &ddq, &dddq);
      path.Evaluate(s - h, &qa, &dqa, &ddqa, nullptr);
      path.Evaluate(s + h, &qb, &dqb, &ddqb, nullptr);
      worst_dev = std::max(worst_dev, DistanceToPolyline(w, q));
      worst_d1 = std::max(worst_d1, ((qb - qa) / (2 * h) - dq).cwiseAbs().maxCoeff());
      worst_d2 = std::max(worst_d2, ((dqb - dqa) / (2 * h) - ddq).cwiseAbs().maxCoeff());
      // Third derivative: only away from piece boundaries (it jumps there).
      bool near_boundary = false;
      for (double b : path.piece_starts()) near_boundary |= std::abs(s - b) < 2 * h;
      if (!near_boundary)
        worst_d3 = std::max(worst_d3, ((ddqb - ddqa) / (2 * h) - dddq).cwiseAbs().maxCoeff() /
                                          std::max(1.0, dddq.cwiseAbs().maxCoeff()));
    }
    EXPECT_LE(worst_dev, o.max_deviation * (1 + 1e-6));
    EXPECT_LT(worst_d1, 1e-6);
    EXPECT_LT(worst_d2, 1e-3);  // includes the piece boundaries: dq/ds and d²q/ds² are continuous
    EXPECT_LT(worst_d3, 1e-3);
    // The ends are the first and last waypoints; the tangent has unit length on the lines.
    path.Evaluate(0.0, &q, &dq, nullptr, nullptr);
    EXPECT_LT((q - w.front()).norm(), 1e-12);
    EXPECT_NEAR(dq.norm(), 1.0, 1e-12);
    path.Evaluate(path.length(), &q, nullptr, nullptr, nullptr);
    EXPECT_LT((q - w.back()).norm(), 1e-12);
    // Sample keeps the step.
    const auto samples = path.Sample(0.01);
    for (size_t k = 0; k + 1 < samples.size(); ++k)
      EXPECT_LE((samples[k + 1] - samples[k]).cwiseAbs().maxCoeff(), 0.01 + 1e-12);
  }
}

TEST(BlendedPathTest, RejectsBadInput) {
  BlendOptions o;
  try {
    BlendedPath({Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 0)}, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("more than max_turn_angle"), std::string::npos) << e.what();
  }
  try {
    BlendedPath({Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 0)}, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("at least two distinct waypoints"), std::string::npos) << e.what();
  }
  o.max_turn_angle = 4.0;
  try {
    BlendedPath({Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0)}, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_turn_angle must be in (0, pi]"), std::string::npos) << e.what();
  }
}

// A straight segment without jerk limits is the bang-bang / trapezoid of the tightest joint.
TEST(TimeOptimalTrajectoryTest, StraightSegmentIsTheTrapezoid) {
  KinematicLimits l{Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(4.0, 3.0), Eigen::Vector2d(100, 100)};
  TimeOptimalOptions o;
  o.use_jerk = false;
  for (double scale : {0.05, 0.3, 2.0}) {
    const Eigen::Vector2d a(0.1, -0.2), d = scale * Eigen::Vector2d(1.0, 1.5);
    const std::vector<Eigen::VectorXd> w{a, a + d};
    // Along the unit direction: v = min v_i/|d_i|, a = min a_i/|d_i| (per unit of path length).
    const double len = d.norm();
    const Eigen::Vector2d u = d / len;
    const double v = std::min(l.velocity[0] / u[0], l.velocity[1] / u[1]);
    const double acc = std::min(l.acceleration[0] / u[0], l.acceleration[1] / u[1]);
    const double expected = len >= v * v / acc ? len / v + v / acc : 2.0 * std::sqrt(len / acc);
    const TimeOptimalTrajectory traj(w, l, o);
    EXPECT_NEAR(traj.duration(), expected, 2e-3 * expected) << "scale " << scale;
    EXPECT_LE(traj.time_stretch(), 1.002);  // the check's first-order margin between its samples
    CheckTrajectory(traj, w, l, false);
  }
}

// With jerk limits, a long straight move is the double-S profile (the FIR filter of width a/j turns the
// trapezoid into it): equal to RestToRestProfile's minimum time.
TEST(TimeOptimalTrajectoryTest, LongStraightSegmentWithJerkIsTheDoubleS) {
  const KinematicLimits l = Ur5eLike();
  Eigen::VectorXd a = Eigen::VectorXd::Zero(6), b(6);
  b << 2.5, -1.0, 0.5, 0.3, -0.2, 1.0;
  const std::vector<Eigen::VectorXd> w{a, b};
  const TimeOptimalTrajectory traj(w, l);
  const double expected = JerkLimitedLowerBound(a, b, l);
  EXPECT_NEAR(traj.duration(), expected, 2e-3 * expected);
  EXPECT_NEAR(PolylineTrajectory(w, l).duration(), expected, 1e-9);
  CheckTrajectory(traj, w, l, true);
}

// Multi-waypoint paths: within every limit (finite differences), on the blended path, never slower than
// the polyline, and much faster when the corners are gentle.
TEST(TimeOptimalTrajectoryTest, RandomPathsWithinLimitsAndFasterThanThePolyline) {
  std::mt19937 rng(3);
  const KinematicLimits l = Ur5eLike();
  double sum_ratio = 0.0;
  int count = 0;
  for (int trial = 0; trial < 12; ++trial) {
    const auto w = RandomPath(rng, 6, 2 + trial % 5, 0.2 + 0.15 * (trial % 4));
    for (bool jerk : {true, false}) {
      TimeOptimalOptions o;
      o.use_jerk = jerk;
      const TimeOptimalTrajectory traj(w, l, o);
      const PolylineTrajectory poly(w, l);
      SCOPED_TRACE("trial " + std::to_string(trial) + (jerk ? " jerk" : " no jerk"));
      CheckTrajectory(traj, w, l, jerk);
      if (jerk) {
        EXPECT_LE(traj.duration(), poly.duration() * (1 + 1e-3));
        sum_ratio += traj.duration() / poly.duration();
        ++count;
      }
      EXPECT_LE(traj.deviation(), o.blend.max_deviation + 1e-12);
      Eigen::VectorXd q;
      for (double t = 0; t <= traj.duration(); t += 0.01) {
        traj.Evaluate(t, &q, nullptr, nullptr, nullptr);
        EXPECT_LE(DistanceToPolyline(w, q), o.blend.max_deviation * (1 + 1e-6));
      }
    }
  }
  EXPECT_LT(sum_ratio / count, 0.9);
}

// Nearly collinear waypoints (a joint path sampled along a Cartesian line): no stop at each one.
TEST(TimeOptimalTrajectoryTest, GentleCornersAreMuchFasterThanStopping) {
  const KinematicLimits l = Ur5eLike();
  std::vector<Eigen::VectorXd> w;
  for (int k = 0; k <= 6; ++k) {
    Eigen::VectorXd q(6);
    const double s = k / 6.0;
    q << 0.4 * s, -0.3 * s + 0.05 * std::sin(3 * s), 0.2 * s * s, 0.1 * s, -0.05 * s, 0.3 * s;
    w.push_back(q);
  }
  TimeOptimalOptions o;
  o.blend.max_deviation = 0.002;
  const TimeOptimalTrajectory traj(w, l, o);
  const PolylineTrajectory poly(w, l);
  CheckTrajectory(traj, w, l, true);
  EXPECT_LT(traj.duration(), 0.6 * poly.duration());
  EXPECT_EQ(traj.paths().size(), 1u);
}

// A reversal is not blended: the path splits there and the motion rests at that waypoint.
TEST(TimeOptimalTrajectoryTest, RestsAtAReversal) {
  const KinematicLimits l{Eigen::Vector2d(1, 1), Eigen::Vector2d(2, 2), Eigen::Vector2d(20, 20)};
  const std::vector<Eigen::VectorXd> w{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 0),
                                       Eigen::Vector2d(0.2, 0.01), Eigen::Vector2d(0.2, 0.8)};
  const TimeOptimalTrajectory traj(w, l);
  ASSERT_EQ(traj.paths().size(), 2u);
  CheckTrajectory(traj, w, l, true);
  // Somewhere the arm is at rest at waypoint 1.
  Eigen::VectorXd q, qd;
  double closest = 1e300, speed = 0.0;
  for (double t = 0; t <= traj.duration(); t += 1e-4) {
    traj.Evaluate(t, &q, &qd, nullptr, nullptr);
    if ((q - w[1]).norm() < closest) {
      closest = (q - w[1]).norm();
      speed = qd.norm();
    }
  }
  EXPECT_LT(closest, 1e-6);
  EXPECT_LT(speed, 1e-3);
}

TEST(TimeOptimalTrajectoryTest, DegenerateAndInvalidInput) {
  const KinematicLimits l = Ur5eLike();
  const TimeOptimalTrajectory still({Eigen::VectorXd::Ones(6), Eigen::VectorXd::Ones(6)}, l);
  EXPECT_EQ(still.duration(), 0.0);
  Eigen::VectorXd q, qd;
  still.Evaluate(1.0, &q, &qd, nullptr, nullptr);
  EXPECT_TRUE(q.isApprox(Eigen::VectorXd::Ones(6)));
  EXPECT_EQ(qd.norm(), 0.0);
  auto expect_throw = [](auto make, const std::string& text) {
    try {
      make();
      ADD_FAILURE() << "no exception, expected: " << text;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  expect_throw([&] { TimeOptimalTrajectory({}, l); }, "needs at least one waypoint");
  expect_throw(
      [&] {
        TimeOptimalTrajectory({Eigen::VectorXd::Zero(6), Eigen::VectorXd::Zero(5)}, l);
      },
      "waypoint 1 has 5 entries");
  expect_throw([&] { TimeOptimalTrajectory({Eigen::VectorXd::Zero(3)}, l); },
               "KinematicLimits.velocity must have 3 entries");
  TimeOptimalOptions o;
  o.grid_step = 0.0;
  expect_throw([&] { TimeOptimalTrajectory({Eigen::VectorXd::Zero(6)}, l, o); }, "grid_step must be > 0");
}

// ChooseBlendedTiming halves the deviation until the path is accepted, and keeps the polyline otherwise.
TEST(TimeOptimalTrajectoryTest, ChooseBlendedTimingHalvesTheDeviation) {
  const KinematicLimits l = Ur5eLike();
  std::mt19937 rng(11);
  const auto w = RandomPath(rng, 6, 4, 0.5);
  TimeOptimalOptions o;
  o.blend.max_deviation = 0.08;
  auto accept = [](const TimeOptimalTrajectory& t) { return t.deviation() <= 0.03; };
  const BlendedTimingResult r = ChooseBlendedTiming(w, l, o, accept, 5);
  EXPECT_TRUE(r.blended);
  EXPECT_GE(r.attempts, 2);  // 0.08 rejected, then halved until accepted
  EXPECT_LE(r.deviation, 0.03);
  EXPECT_LT(r.trajectory->duration(), PolylineTrajectory(w, l).duration());
  const BlendedTimingResult none = ChooseBlendedTiming(
      w, l, o, [](const TimeOptimalTrajectory&) { return false; }, 3);
  EXPECT_FALSE(none.blended);
  EXPECT_EQ(none.attempts, 3);
  EXPECT_NE(none.note.find("rejected"), std::string::npos) << none.note;
  EXPECT_NEAR(none.trajectory->duration(), PolylineTrajectory(w, l).duration(), 1e-12);
}

// The stop from a moving state: starts at the state, ends at rest, within jerk (and acceleration) limits,
// consistent by finite differences, and as fast as the closed-form scalar stop from (v, 0).
TEST(JerkLimitedStopTest, StopsFromAMovingStateWithinTheLimits) {
  KinematicLimits limits;
  limits.velocity = Eigen::VectorXd::Constant(3, 2.0);
  limits.acceleration = Eigen::VectorXd::Constant(3, 6.0);
  limits.jerk = Eigen::VectorXd::Constant(3, 60.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    const Eigen::Vector3d qd = 2.0 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const Eigen::Vector3d qdd = 6.0 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    const JerkLimitedStop stop(q, qd, qdd, limits);
    Eigen::VectorXd x, v, a, j;
    stop.Evaluate(0.0, &x, &v, &a, nullptr);
    EXPECT_LT((x - q).norm(), 1e-12);
    EXPECT_LT((v - qd).norm(), 1e-12);
    EXPECT_LT((a - qdd).norm(), 1e-12);
    stop.Evaluate(stop.duration(), &x, &v, &a, nullptr);
    EXPECT_LT(v.norm(), 1e-9) << trial;
    EXPECT_LT(a.norm(), 1e-9) << trial;
    EXPECT_LT((x - stop.RestPosition()).norm(), 1e-9);
    const double h = 1e-4;
    for (double t = 0.0; t + h <= stop.duration(); t += 0.003) {
      Eigen::VectorXd x1, v1, a1;
      stop.Evaluate(t, &x, &v, &a, &j);
      stop.Evaluate(t + h, &x1, &v1, &a1, nullptr);
      EXPECT_LE(j.cwiseAbs().maxCoeff(), 60.0 + 1e-9);
      EXPECT_LE(a.cwiseAbs().maxCoeff(), 6.0 + 1e-9);
      // Finite differences: v and a are the derivatives of x and v (to second order in h).
      EXPECT_LT(((x1 - x) / h - v).cwiseAbs().maxCoeff(), 0.5 * h * 6.0 + 1e-6);
      EXPECT_LT(((v1 - v) / h - a).cwiseAbs().maxCoeff(), 0.5 * h * 60.0 + 1e-6);
    }
  }
  // From (v, 0) without reaching the acceleration limit the stop takes 2 sqrt(v / j); with it, v / a + a / j.
  const JerkLimitedStop slow(
      Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 0.3), Eigen::VectorXd::Zero(1),
      KinematicLimits{Eigen::VectorXd::Constant(1, 2.0), Eigen::VectorXd::Constant(1, 6.0),
                      Eigen::VectorXd::Constant(1, 60.0)});
  EXPECT_NEAR(slow.duration(), 2.0 * std::sqrt(0.3 / 60.0), 1e-12);
  const JerkLimitedStop fast(
      Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, -1.5), Eigen::VectorXd::Zero(1),
      KinematicLimits{Eigen::VectorXd::Constant(1, 2.0), Eigen::VectorXd::Constant(1, 6.0),
                      Eigen::VectorXd::Constant(1, 60.0)});
  EXPECT_NEAR(fast.duration(), 1.5 / 6.0 + 6.0 / 60.0, 1e-12);
  EXPECT_THROW(
      JerkLimitedStop(Eigen::VectorXd::Zero(2), Eigen::VectorXd::Zero(3), Eigen::VectorXd::Zero(2), limits),
      std::invalid_argument);
}

}  // namespace
}  // namespace hcm::planning
