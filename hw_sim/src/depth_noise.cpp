#include "hcm/hw_sim/depth_noise.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace hcm::hw_sim {
namespace {
constexpr double kHalfPi = 0.5 * std::numbers::pi;
constexpr double kDeg = std::numbers::pi / 180.0;

// σ_L as a function of cos θ, tabulated (1024 intervals, linear interpolation): saves an acos per pixel.
// Interpolation error < 1e-4 px for θ ≤ 80° (where N2 still returns depth).
constexpr int kLateralTable = 1024;
struct LateralTable {
  float values[kLateralTable + 1];
  LateralTable() {
    for (int i = 0; i <= kLateralTable; ++i) {
      values[i] = static_cast<float>(NguyenLateralSigmaPx(std::acos(static_cast<double>(i) / kLateralTable)));
    }
  }
};
const double kLateralSigmaFrontal = 0.8;

double LateralSigmaFromCos(float c) {
  static const LateralTable table;
  const float x = std::clamp(c, 0.0f, 1.0f) * kLateralTable;
  const int i = std::min(static_cast<int>(x), kLateralTable - 1);
  const float t = x - static_cast<float>(i);
  return table.values[i] + t * (table.values[i + 1] - table.values[i]);
}
}  // namespace

const char* ToString(NoiseProfile profile) {
  switch (profile) {
    case NoiseProfile::kN0Ideal:
      return "N0";
    case NoiseProfile::kN1Industrial:
      return "N1";
    case NoiseProfile::kN2KinectLike:
      return "N2";
  }
  return "?";
}

bool DepthNoiseConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  auto positive = [](double x) { return std::isfinite(x) && x > 0.0; };
  auto angle = [](double deg) { return std::isfinite(deg) && deg >= 0.0 && deg <= 90.0; };
  if (!(std::isfinite(n1_sigma_m) && n1_sigma_m >= 0.0)) return fail("n1_sigma_m must be finite and >= 0");
  if (!angle(n1_max_incidence_deg)) return fail("n1_max_incidence_deg must be in [0, 90]");
  if (!angle(n2_dropout_start_deg) || !angle(n2_dropout_full_deg) ||
      n2_dropout_full_deg <= n2_dropout_start_deg) {
    return fail("n2_dropout_start_deg < n2_dropout_full_deg, both in [0, 90], required");
  }
  if (!positive(n2_edge_jump_m)) return fail("n2_edge_jump_m must be finite and > 0");
  if (!(n2_edge_dropout_probability >= 0.0 && n2_edge_dropout_probability <= 1.0)) {
    return fail("n2_edge_dropout_probability must be in [0, 1]");
  }
  if (!positive(n2_baseline_m)) return fail("n2_baseline_m must be finite and > 0");
  if (!positive(n2_disparity_step_px)) return fail("n2_disparity_step_px must be finite and > 0");
  if (!(std::isfinite(n2_min_range_m) && n2_min_range_m >= 0.0 && std::isfinite(n2_max_range_m) &&
        n2_max_range_m > n2_min_range_m)) {
    return fail("0 <= n2_min_range_m < n2_max_range_m (finite) required");
  }
  return true;
}

double NguyenAxialSigma(double z, double theta) {
  const double base = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
  const double limit = 60.0 * kDeg;
  if (theta <= limit) return base;
  const double th = std::min(theta, kHalfPi - 1e-3);
  const double g = th / (kHalfPi - th);
  return base + 0.0001 / std::sqrt(z) * g * g;
}

double NguyenLateralSigmaPx(double theta) {
  const double th = std::clamp(theta, 0.0, kHalfPi - 1e-3);
  return 0.8 + 0.035 * th / (kHalfPi - th);
}

double GrazingDropoutProbability(const DepthNoiseConfig& config, double theta) {
  const double t0 = config.n2_dropout_start_deg * kDeg, t1 = config.n2_dropout_full_deg * kDeg;
  return std::clamp((theta - t0) / (t1 - t0), 0.0, 1.0);
}

DepthNoise::DepthNoise(DepthNoiseConfig config) : config_(config) {
  std::string why;
  if (!config_.IsValid(&why)) throw std::invalid_argument("DepthNoiseConfig: " + why);
}

void DepthNoise::Apply(const geometry::CameraIntrinsics& k, const RenderedFrame& ideal, geometry::Rng& rng,
                       DepthImage* out) {
  const int w = ideal.depth.width, h = ideal.depth.height;
  if (w != k.width || h != k.height || ideal.cos_incidence.width != w || ideal.cos_incidence.height != h) {
    throw std::invalid_argument("DepthNoise::Apply: image sizes do not match the intrinsics");
  }
  const float* const z_in = ideal.depth.data.data();
  const float* const cos_in = ideal.cos_incidence.data.data();
  out->Reset(w, h, 0.0f);
  float* const z_out = out->data.data();
  const std::size_t n = ideal.depth.size();

  switch (config_.profile) {
    case NoiseProfile::kN0Ideal:
      std::copy(z_in, z_in + n, z_out);
      return;

    case NoiseProfile::kN1Industrial: {
      const float cos_min = static_cast<float>(std::cos(config_.n1_max_incidence_deg * kDeg));
      const double sigma = config_.n1_sigma_m;
      for (std::size_t i = 0; i < n; ++i) {
        if (!(z_in[i] > 0.0f) || cos_in[i] < cos_min) continue;
        z_out[i] = static_cast<float>(z_in[i] + sigma * rng.Gaussian());
      }
      return;
    }

    case NoiseProfile::kN2KinectLike:
      break;
  }

  // N2. Discontinuity map of the ideal depth.
  edge_.assign(n, 0);
  const float jump = static_cast<float>(config_.n2_edge_jump_m);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      const float z = z_in[i];
      if (!(z > 0.0f)) continue;
      auto differs = [&](std::size_t j) { return !(z_in[j] > 0.0f) || std::abs(z_in[j] - z) > jump; };
      if ((u > 0 && differs(i - 1)) || (u + 1 < w && differs(i + 1)) || (v > 0 && differs(i - w)) ||
          (v + 1 < h && differs(i + w))) {
        edge_[i] = 1;
      }
    }
  }
  const double fb = k.fx * config_.n2_baseline_m;
  const double step = config_.n2_disparity_step_px;
  const double p_edge = config_.n2_edge_dropout_probability;
  const double cos_start = std::cos(config_.n2_dropout_start_deg * kDeg);
  const double q_per_z2 = step / fb;  // depth quantum q = z² · step / (f·b)
  auto sigma_pre_exact = [&](double z, double theta) {
    const double sigma = NguyenAxialSigma(z, theta);
    const double q = z * z * q_per_z2;
    return std::sqrt(std::max(sigma * sigma - q * q / 12.0, 0.0));
  };
  // Tables for this f·b (rebuilt when the focal length changes): σ_pre(z) at θ ≤ 60° on a 0.5 mm grid
  // (linear interpolation; relative error < 1e-5 away from the zero of σ_pre), and the depth of each integer
  // disparity count with the range limits applied (0 = outside the range).
  constexpr double kBin = 0.0005;
  if (table_fb_ != fb) {
    const int bins = static_cast<int>(std::ceil(config_.n2_max_range_m / kBin)) + 2;
    sigma_pre_table_.resize(bins + 1);
    for (int b = 0; b <= bins; ++b) sigma_pre_table_[b] = static_cast<float>(sigma_pre_exact(b * kBin, 0.0));
    const double max_steps = config_.n2_min_range_m > 0.0 ? fb / (step * config_.n2_min_range_m) + 2.0 : 1e6;
    depth_of_steps_.resize(static_cast<std::size_t>(std::min(max_steps, 1e6)) + 1);
    for (std::size_t d = 0; d < depth_of_steps_.size(); ++d) {
      const double z_q = d == 0 ? 0.0 : fb / (static_cast<double>(d) * step);
      depth_of_steps_[d] =
          (z_q >= config_.n2_min_range_m && z_q <= config_.n2_max_range_m) ? static_cast<float>(z_q) : 0.0f;
    }
    table_fb_ = fb;
  }
  const double inv_bin = 1.0 / kBin;
  const double table_z_max = (static_cast<double>(sigma_pre_table_.size()) - 2.0) * kBin;
  const float steps_per_inv_z = static_cast<float>(fb / step);
  const double max_u = w - 1, max_v = h - 1;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * w + u;
      std::size_t src = i;
      if (config_.n2_lateral) {
        // Background pixels too: they pick up a neighbour's return when the shift lands on it (θ = 0 there).
        const double sl = z_in[i] > 0.0f ? LateralSigmaFromCos(cos_in[i]) : kLateralSigmaFrontal;
        // Round half up after clamping to the image (both ≥ 0, so truncation of x + 0.5 rounds).
        const double fu = std::clamp(u + sl * rng.Gaussian(), 0.0, max_u);
        const double fv = std::clamp(v + sl * rng.Gaussian(), 0.0, max_v);
        src = static_cast<std::size_t>(static_cast<int>(fv + 0.5)) * w + static_cast<std::size_t>(fu + 0.5);
      }
      const double z = z_in[src];
      if (!(z > 0.0)) continue;
      const double c = std::clamp(static_cast<double>(cos_in[src]), 0.0, 1.0);
      double theta = 0.0;
      if (c < cos_start) {
        theta = std::acos(c);
        const double p = GrazingDropoutProbability(config_, theta);
        if (p >= 1.0 || rng.Uniform() < p) continue;
      } else if (c < 0.5) {
        theta = std::acos(c);  // between 60° and the dropout ramp: the axial model's angular term
      }
      if (edge_[src] && rng.Uniform() < p_edge) continue;
      double sigma_pre;
      if (theta <= 60.0 * kDeg && z < table_z_max) {
        const double x = z * inv_bin;
        const auto b = static_cast<std::size_t>(x);
        const double t = x - static_cast<double>(b);
        sigma_pre = sigma_pre_table_[b] + t * (sigma_pre_table_[b + 1] - sigma_pre_table_[b]);
      } else {
        sigma_pre = sigma_pre_exact(z, theta);
      }
      const double z_noisy = z + sigma_pre * rng.Gaussian();
      if (!(z_noisy > 0.0)) continue;
      // Disparity rounded to whole steps (round half up; the count is ≥ 0).
      const float steps_f = steps_per_inv_z / static_cast<float>(z_noisy) + 0.5f;
      if (!(steps_f < static_cast<float>(depth_of_steps_.size()))) continue;  // nearer than the minimum range
      const float z_q = depth_of_steps_[static_cast<std::size_t>(steps_f)];
      if (z_q == 0.0f) continue;  // zero disparity or outside the range
      z_out[i] = z_q;
    }
  }
}

}  // namespace hcm::hw_sim
