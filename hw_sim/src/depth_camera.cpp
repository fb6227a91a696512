#include "hcm/hw_sim/depth_camera.hpp"

#include <stdexcept>

namespace hcm::hw_sim {
namespace {
DepthCameraConfig Validated(DepthCameraConfig config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("DepthCamera '" + config.name + "': " + why);
  return config;
}

std::uint64_t Mix(std::uint64_t seed, std::uint64_t k) {
  std::uint64_t z = seed ^ (k + 0x9E3779B97F4A7C15ull + (seed << 6) + (seed >> 2));
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
}  // namespace

bool DepthCameraConfig::IsValid(std::string* why) const {
  std::string inner;
  auto fail = [&](const std::string& prefix) {
    if (why) *why = prefix + inner;
    return false;
  };
  if (!intrinsics.IsValid(&inner)) return fail("intrinsics.");
  if (!render.IsValid(&inner)) return fail("render.");
  if (!noise.IsValid(&inner)) return fail("noise.");
  if (!X_WC.matrix().allFinite()) {
    inner = "X_WC must be finite";
    return fail("");
  }
  const double ortho = (X_WC.linear().transpose() * X_WC.linear() - Eigen::Matrix3d::Identity()).norm();
  if (ortho > 1e-6 || X_WC.linear().determinant() < 0.0) {
    inner = "X_WC's rotation must be orthonormal and proper";
    return fail("");
  }
  return true;
}

DepthCamera::DepthCamera(DepthCameraConfig config)
    : config_(Validated(std::move(config))), renderer_(config_.render), noise_(config_.noise) {}

void DepthCamera::Reseed(std::uint64_t seed) {
  config_.seed = seed;
  next_sequence_ = 0;
}

void DepthCamera::Capture(std::span<const SceneObject> scene, DepthFrame* out) {
  renderer_.Render(config_.intrinsics, config_.X_WC, scene, &out->truth);
  out->sequence = next_sequence_++;
  out->X_WC = config_.X_WC;
  geometry::Rng rng(Mix(config_.seed, out->sequence));
  noise_.Apply(config_.intrinsics, out->truth, rng, &out->depth);
}

DepthFrame DepthCamera::Capture(std::span<const SceneObject> scene) {
  DepthFrame frame;
  Capture(scene, &frame);
  return frame;
}

}  // namespace hcm::hw_sim
