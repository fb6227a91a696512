// Metrics against hand-computed cases: symmetric poses count as correct, a plain offset gives its length,
// AP/Spearman/ECE on small lists worked out by hand.
#include "hcm/eval/metrics.hpp"

#include <gtest/gtest.h>

#include "hcm/eval/bop.hpp"
#include "hcm/geometry/primitives.hpp"

namespace hcm::eval {
namespace {

Eigen::Isometry3d Rot(const Eigen::Vector3d& axis, double deg,
                      const Eigen::Vector3d& t = Eigen::Vector3d::Zero()) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  X.translation() = t;
  return X;
}

// The box of parts.yaml (60 × 40 × 25 mm) with its three 2-fold axes, and a washer (r 30/12, 5 mm) with its
// axis and a flip.
MetricModel Box(bool with_symmetries) {
  BopModelInfo info;
  info.diameter = std::sqrt(0.06 * 0.06 + 0.04 * 0.04 + 0.025 * 0.025);
  if (with_symmetries) info.symmetries_discrete = {Rot({1, 0, 0}, 180), Rot({0, 1, 0}, 180)};
  return MakeMetricModel(geometry::MakeBox({0.06, 0.04, 0.025}), info);
}
MetricModel Washer() {
  BopModelInfo info;
  info.diameter = 0.06;
  info.symmetries_discrete = {Rot({1, 0, 0}, 180)};
  info.symmetries_continuous = {ContinuousAxis{}};
  return MakeMetricModel(geometry::MakeWasher(0.03, 0.012, 0.005), info);
}

const Eigen::Isometry3d kGt = Rot({0.3, -0.5, 0.8}, 40, {0.02, -0.01, 0.7});

TEST(MetricsTest, WasherRotatedAboutItsAxisIsACorrectPose) {
  const MetricModel w = Washer();
  for (double deg : {37.3, 90.0, 181.7, -12.0}) {
    const Eigen::Isometry3d est = kGt * Rot({0, 0, 1}, deg);
    EXPECT_LT(Mssd(w, est, kGt), 1e-7) << deg;
    const geometry::CameraIntrinsics K;
    EXPECT_LT(Mspd(w, K, est, kGt), 1e-4) << deg;
    const PoseErrors e = ComputeErrors(w, &K, est, kGt);
    EXPECT_LT(e.rotation_deg, 1e-4) << deg;
    EXPECT_LT(e.translation, 1e-9);
  }
  // Upside down (the flip) and rotated: still correct.
  EXPECT_LT(Mssd(w, kGt * Rot({1, 0, 0}, 180) * Rot({0, 0, 1}, 23), kGt), 1e-7);
  // Tilted by 10° about x is wrong: the rim moves by 2·30·sin(5°) mm = 5.229 mm (rim point on the y axis,
  // lifted out of the plane), and the top face's corner on y by the thickness term too:
  // |R_x(10°)·(0, 30, 2.5) − (0, 30, 2.5)| = 2·|(30, 2.5)|·sin 5° = 5.247 mm.
  EXPECT_NEAR(Mssd(w, kGt * Rot({1, 0, 0}, 10), kGt),
              2 * std::hypot(0.030, 0.0025) * std::sin(5 * M_PI / 180), 2e-6);
}

TEST(MetricsTest, BoxRotated180AboutASymmetryAxisHasMssdZero) {
  const MetricModel box = Box(true);
  EXPECT_EQ(box.discrete.size(), 4u);  // {I, Rx, Ry, Rz}: the closure of the two generators
  for (const Eigen::Vector3d axis :
       {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()})
    EXPECT_LT(Mssd(box, kGt * Rot(axis, 180), kGt), 1e-12);
  // Without the symmetries: a corner (x, ±20, ±12.5) moves to (x, ∓20, ∓12.5): 2·√(20² + 12.5²) mm.
  EXPECT_NEAR(Mssd(Box(false), kGt * Rot({1, 0, 0}, 180), kGt), 2 * std::hypot(0.020, 0.0125), 1e-12);
  // 90° about z is not a symmetry of a 60 × 40 box: corner (30, 20) → (−20, 30): |(−50, 10)| = 50.99 mm.
  EXPECT_NEAR(Mssd(box, kGt * Rot({0, 0, 1}, 90), kGt), std::hypot(0.050, 0.010), 1e-12);
}

TEST(MetricsTest, ATranslationGivesItsLengthAndItsProjection) {
  const MetricModel box = Box(true);
  Eigen::Isometry3d gt = Eigen::Isometry3d::Identity();
  gt.translation() = Eigen::Vector3d(0, 0, 0.7);
  Eigen::Isometry3d est = gt;
  est.translation().x() += 0.003;
  EXPECT_NEAR(Mssd(box, est, gt), 0.003, 1e-12);
  // Nearest vertices at z = 0.7 − 0.0125: Δu = 525 · 0.003 / 0.6875 px.
  EXPECT_NEAR(Mspd(box, geometry::CameraIntrinsics{}, est, gt), 525 * 0.003 / 0.6875, 1e-9);
  const PoseErrors e = ComputeErrors(box, nullptr, est, gt);
  EXPECT_NEAR(e.translation, 0.003, 1e-12);
  EXPECT_NEAR(e.rotation_deg, 0.0, 1e-9);
  EXPECT_GT(e.adds, 0.0);  // nearest samples are closer than the offset
  EXPECT_LE(e.adds, 0.003 + 1e-12);
  // The early-out never reports less than the cap when the error exceeds it.
  EXPECT_GE(Mssd(box, est, gt, 0.001), 0.001);
}

TEST(MetricsTest, VsdByHand) {
  // A 4×1 image. gt covers pixels 0..2 at 0.50 m, the estimate pixels 1..3 at 0.51 m; the test image sees
  // the object everywhere (0.50 m) except pixel 3 (0.40 m: something in front, so the estimate is hidden
  // there by more than δ = 15 mm).
  const std::vector<float> test{0.50f, 0.50f, 0.50f, 0.40f}, est{0, 0.51f, 0.51f, 0.51f},
      gt{0.50f, 0.50f, 0.50f, 0};
  // V_gt = {0, 1, 2}; V_est = {1, 2} (pixel 3 occluded); U = {0, 1, 2}. τ = 5 mm: all three cost 1 → 1.
  // τ = 20 mm: pixels 1, 2 match → 1/3.
  const auto e = Vsd(test, est, gt, 4, {0, 0, 4, 1}, 0.015, {0.005, 0.020});
  EXPECT_NEAR(e[0], 1.0, 1e-12);
  EXPECT_NEAR(e[1], 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(Vsd(test, gt, gt, 4, {0, 0, 4, 1}, 0.015, {0.001})[0], 0.0, 1e-12);
}

TEST(MetricsTest, HexNutGeneratorsCloseToD6) {
  const auto g = MetricModel::CloseGroup({Rot({0, 0, 1}, 60), Rot({1, 0, 0}, 180)});
  EXPECT_EQ(g.size(), 12u);
  EXPECT_THROW(MetricModel::CloseGroup({Rot({0, 0, 1}, 1.0 * 180 / M_PI)}), std::invalid_argument);
}

TEST(MetricsTest, AveragePrecisionByHand) {
  // TP 0.9, FP 0.8, TP 0.7 against 2 ground truths: precision 1, 1/2, 2/3 at recall 1/2, 1/2, 1
  // → envelope 1, 2/3, 2/3 → AP = 1/2·1 + 1/2·2/3 = 5/6.
  EXPECT_NEAR(AveragePrecision({{0.8, false}, {0.9, true}, {0.7, true}}, 2), 5.0 / 6.0, 1e-12);
  EXPECT_NEAR(AveragePrecision({{0.9, true}, {0.7, true}}, 4), 0.5, 1e-12);
  EXPECT_EQ(AveragePrecision({}, 0), 0.0);
}

TEST(MetricsTest, GreedyMatchTakesTheBestScoreFirst) {
  // Estimate 1 (score 0.9) takes gt 0 (error 1) though estimate 0 is closer to it; estimate 0 then gets gt 1.
  const auto m = GreedyMatch({0.5, 0.9}, {{0.5, 2.0}, {1.0, 9.0}}, 3.0);
  EXPECT_EQ(m, (std::vector<int>{1, 0}));
  EXPECT_EQ(GreedyMatch({0.5}, {{5.0}}, 3.0), (std::vector<int>{-1}));
}

TEST(MetricsTest, SpearmanAndEce) {
  EXPECT_NEAR(*Spearman({1, 2, 3, 4}, {10, 20, 25, 100}), 1.0, 1e-12);
  EXPECT_NEAR(*Spearman({1, 2, 3, 4}, {4, 3, 2, 1}), -1.0, 1e-12);
  // x ranks 1,2,3,4; y = {0, 1, 0, 1} ranks 1.5, 3.5, 1.5, 3.5 → ρ = 1/√5 = 0.4472.
  EXPECT_NEAR(*Spearman({1, 2, 3, 4}, {0, 1, 0, 1}), 1.0 / std::sqrt(5.0), 1e-12);
  EXPECT_FALSE(Spearman({1, 2}, {3, 3}).has_value());
  // Four at 0.9 with 3 correct: |0.75 − 0.9| = 0.15; plus two at 0.3, both wrong: weight 2/6 · 0.3.
  EXPECT_NEAR(ExpectedCalibrationError({0.9, 0.9, 0.9, 0.9}, {true, true, true, false}), 0.15, 1e-12);
  EXPECT_NEAR(
      ExpectedCalibrationError({0.9, 0.9, 0.9, 0.9, 0.3, 0.3}, {true, true, true, false, false, false}),
      4.0 / 6 * 0.15 + 2.0 / 6 * 0.3, 1e-12);
  EXPECT_NEAR(Percentile({1, 2, 3, 4, 5}, 50), 3.0, 1e-12);
  EXPECT_NEAR(Percentile({1, 2, 3, 4, 5}, 90), 4.6, 1e-12);
}

}  // namespace
}  // namespace hcm::eval
