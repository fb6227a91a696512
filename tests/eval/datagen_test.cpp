// The generator: BOP files that the reader accepts, ground truth consistent with the masks, determinism
// from the seeds, resuming after an interruption, and config errors that name the key.
#include "hcm/eval/datagen.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "hcm/eval/bop.hpp"

namespace hcm::eval {
namespace {
namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("hcm_datagen_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// The shipped config with a small split: 4 bin scenes (L0..L3 of the first types) and 2 trays.
fs::path SmallConfig(const fs::path& dir, const std::string& placement = "physics",
                     const std::string& extra = "") {
  std::string text = Slurp(fs::path(HCM_SOURCE_DIR) / "datasets/configs/bin-sim-v1.yaml");
  text = text.substr(0, text.find("splits:"));
  const std::string reg = "registry: ../workpieces/parts.yaml";
  text.replace(text.find(reg), reg.size(),
               "registry: " + (fs::path(HCM_SOURCE_DIR) / "datasets/workpieces/parts.yaml").string());
  text.replace(text.find("placement: physics"), 18, "placement: " + placement);
  text += "splits:\n  tiny: {bin_scenes: 4, discharge_scenes: 2, noise: N1, seed: 3}\n" + extra;
  const fs::path p = dir / "config.yaml";
  std::ofstream(p) << text;
  return p;
}

TEST(DatagenTest, WritesAConsistentBopDatasetDeterministically) {
  const fs::path dir = TempDir("consistent");
  const DatagenConfig config = LoadDatagenConfig(SmallConfig(dir));
  EXPECT_EQ(config.parts->size(), 9u);  // the registry's 7 and the config's 2 extra parts
  EXPECT_EQ(config.distractors->size(), 2u);
  int calls = 0;
  const DatagenSummary s = GenerateDataset(config, dir / "a", {}, [&](const DatagenProgress& p) {
    ++calls;
    EXPECT_EQ(p.total, 6);
  });
  EXPECT_EQ(s.scenes_written, 6);
  EXPECT_EQ(calls, 6);

  const BopDataset d = BopDataset::Open(dir / "a");
  EXPECT_EQ(d.models_info().size(), 9u);
  EXPECT_EQ(d.metric_model(4).discrete.size(), 12u);      // hex nut: D6
  EXPECT_TRUE(d.metric_model(3).continuous.has_value());  // washer
  EXPECT_NEAR(d.models_info().at(1).diameter, std::sqrt(60 * 60 + 40 * 40 + 25 * 25) * 1e-3, 1e-9);
  ASSERT_EQ(d.SceneIds("tiny").size(), 6u);
  for (int id = 0; id < 4; ++id) {  // bin scenes: type id + 1, clutter level id
    const auto images = d.ReadScene("tiny", id);
    ASSERT_EQ(images.size(), 1u);
    const BopImage& im = images[0];
    ASSERT_TRUE(im.camera.X_CW.has_value());
    ASSERT_EQ(im.gt.size(), im.gt_info.size());
    const auto depth = d.ReadDepth("tiny", id, im);
    ASSERT_EQ(depth.size(), 640u * 480u);
    for (std::size_t g = 0; g < im.gt.size(); ++g) {
      const BopGtInfo& info = im.gt_info[g];
      EXPECT_GE(info.visib_fract, 0.0);
      EXPECT_LE(info.visib_fract, 1.0);
      const auto full = d.ReadMask("tiny", id, 0, static_cast<int>(g), false);
      const auto vis = d.ReadMask("tiny", id, 0, static_cast<int>(g), true);
      int n_full = 0, n_vis = 0, n_vis_not_full = 0;
      for (std::size_t i = 0; i < full.size(); ++i)
        n_full += full[i], n_vis += vis[i], n_vis_not_full += vis[i] && !full[i];
      EXPECT_EQ(n_full, info.px_count_all);
      EXPECT_EQ(n_vis, info.px_count_visib);
      EXPECT_EQ(n_vis_not_full, 0);
      // The ground-truth pose projects its centre near the visible pixels' box when well visible.
      if (info.visib_fract > 0.8) {
        const Eigen::Vector3d c = im.gt[g].X_CM.translation();
        const double u = im.camera.fx * c.x() / c.z() + im.camera.cx,
                     v = im.camera.fy * c.y() / c.z() + im.camera.cy;
        EXPECT_GE(u, info.bbox_obj[0] - 2);
        EXPECT_LE(u, info.bbox_obj[0] + info.bbox_obj[2] + 2);
        EXPECT_GE(v, info.bbox_obj[1] - 2);
        EXPECT_LE(v, info.bbox_obj[1] + info.bbox_obj[3] + 2);
        // And the depth there is about the surface's (within the part's size).
        EXPECT_NEAR(depth[static_cast<std::size_t>(std::lround(v)) * 640 + std::lround(u)], c.z(), 0.1);
      }
    }
    std::ifstream in(d.SceneDir("tiny", id) / "scene_hcm.json");
    const auto h = nlohmann::json::parse(in)["0"];
    EXPECT_EQ(h["task"], "bin");
    EXPECT_EQ(h["clutter"], "L" + std::to_string(id));
    EXPECT_EQ(h["grasps"].size(), im.gt.size());
  }
  for (int id = 4; id < 6; ++id) {
    std::ifstream in(d.SceneDir("tiny", id) / "scene_hcm.json");
    const auto h = nlohmann::json::parse(in)["0"];
    EXPECT_EQ(h["task"], "discharge");
    const GreyImage free = ReadPng(d.SceneDir("tiny", id) / h["free_map"]["file"].get<std::string>());
    EXPECT_EQ(free.width, h["free_map"]["width"].get<int>());
    EXPECT_GE(h["valid_place_count"].get<int>(), 0);
  }

  // Same config and seeds → the same bytes.
  GenerateDataset(config, dir / "b");
  for (const char* f : {"000003/scene_gt.json", "000003/depth/000000.png", "000005/scene_hcm.json"})
    EXPECT_EQ(Slurp(dir / "a" / "tiny" / f), Slurp(dir / "b" / "tiny" / f)) << f;
  fs::remove_all(dir);
}

TEST(DatagenTest, ResumesAfterAnInterruption) {
  const fs::path dir = TempDir("resume");
  const DatagenConfig config = LoadDatagenConfig(SmallConfig(dir, "drop"));
  GenerateDataset(config, dir / "out");
  const std::string before = Slurp(dir / "out/tiny/000002/scene_gt.json");
  // An interrupted run leaves a partial folder and no final one.
  fs::remove_all(dir / "out/tiny/000002");
  fs::create_directories(dir / "out/tiny/000002.partial/depth");
  const DatagenSummary s = GenerateDataset(config, dir / "out");
  EXPECT_EQ(s.scenes_written, 1);
  EXPECT_EQ(s.scenes_skipped, 5);
  EXPECT_FALSE(fs::exists(dir / "out/tiny/000002.partial"));
  EXPECT_EQ(Slurp(dir / "out/tiny/000002/scene_gt.json"), before);
  // Another config into the same folder is refused.
  const DatagenConfig other = LoadDatagenConfig(SmallConfig(dir, "physics"));
  EXPECT_THROW(GenerateDataset(other, dir / "out"), std::invalid_argument);
  EXPECT_THROW(GenerateDataset(config, dir / "out", {"nope"}), std::invalid_argument);
  fs::remove_all(dir);
}

TEST(DatagenTest, ConfigErrorsNameTheKey) {
  const fs::path dir = TempDir("errors");
  auto message = [&](const std::string& from, const std::string& to) {
    std::string text = Slurp(SmallConfig(dir));
    if (from.empty())
      text += to;
    else
      text.replace(text.find(from), from.size(), to);
    std::ofstream(dir / "bad.yaml") << text;
    try {
      LoadDatagenConfig(dir / "bad.yaml");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(
      message("", "  bad: {bin_scenes: 2, noise: N7}\n").find("splits.bad.noise: expected N0, N1 or N2"),
      std::string::npos);
  EXPECT_NE(message("L3: [16, 30]", "L3: [9, 2]").find("clutter.L3"), std::string::npos);
  EXPECT_NE(message("fx: 525,", "fx: abc,").find("camera.fx: expected a number"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace hcm::eval
