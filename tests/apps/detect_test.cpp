// `hcm detect`'s capture input: a depth PNG and scene_camera.json written by `hcm datagen` (the committed
// CI sample) read back and run through the detector find the dataset's parts where its ground truth says.
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "hcm/apps/capture_input.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::apps {
namespace {

const std::string kScenes = HCM_SOURCE_DIR "/datasets/bin-sim-v1-ci/ci/";

// Ground-truth positions (camera frame, m) of image 0 of a scene, and its workpiece type.
std::vector<Eigen::Vector3d> Truth(const std::string& scene, int* type) {
  std::ifstream in(kScenes + scene + "/scene_gt.json");
  const nlohmann::json gt = nlohmann::json::parse(in)["0"];
  std::vector<Eigen::Vector3d> out;
  for (const auto& o : gt) {
    *type = o["obj_id"].get<int>();
    out.emplace_back(o["cam_t_m2c"][0].get<double>() * 1e-3, o["cam_t_m2c"][1].get<double>() * 1e-3,
                     o["cam_t_m2c"][2].get<double>() * 1e-3);
  }
  return out;
}

TEST(DetectCapture, ADatagenDepthPngGivesTheDatasetsParts) {
  auto registry = std::make_shared<perception::WorkpieceRegistry>(
      perception::LoadWorkpieceRegistryFile(HCM_SOURCE_DIR "/datasets/workpieces/parts.yaml"));
  for (const std::string scene : {"000001", "000002"}) {
    int type = 0;
    const std::vector<Eigen::Vector3d> truth = Truth(scene, &type);
    const perception::DepthCapture capture =
        ReadDepthCapture(kScenes + scene + "/depth/000000.png", kScenes + scene + "/scene_camera.json");
    EXPECT_EQ(capture.intrinsics.width, 640);
    perception::WorkDetector detector(registry, DetectorPreset("bin"));
    const Eigen::AlignedBox3d area(Eigen::Vector3d(-0.19, -0.14, 0.01), Eigen::Vector3d(0.19, 0.14, 0.15));
    interface::CallOptions relaxed;
    relaxed.timeout_s = 600.0;
    const perception::DetectionOutcome o = detector.Detect(capture, type, area, relaxed);
    ASSERT_TRUE(o.status.ok()) << o.status.message;
    int matched = 0;
    for (const Eigen::Vector3d& t : truth) {
      bool found = false;
      for (const perception::Detection& d : o.report.detections)
        found = found || (d.X_SM.translation() - t).norm() < 0.005;
      matched += found;
    }
    std::cout << "scene " << scene << ": type " << type << ", " << matched << " of " << truth.size()
              << " parts found within 5 mm, " << o.report.detections.size() << " detections\n";
    EXPECT_GE(matched, static_cast<int>(0.8 * truth.size())) << scene;
    EXPECT_LE(o.report.detections.size(), truth.size()) << scene;
  }
}

// The same image as an organised PLY cloud (640 x 480 points in mm, misses as NaN, PCL's obj_info
// num_cols/num_rows): read as organised, splatted again, the pins are found where the ground truth says.
TEST(DetectCapture, AnOrganisedCloudGivesTheSameParts) {
  int type = 0;
  const std::vector<Eigen::Vector3d> truth = Truth("000001", &type);
  const perception::DepthCapture image =
      ReadDepthCapture(kScenes + "000001/depth/000000.png", kScenes + "000001/scene_camera.json");
  const geometry::CameraIntrinsics& k = image.intrinsics;
  const std::string path = ::testing::TempDir() + "organised_pins.ply";
  {
    std::ofstream out(path);
    out << "ply\nformat ascii 1.0\nobj_info num_cols " << k.width << "\nobj_info num_rows " << k.height
        << "\nelement vertex " << k.width * k.height
        << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const double d = image.depth[static_cast<std::size_t>(v) * k.width + u];
        if (d > 0)
          out << (u - k.cx) / k.fx * d * 1e3 << " " << (v - k.cy) / k.fy * d * 1e3 << " " << d * 1e3 << "\n";
        else
          out << "nan nan nan\n";
      }
  }
  const CloudCapture cloud = ReadCloudCapture(path, 1e-3);
  EXPECT_TRUE(cloud.organised);
  EXPECT_EQ(cloud.organised_width, 640);
  EXPECT_EQ(cloud.organised_height, 480);
  auto registry = std::make_shared<perception::WorkpieceRegistry>(
      perception::LoadWorkpieceRegistryFile(HCM_SOURCE_DIR "/datasets/workpieces/parts.yaml"));
  perception::WorkDetector detector(registry, DetectorPreset("scan"));
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& p : cloud.cloud_W.points) box.extend(p);
  interface::CallOptions relaxed;
  relaxed.timeout_s = 600.0;
  const perception::DetectionOutcome o = detector.Detect(cloud.capture, type, box, relaxed);
  ASSERT_TRUE(o.status.ok()) << o.status.message;
  int matched = 0;
  for (const Eigen::Vector3d& t : truth) {
    bool found = false;
    for (const perception::Detection& d : o.report.detections)
      found = found || ((cloud.capture.X_WS * d.X_SM).translation() - t).norm() < 0.005;
    matched += found;
  }
  std::cout << "organised cloud: " << cloud.cloud_W.size() << " finite points, " << matched << " of "
            << truth.size() << " pins within 5 mm, " << o.report.detections.size() << " detections\n";
  EXPECT_EQ(matched, static_cast<int>(truth.size()));
}

TEST(DetectCapture, BadInputNamesTheFile) {
  EXPECT_THROW(ReadDepthCapture("no.png", kScenes + "000001/scene_camera.json"), std::runtime_error);
  try {
    ReadDepthCapture(kScenes + "000001/depth/000000.png", "no/camera.json");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "no/camera.json: cannot open");
  }
  EXPECT_THROW(ReadCloudCapture("no/cloud.ply", 1e-3), std::runtime_error);
  EXPECT_THROW(DetectorPreset("fast"), std::invalid_argument);
}

}  // namespace
}  // namespace hcm::apps
