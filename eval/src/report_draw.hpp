// The evaluation report: detections drawn over depth images, recall against visibility, runtime histogram,
// and the Markdown page that links them (internal to eval/).
#pragma once

#include <Eigen/Geometry>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hcm/eval/metrics.hpp"
#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::eval {

struct DrawnPose {
  enum Kind { kCorrect, kWrong, kMissed };
  const geometry::TriangleMesh* mesh = nullptr;
  Eigen::Isometry3d X_CM = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Isometry3d> X_CG;  // grasp TCP in the camera frame
  Kind kind = kCorrect;
};

struct SceneDrawing {
  std::string title;
  std::vector<float> depth;
  int width = 0, height = 0;
  geometry::CameraIntrinsics K;
  std::vector<DrawnPose> poses;
};

// Writes report.md, scene_*.png, recall_vs_visibility.png, runtime_histogram.png into `dir`; returns the
// Markdown text. recall_vs_visibility: per 0.1-wide visibility bin, (targets, recall).
std::string WriteReport(const std::filesystem::path& dir, const nlohmann::json& results,
                        const std::vector<SceneDrawing>& scenes,
                        const std::vector<std::pair<double, double>>& recall_vs_visibility,
                        const std::vector<double>& runtime_ms);

}  // namespace hcm::eval
