// Signed distances of the primitives against brute force (dense surface samples) and their gradients
// against finite differences.
#include "hcm/planning/collision_world.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "hcm/geometry/primitives.hpp"
#include "random_pose.hpp"

namespace hcm::planning {
namespace {

using test::RandomPose;

// Dense samples on the surface of a primitive (in W).
std::vector<Eigen::Vector3d> SurfaceSamples(const Primitive& p) {
  std::vector<Eigen::Vector3d> out;
  const int n = 60;
  if (p.type == PrimitiveType::kBox) {
    const Eigen::Vector3d e = 0.5 * p.size;
    for (int axis = 0; axis < 3; ++axis)
      for (double side : {-1.0, 1.0})
        for (int i = 0; i <= n; ++i)
          for (int j = 0; j <= n; ++j) {
            Eigen::Vector3d l;
            const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            l[axis] = side * e[axis];
            l[a1] = -e[a1] + 2.0 * e[a1] * i / n;
            l[a2] = -e[a2] + 2.0 * e[a2] * j / n;
            out.push_back(p.X_WO * l);
          }
  } else if (p.type == PrimitiveType::kCylinder) {
    const double h = 0.5 * p.length;
    for (int i = 0; i < 2 * n; ++i) {
      const double th = 2.0 * M_PI * i / (2 * n);
      for (int j = 0; j <= n; ++j) {
        out.push_back(p.X_WO *
                      Eigen::Vector3d(p.radius * std::cos(th), p.radius * std::sin(th), -h + 2 * h * j / n));
        const double rr = p.radius * j / n;
        out.push_back(p.X_WO * Eigen::Vector3d(rr * std::cos(th), rr * std::sin(th), h));
        out.push_back(p.X_WO * Eigen::Vector3d(rr * std::cos(th), rr * std::sin(th), -h));
      }
    }
  } else {
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j < 2 * n; ++j) {
        const double th = M_PI * i / n, ph = 2 * M_PI * j / (2 * n);
        out.push_back(p.X_WO.translation() + p.radius * Eigen::Vector3d(std::sin(th) * std::cos(ph),
                                                                        std::sin(th) * std::sin(ph),
                                                                        std::cos(th)));
      }
  }
  return out;
}

std::vector<Primitive> TestPrimitives(std::mt19937& rng) {
  return {Primitive::Box("box", RandomPose(rng), Eigen::Vector3d(0.3, 0.1, 0.5)),
          Primitive::Cylinder("cyl", RandomPose(rng), 0.12, 0.4),
          Primitive::Sphere("ball", Eigen::Vector3d(0.1, -0.2, 0.3), 0.15)};
}

TEST(CollisionWorldTest, DistanceMatchesBruteForceSurfaceDistance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  for (const Primitive& prim : TestPrimitives(rng)) {
    const auto surface = SurfaceSamples(prim);
    for (int trial = 0; trial < 200; ++trial) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      double brute = 1e9;
      for (const auto& s : surface) brute = std::min(brute, (s - p).norm());
      const double d = SignedDistance(prim, p, nullptr);
      // Samples are a few mm apart, so brute force over-estimates by at most that.
      EXPECT_NEAR(std::abs(d), brute, 0.01) << prim.name << " at " << p.transpose();
      EXPECT_LE(std::abs(d), brute + 1e-9) << prim.name;
    }
  }
}

TEST(CollisionWorldTest, SignIsNegativeInside) {
  const Primitive box = Primitive::Box("b", Eigen::Isometry3d::Identity(), Eigen::Vector3d(1.0, 2.0, 4.0));
  EXPECT_NEAR(SignedDistance(box, Eigen::Vector3d(0.4, 0.0, 0.0), nullptr), -0.1, 1e-12);
  EXPECT_NEAR(SignedDistance(box, Eigen::Vector3d(0.0, 0.0, 2.5), nullptr), 0.5, 1e-12);
  const Primitive cyl = Primitive::Cylinder("c", Eigen::Isometry3d::Identity(), 0.5, 2.0);
  EXPECT_NEAR(SignedDistance(cyl, Eigen::Vector3d(0.3, 0.0, 0.0), nullptr), -0.2, 1e-12);
  EXPECT_NEAR(SignedDistance(cyl, Eigen::Vector3d(0.0, 0.0, 0.9), nullptr), -0.1, 1e-12);
  EXPECT_NEAR(SignedDistance(cyl, Eigen::Vector3d(0.8, 0.0, 1.4), nullptr), 0.5, 1e-12);
}

TEST(CollisionWorldTest, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  const double h = 1e-6;
  for (const Primitive& prim : TestPrimitives(rng)) {
    int checked = 0;
    for (int trial = 0; trial < 300; ++trial) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      Eigen::Vector3d g;
      SignedDistance(prim, p, &g);
      EXPECT_NEAR(g.norm(), 1.0, 1e-9);
      Eigen::Vector3d fd;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector3d dp = Eigen::Vector3d::Zero();
        dp[i] = h;
        fd[i] = (SignedDistance(prim, p + dp, nullptr) - SignedDistance(prim, p - dp, nullptr)) / (2 * h);
      }
      // Skip points next to a medial set (where the gradient is not defined): there fd is not unit.
      if (std::abs(fd.norm() - 1.0) > 1e-4) continue;
      ++checked;
      EXPECT_LT((fd - g).norm(), 1e-5) << prim.name << " at " << p.transpose();
    }
    EXPECT_GT(checked, 250) << prim.name;
  }
}

TEST(CollisionWorldTest, WorldTakesTheMinimumAndRejectsBadPrimitives) {
  CollisionWorld world;
  EXPECT_TRUE(std::isinf(world.SignedDistance(Eigen::Vector3d::Zero())));
  world.Add(Primitive::Sphere("a", Eigen::Vector3d(1, 0, 0), 0.5));
  world.Add(Primitive::Sphere("b", Eigen::Vector3d(-2, 0, 0), 0.5));
  int index = -1;
  EXPECT_NEAR(world.SignedDistance(Eigen::Vector3d::Zero(), nullptr, &index), 0.5, 1e-12);
  EXPECT_EQ(index, 0);
  try {
    world.Add(Primitive::Box("flat", Eigen::Isometry3d::Identity(), Eigen::Vector3d(1, 0, 1)));
    FAIL() << "expected an exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("box 'flat': size must be positive"), std::string::npos) << e.what();
  }
}

// Meshes: the bounding-box proxy contains the mesh, is linked both ways, survives Append with shifted
// indices, and Add never creates a proxy link.
TEST(CollisionWorldTest, MeshProxiesAreLinkedAndAppendKeepsTheLinks) {
  std::mt19937 rng(21);
  auto mesh = std::make_shared<geometry::TriangleMesh>(geometry::MakeLBracket(0.2, 0.3, 0.1, 0.01));
  const Eigen::Isometry3d X = RandomPose(rng);
  CollisionWorld a;
  a.Add(Primitive::Sphere("s", Eigen::Vector3d(1, 0, 0), 0.1));
  EXPECT_EQ(a.AddMesh({"bracket", X, mesh}), 0);
  ASSERT_EQ(a.size(), 2);
  const Primitive& proxy = a.primitives()[1];
  EXPECT_EQ(proxy.mesh, 0);
  EXPECT_EQ(a.meshes()[0].proxy, 1);
  EXPECT_EQ(proxy.name, "bracket");
  for (const Eigen::Vector3d& v : mesh->vertices()) EXPECT_LE(SignedDistance(proxy, X * v, nullptr), 1e-9);
  CollisionWorld b;
  b.AddMesh({"bare", X, mesh}, MeshProxy::kNone);
  b.Add(proxy);  // a copied proxy is a plain box in another world
  EXPECT_EQ(b.primitives()[0].mesh, -1);
  EXPECT_EQ(b.meshes()[0].proxy, -1);
  b.Append(a);
  ASSERT_EQ(b.size(), 3);
  ASSERT_EQ(b.meshes().size(), 2u);
  EXPECT_EQ(b.primitives()[2].mesh, 1);
  EXPECT_EQ(b.meshes()[1].proxy, 2);
  b.Clear();
  EXPECT_TRUE(b.meshes().empty());
  try {
    b.AddMesh({"moved", Eigen::Isometry3d(Eigen::Scaling(2.0)), mesh});
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mesh 'moved': X_WO must be a finite rigid transform"),
              std::string::npos);
  }
}

}  // namespace
}  // namespace hcm::planning
