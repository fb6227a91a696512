// Ground truth for grasps and placements, shared by the generator (which annotates it) and the evaluator
// (which scores against it).
//
// Grasp set: every vacuum and parallel-jaw grasp of a model (TCP pose X_MG, z into the part, built as
// perception builds it: vacuum z = −normal, x from the model's x; jaw z = approach, x = closing axis) under
// every symmetry of the model (continuous ones discretised). A grasp is *feasible in the true scene* when its
// tool volume is free of every true surface (bin/tray solids and all parts, distractors included) and its
// approach is within the tilt limit of world up. Tool volumes (metres, TCP frame G, outward = −z):
//   vacuum: cup cylinder (cup_radius + margin) over z ∈ [−cup_length, −gap], body cylinder (body_radius +
//           margin) over z ∈ [−cup_length − body_length, −cup_length];
//   jaw:    two open finger boxes, |x| ∈ [width/2 + gap, width/2 + gap + finger_width + margin],
//           |y| ≤ finger_depth/2 + margin, z ∈ ±finger_length/2 (centred on the TCP), and the body cylinder
//           over z ∈ [−finger_length/2 − body_length, −finger_length/2].
// True surfaces are dense surface samples (≈ 3 mm spacing on solids, ≈ 2 mm on parts).
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "hcm/eval/metrics.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::eval {

struct ModelGrasp {
  interface::GripperKind kind = interface::GripperKind::kVacuum;
  int index = 0;                                           // into the model's vacuum_grasps / jaw_grasps
  int symmetry = 0;                                        // into MetricModel::Enumerate(kGraspSymmetrySteps)
  Eigen::Isometry3d X_MG = Eigen::Isometry3d::Identity();  // TCP in the model frame
  double width = 0.0;                                      // jaw opening, m
};

inline constexpr int kGraspSymmetrySteps = 36;  // continuous symmetries discretised at 10°

// Every grasp of `model` under every symmetry of `symmetries`.
std::vector<ModelGrasp> GraspSet(const perception::WorkpieceModel& model, const MetricModel& symmetries);

// The true geometry of a scene as surface points in the world frame.
struct TrueScene {
  std::vector<Eigen::Vector3d> points_W;
  void AddMesh(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_WM, double spacing);
  void AddBox(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WB, double spacing);
};

struct GraspCheckOptions {
  double gap = 0.003;        // m above the contact where the tool volume starts
  double margin = 0.001;     // m added to tool radii
  double max_tilt_deg = 60;  // between the tool's outward axis (−z) and world up
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
};

// Angle (deg) between the tool's outward axis −z of X_WG and world up.
double GraspTiltDeg(const Eigen::Isometry3d& X_WG, const Eigen::Vector3d& world_up);
// True when the tool volume at X_WG contains a true surface point, or the tilt exceeds the limit.
bool GraspBlocked(const TrueScene& scene, const perception::EndEffectorGeometry& ee,
                  interface::GripperKind kind, double width, const Eigen::Isometry3d& X_WG,
                  const GraspCheckOptions& options = {});

// Transfer error of an executed grasp against a ground-truth grasp set: the executed TCP expressed in the
// true part frame (X_MG_exec = X_WM_true⁻¹ · X_WG) compared with every grasp of the same kind; the smallest
// position error among grasps whose approach axes agree within `max_angle_deg` (jaws: closing axes too, up
// to sign). nullopt when no grasp of the kind agrees in angle.
struct Transfer {
  double position = 0.0;  // m
  double angle_deg = 0.0;
  int grasp = -1;  // index into the set
};
std::optional<Transfer> TransferError(const std::vector<ModelGrasp>& set, interface::GripperKind kind,
                                      const Eigen::Isometry3d& X_MG_exec, double max_angle_deg = 10.0);

}  // namespace hcm::eval
