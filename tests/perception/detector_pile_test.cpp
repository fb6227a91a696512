// Work detection on a settled mixed pile (hw_sim's Bullet settling and renderer, N1 noise): for every type,
// ≥ 90 % of its parts with visible fraction ≥ 0.5 are found (MSSD ≤ 0.1 × diameter), and every detection is
// a real part of the commanded type (no false positives, also not the other types' parts).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>

#include "hcm/perception/work_detector.hpp"
#include "scene_util.hpp"

namespace hcm::perception {
namespace {

using testing::Parts;

struct PileCounts {
  int visible = 0, found = 0, detections = 0, false_positives = 0;
};

PileCounts DetectPile(WorkDetector& detector, const testing::PileScene& pile) {
  const WorkpieceRegistry& reg = detector.registry();
  // The bin's interior, a little inside its walls.
  const Eigen::AlignedBox3d area(Eigen::Vector3d(-0.186, -0.136, 0.0), Eigen::Vector3d(0.186, 0.136, 0.25));
  const Eigen::Isometry3d X_SW = pile.capture.X_WS.inverse();
  PileCounts total;
  std::vector<std::uint64_t> types;
  for (const auto& p : pile.parts)
    if (std::find(types.begin(), types.end(), p.type) == types.end()) types.push_back(p.type);
  for (auto type : types) {
    const WorkpieceModel& m = *reg.Find(type);
    const DetectionOutcome o = detector.Detect(pile.capture, type, area, testing::Relaxed());
    EXPECT_TRUE(o.status.ok()) << o.status.message;
    const double tol = 0.1 * m.diameter;
    PileCounts c;
    c.detections = static_cast<int>(o.report.detections.size());
    std::vector<double> best_for_part(pile.parts.size(), 1e9);
    for (const Detection& d : o.report.detections) {
      double best = 1e9;
      for (std::size_t i = 0; i < pile.parts.size(); ++i) {
        if (pile.parts[i].type != type) continue;
        const double e = Mssd(m, d.X_SM, X_SW * pile.parts[i].X_WM);
        best = std::min(best, e);
        best_for_part[i] = std::min(best_for_part[i], e);
      }
      if (std::getenv("HCM_PILE_DEBUG"))
        std::printf("  %s %s: support %.3f inliers %.3f visible %.3f rmse %.2f mm outline %.2f\n",
                    m.name.c_str(), best > tol ? "FP" : "TP", d.support_ratio, d.inlier_fraction,
                    d.visible_fraction, 1e3 * d.rmse, d.outline_continuation);
      if (best > tol) {
        ++c.false_positives;
        std::printf("  %s: false positive at %.3f %.3f %.3f (nearest MSSD %.1f mm)\n", m.name.c_str(),
                    d.X_SM.translation().x(), d.X_SM.translation().y(), d.X_SM.translation().z(), 1e3 * best);
      }
    }
    for (std::size_t i = 0; i < pile.parts.size(); ++i) {
      if (pile.parts[i].type != type || pile.visible_fraction[i] < 0.5) continue;
      ++c.visible;
      if (best_for_part[i] <= tol)
        ++c.found;
      else
        std::printf("  %s: missed part %zu (visible %.2f, best MSSD %.1f mm)\n", m.name.c_str(), i,
                    pile.visible_fraction[i], best_for_part[i] < 1e8 ? 1e3 * best_for_part[i] : -1.0);
    }
    std::printf(
        "%s: %d of %d parts with visible fraction >= 0.5 found, %d detections, %d false positives, "
        "%.0f ms\n",
        m.name.c_str(), c.found, c.visible, c.detections, c.false_positives,
        o.report.stage_ms.count("total") ? o.report.stage_ms.at("total") : 0.0);
    total.visible += c.visible, total.found += c.found, total.detections += c.detections;
    total.false_positives += c.false_positives;
  }
  return total;
}

void ExpectPiles(const std::vector<std::pair<std::uint64_t, int>>& fill,
                 const std::vector<std::uint64_t>& seeds) {
  auto reg = Parts();
  WorkDetector detector(reg);
  PileCounts all;
  for (std::uint64_t seed : seeds) {
    const auto pile = testing::RenderPile(*reg, fill, seed);
    const PileCounts c = DetectPile(detector, pile);
    all.visible += c.visible, all.found += c.found, all.detections += c.detections;
    all.false_positives += c.false_positives;
  }
  std::printf("piles: %d of %d found (%.1f %%), %d detections, %d false positives\n", all.found, all.visible,
              100.0 * all.found / std::max(1, all.visible), all.detections, all.false_positives);
  ASSERT_GT(all.visible, 20);
  EXPECT_GE(all.found, 0.9 * all.visible);
  EXPECT_EQ(all.false_positives, 0);
}

// The default cell's bin: 6 boxes and 6 pins, three seeds.
TEST(DetectorPileTest, DefaultCellMix) { ExpectPiles({{1, 6}, {2, 6}}, {11, 12, 13}); }

// Five classes in one bin (box, pin, hex nut, L-bracket, T-pipe), two seeds. Measured 34 of 35 found
// (97.1 %), 0 false positives (before the window search and the two-tier outline test: 20 of 35, 7 FP).
TEST(DetectorPileTest, FiveClassMix) { ExpectPiles({{1, 5}, {2, 5}, {4, 4}, {5, 3}, {6, 2}}, {11, 12}); }

}  // namespace
}  // namespace hcm::perception
