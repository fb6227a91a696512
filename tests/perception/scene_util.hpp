// Test helpers: rendered bin scenes with ground truth (hw_sim's depth camera), converted to perception's
// input.
#pragma once

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <vector>

#include "hcm/geometry/primitives.hpp"
#include "hcm/hw_sim/depth_camera.hpp"
#include "hcm/hw_sim/scene.hpp"
#include "hcm/hw_sim/settle.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/perception/point_cloud.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::perception::testing {

inline std::shared_ptr<const WorkpieceRegistry> Parts() {
  static auto reg = std::make_shared<const WorkpieceRegistry>(
      LoadWorkpieceRegistryFile(std::string(HCM_SOURCE_DIR) + "/datasets/workpieces/parts.yaml"));
  return reg;
}

// Camera 0.7 m above the world origin looking straight down (sensor x = world x, y = −world y).
inline Eigen::Isometry3d TopCamera(double height = 0.7) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X.translation() = Eigen::Vector3d(0, 0, height);
  return X;
}

struct Placed {
  std::uint64_t type = 0;
  Eigen::Isometry3d X_WM = Eigen::Isometry3d::Identity();
};

// Rotation `R` then resting on the plane z = floor_z at (x, y).
inline Eigen::Isometry3d Resting(const geometry::TriangleMesh& mesh, const Eigen::Matrix3d& R, double x,
                                 double y, double floor_z = 0.0) {
  double zmin = 1e9;
  for (const auto& v : mesh.vertices()) zmin = std::min(zmin, (R * v).z());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = Eigen::Vector3d(x, y, floor_z - zmin);
  return X;
}

struct RenderedScene {
  DepthCapture capture;
  hw_sim::DepthFrame frame;
};

inline DepthCapture ToCapture(const hw_sim::DepthFrame& frame, const hw_sim::DepthCameraConfig& cfg) {
  DepthCapture c;
  c.depth = frame.depth.data;
  const auto& k = cfg.intrinsics;
  c.intrinsics = {k.fx, k.fy, k.cx, k.cy, k.width, k.height};
  c.X_WS = cfg.X_WC;
  return c;
}

// Renders the parts over a bin floor (0.40 × 0.30 m, top at z = 0) with optional walls 0.12 m high.
inline RenderedScene Render(const WorkpieceRegistry& reg, const std::vector<Placed>& parts,
                            hw_sim::NoiseProfile noise = hw_sim::NoiseProfile::kN1Industrial,
                            bool walls = false, std::uint64_t seed = 1) {
  static auto floor = std::make_shared<const geometry::TriangleMesh>(geometry::MakeBox({0.40, 0.30, 0.01}));
  static auto wall_x = std::make_shared<const geometry::TriangleMesh>(geometry::MakeBox({0.01, 0.30, 0.12}));
  static auto wall_y = std::make_shared<const geometry::TriangleMesh>(geometry::MakeBox({0.40, 0.01, 0.12}));
  std::vector<std::shared_ptr<const geometry::TriangleMesh>> meshes;
  std::vector<hw_sim::SceneObject> objects;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = Eigen::Vector3d(0, 0, -0.005);
  objects.push_back({floor, X, 0});
  if (walls) {
    for (double s : {-1.0, 1.0}) {
      X.translation() = Eigen::Vector3d(s * 0.205, 0, 0.06);
      objects.push_back({wall_x, X, 0});
      X.translation() = Eigen::Vector3d(0, s * 0.155, 0.06);
      objects.push_back({wall_y, X, 0});
    }
  }
  for (std::size_t i = 0; i < parts.size(); ++i) {
    auto mesh = std::make_shared<const geometry::TriangleMesh>(reg.Find(parts[i].type)->mesh);
    objects.push_back({mesh, parts[i].X_WM, static_cast<std::uint16_t>(i + 1)});
  }
  hw_sim::DepthCameraConfig cfg;
  cfg.X_WC = TopCamera();
  cfg.noise.profile = noise;
  cfg.seed = seed;
  hw_sim::DepthCamera cam(cfg);
  RenderedScene out;
  out.frame = cam.Capture(objects);
  out.capture = ToCapture(out.frame, cfg);
  return out;
}

// A settled pile (hw_sim's Bullet settling) in a bin 0.40 × 0.30 × 0.15 m (outer; 1 cm walls and floor,
// interior floor at z = 0.01) under TopCamera(), rendered with `noise`, with the ground truth per part:
// pose and visible fraction (its pixels in the pile / its pixels rendered alone, as BOP's visib_fract).
struct PileScene {
  DepthCapture capture;
  std::vector<Placed> parts;
  std::vector<double> visible_fraction;
};

inline PileScene RenderPile(const WorkpieceRegistry& reg,
                            const std::vector<std::pair<std::uint64_t, int>>& fill, std::uint64_t seed,
                            hw_sim::NoiseProfile noise = hw_sim::NoiseProfile::kN1Industrial) {
  hw_sim::Scene world;
  hw_sim::Container bin;
  bin.name = "bin";
  bin.role = "bin";
  bin.outer_size = Eigen::Vector3d(0.40, 0.30, 0.15);
  world.AddContainer(bin);
  std::map<std::uint64_t, std::shared_ptr<const geometry::TriangleMesh>> meshes;
  for (const auto& [type, count] : fill) {
    const WorkpieceModel& m = *reg.Find(type);
    meshes[type] = std::make_shared<const geometry::TriangleMesh>(m.mesh);
    world.AddPartType(hw_sim::PartType::FromMesh(type, m.name, m.mesh, 0.05));
  }
  std::uint64_t s = seed;
  for (const auto& [type, count] : fill) hw_sim::FillContainerSettled(world, "bin", type, count, s++);
  std::vector<hw_sim::SceneObject> objects;
  for (const auto& solid : world.solids()) {
    auto mesh = std::make_shared<const geometry::TriangleMesh>(
        solid.shape == hw_sim::SolidShape::kBox ? geometry::MakeBox(solid.size)
                                                : geometry::MakeCylinder(solid.radius, solid.length));
    objects.push_back({mesh, solid.X_WS, 0});
  }
  PileScene out;
  for (const auto& part : world.parts()) {
    objects.push_back({meshes.at(part.type), part.X_WP, static_cast<std::uint16_t>(out.parts.size() + 1)});
    out.parts.push_back({part.type, part.X_WP});
  }
  hw_sim::DepthCameraConfig cfg;
  cfg.X_WC = TopCamera();
  cfg.noise.profile = noise;
  cfg.seed = seed;
  hw_sim::DepthCamera cam(cfg);
  const hw_sim::DepthFrame frame = cam.Capture(objects);
  out.capture = ToCapture(frame, cfg);
  std::vector<int> in_pile(out.parts.size() + 1, 0);
  for (auto id : frame.truth.instance.data) ++in_pile[id];
  cfg.noise.profile = hw_sim::NoiseProfile::kN0Ideal;
  hw_sim::DepthCamera ideal(cfg);
  for (std::size_t i = 0; i < out.parts.size(); ++i) {
    const hw_sim::SceneObject alone[] = {objects[objects.size() - out.parts.size() + i]};
    const hw_sim::DepthFrame f = ideal.Capture(alone);
    int n = 0;
    for (auto id : f.truth.instance.data) n += id != 0;
    out.visible_fraction.push_back(n > 0 ? static_cast<double>(in_pile[i + 1]) / n : 0.0);
  }
  return out;
}

// Tests judge behaviour, not wall-clock time: a budget no loaded CI machine exceeds.
inline interface::CallOptions Relaxed() {
  interface::CallOptions o;
  o.timeout_s = 600.0;
  return o;
}

inline Eigen::AlignedBox3d BinArea() {
  return Eigen::AlignedBox3d(Eigen::Vector3d(-0.2, -0.15, -0.01), Eigen::Vector3d(0.2, 0.15, 0.25));
}

}  // namespace hcm::perception::testing
