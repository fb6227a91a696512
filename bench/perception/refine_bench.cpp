// Refinement benchmark: hcm's PoseRefiner vs PCL point-to-plane ICP vs PCL GICP (on centred clouds, PCL
// #1147), same inputs, ≥ 30 seeded trials per setting. Model: opencv-doc's parasaurolophus_6700.ply (mm → m),
// or the registry's L-bracket when opencv-doc is absent. Scene: other samples of the whole surface, Gaussian
// noise, optional uniform outliers; start 5–10° / 5–10 mm off. Metric: ADD (mm) over the model vertices;
// CPU time of the refinement call (thread CPU clock).
#include <omp.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/RobustKernel.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench_cli.hpp"
#include "detect_bench.hpp"
#include "hcm/geometry/mesh_io.hpp"
#include "hcm/geometry/random.hpp"
#include "hcm/perception/pose_refiner.hpp"
#include "hcm/perception/workpiece_registry.hpp"

using hcm::perception::Add;

namespace {
double CpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}
Eigen::Isometry3d Perturb(hcm::geometry::Rng& rng, double deg, double mm) {
  Eigen::Vector3d axis(rng.Gaussian(), rng.Gaussian(), rng.Gaussian()),
      dir(rng.Gaussian(), rng.Gaussian(), rng.Gaussian());
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()).toRotationMatrix();
  X.translation() = dir.normalized() * mm * 1e-3;
  return X;
}
}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  int trials = 30, scenes = 12, threads = 2;
  bool refine = true, detect = true;
  double ppf_step = 0.0;
  int only_scene = -1;
  bool only_detection = false, only_refinement = false;
  CLI::App app{"Refinement (hcm beside PCL and Open3D) and detection on bulk bins.", "hcm-bench-perception"};
  app.add_option("--trials", trials, "refinement trials per setting")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--scenes", scenes, "bulk-bin scenes")->check(hcm::bench::Positive())->capture_default_str();
  app.add_option("--threads", threads, "detector worker threads")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--ppf-step", ppf_step, "PPF distance step as a fraction of the diameter (0 = default)")
      ->check(hcm::bench::NonNegative());
  app.add_option("--scene", only_scene, "run only this scene (index)")->check(hcm::bench::NonNegative());
  auto* detection_flag = app.add_flag("--only-detection", only_detection, "skip the refinement rows");
  app.add_flag("--only-refinement", only_refinement, "skip the detection rows")->excludes(detection_flag);
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  refine = !only_detection;
  detect = !only_refinement;
  // Refiners are compared by the CPU time of the calling thread: Open3D's OpenMP loops run on that thread
  // only (measured: with its default threads, Open3D point-to-plane + Tukey took 219 ms of this thread's
  // CPU vs 43 ms single-threaded).
  omp_set_num_threads(1);
  const std::string detection_json =
      detect ? hcm::perception::bench::RunDetectionBench(scenes, threads, ppf_step, only_scene) : "null";
  if (!refine) trials = 0;
  const std::string ply = "/usr/share/doc/opencv-doc/examples/surface_matching/data/parasaurolophus_6700.ply";
  hcm::geometry::TriangleMesh mesh;
  std::string model_name;
  if (std::filesystem::exists(ply)) {
    mesh = hcm::geometry::ReadPly(ply, 1e-3);
    model_name = "parasaurolophus_6700";
  } else {
    mesh = hcm::perception::LoadWorkpieceRegistryFile(std::string(HCM_BENCH_SOURCE_DIR) +
                                                      "/datasets/workpieces/parts.yaml")
               .Find(5)
               ->mesh;
    model_name = "l_bracket";
  }
  Eigen::Isometry3d centre = Eigen::Isometry3d::Identity();
  centre.translation() = -mesh.BoundingBox().Center();
  mesh.Transform(centre);
  const auto model = mesh.SampleSurface(4000, 1);
  const std::vector<Eigen::Vector3d>& verts = mesh.vertices();

  struct Setting {
    const char* name;
    double sigma;
    double outliers;
  };
  const Setting settings[] = {{"noise0.5mm", 0.0005, 0.0}, {"noise0.5mm+outliers20%", 0.0005, 0.2}};
  struct Row {
    std::string method, setting;
    double add, cpu;
  };
  std::vector<Row> rows;
  hcm::perception::PoseRefinerConfig cfg;
  cfg.cull_back_faces = false;  // the scene is the whole surface, not one view
  cfg.max_scene_points = 4000;  // every one of the 3,000–3,600 scene points, as PCL and Open3D get
  // "hcm" is the solver the work detector uses (iteratively reweighted Gauss–Newton) on every scene point;
  // "hcm-1600" the same on a 1,600-point subsample (the detector subsamples); "hcm-ceres" the same
  // cost solved by Ceres on the reusable problem.
  cfg.solver = hcm::perception::PoseRefinerConfig::Solver::kGaussNewton;
  hcm::perception::PoseRefiner refiner(cfg);
  refiner.SetModel(model.points, model.normals);
  cfg.solver = hcm::perception::PoseRefinerConfig::Solver::kCeres;
  hcm::perception::PoseRefiner refiner_ceres(cfg);
  refiner_ceres.SetModel(model.points, model.normals);
  cfg.solver = hcm::perception::PoseRefinerConfig::Solver::kGaussNewton;
  cfg.point_to_point_weight = 0.0;  // variant: pure point-to-plane
  hcm::perception::PoseRefiner refiner_p2p(cfg);
  refiner_p2p.SetModel(model.points, model.normals);
  // The detector's practice: a deterministic subsample of the scene (every k-th point) for speed.
  cfg.point_to_point_weight = hcm::perception::PoseRefinerConfig{}.point_to_point_weight;
  cfg.max_scene_points = 1600;
  hcm::perception::PoseRefiner refiner_sub(cfg);
  refiner_sub.SetModel(model.points, model.normals);

  pcl::PointCloud<pcl::PointNormal>::Ptr tgt_n(new pcl::PointCloud<pcl::PointNormal>);
  pcl::PointCloud<pcl::PointXYZ>::Ptr tgt(new pcl::PointCloud<pcl::PointXYZ>);
  for (std::size_t i = 0; i < model.points.size(); ++i) {
    pcl::PointNormal p;
    p.x = model.points[i].x(), p.y = model.points[i].y(), p.z = model.points[i].z();
    p.normal_x = model.normals[i].x(), p.normal_y = model.normals[i].y(), p.normal_z = model.normals[i].z();
    tgt_n->push_back(p);
    tgt->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  }
  for (const Setting& s : settings) {
    if (!refine) break;
    std::vector<double> add[8], cpu[8];
    hcm::geometry::Rng rng(42);
    for (int t = 0; t < trials; ++t) {
      Eigen::Isometry3d X_true = Perturb(rng, 360 * rng.Uniform(), 0);
      X_true.translation() = Eigen::Vector3d(0.01, -0.02, 0.6);
      const auto smp = mesh.SampleSurface(3000, 1000 + t);
      std::vector<Eigen::Vector3d> scene, scene_n;
      for (std::size_t i = 0; i < smp.points.size(); ++i) {
        scene.push_back(X_true * smp.points[i] +
                        s.sigma * Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian()));
        scene_n.push_back(X_true.linear() * smp.normals[i]);
      }
      const double r = 0.5 * mesh.BoundingBox().Size().norm();
      for (std::size_t i = 0; i < s.outliers * smp.points.size(); ++i) {
        scene.push_back(X_true.translation() + r * Eigen::Vector3d(2 * rng.Uniform() - 1,
                                                                   2 * rng.Uniform() - 1,
                                                                   2 * rng.Uniform() - 1));
        scene_n.push_back(Eigen::Vector3d(rng.Gaussian(), rng.Gaussian(), rng.Gaussian()).normalized());
      }
      const Eigen::Isometry3d init = X_true * Perturb(rng, 5 + 5 * rng.Uniform(), 5 + 5 * rng.Uniform());
      // hcm
      double c0 = CpuMs();
      const auto res = refiner.Refine(scene, init, scene_n);
      cpu[0].push_back(CpuMs() - c0);
      add[0].push_back(1e3 * Add(verts, res.X_SM, X_true));
      c0 = CpuMs();
      const auto res6 = refiner_ceres.Refine(scene, init, scene_n);
      cpu[6].push_back(CpuMs() - c0);
      add[6].push_back(1e3 * Add(verts, res6.X_SM, X_true));
      c0 = CpuMs();
      const auto res3 = refiner_p2p.Refine(scene, init, scene_n);
      cpu[3].push_back(CpuMs() - c0);
      add[3].push_back(1e3 * Add(verts, res3.X_SM, X_true));
      c0 = CpuMs();
      const auto res7 = refiner_sub.Refine(scene, init, scene_n);
      cpu[7].push_back(CpuMs() - c0);
      add[7].push_back(1e3 * Add(verts, res7.X_SM, X_true));
      // PCL clouds: scene expressed in the model frame of the initial guess (source), model = target.
      const Eigen::Isometry3d X_init_inv = init.inverse();
      pcl::PointCloud<pcl::PointNormal>::Ptr src_n(new pcl::PointCloud<pcl::PointNormal>);
      pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>);
      for (std::size_t i = 0; i < scene.size(); ++i) {
        const Eigen::Vector3d p = X_init_inv * scene[i], n = X_init_inv.linear() * scene_n[i];
        pcl::PointNormal q;
        q.x = p.x(), q.y = p.y(), q.z = p.z(), q.normal_x = n.x(), q.normal_y = n.y(), q.normal_z = n.z();
        src_n->push_back(q);
        src->push_back(pcl::PointXYZ(q.x, q.y, q.z));
      }
      // PCL point-to-plane ICP
      {
        c0 = CpuMs();
        pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
        icp.setInputSource(src_n);
        icp.setInputTarget(tgt_n);
        icp.setMaxCorrespondenceDistance(0.02);
        icp.setMaximumIterations(50);
        icp.setTransformationEpsilon(1e-10);
        pcl::PointCloud<pcl::PointNormal> aligned;
        icp.align(aligned);
        cpu[1].push_back(CpuMs() - c0);
        Eigen::Isometry3d T(
            icp.getFinalTransformation().cast<double>());  // X_M_initModel... maps src to model
        add[1].push_back(1e3 * Add(verts, init * T.inverse(), X_true));
      }
      // Open3D (0.16, legacy pipelines): point-to-plane with a Tukey kernel, and generalized ICP (covariances
      // estimated by Open3D from 20 neighbours), same source/target, correspondence distance and budget.
      {
        namespace o3r = open3d::pipelines::registration;
        open3d::geometry::PointCloud o_src, o_tgt;
        for (const auto& q : *src) o_src.points_.emplace_back(q.x, q.y, q.z);
        o_tgt.points_ = model.points;
        o_tgt.normals_ = model.normals;
        const o3r::ICPConvergenceCriteria crit(1e-10, 1e-10, 50);
        c0 = CpuMs();
        const auto r1 = o3r::RegistrationICP(
            o_src, o_tgt, 0.02, Eigen::Matrix4d::Identity(),
            o3r::TransformationEstimationPointToPlane(std::make_shared<o3r::TukeyLoss>(0.0025)), crit);
        cpu[4].push_back(CpuMs() - c0);
        add[4].push_back(1e3 * Add(verts, init * Eigen::Isometry3d(r1.transformation_).inverse(), X_true));
        open3d::geometry::PointCloud g_src = o_src, g_tgt;
        g_tgt.points_ = model.points;
        c0 = CpuMs();
        const auto r2 =
            o3r::RegistrationGeneralizedICP(g_src, g_tgt, 0.02, Eigen::Matrix4d::Identity(),
                                            o3r::TransformationEstimationForGeneralizedICP(), crit);
        cpu[5].push_back(CpuMs() - c0);
        add[5].push_back(1e3 * Add(verts, init * Eigen::Isometry3d(r2.transformation_).inverse(), X_true));
      }
      // PCL GICP (clouds are centred: the model frame is the bounding-box centre)
      {
        c0 = CpuMs();
        pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
        gicp.setInputSource(src);
        gicp.setInputTarget(tgt);
        gicp.setMaxCorrespondenceDistance(0.02);
        gicp.setMaximumIterations(50);
        pcl::PointCloud<pcl::PointXYZ> aligned;
        gicp.align(aligned);
        cpu[2].push_back(CpuMs() - c0);
        Eigen::Isometry3d T(gicp.getFinalTransformation().cast<double>());
        add[2].push_back(1e3 * Add(verts, init * T.inverse(), X_true));
      }
    }
    const char* names[8] = {
        "hcm",         "pcl-p2plane", "pcl-gicp", "hcm-no-point-term", "open3d-p2plane-tukey",
        "open3d-gicp", "hcm-ceres",   "hcm-1600"};
    for (int m = 0; m < 8; ++m) rows.push_back({names[m], s.name, Median(add[m]), Median(cpu[m])});
  }
  std::printf("model %s, %d trials per setting\n%-20s %-26s %14s %12s\n", model_name.c_str(), trials,
              "method", "setting", "median ADD mm", "CPU ms p50");
  for (const Row& r : rows)
    std::printf("%-20s %-26s %14.4f %12.2f\n", r.method.c_str(), r.setting.c_str(), r.add, r.cpu);
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << "{\"model\": \"" << model_name << "\", \"trials\": " << trials << ", \"refinement\": [";
    for (std::size_t i = 0; i < rows.size(); ++i)
      out << (i ? ", " : "") << "{\"method\": \"" << rows[i].method << "\", \"setting\": \""
          << rows[i].setting << "\", \"median_add_mm\": " << rows[i].add
          << ", \"cpu_ms_p50\": " << rows[i].cpu << "}";
    out << "], \"detection\": " << detection_json << "}\n";
  }
  return 0;
}
