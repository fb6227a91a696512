// `hcm detect --type N (--depth D.png --camera K.json | --cloud C.ply) [--area X0 Y0 Z0 X1 Y1 Z1]
//              [--registry FILE | --datasets DIR] [--json OUT] [--overlay OUT.png] [--preset bin|scan]`:
// the work detection (perception::WorkDetectionService) on the user's own capture (capture_input.hpp).
//
// --area: the world box (m) to search, default everything the capture sees. --registry: the workpiece
// registry (default <datasets>/workpieces/parts.yaml). --preset: `bin` (the cell's detector settings, the
// default for depth images) or `scan` (a whole scene from a scanner, the default for clouds: holes from the
// splatting and neighbours touching the part, so lower support/inlier bars, no outline test, grasps at any
// tilt). --json: the spec's WorkpieceRecognitionResultList (sensor frame 10: metres + quaternion). --overlay:
// the depth image with each detection's model points and its grasp (a circle at the TCP, a line along the
// tool's axis).
// Prints one line per detection and why results have no grasp. Exit 0 when it ran (found or not), 2 for bad
// input.
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "hcm/apps/capture_input.hpp"
#include "hcm/hw_sim/cell_config.hpp"
#include "hcm/interface/json.hpp"
#include "hcm/perception/work_detector.hpp"
#include "hcm/report/canvas.hpp"

namespace hcm::apps {
namespace {

namespace hi = hcm::interface;

constexpr hi::FrameId kSensorFrame = 10;
constexpr hi::FrameId kWorkpieceFrame = 100;

struct DetectOptions {
  std::uint64_t type = 0;
  std::string depth, camera, cloud, registry, datasets, json, overlay, preset;
  double cloud_unit_scale = 1e-3;
  std::vector<double> area;
};

class FixedSource : public perception::DepthSource {
 public:
  explicit FixedSource(perception::DepthCapture capture) : capture_(std::move(capture)) {}
  hi::CallResult<perception::DepthCapture> Capture(const hi::CallOptions&) override {
    return hi::CallResult<perception::DepthCapture>::Ok(capture_);
  }

 private:
  perception::DepthCapture capture_;
};

// Everything the capture sees, as a world box (1 cm margin).
Eigen::AlignedBox3d SeenBox(const perception::DepthCapture& capture) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& p : perception::BackProject(capture, 2, false).points)
    box.extend(capture.X_WS * p);
  box.min() -= Eigen::Vector3d::Constant(0.01);
  box.max() += Eigen::Vector3d::Constant(0.01);
  return box;
}

void DrawOverlay(const perception::DepthCapture& capture, const perception::WorkpieceModel& model,
                 const perception::DetectionReport& report, const std::string& path) {
  const geometry::CameraIntrinsics& k = capture.intrinsics;
  report::Canvas c(k.width, k.height, report::colors::kBlack);
  float lo = std::numeric_limits<float>::infinity(), hi_depth = 0;
  for (float d : capture.depth)
    if (d > 0) lo = std::min(lo, d), hi_depth = std::max(hi_depth, d);
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u) {
      const float d = capture.depth[static_cast<std::size_t>(v) * k.width + u];
      if (!(d > 0)) continue;
      const auto g = static_cast<std::uint8_t>(230 - 180 * (d - lo) / std::max(1e-6f, hi_depth - lo));
      c.Set(u, v, {g, g, g});
    }
  auto project = [&](const Eigen::Vector3d& p, double* u, double* v) {
    if (p.z() <= 0) return false;
    *u = k.fx * p.x() / p.z() + k.cx;
    *v = k.fy * p.y() / p.z() + k.cy;
    return true;
  };
  const report::Rgb palette[] = {
      {40, 200, 60}, {250, 170, 30}, {60, 140, 250}, {230, 60, 200}, {240, 230, 40}};
  const geometry::SurfaceSamples samples = model.mesh.SampleSurface(1500, 3);
  for (std::size_t i = 0; i < report.detections.size(); ++i) {
    const perception::Detection& d = report.detections[i];
    const report::Rgb colour = palette[i % 5];
    double u = 0, v = 0;
    for (const Eigen::Vector3d& p : samples.points)
      if (project(d.X_SM * p, &u, &v)) c.Set(static_cast<int>(u), static_cast<int>(v), colour);
    if (project(d.X_SM.translation(), &u, &v))
      c.Text(static_cast<int>(u) + 4, static_cast<int>(v) - 10, std::to_string(i), colour, 2);
    if (!d.grasp) continue;
    const Eigen::Isometry3d X_SG = d.X_SM * d.grasp->X_MG;
    double u1 = 0, v1 = 0;
    if (project(X_SG.translation(), &u, &v) &&
        project(X_SG.translation() - 0.05 * X_SG.linear().col(2), &u1, &v1)) {
      c.Circle(u, v, 5, report::colors::kRed, false);
      c.Line(u, v, u1, v1, report::colors::kRed, 2);
    }
  }
  c.WritePng(path);
}

int RunDetect(const DetectOptions& options) {
  UseDatasetsDir(options.datasets);
  const std::string registry_path =
      options.registry.empty() ? hw_sim::DefaultDatasetsDir() + "/workpieces/parts.yaml" : options.registry;
  std::shared_ptr<perception::WorkpieceRegistry> registry;
  try {
    registry =
        std::make_shared<perception::WorkpieceRegistry>(perception::LoadWorkpieceRegistryFile(registry_path));
  } catch (const perception::RegistryError& e) {
    for (const std::string& p : e.problems()) std::cerr << "hcm detect: " << p << "\n";
    return 2;
  }
  const perception::WorkpieceModel* model = registry->Find(options.type);
  if (!model) {
    std::cerr << "hcm detect: --type " << options.type << ": not in " << registry_path << " (it has "
              << registry->Describe() << ")\n";
    return 2;
  }
  perception::DepthCapture capture;
  try {
    if (!options.cloud.empty()) {
      const CloudCapture cloud = ReadCloudCapture(options.cloud, options.cloud_unit_scale);
      std::cout << "hcm detect: " << options.cloud << ": " << cloud.cloud_W.size() << " points"
                << (cloud.organised ? " (organised " + std::to_string(cloud.organised_width) + " x " +
                                          std::to_string(cloud.organised_height) + ")"
                                    : std::string(" (unorganised)"))
                << ", splatted into a " << cloud.capture.intrinsics.width << " x "
                << cloud.capture.intrinsics.height << " depth image (f " << std::fixed << std::setprecision(1)
                << cloud.capture.intrinsics.fx << " px)\n";
      capture = cloud.capture;
    } else {
      capture = ReadDepthCapture(options.depth, options.camera);
    }
  } catch (const std::exception& e) {
    std::cerr << "hcm detect: " << e.what() << "\n";
    return 2;
  }
  const std::string preset =
      options.preset.empty() ? (options.cloud.empty() ? "bin" : "scan") : options.preset;
  auto detector = std::make_shared<perception::WorkDetector>(registry, DetectorPreset(preset));
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::FrameDefinition sensor;
  sensor.id = kSensorFrame;
  sensor.name = "capture";
  sensor.kind = hi::FrameKind::kSensor;
  sensor.parent = 0;
  sensor.X_parent_frame = capture.X_WS;
  frames.Add(sensor);
  hi::FrameDefinition workpiece;
  workpiece.id = kWorkpieceFrame;
  workpiece.name = "workpiece";
  workpiece.kind = hi::FrameKind::kWorkpiece;
  frames.Add(workpiece);
  Eigen::AlignedBox3d box;
  if (options.area.size() == 6) {
    box.extend(Eigen::Vector3d(options.area[0], options.area[1], options.area[2]));
    box.extend(Eigen::Vector3d(options.area[3], options.area[4], options.area[5]));
  } else {
    box = SeenBox(capture);
  }
  hi::Area3D area;
  area.start.frame_id = 0;
  area.end.frame_id = 0;
  area.start.position = {box.min().x(), box.min().y(), box.min().z()};
  area.end.position = {box.max().x(), box.max().y(), box.max().z()};
  perception::WorkDetectionService service(detector, std::make_shared<FixedSource>(capture), frames,
                                           kSensorFrame, kWorkpieceFrame);
  hi::CallOptions call;
  call.timeout_s = 600.0;
  const auto found = service.RecognizeWorkpieces(options.type, area, call);
  if (!found.ok()) {
    std::cerr << "hcm detect: detection failed (" << hi::ToString(found.status.code)
              << "): " << found.status.message << "\n";
    return 2;
  }
  const perception::DetectionReport& report = service.last_report();
  std::cout << std::fixed << "hcm detect: type " << options.type << " (" << model->name
            << "): " << report.detections.size() << " found";
  if (report.detections.empty()) std::cout << " (no workpiece of this type in the area)";
  std::cout << "\n";
  for (std::size_t i = 0; i < report.detections.size(); ++i) {
    const perception::Detection& d = report.detections[i];
    const Eigen::Vector3d t = d.X_SM.translation() * 1e3;
    std::cout << "  " << i << ": position (" << std::setprecision(1) << t.x() << ", " << t.y() << ", "
              << t.z() << ") mm in the camera, support " << std::setprecision(2) << d.support_ratio
              << ", graspability " << d.graspability << (d.grasp ? "" : ", no grasp: " + d.no_grasp_reason)
              << "\n";
  }
  if (!options.json.empty()) {
    std::ofstream out(options.json);
    out << hi::ToJson(*found.value, 2) << "\n";
    if (!out) {
      std::cerr << "hcm detect: cannot write " << options.json << "\n";
      return 2;
    }
  }
  if (!options.overlay.empty()) {
    try {
      DrawOverlay(capture, *model, report, options.overlay);
    } catch (const std::exception& e) {
      std::cerr << "hcm detect: " << e.what() << "\n";
      return 2;
    }
  }
  return 0;
}

}  // namespace

void AddDetectCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<DetectOptions>();
  CLI::App* cmd =
      app.add_subcommand("detect", "Run the work detection on your own depth image or point cloud");
  cmd->add_option("--type", options->type, "workpiece type id (in the registry)")->required();
  auto* depth = cmd->add_option("--depth", options->depth, "16-bit depth PNG (mm x depth_scale)");
  auto* camera =
      cmd->add_option("--camera", options->camera, "camera JSON of the PNG (BOP camera.json style)");
  auto* cloud = cmd->add_option("--cloud", options->cloud, "PLY point cloud (organised or not)");
  cmd->add_option("--cloud-unit-scale", options->cloud_unit_scale,
                  "metres per cloud unit (default 0.001: a cloud in mm)");
  depth->needs(camera);
  camera->needs(depth);
  depth->excludes(cloud);
  cmd->add_option("--area", options->area, "world box to search: X0 Y0 Z0 X1 Y1 Z1 (m)")->expected(6);
  cmd->add_option("--registry", options->registry,
                  "workpiece registry YAML (default: <datasets>/workpieces/parts.yaml)");
  AddDatasetsOption(cmd, &options->datasets);
  cmd->add_option("--json", options->json, "write the WorkpieceRecognitionResultList JSON here");
  cmd->add_option("--overlay", options->overlay, "write the depth image with detections and grasps (PNG)");
  cmd->add_option("--preset", options->preset, "detector settings: bin (depth images) or scan (clouds)")
      ->check(CLI::IsMember({"bin", "scan"}));
  cmd->callback([options, &run] {
    run = [options] {
      if (options->depth.empty() && options->cloud.empty()) {
        std::cerr << "hcm detect: give --depth D.png --camera K.json or --cloud C.ply\n";
        return 2;
      }
      return RunDetect(*options);
    };
  });
}

}  // namespace hcm::apps
