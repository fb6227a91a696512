// BOP writer → reader round trip (models, symmetries, cameras, poses, info, depth, masks) and the results
// CSV, plus the errors a malformed file gives.
#include "hcm/eval/bop.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "hcm/geometry/primitives.hpp"

namespace hcm::eval {
namespace {
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hcm_eval_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

Eigen::Isometry3d Pose(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  X.translation() = t;
  return X;
}

TEST(BopTest, WriterReaderRoundTrip) {
  const fs::path root = TempDir("roundtrip");
  BopWriter w(root);
  BopCamera cam{525, 526, 319.5, 239.25, 8, 6, 0.1, Pose(3.0, {1, 0, 0}, {0.01, 0.02, 0.7})};
  w.WriteCamera(cam);
  const geometry::TriangleMesh box = geometry::MakeBox({0.06, 0.04, 0.025});
  w.WriteModel(3, box);
  BopModelInfo info;
  info.diameter = 0.0762;
  info.min = {-0.03, -0.02, -0.0125};
  info.size = {0.06, 0.04, 0.025};
  Eigen::Isometry3d S = Pose(M_PI, {1, 0, 0}, {0, 0, 0.001});
  info.symmetries_discrete = {S};
  info.symmetries_continuous = {ContinuousAxis{Eigen::Vector3d::UnitZ(), {0.001, 0, 0}}};
  w.WriteModelsInfo({{3, info}});

  BopImage im;
  im.im_id = 4;
  im.camera = cam;
  im.gt = {{3, Pose(0.4, {0.2, 1, 0.3}, {0.01, -0.02, 0.65})}, {3, Pose(-1.2, {1, 0, 0}, {0, 0, 0.7})}};
  im.gt_info = {{{1, 2, 3, 4}, {1, 2, 3, 3}, 12, 8, 9, 0.75}, {{0, 0, 2, 2}, {-1, -1, -1, -1}, 4, 0, 0, 0.0}};
  const fs::path scene = root / "test" / SceneFolderName(7);
  BopWriter::WriteSceneJson(scene, {im});
  std::vector<float> depth(48);
  for (int i = 0; i < 48; ++i) depth[i] = i == 5 ? 0.0f : 0.5f + 0.01234f * i;
  BopWriter::WriteDepth(scene, 4, depth, 8, 6, 0.1);
  std::vector<std::uint8_t> mask(48, 0);
  mask[10] = mask[11] = 1;
  BopWriter::WriteMask(scene, 4, 1, mask, 8, 6, true);

  const BopDataset d = BopDataset::Open(root);
  ASSERT_EQ(d.models_info().size(), 1u);
  const BopModelInfo& r = d.models_info().at(3);
  EXPECT_NEAR(r.diameter, 0.0762, 1e-12);
  EXPECT_TRUE(r.size.isApprox(info.size, 1e-12));
  ASSERT_EQ(r.symmetries_discrete.size(), 1u);
  EXPECT_TRUE(r.symmetries_discrete[0].isApprox(S, 1e-12));
  ASSERT_EQ(r.symmetries_continuous.size(), 1u);
  EXPECT_TRUE(r.symmetries_continuous[0].offset.isApprox(Eigen::Vector3d(0.001, 0, 0), 1e-12));
  EXPECT_EQ(d.mesh(3).num_faces(), box.num_faces());
  EXPECT_NEAR((d.mesh(3).vertices()[2] - box.vertices()[2]).norm(), 0.0, 1e-12);
  EXPECT_EQ(d.metric_model(3).discrete.size(), 2u);
  EXPECT_TRUE(d.metric_model(3).continuous.has_value());
  EXPECT_THROW(d.mesh(9), BopError);

  EXPECT_EQ(d.Splits(), std::vector<std::string>{"test"});
  EXPECT_EQ(d.SceneIds("test"), std::vector<int>{7});
  const auto images = d.ReadScene("test", 7);
  ASSERT_EQ(images.size(), 1u);
  const BopImage& ri = images[0];
  EXPECT_EQ(ri.im_id, 4);
  EXPECT_EQ(ri.camera.fy, 526);
  EXPECT_EQ(ri.camera.cy, 239.25);
  EXPECT_EQ(ri.camera.width, 8);
  ASSERT_TRUE(ri.camera.X_CW.has_value());
  EXPECT_TRUE(ri.camera.X_CW->isApprox(*cam.X_CW, 1e-12));
  ASSERT_EQ(ri.gt.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(ri.gt[i].obj_id, 3);
    EXPECT_TRUE(ri.gt[i].X_CM.isApprox(im.gt[i].X_CM, 1e-12));
  }
  ASSERT_EQ(ri.gt_info.size(), 2u);
  EXPECT_EQ(ri.gt_info[0].bbox_visib, (std::array<int, 4>{1, 2, 3, 3}));
  EXPECT_EQ(ri.gt_info[0].px_count_visib, 9);
  EXPECT_EQ(ri.gt_info[1].visib_fract, 0.0);

  const auto rd = d.ReadDepth("test", 7, ri);
  ASSERT_EQ(rd.size(), 48u);
  for (int i = 0; i < 48; ++i) EXPECT_NEAR(rd[i], depth[i], 0.05e-3 + 1e-7) << i;  // 0.1 mm units
  EXPECT_EQ(rd[5], 0.0f);
  EXPECT_EQ(d.ReadMask("test", 7, 4, 1, true), mask);
  EXPECT_THROW(d.ReadMask("test", 7, 4, 0, true), BopError);
  fs::remove_all(root);
}

TEST(BopTest, ResultsCsvRoundTripAndErrors) {
  const fs::path root = TempDir("csv");
  std::vector<BopResult> results = {{1, 2, 3, 0.875, Pose(0.3, {1, 2, 3}, {0.1, -0.2, 0.7}), 0.25},
                                    {1, 3, 4, 0.5, Pose(-2.0, {0, 0, 1}, {0, 0, 0.5}), -1}};
  WriteResultsCsv(root / "r.csv", results);
  const auto back = ReadResultsCsv(root / "r.csv");
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].scene_id, results[i].scene_id);
    EXPECT_EQ(back[i].im_id, results[i].im_id);
    EXPECT_EQ(back[i].obj_id, results[i].obj_id);
    EXPECT_EQ(back[i].score, results[i].score);
    EXPECT_EQ(back[i].time_s, results[i].time_s);
    EXPECT_TRUE(back[i].X_CM.isApprox(results[i].X_CM, 1e-14));
  }
  std::ofstream(root / "bad.csv")
      << "scene_id,im_id,obj_id,score,R,t,time\n1,2,3,0.5,1 0 0 0 1 0 0 0 1,1 2,0.1\n";
  try {
    ReadResultsCsv(root / "bad.csv");
    FAIL();
  } catch (const BopError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2: t must be 3 space-separated numbers"), std::string::npos)
        << e.what();
  }
  std::ofstream(root / "cols.csv") << "1,2,3\n";
  EXPECT_THROW(ReadResultsCsv(root / "cols.csv"), BopError);
  fs::remove_all(root);
}

TEST(BopTest, MalformedModelsInfoNamesTheKey) {
  const fs::path root = TempDir("bad_info");
  fs::create_directories(root / "models");
  std::ofstream(root / "models" / "models_info.json")
      << R"({"1": {"diameter": 10, "symmetries_discrete": [[1, 0]]}})";
  try {
    BopDataset::Open(root);
    FAIL();
  } catch (const BopError& e) {
    EXPECT_NE(std::string(e.what()).find("1.symmetries_discrete[0]: expected 16 numbers"), std::string::npos)
        << e.what();
  }
  fs::remove_all(root);
}

}  // namespace
}  // namespace hcm::eval
