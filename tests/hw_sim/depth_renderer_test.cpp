#include "hcm/hw_sim/depth_renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "hcm/geometry/primitives.hpp"
#include "hcm/geometry/random.hpp"
#include "hcm/geometry/ray.hpp"

namespace hcm::hw_sim {
namespace {

using geometry::Ray;
using geometry::TriangleMesh;

std::shared_ptr<const TriangleMesh> Share(TriangleMesh m) {
  return std::make_shared<const TriangleMesh>(std::move(m));
}

Eigen::Isometry3d Pose(const Eigen::Vector3d& t, double angle = 0.0,
                       const Eigen::Vector3d& axis = Eigen::Vector3d::UnitZ()) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  X.translation() = t;
  return X;
}

// A camera 1.2 m above the world origin looking straight down (C's z = world −z, C's x = world x).
Eigen::Isometry3d OverheadCamera() {
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X_WC.translation() = Eigen::Vector3d(0.02, -0.01, 1.2);
  return X_WC;
}

// World ray through pixel (u, v); t along it equals the depth z in C (the direction has z_C = 1).
Ray PixelRay(const geometry::CameraIntrinsics& k, const Eigen::Isometry3d& X_WC, int u, int v) {
  return Ray{X_WC.translation(), X_WC.linear() * k.RayThrough(u, v)};
}

TEST(DepthRendererTest, AnalyticPrimitivesAtN0) {
  // Finely tessellated sphere, box and cylinder, overlapping in the image (occlusion), compared with the
  // analytic ray–primitive intersection through every pixel centre.
  const geometry::CameraIntrinsics k;
  const Eigen::Isometry3d X_WC = OverheadCamera();
  const double r_sphere = 0.08, r_cyl = 0.05, l_cyl = 0.3;
  const Eigen::Vector3d box_size(0.25, 0.15, 0.1);
  const Eigen::Isometry3d X_WS = Pose({-0.12, 0.05, 0.1});
  const Eigen::Isometry3d X_WB = Pose({0.05, 0.0, 0.0}, 0.5, {0.2, 0.3, 1.0});
  const Eigen::Isometry3d X_WY = Pose({0.1, -0.15, 0.12}, 1.2, {1.0, 0.4, 0.0});
  std::vector<SceneObject> scene = {
      {Share(geometry::MakeSphere(r_sphere, 512, 256)), X_WS, 1},
      {Share(geometry::MakeBox(box_size)), X_WB, 2},
      {Share(geometry::MakeCylinder(r_cyl, l_cyl, 512)), X_WY, 3},
  };
  DepthRenderer renderer;
  RenderedFrame frame;
  renderer.Render(k, X_WC, scene, &frame);
  ASSERT_EQ(frame.depth.width, 640);
  ASSERT_EQ(frame.depth.height, 480);

  int compared = 0, hits[4] = {0, 0, 0, 0}, silhouette_mismatch = 0;
  double max_err = 0.0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Ray ray = PixelRay(k, X_WC, u, v);
      std::optional<geometry::RayHit> best;
      int best_id = 0;
      auto consider = [&](const std::optional<geometry::RayHit>& h, int id) {
        if (h && (!best || h->t < best->t)) {
          best = h;
          best_id = id;
        }
      };
      consider(geometry::IntersectRaySphere(ray, X_WS.translation(), r_sphere), 1);
      consider(geometry::IntersectRayBox(ray, X_WB, box_size), 2);
      consider(geometry::IntersectRayCylinder(ray, X_WY, r_cyl, l_cyl), 3);
      const float z = frame.depth.at(u, v);
      const int id = frame.instance.at(u, v);
      if (!best) {
        // The meshes are inscribed in the analytic solids: no return where the analytic ray misses.
        EXPECT_EQ(z, 0.0f) << u << "," << v;
        EXPECT_EQ(id, 0);
        continue;
      }
      const double cos_theta = -ray.direction.normalized().dot(best->normal);
      if (z == 0.0f || id != best_id) {
        // Only where the analytic surface is seen at grazing incidence (the silhouette of a curved solid,
        // which the inscribed polygon misses or a nearer object's inscribed mesh just fails to cover).
        EXPECT_LT(cos_theta, 0.05) << u << "," << v;
        ++silhouette_mismatch;
        continue;
      }
      ++hits[id];
      EXPECT_NEAR(frame.cos_incidence.at(u, v), cos_theta, 0.01);
      if (cos_theta < 0.05) continue;  // tessellation error along the ray grows as 1/cos θ
      const double err = std::abs(z - best->t);
      max_err = std::max(max_err, err);
      ++compared;
      EXPECT_LE(err, 1e-4) << u << "," << v << " id " << id;
    }
  }
  EXPECT_GT(hits[1], 2000);
  EXPECT_GT(hits[2], 5000);
  EXPECT_GT(hits[3], 3000);
  EXPECT_LT(silhouette_mismatch, 200);
  EXPECT_GT(compared, 10000);
  RecordProperty("max_depth_error_m", std::to_string(max_err));
}

TEST(DepthRendererTest, MatchesRayTriangleOfTheSameMesh) {
  // Coarse part meshes at random poses (overlapping), every pixel of a smaller image against a brute-force
  // ray–mesh cast: same hit/miss, same instance, depth within 1e-6 m.
  geometry::CameraIntrinsics k;
  k.width = 200;
  k.height = 150;
  k.fx = k.fy = 180.0;
  k.cx = 99.5;
  k.cy = 74.5;
  const Eigen::Isometry3d X_WC = OverheadCamera();
  std::vector<SceneObject> scene = {
      {Share(geometry::MakeHexNut(0.2, 0.1, 0.06, 3)), Pose({-0.15, 0.1, 0.05}, 0.7, {1, 2, 3}), 1},
      {Share(geometry::MakeLBracket(0.3, 0.2, 0.15, 0.04)), Pose({0.0, -0.1, 0.0}, 2.0, {0, 1, 1}), 2},
      {Share(geometry::MakeTPipe(0.06, 0.045, 0.4, 0.2, 16)), Pose({0.1, 0.1, -0.05}, -0.4, {1, 0, 1}), 3},
      {Share(geometry::MakeSphere(0.1, 12, 6)), Pose({0.2, -0.2, 0.1}), 4},
      {Share(geometry::MakeBox({2.0, 2.0, 0.02})), Pose({0, 0, -0.3}), 0},  // a table: depth, no label
  };
  DepthRenderer renderer;
  RenderedFrame frame;
  renderer.Render(k, X_WC, scene, &frame);
  int mismatches = 0, labelled = 0;
  double max_err = 0.0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Ray ray = PixelRay(k, X_WC, u, v);
      std::optional<geometry::RayHit> best;
      int best_id = 0;
      for (const auto& obj : scene) {
        auto h = geometry::IntersectRayMesh(ray, *obj.mesh, obj.X_WM);
        if (h && (!best || h->t < best->t)) {
          best = h;
          best_id = obj.instance_id;
        }
      }
      const float z = frame.depth.at(u, v);
      if (bool(best) != (z > 0.0f) || (best && frame.instance.at(u, v) != best_id)) {
        ++mismatches;  // a ray grazing a silhouette edge within ~1e-9 of a pixel centre
        continue;
      }
      if (!best) continue;
      labelled += best_id != 0;
      max_err = std::max(max_err, std::abs(z - best->t));
    }
  }
  EXPECT_LE(mismatches, 2);
  EXPECT_GT(labelled, 3000);
  EXPECT_LE(max_err, 1e-6);
}

// A single-sided square (normal +z in its frame) of half-size `half`.
TriangleMesh Square(double half) {
  return TriangleMesh({{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}},
                      {TriangleMesh::Face(0, 1, 2), TriangleMesh::Face(0, 2, 3)});
}

TEST(DepthRendererTest, BackFaceCullingAndNearClipping) {
  const geometry::CameraIntrinsics k;
  const Eigen::Isometry3d I = Eigen::Isometry3d::Identity();
  // Square at z = 1 m in C, facing away from the camera (+z normal): culled by default, seen without culling.
  std::vector<SceneObject> scene = {{Share(Square(5.0)), Pose({0, 0, 1.0}), 7}};
  RenderedFrame frame;
  DepthRenderer culling;
  culling.Render(k, I, scene, &frame);
  EXPECT_EQ(frame.depth.at(320, 240), 0.0f);
  DepthRenderer both_sides({.near_m = 0.05, .far_m = 10.0, .cull_back_faces = false});
  both_sides.Render(k, I, scene, &frame);
  EXPECT_FLOAT_EQ(frame.depth.at(320, 240), 1.0f);
  EXPECT_FLOAT_EQ(frame.depth.at(0, 0), 1.0f);
  EXPECT_EQ(frame.instance.at(100, 400), 7);
  EXPECT_NEAR(frame.cos_incidence.at(320, 240), 1.0, 1e-6);

  // A plane through the near plane (tilted 60° about x, through z = 0.3 on the axis): every pixel whose
  // ray meets it in front of z = near returns the plane's depth, the clipped part returns nothing.
  scene = {{Share(Square(5.0)), Pose({0, 0, 0.3}, M_PI - M_PI / 3, {1, 0, 0}), 1}};
  DepthRenderer near_clip({.near_m = 0.2, .far_m = 10.0, .cull_back_faces = true});
  near_clip.Render(k, I, scene, &frame);
  const Eigen::Vector3d n = scene[0].X_WM.linear() * Eigen::Vector3d::UnitZ();
  int valid = 0, clipped = 0;
  for (int v = 0; v < k.height; ++v) {
    const Eigen::Vector3d r = k.RayThrough(320, v);
    const double nr = n.dot(r);
    const double z = nr < 0 ? n.dot(Eigen::Vector3d(0, 0, 0.3)) / nr : -1.0;
    if (z >= 0.2 && z <= 10.0) {
      ++valid;
      EXPECT_NEAR(frame.depth.at(320, v), z, 1e-6) << v;
    } else {
      ++clipped;
      EXPECT_EQ(frame.depth.at(320, v), 0.0f) << v;
    }
  }
  EXPECT_GT(valid, 50);
  EXPECT_GT(clipped, 50);
}

TEST(DepthRendererTest, FarLimitAndObjectsBehindTheCamera) {
  const geometry::CameraIntrinsics k;
  std::vector<SceneObject> scene = {
      {Share(geometry::MakeBox({1, 1, 1})), Pose({0, 0, -3}), 1},    // behind
      {Share(geometry::MakeBox({1, 1, 1})), Pose({2, 0, 12}), 2},    // beyond far
      {Share(geometry::MakeBox({20, 20, 1})), Pose({0, 0, 11}), 3},  // front face at 10.5 > far
  };
  RenderedFrame frame;
  DepthRenderer renderer;
  renderer.Render(k, Eigen::Isometry3d::Identity(), scene, &frame);
  for (float z : frame.depth.data) ASSERT_EQ(z, 0.0f);
  EXPECT_EQ(renderer.last_triangle_count(), 0u);
}

TEST(DepthRendererTest, InvalidInputsThrow) {
  EXPECT_THROW(DepthRenderer({.near_m = 0.0, .far_m = 1.0, .cull_back_faces = true}), std::invalid_argument);
  DepthRenderer renderer;
  RenderedFrame frame;
  geometry::CameraIntrinsics bad;
  bad.fx = -1;
  std::vector<SceneObject> scene;
  try {
    renderer.Render(bad, Eigen::Isometry3d::Identity(), scene, &frame);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DepthRenderer::Render: intrinsics: fx must be finite and > 0, got -1.000000");
  }
  scene.push_back({nullptr, Eigen::Isometry3d::Identity(), 1});
  try {
    renderer.Render(geometry::CameraIntrinsics{}, Eigen::Isometry3d::Identity(), scene, &frame);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DepthRenderer::Render: scene object 0 has no mesh");
  }
}

}  // namespace
}  // namespace hcm::hw_sim
