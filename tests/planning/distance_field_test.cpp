// DistanceField: distances against the analytic SignedDistance of the primitives (within a cell), gradients
// against the analytic gradient's direction, incremental sensed updates equal to a full rebuild, appearing
// and vanishing obstacles, option errors.
#include "hcm/planning/distance_field.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace hcm::planning {
namespace {

CollisionWorld Scene() {
  CollisionWorld w;
  w.Add(Primitive::Box("table", Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, -0.05)),
                       Eigen::Vector3d(1.6, 1.6, 0.1)));
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.3, -0.2, 0.4);
  w.Add(Primitive::Cylinder("post", X, 0.05, 0.4));
  w.Add(Primitive::Sphere("ball", Eigen::Vector3d(-0.4, 0.3, 0.5), 0.08));
  return w;
}

TEST(DistanceFieldTest, DistancesAndGradientsMatchTheAnalyticOnes) {
  DistanceFieldOptions o;
  DistanceField field(o);
  const CollisionWorld w = Scene();
  const FieldUpdate built = field.SetStatic(w);
  EXPECT_GT(built.cells_added, 1000);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> ux(-0.8, 0.8), uz(0.02, 1.0);
  int compared = 0, graded = 0;
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const Eigen::Vector3d p(ux(rng), ux(rng), uz(rng));
    Eigen::Vector3d g_ref;
    const double ref = w.SignedDistance(p, &g_ref);
    if (ref < 0.0 || ref > o.max_distance - 0.05) continue;
    Eigen::Vector3d g;
    const double d = field.Distance(p, &g);
    EXPECT_NEAR(d, ref, 1.25 * o.resolution) << p.transpose();
    worst = std::max(worst, std::abs(d - ref));
    ++compared;
    // Gradients away from the medial surfaces (where the nearest primitive changes, the field blends).
    std::vector<double> each;
    for (const Primitive& prim : w.primitives()) each.push_back(SignedDistance(prim, p, nullptr));
    std::sort(each.begin(), each.end());
    if (ref > 4 * o.resolution && each[1] - each[0] > 6 * o.resolution) {
      EXPECT_GT(g.normalized().dot(g_ref), 0.85) << p.transpose();
      EXPECT_NEAR(g.norm(), 1.0, 0.25) << p.transpose();
      ++graded;
    }
  }
  EXPECT_GT(compared, 1000);
  EXPECT_GT(graded, 500);
  RecordProperty("worst_abs_error_m", std::to_string(worst));
  // Inside an obstacle: 0; outside the bounds: max_distance with no gradient.
  EXPECT_EQ(field.Distance(Eigen::Vector3d(-0.4, 0.3, 0.5)), 0.0);
  Eigen::Vector3d g;
  EXPECT_EQ(field.Distance(Eigen::Vector3d(5, 5, 5), &g), o.max_distance);
  EXPECT_EQ(g, Eigen::Vector3d::Zero());
}

TEST(DistanceFieldTest, IncrementalSensedUpdatesEqualARebuild) {
  DistanceFieldOptions o;
  o.resolution = 0.03;
  const CollisionWorld w = Scene();
  DistanceField incremental(o);
  incremental.SetStatic(w);
  const std::vector<OccupiedCell> first = {
      {{0.0, 0.0, 0.6}, 0.05}, {{0.05, 0.0, 0.6}, 0.05}, {{0.5, 0.5, 0.2}, 0.1}};
  const std::vector<OccupiedCell> second = {{{0.05, 0.0, 0.6}, 0.05}, {{-0.3, -0.5, 0.3}, 0.05}};
  const Eigen::Vector3d probe(0.0, 0.0, 0.75);
  const double before = incremental.Distance(probe);
  const FieldUpdate add = incremental.SetSensed(first);
  EXPECT_GT(add.cells_added, 0);
  EXPECT_EQ(add.cells_removed, 0);
  const double with = incremental.Distance(probe);
  EXPECT_LT(with, before - 0.1);
  EXPECT_NEAR(with, 0.75 - 0.625, 1.25 * o.resolution);
  const FieldUpdate change = incremental.SetSensed(second);
  EXPECT_GT(change.cells_removed, 0);
  DistanceField rebuilt(o);
  rebuilt.SetSensed(second);
  rebuilt.SetStatic(w);
  EXPECT_EQ(incremental.obstacle_cells(), rebuilt.obstacle_cells());
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-0.9, 0.9), uz(-0.1, 1.1);
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d p(u(rng), u(rng), uz(rng));
    ASSERT_NEAR(incremental.Distance(p), rebuilt.Distance(p), 1e-6) << p.transpose();
  }
  // Everything sensed vanishes: back to the static field.
  incremental.SetSensed({});
  EXPECT_NEAR(incremental.Distance(probe), before, 1e-9);
}

TEST(DistanceFieldTest, SphereFieldClearanceMatchesTheCheckerAndItsGradientFiniteDifferences) {
  const robot::RobotModel model =
      robot::RobotModel::FromUrdfFile(std::string(HCM_SOURCE_DIR) + "/datasets/robots/ur5e_vacuum.urdf");
  SphereChecker checker(model, robot::DisabledCollisionPairs(model, {}));
  CollisionWorld w;
  w.Add(Primitive::Box("wall", Eigen::Isometry3d(Eigen::Translation3d(0.55, 0.0, 0.4)),
                       Eigen::Vector3d(0.1, 1.2, 0.8)));
  w.Add(Primitive::Sphere("ball", Eigen::Vector3d(0.1, 0.45, 0.5), 0.1));
  checker.SetWorld(w);
  DistanceFieldOptions o;
  o.bounds = Eigen::AlignedBox3d(Eigen::Vector3d(-0.9, -0.9, -0.3), Eigen::Vector3d(0.9, 0.9, 1.2));
  o.resolution = 0.015;
  DistanceField field(o);
  field.SetStatic(w);
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd home(6);
  home << 0.0, -1.6, 1.6, -1.57, -1.57, 0.0;
  int compared = 0, fd_checked = 0, fd_agree = 0;
  for (int k = 0; k < 200; ++k) {
    Eigen::VectorXd q = home;
    for (int i = 0; i < 6; ++i) q[i] += 0.9 * u(rng);
    const double ref = checker.WorldClearance(q);
    if (!(ref > 0.0 && ref < o.max_distance - 0.1)) continue;
    const SphereFieldClearance c = FieldClearance(field, checker, q);
    EXPECT_NEAR(c.clearance, ref, 1.25 * o.resolution);
    ++compared;
    const double h = 1e-6;
    Eigen::VectorXd fd(6);
    for (int i = 0; i < 6; ++i) {
      Eigen::VectorXd qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      fd[i] = (FieldClearance(field, checker, qp).clearance - FieldClearance(field, checker, qm).clearance) /
              (2 * h);
    }
    ++fd_checked;
    if ((fd - c.gradient).norm() <= 1e-3 * std::max(1.0, fd.norm())) ++fd_agree;
  }
  EXPECT_GT(compared, 20);
  // The interpolant is piecewise smooth: a difference across a cell face or a change of minimising sphere
  // may disagree; almost all must match.
  EXPECT_GE(fd_agree, 0.9 * fd_checked) << fd_agree << " of " << fd_checked;
}

TEST(DistanceFieldTest, InvalidOptionsAreNamed) {
  DistanceFieldOptions o;
  o.max_distance = 0.01;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_distance"), std::string::npos);
  EXPECT_THROW(DistanceField bad(o), std::invalid_argument);
  o = {};
  o.resolution = 1e-4;
  EXPECT_THROW(DistanceField huge(o), std::invalid_argument);
}

}  // namespace
}  // namespace hcm::planning
