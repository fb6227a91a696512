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
#include <ctime>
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
// CPU time of the whole process (the detector's worker threads included), ms.
double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

std::string RunDetectionBench(int scenes, int threads, double ppf_step_fraction, int only_scene) {
  auto reg = testing::Parts();
  WorkDetectorConfig cfg;
  cfg.threads = threads;
  if (ppf_step_fraction > 0) cfg.ppf_step_fraction = ppf_step_fraction;

  WorkDetector detector(reg, cfg);
  const std::uint64_t types[] = {1, 2, 4, 3, 5, 6};
  detector.Prepare({1, 2, 3, 4, 5, 6});
  const Eigen::AlignedBox3d area(Eigen::Vector3d(-0.186, -0.136, 0.0), Eigen::Vector3d(0.186, 0.136, 0.25));
  std::vector<double> runtime, cpu;
  std::map<std::string, std::vector<double>> stages;
  int visible = 0, found = 0, false_pos = 0, parts_total = 0;
  std::printf(
      "\ndetection on bulk bins (N1, %d thread(s))\n%-6s %-10s %6s %9s %9s %8s %4s %5s %5s %5s %7s %7s %7s\n",
      threads, "scene", "type", "parts", "wall ms", "cpu ms", "found", "FP", "segs", "skip", "srch", "ppf",
      "refine", "verify");
  for (int s = 0; s < scenes; ++s) {
    if (only_scene >= 0 && s != only_scene) continue;
    const std::uint64_t type = types[s % 6];
    const int count = scenes > 1 ? 16 + (14 * s) / (scenes - 1) : 16;
    const auto pile = testing::RenderPile(*reg, {{type, count}}, 100 + s);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = ProcessCpuMs();
    interface::CallOptions options;
    options.timeout_s = 120.0;  // measure the whole call, also when it is slow
    const DetectionOutcome o = detector.Detect(pile.capture, type, area, options);
    runtime.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    cpu.push_back(ProcessCpuMs() - c0);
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
    auto stage = [&](const char* name) {
      const auto it = o.report.stage_ms.find(name);
      return it == o.report.stage_ms.end() ? 0.0 : it->second;
    };
    std::printf("%-6d %-10s %6d %9.1f %9.1f %5d/%-2d %4d %5d %5d %5d %7.0f %7.0f %7.0f%s\n", s,
                m.name.c_str(), count, runtime.back(), cpu.back(), fnd, vis, fp, o.report.segments,
                o.report.segments_skipped, o.report.searches, stage("ppf"), stage("refine"), stage("verify"),
                o.status.ok() ? "" : (" " + o.status.message).c_str());
  }
  std::ostringstream js;
  js << "{\"scenes\": " << scenes << ", \"threads\": " << threads << ", \"parts\": " << parts_total
     << ", \"noise\": \"N1\", \"runtime_ms_p50\": " << Percentile(runtime, 0.5)
     << ", \"runtime_ms_p95\": " << Percentile(runtime, 0.95) << ", \"cpu_ms_p50\": " << Percentile(cpu, 0.5)
     << ", \"cpu_ms_p95\": " << Percentile(cpu, 0.95) << ", \"stages_ms_p50\": {";
  bool first = true;
  for (const auto& [name, v] : stages) {
    js << (first ? "" : ", ") << "\"" << name << "\": " << Percentile(v, 0.5);
    first = false;
  }
  js << "}, \"visible_parts\": " << visible << ", \"found\": " << found
     << ", \"false_positives\": " << false_pos << "}";
  std::printf(
      "runtime p50 %.1f ms, p95 %.1f ms; CPU p50 %.1f ms, p95 %.1f ms; found %d of %d visible parts, %d "
      "false "
      "positives\n",
      Percentile(runtime, 0.5), Percentile(runtime, 0.95), Percentile(cpu, 0.5), Percentile(cpu, 0.95), found,
      visible, false_pos);
  return js.str();
}

}  // namespace hcm::perception::bench
