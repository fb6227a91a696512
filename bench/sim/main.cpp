// hcm-bench-sim --json PATH [--iterations N] [--seed S] [--dump DIR] [--seconds S]
//
// Part 1, the whole simulator (stepping.hpp): the default cell stepped at 1 kHz on one thread for --seconds
// (default 20) of simulated time under a computed-torque controller, the WS and surrounding sensors at their
// rates, the worker walking, one capture per simulated second from each camera: real_time_factor,
// step_us_p50/p95, capture_ms_p50.
//
// Part 2, the renderer:
// Renders a bin holding 30 procedural part meshes (hex nuts, washers, chamfered pins, L-brackets, T-pipes,
// capsules; random poses inside the bin, NOT physically settled: parts may interpenetrate) on a table, seen
// by a 640×480 depth camera 1 m above the bin floor, with the N0, N1 and N2 noise profiles. Measures, on one
// core (the renderer is single-threaded):
//   render_ms  — DepthRenderer::Render (rasterise + resolve depth, mask and incidence);
//   capture_ms — DepthCamera::Capture (render + noise + copying the ground-truth images into the frame).
// Wall-clock and thread-CPU times are both reported: on a shared machine the wall clock includes time
// spent descheduled. JSON keys: render_ms_p50 / render_ms_p95 over every capture of every profile; rows
// per profile.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "../bench_stats.hpp"
#include "bench_cli.hpp"
#include "hcm/geometry/primitives.hpp"
#include "hcm/geometry/random.hpp"
#include "hcm/hw_sim/depth_camera.hpp"
#include "stepping.hpp"

namespace {

using hcm::bench::Percentile;

using hcm::geometry::TriangleMesh;
using hcm::hw_sim::SceneObject;
using Clock = std::chrono::steady_clock;

// CPU time of this thread in ms: unlike wall time it is not inflated when other processes share the cores.
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::shared_ptr<const TriangleMesh> Share(TriangleMesh m) {
  return std::make_shared<const TriangleMesh>(std::move(m));
}

Eigen::Isometry3d At(double x, double y, double z) {
  return Eigen::Isometry3d(Eigen::Translation3d(x, y, z));
}

struct Bench {
  std::vector<SceneObject> scene;
  std::size_t part_triangles = 0;
};

Bench MakeScene(std::uint64_t seed) {
  Bench b;
  // Table (top at z = 0) and an open bin 0.6 × 0.4 × 0.2 m with 1 cm walls: unlabelled (instance 0).
  b.scene.push_back({Share(hcm::geometry::MakeBox({2.0, 2.0, 0.05})), At(0, 0, -0.025), 0});
  b.scene.push_back({Share(hcm::geometry::MakeBox({0.6, 0.4, 0.01})), At(0, 0, 0.005), 0});
  b.scene.push_back({Share(hcm::geometry::MakeBox({0.01, 0.4, 0.2})), At(-0.295, 0, 0.1), 0});
  b.scene.push_back({Share(hcm::geometry::MakeBox({0.01, 0.4, 0.2})), At(0.295, 0, 0.1), 0});
  b.scene.push_back({Share(hcm::geometry::MakeBox({0.58, 0.01, 0.2})), At(0, -0.195, 0.1), 0});
  b.scene.push_back({Share(hcm::geometry::MakeBox({0.58, 0.01, 0.2})), At(0, 0.195, 0.1), 0});
  const std::vector<std::shared_ptr<const TriangleMesh>> parts = {
      Share(hcm::geometry::MakeHexNut(0.030, 0.015, 0.009, 12)),       // 576 triangles
      Share(hcm::geometry::MakeWasher(0.020, 0.010, 0.0025, 128)),     // 1024
      Share(hcm::geometry::MakePin(0.006, 0.05, 0.001, 96)),           // 768
      Share(hcm::geometry::MakeLBracket(0.05, 0.04, 0.03, 0.004)),     // 20
      Share(hcm::geometry::MakeTPipe(0.012, 0.009, 0.06, 0.035, 64)),  // 1024
      Share(hcm::geometry::MakeCapsule(0.01, 0.03, 48, 10)),           // 1920
  };
  hcm::geometry::Rng rng(seed);
  for (int i = 0; i < 30; ++i) {
    const auto& mesh = parts[i % parts.size()];
    // Uniformly random rotation (normalised Gaussian quaternion), position inside the bin.
    Eigen::Quaterniond q(rng.Gaussian(), rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
    q.normalize();
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear() = q.toRotationMatrix();
    X.translation() = Eigen::Vector3d(-0.24 + 0.48 * rng.Uniform(), -0.14 + 0.28 * rng.Uniform(),
                                      0.03 + 0.08 * rng.Uniform());
    b.scene.push_back({mesh, X, static_cast<std::uint16_t>(i + 1)});
    b.part_triangles += mesh->num_faces();
  }
  return b;
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path, dump_dir;
  int iterations = 200;
  double seconds = 20.0;
  std::uint64_t seed = 1;
  CLI::App app{"The simulated cell: depth rendering per noise profile and world stepping.", "hcm-bench-sim"};
  app.add_option("--iterations", iterations, "renders per profile")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--seed", seed, "scene seed")->capture_default_str();
  app.add_option("--dump", dump_dir, "write the last frame per profile as 16-bit PGM into DIR");
  app.add_option("--seconds", seconds, "simulated seconds of stepping")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;

  const Bench bench = MakeScene(seed);
  std::size_t total_triangles = 0;
  for (const auto& o : bench.scene) total_triangles += o.mesh->num_faces();

  struct Row {
    std::string profile;
    double render_p50, render_p95, capture_p50, capture_p95, render_cpu_p50, capture_cpu_p50, valid_fraction;
    std::size_t rasterised;
  };
  std::vector<Row> rows;
  std::vector<double> all_render, all_render_cpu;
  for (auto profile : {hcm::hw_sim::NoiseProfile::kN0Ideal, hcm::hw_sim::NoiseProfile::kN1Industrial,
                       hcm::hw_sim::NoiseProfile::kN2KinectLike}) {
    hcm::hw_sim::DepthCameraConfig config;
    config.name = "bin_camera";
    config.X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // looking straight down
    config.X_WC.translation() = Eigen::Vector3d(0, 0, 1.01);         // 1 m above the bin floor
    config.noise.profile = profile;
    config.seed = seed;
    hcm::hw_sim::DepthCamera camera(config);
    hcm::hw_sim::DepthRenderer renderer(config.render);
    hcm::hw_sim::RenderedFrame rendered;
    hcm::hw_sim::DepthFrame frame;
    for (int w = 0; w < 5; ++w) camera.Capture(bench.scene, &frame);  // warm-up: buffers, caches
    std::vector<double> render_ms, capture_ms, render_cpu_ms, capture_cpu_ms;
    for (int it = 0; it < iterations; ++it) {
      const double c0 = ThreadCpuMs();
      auto t0 = Clock::now();
      renderer.Render(config.intrinsics, config.X_WC, bench.scene, &rendered);
      auto t1 = Clock::now();
      const double c1 = ThreadCpuMs();
      camera.Capture(bench.scene, &frame);
      auto t2 = Clock::now();
      const double c2 = ThreadCpuMs();
      render_ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
      capture_ms.push_back(std::chrono::duration<double, std::milli>(t2 - t1).count());
      render_cpu_ms.push_back(c1 - c0);
      capture_cpu_ms.push_back(c2 - c1);
    }
    if (!dump_dir.empty()) {
      const std::string prefix = dump_dir + "/" + hcm::hw_sim::ToString(profile);
      hcm::hw_sim::WriteDepthPgm(prefix + "_depth.pgm", frame.depth);
      hcm::hw_sim::WriteMaskPgm(prefix + "_mask.pgm", frame.truth.instance);
    }
    std::size_t valid = 0;
    for (float z : frame.depth.data) valid += z > 0.0f;
    all_render.insert(all_render.end(), render_ms.begin(), render_ms.end());
    all_render_cpu.insert(all_render_cpu.end(), render_cpu_ms.begin(), render_cpu_ms.end());
    rows.push_back({hcm::hw_sim::ToString(profile), Percentile(render_ms, 0.5), Percentile(render_ms, 0.95),
                    Percentile(capture_ms, 0.5), Percentile(capture_ms, 0.95), Percentile(render_cpu_ms, 0.5),
                    Percentile(capture_cpu_ms, 0.5), static_cast<double>(valid) / frame.depth.size(),
                    renderer.last_triangle_count()});
  }
  const double p50 = Percentile(all_render, 0.5), p95 = Percentile(all_render, 0.95);
  const double cpu50 = Percentile(all_render_cpu, 0.5), cpu95 = Percentile(all_render_cpu, 0.95);
  double load = -1.0;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &load) != 1) load = -1.0;
    std::fclose(f);
  }

  std::printf("hcm-bench-sim: depth render of a 30-part bin, 640x480, %d iterations per profile, one core\n",
              iterations);
  std::printf("scene: %zu objects, %zu triangles (%zu in the 30 parts, mean %.0f per part)\n",
              bench.scene.size(), total_triangles, bench.part_triangles, bench.part_triangles / 30.0);
  std::printf("wall-clock ms (p50 / p95) and this thread's CPU ms (p50):\n");
  std::printf("%-8s %12s %12s %12s %13s %13s %13s %8s %11s\n", "profile", "render p50", "render p95",
              "render cpu", "capture p50", "capture p95", "capture cpu", "valid", "rasterised");
  for (const auto& r : rows) {
    std::printf("%-8s %9.3f ms %9.3f ms %9.3f ms %10.3f ms %10.3f ms %10.3f ms %7.1f%% %11zu\n",
                r.profile.c_str(), r.render_p50, r.render_p95, r.render_cpu_p50, r.capture_p50, r.capture_p95,
                r.capture_cpu_p50, 100.0 * r.valid_fraction, r.rasterised);
  }
  std::printf(
      "render_ms p50 %.3f, p95 %.3f wall; %.3f / %.3f thread CPU (target <= 10 ms); 1-min load average "
      "%.2f\n",
      p50, p95, cpu50, cpu95, load);
  const hcm::bench::SteppingResult st = hcm::bench::RunDefaultCellStepping(seconds);
  std::printf(
      "stepping: default cell, %.1f s simulated (%ld steps, %ld captures) in %.2f s wall: real_time_factor "
      "%.1f (target >= 20), step_us p50 %.1f p95 %.1f, controller_us p50 %.1f, capture_ms p50 %.2f, "
      "surrounding messages %llu, torque clips %llu\n",
      st.sim_seconds, st.steps, st.captures, st.wall_seconds, st.real_time_factor, st.step_us_p50,
      st.step_us_p95, st.controller_us_p50, st.capture_ms_p50,
      static_cast<unsigned long long>(st.surrounding_messages),
      static_cast<unsigned long long>(st.torque_clips));

  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::fprintf(stderr, "hcm-bench-sim: cannot write '%s'\n", json_path.c_str());
      return 1;
    }
    out << "{\n  \"real_time_factor\": " << st.real_time_factor << ",\n  \"step_us_p50\": " << st.step_us_p50
        << ",\n  \"step_us_p95\": " << st.step_us_p95
        << ",\n  \"controller_us_p50\": " << st.controller_us_p50
        << ",\n  \"capture_ms_p50\": " << st.capture_ms_p50
        << ",\n  \"stepping\": {\"sim_seconds\": " << st.sim_seconds
        << ", \"wall_seconds\": " << st.wall_seconds << ", \"steps\": " << st.steps
        << ", \"captures\": " << st.captures << "},\n"
        << "  \"render_ms_p50\": " << p50 << ",\n  \"render_ms_p95\": " << p95 << ",\n"
        << "  \"render_cpu_ms_p50\": " << cpu50 << ",\n  \"render_cpu_ms_p95\": " << cpu95 << ",\n"
        << "  \"note\": \"render_ms_* are wall clock, render_cpu_ms_* this thread's CPU time (30-part bin, "
           "640x480, one core); real_time_factor and step_us_* from the default cell stepped at 1 kHz "
           "on one thread with one capture per simulated second per camera\",\n"
        << "  \"scene\": {\"objects\": " << bench.scene.size() << ", \"triangles\": " << total_triangles
        << ", \"part_triangles\": " << bench.part_triangles << ", \"iterations\": " << iterations
        << ", \"seed\": " << seed << "},\n  \"load_average_1min\": " << load << ",\n  \"rows\": [\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto& r = rows[i];
      out << "    {\"profile\": \"" << r.profile << "\", \"render_ms_p50\": " << r.render_p50
          << ", \"render_ms_p95\": " << r.render_p95 << ", \"capture_ms_p50\": " << r.capture_p50
          << ", \"capture_ms_p95\": " << r.capture_p95 << ", \"render_cpu_ms_p50\": " << r.render_cpu_p50
          << ", \"capture_cpu_ms_p50\": " << r.capture_cpu_p50 << ", \"valid_fraction\": " << r.valid_fraction
          << ", \"rasterised_triangles\": " << r.rasterised << "}" << (i + 1 < rows.size() ? "," : "")
          << "\n";
    }
    out << "  ]\n}\n";
    if (!out) {
      std::fprintf(stderr, "hcm-bench-sim: write error on '%s'\n", json_path.c_str());
      return 1;
    }
  }
  return 0;
}
