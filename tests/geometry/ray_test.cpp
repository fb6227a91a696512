#include "hcm/geometry/ray.hpp"

#include <gtest/gtest.h>

#include "hcm/geometry/primitives.hpp"
#include "hcm/geometry/random.hpp"

namespace hcm::geometry {
namespace {

TEST(RayTest, Triangle) {
  const Eigen::Vector3d a(0, 0, 1), b(1, 0, 1), c(0, 1, 1);
  auto hit = IntersectRayTriangle({{0.2, 0.2, 0}, {0, 0, 1}}, a, b, c);
  ASSERT_TRUE(hit);
  EXPECT_DOUBLE_EQ(hit->t, 1.0);
  EXPECT_EQ(hit->normal, Eigen::Vector3d::UnitZ());
  EXPECT_FALSE(IntersectRayTriangle({{0.8, 0.8, 0}, {0, 0, 1}}, a, b, c));  // outside
  EXPECT_FALSE(IntersectRayTriangle({{0.2, 0.2, 2}, {0, 0, 1}}, a, b, c));  // behind
  EXPECT_FALSE(IntersectRayTriangle({{0.2, 0.2, 0}, {1, 0, 0}}, a, b, c));  // parallel
  hit = IntersectRayTriangle({{0.2, 0.2, 0}, {0, 0, 2}}, a, b, c);          // unnormalised direction
  EXPECT_DOUBLE_EQ(hit->t, 0.5);
}

TEST(RayTest, SphereBoxCylinderKnownHits) {
  auto s = IntersectRaySphere({{0, 0, -5}, {0, 0, 1}}, {0, 0, 0}, 2);
  ASSERT_TRUE(s);
  EXPECT_DOUBLE_EQ(s->t, 3.0);
  EXPECT_EQ(s->normal, Eigen::Vector3d(0, 0, -1));
  s = IntersectRaySphere({{0, 0, 0}, {1, 0, 0}}, {0, 0, 0}, 2);  // from inside: the exit
  EXPECT_DOUBLE_EQ(s->t, 2.0);
  EXPECT_FALSE(IntersectRaySphere({{0, 3, -5}, {0, 0, 1}}, {0, 0, 0}, 2));

  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0, 0, 2);
  auto b = IntersectRayBox({{0.1, 0.2, 0}, {0, 0, 1}}, X, {1, 1, 0.5});
  ASSERT_TRUE(b);
  EXPECT_DOUBLE_EQ(b->t, 1.75);
  EXPECT_EQ(b->normal, Eigen::Vector3d(0, 0, -1));
  EXPECT_FALSE(IntersectRayBox({{0.6, 0, 0}, {0, 0, 1}}, X, {1, 1, 0.5}));

  // Cylinder along x (rotated), hit on its side from below, and on its cap from the side.
  Eigen::Isometry3d Y = Eigen::Isometry3d::Identity();
  Y.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  Y.translation() = Eigen::Vector3d(0, 0, 1);
  auto c = IntersectRayCylinder({{0, 0, 0}, {0, 0, 1}}, Y, 0.25, 2.0);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->t, 0.75, 1e-15);
  EXPECT_NEAR((c->normal - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-15);
  c = IntersectRayCylinder({{-5, 0, 1.1}, {1, 0, 0}}, Y, 0.25, 2.0);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->t, 4.0, 1e-15);
  EXPECT_NEAR((c->normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0, 1e-15);
  EXPECT_FALSE(IntersectRayCylinder({{-5, 0, 1.3}, {1, 0, 0}}, Y, 0.25, 2.0));
}

TEST(RayTest, MeshAgreesWithAnalyticWithinTessellation) {
  // Random rays at finely tessellated meshes: for the box the hit is the analytic one; for curved solids the
  // mesh hit lies on or inside the analytic surface, within the tessellation's sagitta of it, and the same
  // rays hit both (away from the silhouette).
  Rng rng(3);
  const double r = 0.05, len = 0.1;
  const int n = 256;
  const double sagitta = r * (1 - std::cos(M_PI / n));
  const TriangleMesh sphere = MakeSphere(r, n, n / 2), cyl = MakeCylinder(r, len, n),
                     box = MakeBox({0.1, 0.06, 0.08});
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.01, 0.0, 0.2);
  int sphere_hits = 0, cyl_hits = 0, box_hits = 0;
  for (int i = 0; i < 400; ++i) {
    const Ray ray{{rng.Uniform() * 0.1 - 0.04, rng.Uniform() * 0.1 - 0.05, -1.0}, {0, 0, 1}};
    auto ms = IntersectRayMesh(ray, sphere, X), as = IntersectRaySphere(ray, X.translation(), r);
    if (ms && as) {
      ++sphere_hits;
      const double depth_inside = r - (ms->point - X.translation()).norm();
      EXPECT_GE(depth_inside, -1e-12);
      EXPECT_LE(depth_inside, 2 * sagitta);  // longitude and latitude facets
      EXPECT_GT(ms->normal.dot(as->normal), 0.999);
    } else {
      EXPECT_FALSE(ms) << "the mesh is inside the sphere";
    }
    auto mb = IntersectRayMesh(ray, box, X), ab = IntersectRayBox(ray, X, {0.1, 0.06, 0.08});
    ASSERT_EQ(bool(mb), bool(ab));
    if (mb) {
      ++box_hits;
      EXPECT_NEAR(mb->t, ab->t, 1e-12);
      EXPECT_NEAR((mb->normal - ab->normal).norm(), 0.0, 1e-12);
    }
    auto mc = IntersectRayMesh(ray, cyl, X), ac = IntersectRayCylinder(ray, X, r, len);
    if (mc && ac) {
      ++cyl_hits;
      const Eigen::Vector3d p = X.inverse() * mc->point;
      const double inside = std::min(r - std::hypot(p.x(), p.y()), len / 2 - std::abs(p.z()));
      EXPECT_GE(inside, -1e-12);
      EXPECT_LE(inside, sagitta + 1e-12);
    } else {
      EXPECT_FALSE(mc) << "the mesh is inside the cylinder";
    }
  }
  EXPECT_GT(sphere_hits, 100);
  EXPECT_GT(cyl_hits, 100);
  EXPECT_GT(box_hits, 100);
}

}  // namespace
}  // namespace hcm::geometry
