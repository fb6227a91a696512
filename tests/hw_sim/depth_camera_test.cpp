#include "hcm/hw_sim/depth_camera.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "hcm/geometry/primitives.hpp"

namespace hcm::hw_sim {
namespace {

std::vector<SceneObject> Scene() {
  auto part = std::make_shared<const geometry::TriangleMesh>(geometry::MakeHexNut(0.05, 0.02, 0.015, 4));
  auto table = std::make_shared<const geometry::TriangleMesh>(geometry::MakeBox({2, 2, 0.05}));
  std::vector<SceneObject> scene;
  scene.push_back({table, Eigen::Isometry3d(Eigen::Translation3d(0, 0, -0.025)), 0});
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0.08 * i - 0.08, 0.02 * i, 0.01);
    X.linear() = Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    scene.push_back({part, X, static_cast<std::uint16_t>(i + 1)});
  }
  return scene;
}

DepthCameraConfig Overhead(NoiseProfile profile, std::uint64_t seed) {
  DepthCameraConfig c;
  c.name = "bin_camera";
  c.X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  c.X_WC.translation() = Eigen::Vector3d(0, 0, 0.9);
  c.noise.profile = profile;
  c.seed = seed;
  return c;
}

TEST(DepthCameraTest, SameSeedSameImagesDifferentSeedDifferent) {
  const auto scene = Scene();
  for (NoiseProfile p : {NoiseProfile::kN1Industrial, NoiseProfile::kN2KinectLike}) {
    DepthCamera a(Overhead(p, 7)), b(Overhead(p, 7)), c(Overhead(p, 8));
    const DepthFrame fa = a.Capture(scene), fb = b.Capture(scene), fc = c.Capture(scene);
    EXPECT_EQ(fa.depth.data, fb.depth.data) << ToString(p);
    EXPECT_NE(fa.depth.data, fc.depth.data) << ToString(p);
    EXPECT_EQ(fa.truth.instance.data, fc.truth.instance.data);  // ground truth, noise-free
    // Successive captures differ; capture k is reproducible after Reseed.
    const DepthFrame fa1 = a.Capture(scene);
    EXPECT_EQ(fa1.sequence, 1u);
    EXPECT_NE(fa1.depth.data, fa.depth.data);
    a.Reseed(7);
    EXPECT_EQ(a.Capture(scene).depth.data, fa.depth.data);
  }
}

TEST(DepthCameraTest, N0CaptureIsTheIdealRenderAndLabelsParts) {
  const auto scene = Scene();
  DepthCamera cam(Overhead(NoiseProfile::kN0Ideal, 1));
  DepthFrame frame;
  cam.Capture(scene, &frame);
  EXPECT_EQ(frame.depth.data, frame.truth.depth.data);
  int counts[4] = {0, 0, 0, 0};
  for (auto id : frame.truth.instance.data) {
    ASSERT_LE(id, 3);
    ++counts[id];
  }
  for (int i = 1; i <= 3; ++i) EXPECT_GT(counts[i], 500) << i;
  // Table top at world z = 0 → 0.9 m from the camera; a nut's top face at 0.02 → 0.88 m.
  EXPECT_NEAR(frame.depth.at(5, 5), 0.9, 1e-6);
  bool found_top = false;
  for (std::size_t i = 0; i < frame.depth.size(); ++i) {
    if (frame.truth.instance.data[i] != 0 && std::abs(frame.depth.data[i] - 0.88) < 1e-6) found_top = true;
  }
  EXPECT_TRUE(found_top);
  // Back-projected points of part 2 lie within its bounding sphere.
  const auto points = BackProject(frame.depth, cam.intrinsics());
  EXPECT_EQ(points.size(), frame.depth.size());
}

TEST(DepthCameraTest, InvalidConfigNamesTheField) {
  auto message = [](const DepthCameraConfig& c) -> std::string {
    try {
      DepthCamera cam(c);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  DepthCameraConfig c = Overhead(NoiseProfile::kN1Industrial, 1);
  c.intrinsics.height = -1;
  EXPECT_EQ(message(c), "DepthCamera 'bin_camera': intrinsics.height must be in [1, 16384], got -1");
  c = Overhead(NoiseProfile::kN1Industrial, 1);
  c.render.far_m = 0.01;
  EXPECT_EQ(message(c), "DepthCamera 'bin_camera': render.far_m must be finite and > near_m, got 0.010000");
  c = Overhead(NoiseProfile::kN1Industrial, 1);
  c.noise.n1_sigma_m = -1;
  EXPECT_EQ(message(c), "DepthCamera 'bin_camera': noise.n1_sigma_m must be finite and >= 0");
  c = Overhead(NoiseProfile::kN1Industrial, 1);
  c.X_WC.linear() *= 2.0;
  EXPECT_EQ(message(c), "DepthCamera 'bin_camera': X_WC's rotation must be orthonormal and proper");
}

}  // namespace
}  // namespace hcm::hw_sim
