// The B-spline trajectory optimiser: curve end conditions and time scaling, finite-difference checks of the
// NLP's objective gradient, Hessian and constraint Jacobian, and a solve around an obstacle.
#include "hcm/planning/bspline_optimiser.hpp"

#include <gtest/gtest.h>

#include <random>

#include "hcm/planning/mbm_problem.hpp"
#include "hcm/planning/motion_planner.hpp"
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

TEST(BSplineOptimiserTest, DerivativesMatchFiniteDifferences) {
  const MbmRobot robot = LoadMbmRobot(kMbm, "panda");
  const MbmProblem p = LoadMbmProblem(kMbm + "/panda/box_panda/request0001.yaml",
                                      kMbm + "/panda/box_panda/scene0001.yaml", robot.model);
  SphereChecker checker(robot.model, robot.disabled_pairs);
  checker.SetWorld(p.world);
  const int S = 7;
  TrajectoryNlp nlp(checker, p.start, p.goal, S, PandaLimits(robot.model), SmoothnessWeights{}, 0.1);
  const int n = nlp.num_variables();
  ASSERT_EQ(n, (S - 3) * 7);
  // A point on the straight line with noise.
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.05);
  Eigen::MatrixXd P(7, S + 3);
  for (int c = 0; c < S + 3; ++c) {
    const double f = std::clamp((c - 2.0) / (S - 2.0), 0.0, 1.0);
    P.col(c) = p.start + f * (p.goal - p.start);
  }
  std::vector<double> x(n);
  nlp.Pack(P, x.data());
  for (double& v : x) v += noise(rng);
  // Active pairs: everything within 0.3 m at three samples per segment.
  std::vector<ActivePair> pairs;
  std::vector<Contact> contacts;
  for (int s = 0; s < S; ++s)
    for (double u : {0.1, 0.5, 0.9}) {
      checker.Contacts(nlp.PointAt(x.data(), s, u), 0.3, &contacts);
      for (size_t k = 0; k < contacts.size(); k += 7)  // a spread of world and self pairs
        pairs.push_back({s, u, contacts[k].self, contacts[k].a, contacts[k].b, 0.0});
    }
  ASSERT_GT(pairs.size(), 20u);
  nlp.set_active_pairs(pairs);
  const int m = nlp.num_constraints();

  // Objective gradient.
  std::vector<double> g(n), xp = x, xm = x;
  nlp.ObjectiveGradient(x.data(), g.data());
  const double h = 1e-6;
  double scale = 1.0;
  for (double v : g) scale = std::max(scale, std::abs(v));
  for (int i = 0; i < n; ++i) {
    xp = x;
    xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (nlp.Objective(xp.data()) - nlp.Objective(xm.data())) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-6 * scale) << "objective gradient " << i;
  }
  // Hessian (constant) against differences of the gradient.
  std::vector<int> hr(nlp.hessian_nonzeros()), hc(nlp.hessian_nonzeros());
  std::vector<double> hv(nlp.hessian_nonzeros());
  nlp.HessianStructure(hr.data(), hc.data());
  nlp.HessianValues(x.data(), 1.0, nullptr, hv.data());
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (size_t k = 0; k < hv.size(); ++k) {
    ASSERT_GE(hr[k], hc[k]);  // lower triangle
    H(hr[k], hc[k]) = hv[k];
    H(hc[k], hr[k]) = hv[k];
  }
  std::vector<double> gp(n), gm(n);
  for (int i = 0; i < n; ++i) {
    xp = x;
    xm = x;
    xp[i] += 1e-4;
    xm[i] -= 1e-4;
    nlp.ObjectiveGradient(xp.data(), gp.data());
    nlp.ObjectiveGradient(xm.data(), gm.data());
    for (int r = 0; r < n; ++r) EXPECT_NEAR(H(r, i), (gp[r] - gm[r]) / 2e-4, 1e-5 * H.cwiseAbs().maxCoeff());
  }
  // Constraint Jacobian.
  std::vector<int> jr(nlp.jacobian_nonzeros()), jc(nlp.jacobian_nonzeros());
  std::vector<double> jv(nlp.jacobian_nonzeros());
  nlp.JacobianStructure(jr.data(), jc.data());
  nlp.JacobianValues(x.data(), jv.data());
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(m, n);
  for (size_t k = 0; k < jv.size(); ++k) J(jr[k], jc[k]) += jv[k];
  std::vector<double> cp(m), cm(m);
  int mismatches = 0, compared = 0;
  for (int i = 0; i < n; ++i) {
    xp = x;
    xm = x;
    xp[i] += h;
    xm[i] -= h;
    nlp.Constraints(xp.data(), cp.data());
    nlp.Constraints(xm.data(), cm.data());
    for (int r = 0; r < m; ++r) {
      const double fd = (cp[r] - cm[r]) / (2 * h);
      ++compared;
      // A box pair whose nearest feature switches inside the stencil is not differentiable there.
      if (std::abs(fd - J(r, i)) > 1e-5) ++mismatches;
    }
  }
  EXPECT_LE(mismatches, compared / 200) << mismatches << " of " << compared << " Jacobian entries differ";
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
