// Work detection on bad input: unknown type, corrupt depth, area outside the view, the port's conversions.
#include <gtest/gtest.h>

#include <cmath>

#include "hcm/perception/work_detector.hpp"
#include "scene_util.hpp"

namespace hcm::perception {
namespace {

using Code = interface::CallStatus::Code;

TEST(DetectorErrorsTest, UnknownTypeIsNotFoundNamingTheId) {
  WorkDetector detector(testing::Parts());
  const auto scene = testing::Render(*testing::Parts(), {});
  const DetectionOutcome o = detector.Detect(scene.capture, 77, testing::BinArea(), testing::Relaxed());
  EXPECT_EQ(o.status.code, Code::kNotFound);
  EXPECT_NE(o.status.message.find("unknown workpiece type ID 77"), std::string::npos) << o.status.message;
  EXPECT_NE(o.status.message.find("1 (box)"), std::string::npos) << o.status.message;
  EXPECT_TRUE(o.report.detections.empty());
}

TEST(DetectorErrorsTest, CorruptDepthIsAnErrorNotACrash) {
  WorkDetector detector(testing::Parts());
  auto scene = testing::Render(*testing::Parts(), {});
  DepthCapture wrong_size = scene.capture;
  wrong_size.depth.resize(100);
  DetectionOutcome o = detector.Detect(wrong_size, 1, testing::BinArea(), testing::Relaxed());
  EXPECT_EQ(o.status.code, Code::kInvalidArgument);
  EXPECT_NE(o.status.message.find("depth image has 100 pixels but the intrinsics say 640x480"),
            std::string::npos)
      << o.status.message;
  DepthCapture nan = scene.capture;
  nan.depth[5 * 640 + 7] = std::nanf("");
  o = detector.Detect(nan, 1, testing::BinArea(), testing::Relaxed());
  EXPECT_EQ(o.status.code, Code::kInvalidArgument);
  EXPECT_NE(o.status.message.find("first at (u=7, v=5)"), std::string::npos) << o.status.message;
  DepthCapture bad_k = scene.capture;
  bad_k.intrinsics.fx = -1;
  EXPECT_EQ(detector.Detect(bad_k, 1, testing::BinArea(), testing::Relaxed()).status.code,
            Code::kInvalidArgument);
}

TEST(DetectorErrorsTest, AreaOutsideTheViewOrEmptyImage) {
  WorkDetector detector(testing::Parts());
  const auto scene = testing::Render(*testing::Parts(), {});
  const Eigen::AlignedBox3d far(Eigen::Vector3d(5, 5, 0), Eigen::Vector3d(6, 6, 1));
  DetectionOutcome o = detector.Detect(scene.capture, 1, far, testing::Relaxed());
  EXPECT_EQ(o.status.code, Code::kFailed);
  EXPECT_NE(o.status.message.find("outside the sensor's view"), std::string::npos) << o.status.message;
  DepthCapture empty = scene.capture;
  std::fill(empty.depth.begin(), empty.depth.end(), 0.0f);
  o = detector.Detect(empty, 1, testing::BinArea(), testing::Relaxed());
  EXPECT_EQ(o.status.code, Code::kFailed);
  EXPECT_NE(o.status.message.find("0 of 0 valid pixels"), std::string::npos) << o.status.message;
}

class FixedSource : public DepthSource {
 public:
  explicit FixedSource(DepthCapture c) : c_(std::move(c)) {}
  interface::CallResult<DepthCapture> Capture(const interface::CallOptions&) override {
    return interface::CallResult<DepthCapture>::Ok(c_);
  } DepthCapture c_;
};

TEST(DetectorErrorsTest, PortConvertsAreasAndPosesThroughTheFrameRegistry) {
  auto reg = testing::Parts();
  const WorkpieceModel& washer = *reg->Find(3);
  const testing::Placed part{3, testing::Resting(washer.mesh, Eigen::Matrix3d::Identity(), 0.01, 0.02)};
  const auto scene = testing::Render(*reg, {part});
  interface::FrameRegistry frames = interface::FrameRegistry::Default();
  interface::FrameDefinition cam;
  cam.id = 10;
  cam.name = "bin_camera";
  cam.kind = interface::FrameKind::kSensor;
  cam.parent = 0;
  cam.X_parent_frame = scene.capture.X_WS;
  cam.position = interface::PositionRepresentation::kCartesianMillimetres;
  frames.Add(cam);
  interface::FrameDefinition wp;
  wp.id = 100;
  wp.name = "workpiece";
  wp.kind = interface::FrameKind::kWorkpiece;
  frames.Add(wp);
  WorkDetectionService service(std::make_shared<WorkDetector>(reg),
                               std::make_shared<FixedSource>(scene.capture), frames, 10, 100);
  interface::Area3D area;
  area.start.position = {0.2, 0.15, 0.25};  // corners in either order
  area.end.position = {-0.2, -0.15, -0.01};
  auto r = service.RecognizeWorkpieces(3, area, testing::Relaxed());
  ASSERT_TRUE(r.ok()) << r.status.message;
  ASSERT_EQ(r.value->workpieces.size(), 1u);
  const auto& w = r.value->workpieces[0];
  EXPECT_EQ(w.pose.frame_id, 10u);
  // Millimetres on the wire: the washer is ≈ 0.7 m in front of the camera.
  EXPECT_NEAR(w.pose.position[2], 700.0 - 5.0, 5.0);
  EXPECT_TRUE(w.grasp_pose.has_value());
  ASSERT_TRUE(w.graspability.has_value());
  EXPECT_GT(*w.graspability, 0.5);
  auto missing = service.RecognizeWorkpieces(42, area, {});
  EXPECT_EQ(missing.status.code, Code::kNotFound);
  EXPECT_NE(missing.status.message.find("42"), std::string::npos);
  area.start.frame_id = 999;
  auto bad = service.RecognizeWorkpieces(3, area, testing::Relaxed());
  EXPECT_EQ(bad.status.code, Code::kInvalidArgument);
  EXPECT_NE(bad.status.message.find("999"), std::string::npos) << bad.status.message;
}

// Configuration mistakes are refused up front, each named.
TEST(DetectorErrorsTest, InvalidConfigurationsAreNamed) {
  auto why_of = [](const WorkDetectorConfig& c) {
    std::string why;
    EXPECT_FALSE(c.IsValid(&why));
    return why;
  };
  WorkDetectorConfig c;
  c.voxel = 0.0;
  EXPECT_EQ(why_of(c), "voxel must be finite and > 0");
  c = {};
  c.model_samples = 10;
  EXPECT_EQ(why_of(c), "model_samples must be >= 100");
  c = {};
  c.min_cluster_points = 2;
  EXPECT_EQ(why_of(c), "min_cluster_points must be >= 3");
  c = {};
  c.small_segment_fraction = -0.1;
  EXPECT_EQ(why_of(c), "small_segment_fraction must be finite and >= 0, skip_explained_fraction >= 0");
  c = {};
  c.coarse_accept_inliers = std::nan("");
  EXPECT_EQ(why_of(c), "coarse_accept_support and coarse_accept_inliers must be >= 0 (> 1 switches it off)");
  c = {};
  c.coarse_accept_support = -0.5;
  EXPECT_EQ(why_of(c), "coarse_accept_support and coarse_accept_inliers must be >= 0 (> 1 switches it off)");
  c = {};
  c.coarse_accept_support = c.coarse_accept_inliers = 2.0;  // switched off
  EXPECT_TRUE(c.IsValid());
  EXPECT_TRUE(WorkDetectorConfig{}.IsValid());
}

}  // namespace
}  // namespace hcm::perception
