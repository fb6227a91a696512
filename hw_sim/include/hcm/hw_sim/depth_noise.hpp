// Depth noise profiles applied to an ideal render. Seeded and deterministic: the same ideal frame, config
// and generator state give the same noisy image on every platform (hcm's own generator, see
// hcm/geometry/random.hpp).
//
// θ below is the incidence angle: between the surface normal and the reverse viewing ray (0 = facing the
// camera, 90° = grazing), from RenderedFrame::cos_incidence.
//
// Profiles
// - N0 ideal: the render, unchanged.
// - N1 industrial (structured-light / stereo industrial 3D camera): z += N(0, n1_sigma_m²); pixels with
//   θ > n1_max_incidence_deg give no return.
// - N2 Kinect-like (structured light, after Nguyen, Izadi & Lovell, "Modeling Kinect sensor noise for
//   improved 3D reconstruction and tracking", 3DIMPVT 2012), in this order per pixel:
//   1. lateral: the value is taken from the pixel nearest to (u + δu, v + δv), δ ~ N(0, σ_L²) per axis,
//      σ_L(θ) = 0.8 + 0.035·θ/(π/2 − θ) px (θ of the pixel itself);
//   2. dropouts: no return with probability ramping linearly from 0 at n2_dropout_start_deg to 1 at
//      n2_dropout_full_deg (θ of the source pixel); and with probability n2_edge_dropout_probability where
//      the source pixel lies on a depth discontinuity (a 4-neighbour with no return or whose depth differs by
//      more than n2_edge_jump_m);
//   3. axial: σ_z(z, θ) = 0.0012 + 0.0019 (z − 0.4)² m for θ ≤ 60°, plus 0.0001/√z · θ²/(π/2 − θ)² m beyond
//      (the paper's fit, z in metres);
//   4. disparity quantisation: d = f·b/z with f = intrinsics.fx and b = n2_baseline_m, rounded to a
//      multiple of n2_disparity_step_px, back to z = f·b/d. The Nguyen σ_z is the *measured total* noise of
//      the sensor, quantisation included, so step 3 draws σ_pre = √max(σ_z² − q²/12, 0) with q the depth
//      step at z (q = z²·step/(f·b)); the total axial σ then matches σ_z wherever σ_pre ≳ q/2 (z ≲ 1.5 m at
//      the defaults); beyond that quantisation dominates, as on the real sensor;
//   5. range: depths outside [n2_min_range_m, n2_max_range_m] give no return.
//
// The instance mask is never altered: it stays the ground truth of what is visible.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hcm/geometry/random.hpp"
#include "hcm/hw_sim/camera_model.hpp"
#include "hcm/hw_sim/depth_renderer.hpp"

namespace hcm::hw_sim {

enum class NoiseProfile { kN0Ideal, kN1Industrial, kN2KinectLike };

/// "N0", "N1", "N2".
const char* ToString(NoiseProfile profile);

struct DepthNoiseConfig {
  NoiseProfile profile = NoiseProfile::kN0Ideal;

  // N1
  double n1_sigma_m = 0.0002;          // axial σ, metres
  double n1_max_incidence_deg = 75.0;  // beyond: no return

  // N2
  bool n2_lateral = true;              // step 1 (switch off to measure axial noise on slanted planes)
  double n2_dropout_start_deg = 70.0;  // dropout probability 0 here ...
  double n2_dropout_full_deg = 80.0;   // ... and 1 here
  double n2_edge_jump_m = 0.02;        // depth step that counts as a discontinuity
  double n2_edge_dropout_probability = 0.5;
  double n2_baseline_m = 0.075;         // projector–camera baseline (Kinect v1 ≈ 7.5 cm)
  double n2_disparity_step_px = 0.125;  // Kinect v1 reports disparity in 1/8 px
  double n2_min_range_m = 0.4;
  double n2_max_range_m = 4.0;

  bool IsValid(std::string* why = nullptr) const;
};

/// Nguyen et al. axial σ_z(z, θ) in metres (z in metres, θ in radians, clamped just below π/2).
double NguyenAxialSigma(double z, double theta);
/// Nguyen et al. lateral σ_L(θ) in pixels.
double NguyenLateralSigmaPx(double theta);
/// N2 dropout probability for incidence θ (radians) from the grazing-angle ramp alone.
double GrazingDropoutProbability(const DepthNoiseConfig& config, double theta);

/// Applies the noise profile to `ideal`, writing the noisy depth to `out` (resized to match). Reuses its
/// internal scratch buffers across calls. Throws std::invalid_argument for an invalid config or images of
/// mismatched sizes.
class DepthNoise {
 public:
  explicit DepthNoise(DepthNoiseConfig config);
  const DepthNoiseConfig& config() const { return config_; }
  void Apply(const geometry::CameraIntrinsics& intrinsics, const RenderedFrame& ideal, geometry::Rng& rng,
             DepthImage* out);

 private:
  DepthNoiseConfig config_;
  std::vector<std::uint8_t> edge_;  // N2: 1 where the ideal depth has a discontinuity
  double table_fb_ = 0.0;           // f·b the tables below were built for
  std::vector<float> sigma_pre_table_;
  std::vector<float> depth_of_steps_;
};

}  // namespace hcm::hw_sim
