// Discharge detection: a free placement pose for a workpiece inside a candidate area (world box).
//
// Method: the depth points inside the area (world frame) → the floor plane by RANSAC (the plane most aligned
// with world up) → an occupancy image over the area's x-y extent at `cell` resolution: a cell is free when it
// holds floor points and nothing higher than `occupied_height` above the floor; cells with nothing observed
// and the area's border count as occupied → OpenCV distance transform → the free cell farthest from anything
// occupied. It fits when that distance ≥ footprint radius + margin; the footprint radius is the part's
// largest horizontal extent from its centre in its resting pose (model frame z up, lying on its lowest
// point), or `default_footprint_radius` without a type.
//
// Result: the model frame resting on the floor at that cell, z = world up, in the sensor frame.
// confidence = clamp(0.5 + 0.5 · (clearance − needed) / needed, 0.5, 1) for a fit (more room → more
// confident), where clearance is the distance-transform value and needed = radius + margin. Errors: kNotFound
// (unknown type), kInvalidArgument (bad capture), kFailed "no floor plane found" / "no free place: ..." with
// the numbers (a full tray).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>

#include "hcm/interface/frames.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/perception/point_cloud.hpp"
#include "hcm/perception/work_detector.hpp"
#include "hcm/perception/workpiece_registry.hpp"

namespace hcm::perception {

struct DischargeConfig {
  double cell = 0.002;                     // m
  double plane_threshold = 0.003;          // m
  double occupied_height = 0.004;          // m above the floor
  double margin = 0.003;                   // m added to the footprint radius
  double default_footprint_radius = 0.02;  // m, without a workpiece type
  Eigen::Vector3d world_up = Eigen::Vector3d::UnitZ();
  bool IsValid(std::string* why = nullptr) const;
};

struct DischargePlacement {
  Eigen::Isometry3d X_SM = Eigen::Isometry3d::Identity();  // placed model frame in the sensor frame
  Eigen::Isometry3d X_WM = Eigen::Isometry3d::Identity();  // the same in the world
  double confidence = 0.0;
  double clearance = 0.0;  // m, free radius at the chosen place
  double needed = 0.0;     // m, footprint radius + margin
};

struct DischargeOutcome {
  interface::CallStatus status;
  std::optional<DischargePlacement> placement;
};

class DischargeDetector {
 public:
  // Throws std::invalid_argument for a null registry or an invalid config.
  DischargeDetector(std::shared_ptr<const WorkpieceRegistry> registry, DischargeConfig config = {});
  DischargeOutcome Detect(const DepthCapture& capture, const Eigen::AlignedBox3d& area_W,
                          std::optional<std::uint64_t> workpiece_type_id) const;

 private:
  std::shared_ptr<const WorkpieceRegistry> registry_;
  DischargeConfig config_;
};

// The interface::DischargeDetection port (areas in world positions of `frames`, results in `sensor_frame`).
class DischargeDetectionService : public interface::DischargeDetection {
 public:
  DischargeDetectionService(std::shared_ptr<DischargeDetector> detector, std::shared_ptr<DepthSource> source,
                            interface::FrameRegistry frames, interface::FrameId sensor_frame);
  interface::CallResult<interface::DischargePositionResult> DetectDischargePosition(
      const interface::Area3D& candidate_area, std::optional<interface::WorkpieceTypeId> workpiece_type_id,
      const interface::CallOptions& options) override;

 private:
  std::shared_ptr<DischargeDetector> detector_;
  std::shared_ptr<DepthSource> source_;
  interface::FrameRegistry frames_;
  interface::FrameId sensor_frame_;
};

}  // namespace hcm::perception
