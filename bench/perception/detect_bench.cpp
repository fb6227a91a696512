// Detection runtime on bulk bins: settled piles of 16–30 parts of one type (hw_sim's Bullet settling and
// renderer, N1 noise, the same scene builder as tests/perception's pile test), one Detect call per scene for
// that type, wall time per call (the detector's own threads included) and the per-stage times; the models
// are prepared (trained) before timing. Also counts how many of the parts with visible fraction ≥ 0.5 were
// found (MSSD ≤ 0.1 × diameter) and the detections that match no part (false positives).
#include "detect_bench.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "hcm/perception/work_detector.hpp"
#include "scene_util.hpp"

namespace hcm::perception::bench {

namespace {
// Nearest-rank percentile (the smallest value with at least p of the samples at or below it).
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  const std::size_t k = std::clamp<std::size_t>(rank, 1, v.size()) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}
}  // namespace

std::string RunDetectionBench(int scenes, int threads, double ppf_step_fraction) {
  auto reg = testing::Parts();
  WorkDetectorConfig cfg;
  cfg.threads = threads;
  if (ppf_step_fraction > 0) cfg.ppf_step_fraction = ppf_step_fraction;
  WorkDetector detector(reg, cfg);
  const std::uint64_t types[] = {1, 2, 4, 3, 5, 6};
  detector.Prepare({1, 2, 3, 4, 5, 6});
  const Eigen::AlignedBox3d area(Eigen::Vector3d(-0.186, -0.136, 0.0), Eigen::Vector3d(0.186, 0.136, 0.25));
  std::vector<double> runtime;
  std::map<std::string, std::vector<double>> stages;
  int visible = 0, found = 0, false_pos = 0, parts_total = 0;
  std::printf("\ndetection on bulk bins (N1, %d thread(s))\n%-6s %-10s %6s %10s %8s %6s\n", threads, "scene",
              "type", "parts", "wall ms", "found", "FP");
  for (int s = 0; s < scenes; ++s) {
    const std::uint64_t type = types[s % 6];
    const int count = scenes > 1 ? 16 + (14 * s) / (scenes - 1) : 16;
    const auto pile = testing::RenderPile(*reg, {{type, count}}, 100 + s);
    const auto t0 = std::chrono::steady_clock::now();
    interface::CallOptions options;
    options.timeout_s = 120.0;  // measure the whole call, also when it is slow
    const DetectionOutcome o = detector.Detect(pile.capture, type, area, options);
    runtime.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    for (const auto& [name, ms] : o.report.stage_ms) stages[name].push_back(ms);
    const WorkpieceModel& m = *reg->Find(type);
    const Eigen::Isometry3d X_SW = pile.capture.X_WS.inverse();
    std::vector<double> best(pile.parts.size(), 1e9);
    int fp = 0;
    for (const Detection& d : o.report.detections) {
      double b = 1e9;
      for (std::size_t i = 0; i < pile.parts.size(); ++i) {
        const double e = Mssd(m, d.X_SM, X_SW * pile.parts[i].X_WM);
        b = std::min(b, e), best[i] = std::min(best[i], e);
      }
      fp += b > 0.1 * m.diameter;
    }
    int vis = 0, fnd = 0;
    for (std::size_t i = 0; i < pile.parts.size(); ++i)
      if (pile.visible_fraction[i] >= 0.5) ++vis, fnd += best[i] <= 0.1 * m.diameter;
    visible += vis, found += fnd, false_pos += fp, parts_total += count;
    std::printf("%-6d %-10s %6d %10.1f %5d/%-2d %6d%s\n", s, m.name.c_str(), count, runtime.back(), fnd, vis,
                fp, o.status.ok() ? "" : (" " + o.status.message).c_str());
  }
  std::ostringstream js;
  js << "{\"scenes\": " << scenes << ", \"threads\": " << threads << ", \"parts\": " << parts_total
     << ", \"noise\": \"N1\", \"runtime_ms_p50\": " << Percentile(runtime, 0.5)
     << ", \"runtime_ms_p95\": " << Percentile(runtime, 0.95) << ", \"stages_ms_p50\": {";
  bool first = true;
  for (const auto& [name, v] : stages) {
    js << (first ? "" : ", ") << "\"" << name << "\": " << Percentile(v, 0.5);
    first = false;
  }
  js << "}, \"visible_parts\": " << visible << ", \"found\": " << found
     << ", \"false_positives\": " << false_pos << "}";
  std::printf("runtime p50 %.1f ms, p95 %.1f ms; found %d of %d visible parts, %d false positives\n",
              Percentile(runtime, 0.5), Percentile(runtime, 0.95), found, visible, false_pos);
  return js.str();
}

}  // namespace hcm::perception::bench
