#include "hcm/hw_sim/camera_model.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace hcm::hw_sim {
namespace {

TEST(CameraModelTest, DefaultsAndValidation) {
  const geometry::CameraIntrinsics k;
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
  std::string why;
  EXPECT_TRUE(k.IsValid(&why));
  geometry::CameraIntrinsics bad = k;
  bad.fy = 0.0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "fy must be finite and > 0, got 0.000000");
  bad = k;
  bad.width = 0;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "width must be in [1, 16384], got 0");
  bad = k;
  bad.cx = NAN;
  EXPECT_FALSE(bad.IsValid(&why));
  EXPECT_EQ(why, "cx and cy must be finite");
}

TEST(CameraModelTest, ProjectInvertsRayThrough) {
  geometry::CameraIntrinsics k;
  k.fx = 600;
  k.fy = 610;
  k.cx = 300.2;
  k.cy = 250.7;
  for (double u : {0.0, 17.3, 639.0}) {
    for (double v : {0.0, 240.5, 479.0}) {
      const auto px = k.Project(k.RayThrough(u, v) * 1.7);
      ASSERT_TRUE(px);
      EXPECT_NEAR(px->x(), u, 1e-12);
      EXPECT_NEAR(px->y(), v, 1e-12);
    }
  }
  EXPECT_FALSE(k.Project({0, 0, 0}));
  EXPECT_FALSE(k.Project({0, 0, -1}));
  // OpenCV convention: +x to the right, +y down.
  EXPECT_GT(k.Project({0.1, 0, 1})->x(), k.cx);
  EXPECT_GT(k.Project({0, 0.1, 1})->y(), k.cy);
}

TEST(CameraModelTest, BackProjectSkipsHolesAndReportsPixels) {
  geometry::CameraIntrinsics k;
  k.width = 4;
  k.height = 3;
  k.cx = 1.5;
  k.cy = 1.0;
  k.fx = k.fy = 2.0;
  DepthImage d;
  d.Reset(4, 3, 0.0f);
  d.at(3, 2) = 2.0f;
  d.at(0, 0) = 1.0f;
  std::vector<Eigen::Vector2i> pixels;
  const auto points = BackProject(d, k, &pixels);
  ASSERT_EQ(points.size(), 2u);
  EXPECT_EQ(pixels[0], Eigen::Vector2i(0, 0));
  EXPECT_EQ(pixels[1], Eigen::Vector2i(3, 2));
  EXPECT_NEAR((points[0] - Eigen::Vector3d(-0.75, -0.5, 1.0)).norm(), 0, 1e-15);
  EXPECT_NEAR((points[1] - Eigen::Vector3d(1.5, 1.0, 2.0)).norm(), 0, 1e-15);
  DepthImage wrong;
  wrong.Reset(5, 3);
  try {
    BackProject(wrong, k);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "BackProject: depth image is 5x3 but the intrinsics are 4x3");
  }
}

TEST(CameraModelTest, WritesPgm) {
  DepthImage d;
  d.Reset(3, 2, 0.0f);
  d.at(1, 0) = 0.5f;   // 5000 in 0.1 mm units
  d.at(2, 1) = 10.0f;  // clamped to 65535
  const auto path = std::filesystem::temp_directory_path() / "hcm_camera_model_test.pgm";
  WriteDepthPgm(path, d);
  std::ifstream in(path, std::ios::binary);
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string header = "P5\n3 2\n65535\n";
  ASSERT_EQ(data.size(), header.size() + 12);
  EXPECT_EQ(data.substr(0, header.size()), header);
  EXPECT_EQ(static_cast<unsigned char>(data[header.size() + 2]), 5000 >> 8);
  EXPECT_EQ(static_cast<unsigned char>(data[header.size() + 3]), 5000 & 0xFF);
  EXPECT_EQ(static_cast<unsigned char>(data[header.size() + 10]), 0xFF);
  EXPECT_THROW(WriteDepthPgm("/nonexistent/dir/x.pgm", d), std::runtime_error);
}

}  // namespace
}  // namespace hcm::hw_sim
