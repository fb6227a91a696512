// The B-spline trajectory optimiser: curve end conditions and time scaling, finite-difference checks of the
// NLP's objective gradient, Hessian and constraint Jacobian, and a solve around an obstacle.
#include "hcm/planning/bspline_optimiser.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/kinematics.hpp"
#include "panda_limits.hpp"

namespace hcm::planning {
namespace {

using test::kMbm;
using test::PandaLimits;

TEST(BSplineOptimiserTest, ClampedCurveStartsAndEndsAtRestAndTimeScaleFitsLimits) {
  Eigen::MatrixXd P(2, 8);
  P << 0, 0, 0, 0.3, 0.9, 1, 1, 1,  //
      0, 0, 0, -0.5, -0.2, 0.4, 0.4, 0.4;
  KinematicLimits l{Eigen::Vector2d(1.0, 2.0), Eigen::Vector2d(5.0, 5.0), Eigen::Vector2d(100.0, 200.0)};
  const BSplineTrajectory unit(P, 1.0);
  const BSplineTrajectory traj(P, unit.FitTimeScale(l));
  Eigen::VectorXd q, qd, qdd, qddd;
  traj.Evaluate(0.0, &q, &qd, &qdd, nullptr);
  EXPECT_TRUE(q.isZero(1e-12));
  EXPECT_TRUE(qd.isZero(1e-12));
  EXPECT_TRUE(qdd.isZero(1e-12));
  traj.Evaluate(traj.duration(), &q, &qd, &qdd, nullptr);
  EXPECT_TRUE(q.isApprox(Eigen::Vector2d(1.0, 0.4)));
  EXPECT_TRUE(qd.isZero(1e-12));
  EXPECT_TRUE(qdd.isZero(1e-12));
  double worst = 0.0;
  for (double t = 0; t <= traj.duration(); t += 1e-4) {
    traj.Evaluate(t, &q, &qd, &qdd, &qddd);
    for (int i = 0; i < 2; ++i) {
      worst = std::max({worst, std::abs(qd[i]) / l.velocity[i], std::abs(qdd[i]) / l.acceleration[i],
                        std::abs(qddd[i]) / l.jerk[i]});
    }
  }
  EXPECT_LE(worst, 1.0 + 1e-9);
  EXPECT_GT(worst, 0.5);  // the scaling is not grossly conservative
  // Continuity of the velocity across a knot (C²).
  const double h = traj.segment_duration();
  Eigen::VectorXd qd_a, qd_b, qdd_a, qdd_b;
  traj.Evaluate(2 * h - 1e-9, nullptr, &qd_a, &qdd_a, nullptr);
  traj.Evaluate(2 * h + 1e-9, nullptr, &qd_b, &qdd_b, nullptr);
  EXPECT_LT((qd_a - qd_b).norm(), 1e-6);
  EXPECT_LT((qdd_a - qdd_b).norm(), 1e-5);
}

// Central-difference checks of an NLP's derivatives at x: the objective gradient; the Lagrangian Hessian
// (objective plus Σ lambda_k ∇²c_k, lambda zero on the collision rows, whose curvature the NLP leaves out)
// against differences of the objective gradient plus lambdaᵀ J; the constraint Jacobian. Rows before
// num_fixed_rows() (goal and limit rows) must match everywhere; a collision row may differ where the nearest
// feature of a box switches inside the stencil (at most 1 in 200 entries).
void ExpectDerivativesMatchFiniteDifferences(const TrajectoryNlp& nlp, const std::vector<double>& x,
                                             const std::vector<double>& lambda) {
  const int n = nlp.num_variables(), m = nlp.num_constraints();
  ASSERT_EQ(static_cast<int>(lambda.size()), m);
  auto dense_jacobian = [&](const std::vector<double>& at) {
    std::vector<int> jr(nlp.jacobian_nonzeros()), jc(nlp.jacobian_nonzeros());
    std::vector<double> jv(nlp.jacobian_nonzeros());
    nlp.JacobianStructure(jr.data(), jc.data());
    nlp.JacobianValues(at.data(), jv.data());
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n);
    for (size_t k = 0; k < jv.size(); ++k) {
      EXPECT_EQ(J(jr[k], jc[k]), 0.0) << "duplicate Jacobian entry " << jr[k] << ", " << jc[k];
      J(jr[k], jc[k]) += jv[k];
    }
    return J;
  };
  auto lagrangian_gradient = [&](const std::vector<double>& at) {
    std::vector<double> g(n);
    nlp.ObjectiveGradient(at.data(), g.data());
    return Eigen::VectorXd(Eigen::Map<Eigen::VectorXd>(g.data(), n) +
                           dense_jacobian(at).transpose() *
                               Eigen::Map<const Eigen::VectorXd>(lambda.data(), m));
  };
  auto shifted = [&](int i, double d) {
    std::vector<double> y = x;
    y[i] += d;
    return y;
  };
  // Step sizes relative to the variable (h is ~0.1 s).
  auto step = [&](int i, double rel) {
    return rel * std::max(1.0, std::abs(x[i])) * (i == nlp.duration_variable() ? 0.1 : 1.0);
  };
  // Objective gradient.
  std::vector<double> g(n);
  nlp.ObjectiveGradient(x.data(), g.data());
  double scale = 1.0;
  for (double v : g) scale = std::max(scale, std::abs(v));
  for (int i = 0; i < n; ++i) {
    const double d = step(i, 1e-6);
    const double fd = (nlp.Objective(shifted(i, d).data()) - nlp.Objective(shifted(i, -d).data())) / (2 * d);
    EXPECT_NEAR(g[i], fd, 1e-6 * scale) << "objective gradient " << i;
  }
  // Lagrangian Hessian, lower triangle in a fixed structure.
  std::vector<int> hr(nlp.hessian_nonzeros()), hc(nlp.hessian_nonzeros());
  std::vector<double> hv(nlp.hessian_nonzeros());
  nlp.HessianStructure(hr.data(), hc.data());
  nlp.HessianValues(x.data(), 1.0, lambda.data(), hv.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (size_t k = 0; k < hv.size(); ++k) {
    ASSERT_GE(hr[k], hc[k]);  // lower triangle
    H(hr[k], hc[k]) = hv[k];
    H(hc[k], hr[k]) = hv[k];
  }
  Eigen::MatrixXd Hfd(n, n);
  for (int i = 0; i < n; ++i) {
    const double d = step(i, 1e-5);
    Hfd.col(i) = (lagrangian_gradient(shifted(i, d)) - lagrangian_gradient(shifted(i, -d))) / (2 * d);
  }
  const double hscale = std::max(1.0, Hfd.cwiseAbs().maxCoeff());
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c)
      EXPECT_NEAR(H(r, c), Hfd(r, c), 1e-6 * hscale + 1e-4 * std::abs(Hfd(r, c)))
          << "Hessian " << r << ", " << c;
  // Each fixed row's own Hessian (multiplier 1 on it alone, no objective) against differences of its
  // Jacobian row, relative to that row's largest second derivative (the sum above is dominated by the
  // largest terms).
  std::vector<Eigen::MatrixXd> J_plus(n), J_minus(n);
  for (int i = 0; i < n; ++i) {
    const double d = step(i, 1e-5);
    J_plus[i] = dense_jacobian(shifted(i, d));
    J_minus[i] = dense_jacobian(shifted(i, -d));
  }
  for (int k = 0; k < nlp.num_fixed_rows(); ++k) {
    std::vector<double> unit(m, 0.0);
    unit[k] = 1.0;
    nlp.HessianValues(x.data(), 0.0, unit.data(), hv.data());
    Eigen::MatrixXd Hk = Eigen::MatrixXd::Zero(n, n);
    for (size_t e = 0; e < hv.size(); ++e) Hk(hr[e], hc[e]) = Hk(hc[e], hr[e]) = hv[e];
    Eigen::MatrixXd Hk_fd(n, n);
    for (int i = 0; i < n; ++i)
      Hk_fd.col(i) = (J_plus[i].row(k) - J_minus[i].row(k)).transpose() / (2 * step(i, 1e-5));
    const double row_scale = std::max(1e-2, Hk_fd.cwiseAbs().maxCoeff());
    EXPECT_LT((Hk - Hk_fd).cwiseAbs().maxCoeff(), 1e-6 * row_scale) << "Hessian of fixed row " << k;
  }
  // Constraint Jacobian.
  const Eigen::MatrixXd J = dense_jacobian(x);
  std::vector<double> cp(m), cm(m);
  int mismatches = 0, compared = 0;
  for (int i = 0; i < n; ++i) {
    const double d = step(i, 1e-6);
    nlp.Constraints(shifted(i, d).data(), cp.data());
    nlp.Constraints(shifted(i, -d).data(), cm.data());
    for (int r = 0; r < m; ++r) {
      const double fd = (cp[r] - cm[r]) / (2 * d);
      if (r < nlp.num_fixed_rows()) {
        EXPECT_NEAR(J(r, i), fd, 1e-6 * std::max(1.0, std::abs(fd)))
            << "fixed row " << r << ", variable " << i;
        continue;
      }
      ++compared;
      if (std::abs(fd - J(r, i)) > 1e-5) ++mismatches;
    }
  }
  EXPECT_LE(mismatches, compared / 200) << mismatches << " of " << compared << " Jacobian entries differ";
}

// Collision pairs for derivative checks: everything within 0.3 m at three samples per segment, a spread of
// world and self pairs.
std::vector<ActivePair> SpreadOfPairs(const SphereChecker& checker, const TrajectoryNlp& nlp,
                                      const std::vector<double>& x) {
  std::vector<ActivePair> pairs;
  std::vector<Contact> contacts;
  for (int s = 0; s < nlp.segments(); ++s)
    for (double u : {0.1, 0.5, 0.9}) {
      checker.Contacts(nlp.PointAt(x.data(), s, u), 0.3, &contacts);
      for (size_t k = 0; k < contacts.size(); k += 7)
        pairs.push_back({s, u, contacts[k].self, contacts[k].a, contacts[k].b, 0.0});
    }
  return pairs;
}

// Control points on the straight line from a to b with noise.
std::vector<double> NoisyLine(const TrajectoryNlp& nlp, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                              double h, unsigned seed) {
  const int S = nlp.segments();
  Eigen::MatrixXd P(a.size(), S + 3);
  for (int c = 0; c < S + 3; ++c) {
    const double f = std::clamp((c - 2.0) / (S - 2.0), 0.0, 1.0);
    P.col(c) = a + f * (b - a);
  }
  std::vector<double> x(nlp.num_variables());
  nlp.Pack(P, h, x.data());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (int i = 0; i < nlp.num_variables(); ++i)
    if (i != nlp.duration_variable()) x[i] += noise(rng);
  return x;
}

TEST(BSplineOptimiserTest, DerivativesMatchFiniteDifferences) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot.model);
  SphereChecker checker(robot.model, robot.disabled_pairs);
  checker.SetWorld(p.world);
  const int S = 7;
  TrajectoryNlp nlp(checker, p.start, p.goal, S, PandaLimits(robot.model), SmoothnessWeights{}, 0.1);
  ASSERT_EQ(nlp.num_variables(), (S - 3) * 7);
  const std::vector<double> x = NoisyLine(nlp, p.start, p.goal, 0.1, 1);
  const std::vector<ActivePair> pairs = SpreadOfPairs(checker, nlp, x);
  ASSERT_GT(pairs.size(), 20u);
  nlp.set_active_pairs(pairs);
  ExpectDerivativesMatchFiniteDifferences(nlp, x, std::vector<double>(nlp.num_constraints(), 0.0));
}

// The moving start (variable segment duration, limit rows) and the TCP goal rows, full orientation and free
// about the tool axis, each with random multipliers in the Lagrangian Hessian.
TEST(BSplineOptimiserTest, MovingStartAndTcpGoalDerivativesMatchFiniteDifferences) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot.model);
  SphereChecker checker(robot.model, robot.disabled_pairs);
  checker.SetWorld(p.world);
  const KinematicLimits limits = PandaLimits(robot.model);
  robot::RobotData data(robot.model);
  robot::ForwardKinematics(robot.model, data, p.goal);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const bool tcp : {false, true})
    for (const bool free_axis : {false, true}) {
      if (!tcp && free_axis) continue;
      SCOPED_TRACE(tcp ? (free_axis ? "TCP goal, free about the tool axis" : "TCP goal, full orientation")
                       : "joint goal");
      NlpProblem problem;
      problem.start.q = p.start;
      problem.start.qd = Eigen::VectorXd(7);
      problem.start.qdd = Eigen::VectorXd(7);
      for (int j = 0; j < 7; ++j) {
        problem.start.qd[j] = 0.6 * unit(rng) * limits.velocity[j];
        problem.start.qdd[j] = 0.6 * unit(rng) * limits.acceleration[j];
      }
      problem.goal = p.goal;
      problem.timing = TimingMode::kVariableDuration;
      if (tcp) {
        problem.model = &robot.model;
        TcpGoal goal;
        // A pose near the goal configuration's TCP, so that the goal rows are not zero.
        goal.X_base_tcp = data.X_base_tcp * Eigen::Translation3d(0.02, -0.01, 0.03) *
                          Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized());
        goal.free_about_tool_axis = free_axis;
        problem.tcp_goal = goal;
      }
      const int S = 8;
      TrajectoryNlp nlp(checker, problem, S, limits, SmoothnessWeights{}, 0.1);
      ASSERT_EQ(nlp.num_variables(), (S - 3) * 7 + (tcp ? 7 : 0) + 1);
      ASSERT_EQ(nlp.num_goal_rows(), tcp ? 6 : 0);
      const std::vector<double> x = NoisyLine(nlp, p.start, p.goal, 0.13, 2);
      nlp.set_active_pairs(SpreadOfPairs(checker, nlp, x));
      ASSERT_GT(nlp.num_constraints() - nlp.num_fixed_rows(), 20);
      std::vector<double> lambda(nlp.num_constraints(), 0.0);
      for (int k = 0; k < nlp.num_fixed_rows(); ++k) lambda[k] = unit(rng);
      ExpectDerivativesMatchFiniteDifferences(nlp, x, lambda);
      // The start state is exact at any segment duration.
      const BSplineTrajectory curve(nlp.ControlPoints(x.data()), x[nlp.duration_variable()]);
      Eigen::VectorXd q, qd, qdd;
      curve.Evaluate(0.0, &q, &qd, &qdd, nullptr);
      EXPECT_LT((q - problem.start.q).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((qd - problem.start.qd).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LT((qdd - problem.start.qdd).cwiseAbs().maxCoeff(), 1e-9);
    }
}

// 1 kHz validation (positions, limits, clearance against the checker's world at its margin).
void ExpectValid(const Trajectory& t, const SphereChecker& checker, const KinematicLimits& limits,
                 const robot::RobotModel& model) {
  ValidationOptions vopt;
  vopt.compute_min_clearance = true;
  const ValidationReport r =
      ValidateTrajectory(t, checker, limits, model.PositionMin(), model.PositionMax(), vopt);
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_LE(r.max_jerk_ratio, 1.0 + 1e-6);
}

// Two Panda configurations 2.4 rad apart on the first joint and a pillar where the hand passes halfway, in a
// planner (its checkers and limits).
struct PillarScene {
  PillarScene() : robot(LoadMbmRobot(kMbm, "panda")), a(7), b(7) {
    a << -1.2, 0.3, 0, -1.8, 0, 2.0, 0.8;
    b = a;
    b[0] = 1.2;
    planner = std::make_unique<MotionPlanner>(robot.model, robot.disabled_pairs, PandaLimits(robot.model));
    planner->checker().PlaceAll((a + b) / 2);
    const Eigen::Vector3d hand = planner->checker().SphereCentre(planner->checker().num_spheres() - 1);
    CollisionWorld world;
    world.Add(Primitive::Cylinder(
        "pillar", Eigen::Isometry3d(Eigen::Translation3d(hand.x(), hand.y(), hand.z())), 0.05, 0.3));
    planner->SetWorld(world);
  }
  // Checks at 1 kHz against the planner's validation checker and limits.
  void ExpectValid(const Trajectory& t) const {
    planning::ExpectValid(t, planner->validation_checker(), planner->limits(), robot.model);
  }
  MbmRobot robot;
  Eigen::VectorXd a, b;
  std::unique_ptr<MotionPlanner> planner;
};

TEST(BSplineOptimiserTest, SmoothsAnRrtSeedAroundAPillar) {
  PillarScene scene;
  const PlanOutcome seed = scene.planner->Plan(scene.a, scene.b, PlanMethod::kOmplRrtConnect, 10.0);
  ASSERT_TRUE(seed.ok()) << seed.message;
  ASSERT_GT(seed.path.size(), 2u);

  OptimiserOptions options;
  options.segments = 10;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const OptimiserOutcome out =
      OptimiseTrajectory(scene.planner->checker(), scene.planner->limits(), scene.robot.model.PositionMin(),
                         scene.robot.model.PositionMax(), seed.path, options, deadline);
  ASSERT_TRUE(out.success) << out.message;
  EXPECT_EQ(out.timing, TimingMode::kUniformScaling);
  EXPECT_GT(out.iterations, 0);
  EXPECT_GT(out.constraints, 0);
  scene.ExpectValid(*out.trajectory);
}

// From a moving state (heading towards the goal on joint 0, sideways on others, braking and accelerating)
// around the pillar: the curve starts exactly at (q, qd, qdd), keeps every limit at 1 kHz (the limit
// rows are sufficient conditions, not samples) and passes the 1 kHz validation.
TEST(BSplineOptimiserTest, MovingStartAroundAPillarStartsExactlyAtTheStateWithinTheLimits) {
  PillarScene scene;
  const PlanOutcome seed = scene.planner->Plan(scene.a, scene.b, PlanMethod::kOmplRrtConnect, 10.0);
  ASSERT_TRUE(seed.ok()) << seed.message;
  const KinematicLimits& limits = scene.planner->limits();
  OptimiserRequest request;
  request.start_velocity = Eigen::VectorXd(7);
  request.start_acceleration = Eigen::VectorXd(7);
  request.start_velocity << 0.6, -0.4, 0.3, 0.5, -0.8, 0.2, 1.0;
  request.start_velocity = request.start_velocity.cwiseProduct(limits.velocity);
  request.start_acceleration << -0.5, 0.3, 0.6, -0.2, 0.4, -0.7, 0.1;
  request.start_acceleration = request.start_acceleration.cwiseProduct(limits.acceleration);
  request.start_velocity[6] = limits.velocity[6];  // at the velocity limit, braking (a6 < 0 after the sign)
  request.start_acceleration[6] = -0.3 * limits.acceleration[6];
  OptimiserOptions options;
  options.segments = 12;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const OptimiserOutcome out =
      OptimiseTrajectory(scene.planner->checker(), limits, scene.robot.model.PositionMin(),
                         scene.robot.model.PositionMax(), seed.path, request, options, deadline);
  ASSERT_TRUE(out.success) << out.message;
  EXPECT_EQ(out.timing, TimingMode::kVariableDuration);
  EXPECT_LE(out.limit_ratio, 1.0 + 1e-6);
  EXPECT_GT(out.limit_ratio, 0.9);  // the duration term drives the motion to a limit
  const Trajectory& t = *out.trajectory;
  Eigen::VectorXd q, qd, qdd, qddd;
  t.Evaluate(0.0, &q, &qd, &qdd, nullptr);
  EXPECT_LT((q - scene.a).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((qd - request.start_velocity).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((qdd - request.start_acceleration).cwiseAbs().maxCoeff(), 1e-9);
  t.Evaluate(t.duration(), &q, &qd, &qdd, nullptr);
  EXPECT_LT((q - scene.b).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(qd.cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(qdd.cwiseAbs().maxCoeff(), 1e-9);
  double worst = 0.0;
  for (int k = 0; k <= static_cast<int>(std::floor(t.duration() * 1000.0)); ++k) {
    t.Evaluate(k * 1e-3, &q, &qd, &qdd, &qddd);
    worst = std::max({worst, qd.cwiseQuotient(limits.velocity).cwiseAbs().maxCoeff(),
                      qdd.cwiseQuotient(limits.acceleration).cwiseAbs().maxCoeff(),
                      qddd.cwiseQuotient(limits.jerk).cwiseAbs().maxCoeff()});
  }
  EXPECT_LE(worst, 1.0 + 1e-6);
  scene.ExpectValid(t);
}

// A TCP pose goal: the pose of a goal configuration turned 1.2 rad about its tool axis. With the full
// orientation the last joint must turn 1.2 rad; free about the tool axis it need not turn at all, so that
// motion is shorter. Both reach the pose (position < 1e-4 m; orientation / tool axis < 1e-4 rad, checked
// with the model's forward kinematics).
TEST(BSplineOptimiserTest, ReachesATcpGoalAndTheFreeToolAxisGivesAShorterMotion) {
  PillarScene scene;
  const robot::RobotModel& model = scene.robot.model;
  Eigen::VectorXd start(7), goal(7);
  start << -0.3, 0.2, 0.1, -2.0, 0.1, 2.2, 0.3;
  goal << 0.1, 0.4, 0.0, -1.7, 0.0, 2.1, 0.3;
  robot::RobotData data(model);
  robot::ForwardKinematics(model, data, goal);
  TcpGoal pose;
  pose.X_base_tcp = data.X_base_tcp * Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ());
  // The seed ends at an IK solution of the full pose: the last joint turned by the same angle (the Panda
  // hand's z axis is joint 7's axis).
  Eigen::VectorXd ik = goal;
  ik[6] += 1.2;
  robot::ForwardKinematics(model, data, ik);
  ASSERT_LT((data.X_base_tcp.linear() - pose.X_base_tcp.linear()).norm(), 1e-9);
  SphereChecker free_space(model, scene.robot.disabled_pairs);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  double duration[2] = {0, 0}, last_joint_travel[2] = {0, 0};
  for (const bool free_axis : {false, true}) {
    SCOPED_TRACE(free_axis ? "free about the tool axis" : "full orientation");
    OptimiserRequest request;
    request.model = &model;
    pose.free_about_tool_axis = free_axis;
    request.tcp_goal = pose;
    OptimiserOptions options;
    options.segments = 8;
    const OptimiserOutcome out =
        OptimiseTrajectory(free_space, scene.planner->limits(), model.PositionMin(), model.PositionMax(),
                           {start, ik}, request, options, deadline);
    ASSERT_TRUE(out.success) << out.message;
    EXPECT_LT(out.goal_position_error, 1e-4);
    EXPECT_LT(out.goal_angle_error, 1e-4);
    Eigen::VectorXd q;
    out.trajectory->Evaluate(out.trajectory->duration(), &q, nullptr, nullptr, nullptr);
    robot::ForwardKinematics(model, data, q);
    const Eigen::Isometry3d& T = data.X_base_tcp;
    EXPECT_LT((T.translation() - pose.X_base_tcp.translation()).norm(), 1e-4);
    const Eigen::Vector3d z = T.linear().col(2), zg = pose.X_base_tcp.linear().col(2);
    EXPECT_LT(std::atan2(z.cross(zg).norm(), z.dot(zg)), 1e-4);
    if (!free_axis) {
      EXPECT_LT(Eigen::AngleAxisd(pose.X_base_tcp.linear().transpose() * T.linear()).angle(), 1e-4);
    }
    duration[free_axis] = out.trajectory->duration();
    last_joint_travel[free_axis] = std::abs(q[6] - start[6]);
    ExpectValid(*out.trajectory, free_space, scene.planner->limits(), model);
  }
  EXPECT_GT(last_joint_travel[0], 1.0);  // about 1.2 (other joints may take a share of the turn)
  EXPECT_LT(last_joint_travel[1], 0.5 * last_joint_travel[0]);
  EXPECT_LT(duration[1], 0.9 * duration[0]) << duration[1] << " s free vs " << duration[0] << " s fixed";
  std::printf("TCP goal: %.3f s with the full orientation, %.3f s free about the tool axis\n", duration[0],
              duration[1]);
}

TEST(BSplineOptimiserTest, RejectsBadInputWithClearMessages) {
  PillarScene scene;
  const robot::RobotModel& model = scene.robot.model;
  const SphereChecker& checker = scene.planner->checker();
  const KinematicLimits& limits = scene.planner->limits();
  const std::vector<Eigen::VectorXd> seed = {scene.a, scene.b};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  auto message = [&](const OptimiserRequest& request) {
    try {
      OptimiseTrajectory(checker, limits, model.PositionMin(), model.PositionMax(), seed, request,
                         OptimiserOptions{}, deadline);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  OptimiserRequest r;
  r.start_velocity = Eigen::VectorXd::Zero(7);
  r.start_velocity[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(message(r), "OptimiseTrajectory: start_velocity has a non-finite entry");
  r.start_velocity = Eigen::VectorXd::Zero(3);
  EXPECT_EQ(message(r), "OptimiseTrajectory: start_velocity has 3 entries, expected 7");
  r = {};
  r.start_acceleration = Eigen::VectorXd::Zero(8);
  EXPECT_EQ(message(r), "OptimiseTrajectory: start_acceleration has 8 entries, expected 7");
  r = {};
  TcpGoal pose;
  r.tcp_goal = pose;
  EXPECT_EQ(message(r),
            "OptimiseTrajectory: a tcp_goal needs request.model, the checker's robot model (same dof)");
  r.model = &model;
  // A rotation from a quaternion that was not normalised (Eigen does not normalise it).
  pose.X_base_tcp.linear() = Eigen::Quaterniond(1.0, 0.2, 0.0, 0.0).toRotationMatrix();
  r.tcp_goal = pose;
  EXPECT_NE(
      message(r).find("OptimiseTrajectory: TcpGoal.X_base_tcp's rotation is not orthonormal with det +1"),
      std::string::npos)
      << message(r);
  pose.X_base_tcp.linear() = -Eigen::Matrix3d::Identity();  // a reflection
  r.tcp_goal = pose;
  EXPECT_NE(message(r).find("is not orthonormal with det +1"), std::string::npos) << message(r);
  // A start state beyond a limit is a failed outcome naming the joint.
  r = {};
  r.start_velocity = Eigen::VectorXd::Zero(7);
  r.start_velocity[3] = 1.5 * limits.velocity[3];
  const OptimiserOutcome out = OptimiseTrajectory(checker, limits, model.PositionMin(), model.PositionMax(),
                                                  seed, r, OptimiserOptions{}, deadline);
  EXPECT_FALSE(out.success);
  EXPECT_EQ(out.message.rfind("the start state of joint 3 (velocity ", 0), 0u) << out.message;
  // ... but not one at the limit up to rounding (sampled from a trajectory that cruises at it).
  r.start_velocity[3] = limits.velocity[3] * (1.0 + 1e-12);
  OptimiserOptions one_iteration;
  one_iteration.max_iterations = 1;
  const OptimiserOutcome at_limit = OptimiseTrajectory(checker, limits, model.PositionMin(),
                                                       model.PositionMax(), seed, r, one_iteration, deadline);
  EXPECT_EQ(at_limit.message.find("the start state"), std::string::npos) << at_limit.message;
  // The seed's waypoints have the checker's size.
  EXPECT_THROW(OptimiseTrajectory(checker, limits, model.PositionMin(), model.PositionMax(),
                                  {scene.a, Eigen::VectorXd::Zero(6)}, OptimiserRequest{}, OptimiserOptions{},
                                  deadline),
               std::invalid_argument);
}

}  // namespace
}  // namespace hcm::planning
