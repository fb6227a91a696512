// CoverMeshWithSpheres: every vertex and every sampled surface point lies inside the cover, every
// sub-triangle corner too (checked independently of the cover's own bookkeeping), and the cover reaches no
// farther beyond the solid than its bound, measured by sampling the spheres' surfaces against an exact
// point-to-mesh distance. The over-approximation is printed for the record.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "hcm/geometry/primitives.hpp"
#include "hcm/robot/collision.hpp"

namespace hcm::robot {
namespace {

using Eigen::Vector3d;

bool Inside(const std::vector<Sphere>& spheres, const Vector3d& p) {
  for (const Sphere& s : spheres)
    if ((p - s.centre_in_link).norm() <= s.radius) return true;
  return false;
}

// Distance from p to the triangle abc, by projecting onto the plane and clamping to the edges: an
// implementation independent of the cover's.
double TriangleDistance(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d n = (b - a).cross(c - a);
  if (n.norm() > 0.0) {
    const Vector3d u = n.normalized();
    const Vector3d q = p - u * u.dot(p - a);
    const bool inside = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
                        (a - c).cross(q - c).dot(n) >= 0;
    if (inside) return (p - q).norm();
  }
  auto segment = [&](const Vector3d& x, const Vector3d& y) {
    const double t = std::clamp((p - x).dot(y - x) / std::max((y - x).squaredNorm(), 1e-300), 0.0, 1.0);
    return (p - (x + t * (y - x))).norm();
  };
  return std::min({segment(a, b), segment(b, c), segment(c, a)});
}

// Distance from p to the solid of a closed mesh: 0 inside (ray parity along a skewed direction), else the
// distance to the surface.
double DistanceToSolid(const geometry::TriangleMesh& mesh, const Vector3d& p) {
  const Vector3d dir = Vector3d(0.5773, 0.5774, 0.5775).normalized();
  int crossings = 0;
  double distance = std::numeric_limits<double>::infinity();
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    const Vector3d &a = mesh.Corner(f, 0), &b = mesh.Corner(f, 1), &c = mesh.Corner(f, 2);
    distance = std::min(distance, TriangleDistance(p, a, b, c));
    // Möller–Trumbore
    const Vector3d e1 = b - a, e2 = c - a, h = dir.cross(e2);
    const double det = e1.dot(h);
    if (std::abs(det) < 1e-18) continue;
    const Vector3d s = p - a;
    const double u = s.dot(h) / det;
    const Vector3d q = s.cross(e1);
    const double v = dir.dot(q) / det;
    if (u < 0 || v < 0 || u + v > 1) continue;
    if (e2.dot(q) / det > 0) ++crossings;
  }
  return crossings % 2 == 1 ? 0.0 : distance;
}

// Largest distance from the solid over points spread on every sphere's surface.
double MeasuredExcess(const geometry::TriangleMesh& mesh, const std::vector<Sphere>& spheres) {
  const geometry::TriangleMesh unit = geometry::MakeSphere(1.0, 12, 6);
  double worst = 0.0;
  for (const Sphere& s : spheres)
    for (const Vector3d& d : unit.vertices())
      worst = std::max(worst, DistanceToSolid(mesh, s.centre_in_link + s.radius * d));
  return worst;
}

struct Case {
  const char* name;
  geometry::TriangleMesh mesh;
  double max_excess;
};

class SphereCoverTest : public testing::TestWithParam<int> {};

std::vector<Case> Cases() {
  return {{"capsule r55 l425 (a UR5e upper arm)", geometry::MakeCapsule(0.055, 0.425, 24, 6), 0.01},
          {"cylinder r40 l110 (a wrist)", geometry::MakeCylinder(0.04, 0.11, 24), 0.01},
          {"box 100 x 200 x 50", geometry::MakeBox({0.1, 0.2, 0.05}), 0.01},
          {"L bracket, 4 mm plate", geometry::MakeLBracket(0.05, 0.04, 0.03, 0.004), 0.005},
          {"cylinder r40 l110, 20 mm excess", geometry::MakeCylinder(0.04, 0.11, 24), 0.02}};
}

TEST_P(SphereCoverTest, ContainsTheSurfaceAndReachesNoFartherThanItsBound) {
  const Case c = Cases()[GetParam()];
  SphereCoverOptions options;
  options.max_excess = c.max_excess;
  const SphereCover cover = CoverMeshWithSpheres(c.mesh, options);
  ASSERT_FALSE(cover.spheres.empty());
  EXPECT_TRUE(cover.stats.closed);
  EXPECT_EQ(cover.stats.spheres, static_cast<int>(cover.spheres.size()));
  for (std::size_t v = 0; v < c.mesh.num_vertices(); ++v)
    EXPECT_TRUE(Inside(cover.spheres, c.mesh.vertices()[v])) << c.name << ": vertex " << v;
  // Surface points: face centroids, edge midpoints and 20 000 area-uniform samples.
  for (std::size_t f = 0; f < c.mesh.num_faces(); ++f) {
    const Vector3d &a = c.mesh.Corner(f, 0), &b = c.mesh.Corner(f, 1), &d = c.mesh.Corner(f, 2);
    for (const Vector3d& p : {Vector3d((a + b + d) / 3.0), Vector3d(0.5 * (a + b)), Vector3d(0.5 * (b + d)),
                              Vector3d(0.5 * (d + a))})
      EXPECT_TRUE(Inside(cover.spheres, p)) << c.name << ": face " << f;
  }
  int outside = 0;
  for (const Vector3d& p : c.mesh.SampleSurface(20000, 7).points) outside += !Inside(cover.spheres, p);
  EXPECT_EQ(outside, 0) << c.name;
  // Interior: the mesh's centroid when it lies inside the solid.
  if (DistanceToSolid(c.mesh, c.mesh.Centroid()) == 0.0) {
    EXPECT_TRUE(Inside(cover.spheres, c.mesh.Centroid())) << c.name;
  }

  EXPECT_LE(cover.stats.max_excess_bound, c.max_excess + 2e-6) << c.name;
  const double measured = MeasuredExcess(c.mesh, cover.spheres);
  EXPECT_LE(measured, cover.stats.max_excess_bound + 1e-9) << c.name;
  EXPECT_GT(cover.stats.volume_ratio, 1.0) << c.name;
  std::cout << c.name << ": " << cover.stats.spheres << " spheres over " << cover.stats.mesh_faces
            << " faces, reach beyond the solid <= " << cover.stats.max_excess_bound * 1e3
            << " mm (bound), measured " << measured * 1e3 << " mm, volume ratio " << cover.stats.volume_ratio
            << ", " << cover.stats.seconds * 1e3 << " ms\n";
}

INSTANTIATE_TEST_SUITE_P(Meshes, SphereCoverTest, testing::Range(0, 5));

TEST(SphereCover, OpenMeshCoversItsSurfaceOnly) {
  // One face of a box: no inside, so no interior spheres; every point of the quad is covered.
  const geometry::TriangleMesh quad({{0, 0, 0}, {0.2, 0, 0}, {0.2, 0.1, 0}, {0, 0.1, 0}},
                                    {{0, 1, 2}, {0, 2, 3}});
  const SphereCover cover = CoverMeshWithSpheres(quad);
  EXPECT_FALSE(cover.stats.closed);
  EXPECT_EQ(cover.stats.interior_points, 0);
  EXPECT_EQ(cover.stats.volume_ratio, 0.0);
  EXPECT_LE(cover.stats.max_excess_bound, 0.01 + 2e-6);
  for (const Vector3d& p : quad.SampleSurface(5000, 3).points) EXPECT_TRUE(Inside(cover.spheres, p));
  for (const Sphere& s : cover.spheres) EXPECT_LE(s.radius, 0.01 + 2e-6);  // centred on the surface
}

TEST(SphereCover, IsDeterministicAndChecksItsInput) {
  const geometry::TriangleMesh mesh = geometry::MakeCylinder(0.03, 0.08, 16);
  const SphereCover a = CoverMeshWithSpheres(mesh), b = CoverMeshWithSpheres(mesh);
  ASSERT_EQ(a.spheres.size(), b.spheres.size());
  for (std::size_t i = 0; i < a.spheres.size(); ++i) {
    EXPECT_EQ(a.spheres[i].centre_in_link, b.spheres[i].centre_in_link);
    EXPECT_EQ(a.spheres[i].radius, b.spheres[i].radius);
  }
  SphereCoverOptions bad;
  bad.max_excess = 0.0;
  std::string why;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "SphereCoverOptions.max_excess must be finite and > 0");
  EXPECT_THROW(CoverMeshWithSpheres(mesh, bad), std::invalid_argument);
  EXPECT_THROW(CoverMeshWithSpheres(geometry::TriangleMesh()), std::invalid_argument);
}

}  // namespace
}  // namespace hcm::robot
