// The B-spline trajectory optimiser: curve end conditions and time scaling, finite-difference checks of the
// NLP's objective gradient, Hessian and constraint Jacobian, and a solve around an obstacle.
#include "hcm/planning/bspline_optimiser.hpp"

#include <gtest/gtest.h>

#include <random>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/validation.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::planning {
namespace {

const std::string kMbm = std::string(HCM_SHARED_DIR) + "/benchmarks/mbm";

KinematicLimits PandaLimits(const robot::RobotModel& model) {
  Eigen::VectorXd acc(7), jerk(7);
  acc << 15, 7.5, 10, 12.5, 15, 20, 20;
  jerk << 7500, 3750, 5000, 6250, 7500, 10000, 10000;
  return LimitsFromModel(model, acc, jerk);
}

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

TEST(BSplineOptimiserTest, SmoothsAnRrtSeedAroundAPillar) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  Eigen::VectorXd a(7), b(7);
  a << -1.2, 0.3, 0, -1.8, 0, 2.0, 0.8;
  b = a;
  b[0] = 1.2;
  PlannerConfig config;
  MotionPlanner planner(robot.model, robot.disabled_pairs, PandaLimits(robot.model), config);
  planner.checker().PlaceAll((a + b) / 2);
  const Eigen::Vector3d hand = planner.checker().SphereCentre(planner.checker().num_spheres() - 1);
  CollisionWorld world;
  world.Add(Primitive::Cylinder(
      "pillar", Eigen::Isometry3d(Eigen::Translation3d(hand.x(), hand.y(), hand.z())), 0.05, 0.3));
  planner.SetWorld(world);
  const PlanOutcome seed = planner.Plan(a, b, PlanMethod::kOmplRrtConnect, 10.0);
  ASSERT_TRUE(seed.ok()) << seed.message;
  ASSERT_GT(seed.path.size(), 2u);

  OptimiserOptions options;
  options.segments = 10;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const OptimiserOutcome out =
      OptimiseTrajectory(planner.checker(), planner.limits(), robot.model.PositionMin(),
                         robot.model.PositionMax(), seed.path, options, deadline);
  ASSERT_TRUE(out.success) << out.message;
  EXPECT_GT(out.iterations, 0);
  EXPECT_GT(out.constraints, 0);
  ValidationOptions vopt;
  vopt.compute_min_clearance = true;
  const ValidationReport r =
      ValidateTrajectory(*out.trajectory, planner.validation_checker(), planner.limits(),
                         robot.model.PositionMin(), robot.model.PositionMax(), vopt);
  EXPECT_TRUE(r.valid) << r.message;
  EXPECT_GT(r.min_clearance, 0.0);
  EXPECT_LE(r.max_jerk_ratio, 1.0 + 1e-6);
}

}  // namespace
}  // namespace hcm::planning
