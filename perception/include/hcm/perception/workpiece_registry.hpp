// Workpiece registry: workpiece type ID → model (mesh in metres), symmetries, grasp set and the end-effector
// geometry used for interference checks. Loaded from YAML (datasets/workpieces/*.yaml).
//
// Frames: everything per workpiece is in its model frame M (the mesh's own frame). Grasp poses are TCP poses
// X_MG with the TCP z axis pointing *into* the part along the approach (a vacuum cup's axis; a jaw's approach
// direction) — the convention of interface::WorkpieceRecognitionResult::grasp_pose.
//
// YAML (lengths in `units`, "m" or "mm", default "m"; angles in degrees):
//   units: mm
//   end_effector: {cup_radius: 8, cup_length: 20, body_radius: 30, body_length: 100,
//                  finger_width: 10, finger_depth: 10, finger_length: 40,
//                  max_opening: 80, opening_margin: 10}                         # defaults for every part
//   workpieces:
//     - id: 1
//       name: box
//       shape: {type: box, size: [60, 40, 20]}           # or cylinder/pin/washer/hex_nut/l_bracket/t_pipe
//       # mesh: {file: pinion.stl, unit_scale: 0.001, scale_to_diameter: 80, center: true}  (path relative
//       #        to the YAML file; the file's numbers are in `units` unless unit_scale (file unit → m)
//       #        says otherwise; scale_to_diameter rescales the mesh so its diameter is that length;
//       #        center (default true) moves the bounding box's centre to the origin)
//       mass: 0.1                      # kg; or density: 2700 (kg/m³, the default) × the mesh's volume
//       symmetries:                    # absent: found from the mesh (part_analysis.hpp); `none`: none
//         discrete: [{axis: [0, 0, 1], order: 2}, [16 numbers: row-major 4×4, translation in units]]
//         continuous: [{axis: [0, 0, 1], offset: [0, 0, 0]}]            # BOP models_info.json style
//       grasps:                        # absent: generated from the mesh (part_analysis.hpp)
//         vacuum: [{point: [0, 0, 10], normal: [0, 0, 1]}]   # outward surface normal at the contact
//         parallel_jaw: [{center: [0, 0, 0], closing_axis: [1, 0, 0], approach: [0, 0, -1], width: 40}]
//       end_effector: {...}                                  # optional per-part override
// Shape parameters (units as above): box size[3]; cylinder/pin radius, length, chamfer (pin, optional);
// washer outer_radius, inner_radius, thickness; hex_nut across_flats, thickness, hole_radius; l_bracket
// leg_x, leg_z, width, thickness; t_pipe outer_radius, inner_radius, run_length, branch_length.
//
// Every grasp, written or generated, passes CheckVacuumGrasp / CheckJawGrasp (contact on the surface, tool
// clear of the part). A part must measure between 1 mm and 1 m across (a units mistake otherwise).
//
// Errors: LoadWorkpieceRegistry* throw RegistryError listing every problem (one per workpiece entry, and
// the file-level ones), each naming the file, the line and the YAML key path (e.g.
// "parts.yaml:23: workpieces[2].grasps.vacuum[0].normal: expected 3 numbers"); problems() has them apart.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"

namespace hcm::perception {

class RegistryError : public std::runtime_error {
 public:
  explicit RegistryError(const std::string& message) : std::runtime_error(message), problems_{message} {}
  explicit RegistryError(std::vector<std::string> problems);
  // One line per problem ("file:line: key: reason").
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

// The 1-based line of the node at `key_path` ("workpieces[2].grasps.vacuum[0]", "cell.bins[0].size") in the
// YAML text, or of its deepest existing ancestor; 0 when the text does not parse.
int YamlLineOfKey(const std::string& yaml_text, const std::string& key_path);

struct ContinuousSymmetry {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();   // unit
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // a point on the axis, m
};

// The TCP frame of a grasp: origin at `origin`, z along `z` (normalised; into the part), x as close to
// `x_hint` as possible (any x orthogonal to z when the hint is parallel to it), y = z × x.
Eigen::Isometry3d TcpFrameWithZ(const Eigen::Vector3d& origin, const Eigen::Vector3d& z,
                                const Eigen::Vector3d& x_hint);

struct VacuumGrasp {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();    // contact point on the surface, m
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // outward surface normal there (unit)
};

struct ParallelJawGrasp {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();         // between the jaw tips, m
  Eigen::Vector3d closing_axis = Eigen::Vector3d::UnitX();  // jaws close along ±this (unit)
  Eigen::Vector3d approach = -Eigen::Vector3d::UnitZ();     // the gripper moves along this to reach (unit)
  double width = 0.0;                                       // jaw opening needed at the part, m
};

// End-effector geometry for interference checks, all in metres. A vacuum tool is a cup (cylinder of
// cup_radius, cup_length from the contact outward) below a body cylinder (body_radius, body_length). A
// parallel-jaw tool is two fingers (finger_width along the closing axis × finger_depth × finger_length along
// the approach) below the same body.
struct EndEffectorGeometry {
  double cup_radius = 0.008;
  double cup_length = 0.020;
  double body_radius = 0.030;
  double body_length = 0.100;
  double finger_width = 0.010;
  double finger_depth = 0.012;
  double finger_length = 0.040;
  double max_opening = 0.080;     // the jaw's stroke: widest opening between the fingers
  double opening_margin = 0.010;  // the jaws open this much wider than the part before closing
  // Where a robot's own jaw differs from the generic one (set from its collision model, e.g. by
  // apps::JawEndEffector; not read from the registry YAML): the fingertips' height above the TCP along the
  // approach (m; negative: they reach past it), and the fingers' fixed inner gap before closing (m; 0: they
  // open to the grasp width).
  double finger_tip_height = -0.012;
  double finger_gap = 0.0;
  // The fingers' inner faces' distance from the closing centre before closing, for a grasp `jaw_width` wide.
  double FingerInner(double jaw_width) const { return finger_gap > 0 ? 0.5 * finger_gap : 0.5 * jaw_width; }
  bool IsValid(std::string* why = nullptr) const;
};

struct WorkpieceModel {
  std::uint64_t id = 0;
  std::string name;
  std::string source;                                  // "box(...)" or the mesh file, for messages
  geometry::TriangleMesh mesh;                         // metres, frame M
  double diameter = 0.0;                               // largest distance between two vertices, m
  std::vector<Eigen::Isometry3d> symmetries_discrete;  // each maps the model onto itself (identity excluded)
  std::vector<ContinuousSymmetry> symmetries_continuous;
  bool symmetries_found = false;  // found from the mesh (FindSymmetries), not given in the YAML
  double mass = 0.1;              // kg
  std::vector<VacuumGrasp> vacuum_grasps;
  std::vector<ParallelJawGrasp> jaw_grasps;
  bool grasps_generated = false;  // generated from the mesh (GenerateVacuumGrasps / GenerateJawGrasps)
  EndEffectorGeometry end_effector;

  // Every symmetry transform, identity first, with continuous symmetries discretised into `steps` rotations
  // (combined with the discrete ones). The set used for symmetry-aware errors and grasp selection.
  std::vector<Eigen::Isometry3d> SymmetryTransforms(int continuous_steps = 12) const;
};

class WorkpieceRegistry {
 public:
  void Add(WorkpieceModel model);  // throws RegistryError on a duplicate id
  const WorkpieceModel* Find(std::uint64_t id) const;
  std::vector<std::uint64_t> Ids() const;
  std::size_t size() const { return models_.size(); }
  // "1 (box), 2 (pin), ..." for messages.
  std::string Describe() const;

 private:
  std::map<std::uint64_t, WorkpieceModel> models_;
};

WorkpieceRegistry LoadWorkpieceRegistryFile(const std::filesystem::path& path);
// `base_dir` resolves relative mesh paths; `name` prefixes messages.
WorkpieceRegistry LoadWorkpieceRegistryString(const std::string& yaml,
                                              const std::filesystem::path& base_dir = ".",
                                              const std::string& name = "<string>");

// Symmetry-aware errors between two poses of one model (m): MSSD = min over symmetries S of the max over
// the model's vertices of |X_est S v − X_gt v|; ADD = mean over vertices of |X_est v − X_gt v| (no
// symmetries).
double Mssd(const WorkpieceModel& model, const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt);
double Add(const std::vector<Eigen::Vector3d>& points, const Eigen::Isometry3d& X_est,
           const Eigen::Isometry3d& X_gt);

}  // namespace hcm::perception
