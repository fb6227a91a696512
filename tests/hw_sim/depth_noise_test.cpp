#include "hcm/hw_sim/depth_noise.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <vector>

#include "hcm/geometry/primitives.hpp"

namespace hcm::hw_sim {
namespace {

using geometry::TriangleMesh;
constexpr double kDeg = std::numbers::pi / 180.0;

// A single-sided square of half-size `half`, normal +z in its frame.
std::shared_ptr<const TriangleMesh> Square(double half) {
  return std::make_shared<const TriangleMesh>(
      TriangleMesh({{-half, -half, 0}, {half, -half, 0}, {half, half, 0}, {-half, half, 0}},
                   {TriangleMesh::Face(0, 1, 2), TriangleMesh::Face(0, 2, 3)}));
}

// The camera sits at the world origin (X_WC = identity). A large plane through (0, 0, depth) whose normal
// makes `tilt` with the optical axis (tilted about x) and faces the camera.
RenderedFrame RenderPlane(double depth, double tilt, const geometry::CameraIntrinsics& k = {}) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(std::numbers::pi + tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0, 0, depth);
  std::vector<SceneObject> scene = {{Square(50.0), X, 1}};
  DepthRenderer renderer({.near_m = 0.05, .far_m = 20.0, .cull_back_faces = true});
  RenderedFrame frame;
  renderer.Render(k, Eigen::Isometry3d::Identity(), scene, &frame);
  return frame;
}

struct Stats {
  double mean = 0, stddev = 0;
  long n = 0;
};
template <typename F>
Stats Collect(const RenderedFrame& ideal, const DepthImage& noisy, F&& value_or_nan) {
  double s = 0, s2 = 0;
  long n = 0;
  for (std::size_t i = 0; i < ideal.depth.size(); ++i) {
    if (!(ideal.depth.data[i] > 0.0f) || !(noisy.data[i] > 0.0f)) continue;
    const double x = value_or_nan(i);
    if (std::isnan(x)) continue;
    s += x;
    s2 += x * x;
    ++n;
  }
  Stats st;
  st.n = n;
  st.mean = s / n;
  st.stddev = std::sqrt(std::max(s2 / n - st.mean * st.mean, 0.0));
  return st;
}

DepthImage ApplyNoise(const DepthNoiseConfig& config, const RenderedFrame& ideal, std::uint64_t seed = 5,
                      const geometry::CameraIntrinsics& k = {}) {
  DepthNoise noise(config);
  geometry::Rng rng(seed);
  DepthImage out;
  noise.Apply(k, ideal, rng, &out);
  return out;
}

TEST(DepthNoiseTest, N0IsTheRender) {
  const RenderedFrame ideal = RenderPlane(1.0, 0.3);
  EXPECT_EQ(ApplyNoise({}, ideal).data, ideal.depth.data);
}

TEST(DepthNoiseTest, N1AxialSigmaOnFrontalAndSlantedPlanes) {
  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN1Industrial;
  for (double tilt : {0.0, 50.0 * kDeg}) {
    const RenderedFrame ideal = RenderPlane(0.9, tilt);
    const DepthImage noisy = ApplyNoise(config, ideal);
    const Stats st =
        Collect(ideal, noisy, [&](std::size_t i) { return double(noisy.data[i]) - ideal.depth.data[i]; });
    ASSERT_GE(st.n, 100000);
    EXPECT_NEAR(st.stddev / config.n1_sigma_m, 1.0, 0.10) << "tilt " << tilt;
    EXPECT_NEAR(st.mean, 0.0, 5 * config.n1_sigma_m / std::sqrt(double(st.n)) + 1e-7);
  }
}

TEST(DepthNoiseTest, N1DropsExactlyBeyondTheGrazingLimit) {
  // A plane at 75° to the optical axis: across the image θ spans ~55°–95°.
  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN1Industrial;
  const RenderedFrame ideal = RenderPlane(1.0, 75.0 * kDeg);
  const DepthImage noisy = ApplyNoise(config, ideal);
  const float cos_limit = static_cast<float>(std::cos(75.0 * kDeg));
  long dropped = 0, kept = 0;
  for (std::size_t i = 0; i < ideal.depth.size(); ++i) {
    if (!(ideal.depth.data[i] > 0.0f)) continue;
    const bool grazing = ideal.cos_incidence.data[i] < cos_limit;
    EXPECT_EQ(noisy.data[i] == 0.0f, grazing) << i;
    (grazing ? dropped : kept)++;
  }
  EXPECT_GT(dropped, 10000);
  EXPECT_GT(kept, 10000);
}

TEST(DepthNoiseTest, N2AxialSigmaMatchesNguyenOnAFrontalPlane) {
  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN2KinectLike;  // lateral noise on: on a flat plane it changes nothing
  for (double depth : {0.7, 1.0, 1.3}) {
    const RenderedFrame ideal = RenderPlane(depth, 0.0);
    const DepthImage noisy = ApplyNoise(config, ideal, 11);
    const Stats st =
        Collect(ideal, noisy, [&](std::size_t i) { return double(noisy.data[i]) - ideal.depth.data[i]; });
    ASSERT_GE(st.n, 100000);
    const double model = NguyenAxialSigma(depth, 0.0);
    EXPECT_NEAR(st.stddev / model, 1.0, 0.10)
        << "z = " << depth << ": measured " << st.stddev << " model " << model;
    // The output is quantised in disparity: every value is f·b / (k · step).
    const double fb = 525.0 * config.n2_baseline_m;
    const double k_steps = fb / noisy.data[100000] / config.n2_disparity_step_px;
    EXPECT_NEAR(k_steps, std::round(k_steps), 1e-3);
  }
}

TEST(DepthNoiseTest, N2AxialSigmaOnASlantedPlaneAsZScores) {
  // 45° slant, lateral shifts off (on a slanted plane they would add slope × shift, which is not axial
  // noise). Residual / σ_model(z, θ) over pixels up to 1.2 m must have unit spread.
  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN2KinectLike;
  config.n2_lateral = false;
  const RenderedFrame ideal = RenderPlane(1.0, 45.0 * kDeg);
  const DepthImage noisy = ApplyNoise(config, ideal, 12);
  const Stats st = Collect(ideal, noisy, [&](std::size_t i) {
    const double z = ideal.depth.data[i];
    if (z > 1.2) return std::nan("");
    const double theta = std::acos(static_cast<double>(ideal.cos_incidence.data[i]));
    return (noisy.data[i] - z) / NguyenAxialSigma(z, theta);
  });
  ASSERT_GE(st.n, 100000);
  EXPECT_NEAR(st.stddev, 1.0, 0.10);
  EXPECT_NEAR(st.mean, 0.0, 0.05);
}

TEST(DepthNoiseTest, N2GrazingDropoutsFollowTheRamp) {
  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN2KinectLike;
  config.n2_lateral = false;
  config.n2_edge_dropout_probability = 0.0;
  const RenderedFrame ideal = RenderPlane(1.0, 72.0 * kDeg);
  const DepthImage noisy = ApplyNoise(config, ideal, 13);
  // Dropout rate per 1° band of θ vs the ramp, within 4 binomial standard errors (+1 % for the band width).
  std::vector<long> total(91, 0), dropped(91, 0);
  for (std::size_t i = 0; i < ideal.depth.size(); ++i) {
    const double z = ideal.depth.data[i];
    if (!(z > 0.5 && z < 3.5)) continue;  // inside the range limits
    const int band = static_cast<int>(std::acos(static_cast<double>(ideal.cos_incidence.data[i])) / kDeg);
    ++total[band];
    dropped[band] += noisy.data[i] == 0.0f;
  }
  int bands_checked = 0;
  for (int b = 55; b < 90; ++b) {
    if (total[b] < 2000) continue;
    const double p = GrazingDropoutProbability(config, (b + 0.5) * kDeg);
    const double rate = double(dropped[b]) / total[b];
    EXPECT_NEAR(rate, p, 4 * std::sqrt(p * (1 - p) / total[b]) + 0.01) << "θ band " << b;
    ++bands_checked;
  }
  EXPECT_GE(bands_checked, 12);
}

TEST(DepthNoiseTest, N2DropsAtDepthDiscontinuitiesAndShiftsEdgesLaterally) {
  // A box in front of a far wall: its outline is a discontinuity.
  geometry::CameraIntrinsics k;
  std::vector<SceneObject> scene = {
      {std::make_shared<const TriangleMesh>(geometry::MakeBox({0.4, 0.3, 0.1})),
       Eigen::Isometry3d(Eigen::Translation3d(0, 0, 1.0)), 1},
  };
  DepthRenderer renderer;
  RenderedFrame ideal;
  renderer.Render(k, Eigen::Isometry3d::Identity(), scene, &ideal);

  DepthNoiseConfig config;
  config.profile = NoiseProfile::kN2KinectLike;
  config.n2_lateral = false;
  const DepthImage noisy = ApplyNoise(config, ideal, 21);
  long edge = 0, edge_dropped = 0, inner = 0, inner_dropped = 0;
  for (int v = 1; v + 1 < k.height; ++v) {
    for (int u = 1; u + 1 < k.width; ++u) {
      if (!(ideal.depth.at(u, v) > 0.0f)) continue;
      const bool on_edge = !(ideal.depth.at(u - 1, v) > 0) || !(ideal.depth.at(u + 1, v) > 0) ||
                           !(ideal.depth.at(u, v - 1) > 0) || !(ideal.depth.at(u, v + 1) > 0);
      (on_edge ? edge : inner)++;
      (on_edge ? edge_dropped : inner_dropped) += noisy.at(u, v) == 0.0f;
    }
  }
  ASSERT_GT(edge, 500);
  EXPECT_NEAR(double(edge_dropped) / edge, 0.5, 4 * std::sqrt(0.25 / edge));
  EXPECT_EQ(inner_dropped, 0);

  // Lateral: a background pixel right outside a vertical edge picks up the box's depth when the horizontal
  // shift δu < −0.5 px (for the left... right edge, δu > 0.5): P = Φ(−0.5/σ_L(0)); two pixels out:
  // Φ(−1.5/σ_L(0)). Rows away from the corners; several captures; edge dropouts off to isolate the shift.
  config.n2_lateral = true;
  config.n2_edge_dropout_probability = 0.0;
  int left = k.width, right = -1;
  for (int u = 0; u < k.width; ++u) {
    if (ideal.depth.at(u, k.height / 2) > 0.0f) {
      left = std::min(left, u);
      right = std::max(right, u);
    }
  }
  ASSERT_LT(left, right);
  long n = 0, hit1 = 0, hit2 = 0;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    const DepthImage shifted = ApplyNoise(config, ideal, 100 + seed);
    for (int v = k.height / 2 - 60; v < k.height / 2 + 60; ++v) {
      ++n;
      hit1 += (shifted.at(left - 1, v) > 0.0f) + (shifted.at(right + 1, v) > 0.0f);
      hit2 += (shifted.at(left - 2, v) > 0.0f) + (shifted.at(right + 2, v) > 0.0f);
    }
  }
  n *= 2;
  const double sigma = NguyenLateralSigmaPx(0.0);
  auto phi = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
  const double p1 = phi(-0.5 / sigma), p2 = phi(-1.5 / sigma);
  EXPECT_NEAR(double(hit1) / n, p1, 4 * std::sqrt(p1 * (1 - p1) / n));
  EXPECT_NEAR(double(hit2) / n, p2, 4 * std::sqrt(p2 * (1 - p2) / n));
}

TEST(DepthNoiseTest, ModelFunctions) {
  EXPECT_DOUBLE_EQ(NguyenAxialSigma(0.4, 0.0), 0.0012);
  EXPECT_DOUBLE_EQ(NguyenAxialSigma(1.4, 30 * kDeg), 0.0012 + 0.0019);
  EXPECT_GT(NguyenAxialSigma(1.0, 70 * kDeg), NguyenAxialSigma(1.0, 60 * kDeg));
  EXPECT_DOUBLE_EQ(NguyenLateralSigmaPx(0.0), 0.8);
  EXPECT_NEAR(NguyenLateralSigmaPx(45 * kDeg), 0.835, 1e-12);
  DepthNoiseConfig c;
  EXPECT_EQ(GrazingDropoutProbability(c, 60 * kDeg), 0.0);
  EXPECT_NEAR(GrazingDropoutProbability(c, 75 * kDeg), 0.5, 1e-12);
  EXPECT_EQ(GrazingDropoutProbability(c, 85 * kDeg), 1.0);
}

TEST(DepthNoiseTest, ConfigValidation) {
  std::string why;
  DepthNoiseConfig c;
  EXPECT_TRUE(c.IsValid(&why));
  c.n2_dropout_full_deg = 60.0;
  EXPECT_FALSE(c.IsValid(&why));
  EXPECT_EQ(why, "n2_dropout_start_deg < n2_dropout_full_deg, both in [0, 90], required");
  c = {};
  c.n2_edge_dropout_probability = 1.5;
  EXPECT_FALSE(c.IsValid(&why));
  EXPECT_EQ(why, "n2_edge_dropout_probability must be in [0, 1]");
  try {
    DepthNoise noise(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DepthNoiseConfig: n2_edge_dropout_probability must be in [0, 1]");
  }
}

}  // namespace
}  // namespace hcm::hw_sim
