// CellConfig: the description of a simulated cell, read from YAML (datasets/cells/default.yaml documents
// every key). All lengths in metres, angles in radians, times in seconds, masses in kg; poses are
// {position: [x, y, z], rpy: [roll, pitch, yaw]} (R = Rz(yaw)·Ry(pitch)·Rx(roll)) in the world frame.
//
// Loading validates everything and throws CellConfigError whose message starts with the key path, e.g.
// "cell.bins[0].size: expected 3 positive numbers". Unknown keys are rejected too (typos must not pass
// silently): "cell.bins[0].sise: unknown key".
//
// The cameras are only parsed and stored here (the depth camera classes own their behaviour).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hcm/hw_sim/people.hpp"
#include "hcm/hw_sim/surrounding_sensor.hpp"
#include "hcm/hw_sim/ws_sensor.hpp"
#include "hcm/interface/types.hpp"

namespace hcm::hw_sim {

class CellConfigError : public std::runtime_error {
 public:
  explicit CellConfigError(const std::string& message) : std::runtime_error(message), problems_{message} {}
  explicit CellConfigError(std::vector<std::string> problems);
  // One line per problem ("file:line: key: reason"); what() joins them with newlines.
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

struct RobotSpec {
  std::string urdf;  // relative to the datasets directory (or absolute)
  Eigen::Isometry3d X_W_base = Eigen::Isometry3d::Identity();
  interface::GripperKind end_effector = interface::GripperKind::kVacuum;
  std::vector<double> initial_q;      // empty: the plant's default
  double mass_scale = 1.0;            // the true plant's masses/inertias relative to the URDF (> 0)
  double unknown_payload_mass = 0.0;  // kg at the TCP, unknown to the controller (≥ 0)
  double viscous = 0.0;               // N·m·s/rad on every joint (≥ 0)
  double coulomb = 0.0;               // N·m on every joint (≥ 0)
  double encoder_resolution = 0.0;
  double encoder_noise = 0.0;
  double velocity_noise = 0.0;
  bool command_delay = false;
  // Loading the URDF (robot::LoadOptions; checked when the world is built, before the URDF is read).
  // package:// lookup directories, relative to the datasets directory (or absolute), searched before
  // $HCM_PACKAGE_PATH (YAML `package_path: [dir, ...]`).
  std::vector<std::string> package_path;
  bool allow_zero_mass_links = false;  // mass="0" links are massless frames (e.g. MotionBenchMaker URDFs)
  // X_tip_tcp, overriding the limits YAML's tool section (YAML `tool_offset: {position: [...], rpy: [...]}`).
  std::optional<Eigen::Isometry3d> tool_offset;
  double mesh_cover_excess = 0.01;  // m, how far mesh links' sphere covers may reach beyond the mesh (> 0)
  // Per link, replacing mesh_cover_excess (YAML `mesh_cover_excess_links: {link: m, ...}`), e.g. a tighter
  // cover for the tool, whose spheres are the grasp planner's tool model.
  std::map<std::string, double> mesh_cover_excess_links;
};

struct ContainerSpec {
  std::string name;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // centre of the outer bottom face
  Eigen::Vector3d size = Eigen::Vector3d::Zero();          // outer
  double wall = 0.01;
  double floor = 0.01;
  int pockets_x = 1, pockets_y = 1;  // YAML `pockets: [columns, rows]` (a kitting tray); 1 × 1 = none
  double divider = 0.004;            // m, YAML `divider`: the pockets' divider thickness
};

struct ObstacleSpec {
  std::string name;
  SolidShape shape = SolidShape::kBox;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();  // box
  double radius = 0.0, length = 0.0;               // cylinder
  std::string mesh;                                // mesh: PLY/OFF path relative to the datasets directory
  double mesh_scale = 1.0;                         // mesh: multiplies the file's coordinates into metres
  double appear_s = -std::numeric_limits<double>::infinity();
  double vanish_s = std::numeric_limits<double>::infinity();
  bool known = true;  // known obstacles are part of the static cell; unknown ones are seen by the WS sensor
};

struct CameraSpec {
  std::string name;
  interface::FrameId frame_id = 10;
  Eigen::Isometry3d X_world_camera = Eigen::Isometry3d::Identity();
  int width = 640, height = 480;
  double fx = 600.0, fy = 600.0, cx = 319.5, cy = 239.5;
  double rate_hz = 0.0;       // 0: capture on trigger; > 0: streams, World::Capture gives the newest exposure
  std::string noise_profile;  // empty: the cell's
};

// A part type of the cell: an id of the workpiece registry (CellConfig::workpiece_registry), where the part
// is defined (mesh, units, mass, symmetries, grasps; perception/workpiece_registry.hpp).
struct WorkpieceTypeRef {
  interface::WorkpieceTypeId id = 0;
  std::string name;  // optional; when given, must be the registry's name for the id
};

struct FillSpec {
  std::string container;
  interface::WorkpieceTypeId type = 0;
  int count = 0;
};

struct CellConfig {
  std::string name = "cell";
  std::uint64_t seed = 1;
  std::string noise_profile = "N1";
  double rate_hz = 1000.0;  // world step rate
  RobotSpec robot;
  std::optional<ContainerSpec> table;  // a box: pose is its top centre, size its extent
  std::vector<ContainerSpec> bins;
  std::vector<ContainerSpec> trays;
  std::vector<ObstacleSpec> obstacles;
  std::vector<CameraSpec> cameras;
  // Relative to the datasets directory (or absolute): the one definition of every part.
  std::string workpiece_registry = "workpieces/parts.yaml";
  std::vector<WorkpieceTypeRef> workpiece_types;  // `types` and every type a fill names
  std::vector<FillSpec> fills;
  bool settle_with_physics =
      false;  // workpieces.placement: "physics" (Bullet, settle.hpp) or "drop" (default)
  std::vector<HumanConfig> people;
  SurroundingSensorConfig surrounding;
  interface::AreaSettingList initial_areas;  // set on the surrounding sensor at start (world frame)
  WsSensorConfig ws;
};

// Parse + validate. Throw CellConfigError listing every problem found ("<name>:<line>: <key path>: <what was
// expected>"; a list entry with a problem is skipped and the next one parsed, so all of them show).
// Part types are checked against the registry where it is loaded (World, `hcm cell check`).
CellConfig LoadCellYamlString(std::string_view text, const std::string& name = "(yaml)");
CellConfig LoadCellYamlFile(const std::string& path);  // "<path>: cannot open" when unreadable

// The embedded default cell (datasets/cells/default.yaml compiled into the library).
std::string_view DefaultCellYaml();
CellConfig LoadDefaultCell();

// Where URDFs, meshes and the registry are looked up: $HCM_DATASETS_DIR when set, else the source tree's
// datasets/ (the `hcm` commands' --datasets DIR sets the variable).
std::string DefaultDatasetsDir();

}  // namespace hcm::hw_sim
