// A simulated depth camera: pose, intrinsics, renderer and noise profile, capturing on trigger.
//
// Determinism: capture k (k = 0, 1, … counted since construction or the last Reseed) draws its noise from a
// generator seeded with a hash of (seed, k), so a given capture is reproducible on its own: two cameras with
// the same config produce identical sequences, and a different seed gives different noise.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>

#include "hcm/hw_sim/camera_model.hpp"
#include "hcm/hw_sim/depth_noise.hpp"
#include "hcm/hw_sim/depth_renderer.hpp"

namespace hcm::hw_sim {

struct DepthCameraConfig {
  std::string name = "depth_camera";
  geometry::CameraIntrinsics intrinsics;                   // default 640×480, see geometry::CameraIntrinsics
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  // camera in world; C: x right, y down, z forward
  RenderOptions render;
  DepthNoiseConfig noise;  // default N0
  std::uint64_t seed = 1;

  /// False with a reason naming the offending field (e.g. "intrinsics.fx must be ...").
  bool IsValid(std::string* why = nullptr) const;
};

/// One capture: the sensor's output (`depth`, with noise) and the ground truth it came from.
struct DepthFrame {
  std::uint64_t sequence = 0;  // capture index k
  double stamp_s = 0.0;  // simulated time of the exposure (set by World::Capture; 0 when captured directly)
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  DepthImage depth;  // noisy depth, metres along z, 0 = no return
  /// Ground truth: the ideal (N0) depth, the visible instance per pixel (not affected by dropouts) and the
  /// incidence cos θ per pixel.
  RenderedFrame truth;
};

class DepthCamera {
 public:
  /// Throws std::invalid_argument ("DepthCamera '<name>': <why>") for an invalid config.
  explicit DepthCamera(DepthCameraConfig config);

  const DepthCameraConfig& config() const { return config_; }
  const geometry::CameraIntrinsics& intrinsics() const { return config_.intrinsics; }
  const Eigen::Isometry3d& pose() const { return config_.X_WC; }
  void SetPose(const Eigen::Isometry3d& X_WC) { config_.X_WC = X_WC; }
  /// Restarts the capture count with a new seed.
  void Reseed(std::uint64_t seed);
  std::uint64_t captures() const { return next_sequence_; }

  /// Renders `scene` and applies the noise profile into `out` (its buffers are reused: no allocation after
  /// the first capture of a given size).
  void Capture(std::span<const SceneObject> scene, DepthFrame* out);
  DepthFrame Capture(std::span<const SceneObject> scene);

 private:
  DepthCameraConfig config_;
  DepthRenderer renderer_;
  DepthNoise noise_;
  std::uint64_t next_sequence_ = 0;
};

}  // namespace hcm::hw_sim
