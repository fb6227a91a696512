#include "hcm/eval/evaluator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "hcm/eval/dataset_models.hpp"
#include "hcm/eval/grasp_truth.hpp"
#include "hcm/geometry/mesh_io.hpp"
#include "hcm/hw_sim/depth_renderer.hpp"
#include "hcm/perception/discharge_detector.hpp"
#include "hcm/perception/work_detector.hpp"
#include "report_draw.hpp"

namespace hcm::eval {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d V3(const json& j, double scale) {
  return Eigen::Vector3d(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()) * scale;
}
Eigen::Isometry3d PoseW(const json& R, const json& t_mm) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 9; ++i) X.linear()(i / 3, i % 3) = R[i].get<double>();
  X.translation() = V3(t_mm, 1e-3);
  return X;
}

struct Counts {
  int gt = 0, tp = 0, fp = 0;
  json Json() const {
    const double p = tp + fp > 0 ? static_cast<double>(tp) / (tp + fp) : 0.0;
    const double r = gt > 0 ? static_cast<double>(tp) / gt : 0.0;
    return {{"targets", gt}, {"tp", tp}, {"fp", fp}, {"precision", p}, {"recall", r}};
  }
};

const char* VisBin(double v) {
  return v >= 0.75 ? ">=0.75" : v >= 0.5 ? "0.5-0.75" : v >= 0.1 ? "0.1-0.5" : "<0.1";
}

double Ratio(int a, int b) { return b > 0 ? static_cast<double>(a) / b : 0.0; }

json Stats(const std::vector<double>& v) {
  return {{"median", Percentile(v, 50)}, {"p90", Percentile(v, 90)}, {"count", v.size()}};
}

struct Estimate {
  int obj_id = 0;
  double score = 0;
  Eigen::Isometry3d X_CM = Eigen::Isometry3d::Identity();
  double graspability = 0;
  std::optional<perception::GraspChoice> grasp;
};

}  // namespace

EvalSummary Evaluate(const BopDataset& ds, const EvalOptions& opt) {
  std::string split = opt.split;
  const auto splits = ds.Splits();
  if (split.empty()) {
    if (splits.empty()) throw std::invalid_argument(ds.root().string() + ": no split folder with scenes");
    split = std::find(splits.begin(), splits.end(), "test") != splits.end() ? "test" : splits.front();
  } else if (std::find(splits.begin(), splits.end(), split) == splits.end()) {
    std::string known;
    for (const auto& s : splits) known += (known.empty() ? "" : ", ") + s;
    throw std::invalid_argument("unknown split '" + split + "' in " + ds.root().string() +
                                " (it has: " + known + ")");
  }
  auto registry = std::make_shared<const perception::WorkpieceRegistry>(RegistryFromDataset(ds));
  perception::WorkDetector detector(registry);
  perception::DischargeDetector discharger(registry);
  std::map<int, std::vector<ModelGrasp>> grasp_sets;
  for (const auto& [id, info] : ds.models_info())
    grasp_sets[id] = GraspSet(*registry->Find(static_cast<std::uint64_t>(id)), ds.metric_model(id));

  std::map<std::pair<int, int>, std::vector<BopResult>> csv;
  if (opt.results_in)
    for (const auto& r : ReadResultsCsv(*opt.results_in)) csv[{r.scene_id, r.im_id}].push_back(r);

  // HCM_EVAL_DEBUG: one line per offered grasp (pose TP/FP, clear, transfer error) on stderr.
  const bool debug = std::getenv("HCM_EVAL_DEBUG") != nullptr;
  std::vector<int> scene_ids = ds.SceneIds(split);
  if (opt.max_scenes >= 0 && static_cast<int>(scene_ids.size()) > opt.max_scenes)
    scene_ids.resize(opt.max_scenes);

  // Accumulators.
  Counts all;
  std::map<std::string, Counts> by_class, by_clutter, by_vis;
  std::vector<ScoredHit> hits;
  int targets = 0, targets_05 = 0, tp_05 = 0;
  int adds_tp = 0, mssd5_tp = 0, mssd10_tp = 0;
  const std::vector<double> ar_fracs = {0.05, 0.10, 0.15, 0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50};
  std::vector<int> ar_mssd(10, 0), ar_mspd(10, 0), ar_vsd(100, 0);
  hw_sim::DepthRenderer renderer;
  std::map<int, std::shared_ptr<const geometry::TriangleMesh>> shared_meshes;
  for (const auto& [id, info] : ds.models_info())
    shared_meshes[id] = std::make_shared<const geometry::TriangleMesh>(ds.mesh(id));
  // Renders one object alone: its depth image and the pixel box [u0, v0, u1, v1) it covers.
  auto render_alone = [&](int obj, const Eigen::Isometry3d& X_CM, const hw_sim::CameraIntrinsics& k,
                          std::array<int, 4>* box) {
    hw_sim::RenderedFrame f;
    const hw_sim::SceneObject o{shared_meshes.at(obj), X_CM, 1};
    renderer.Render(k, Eigen::Isometry3d::Identity(), std::span<const hw_sim::SceneObject>(&o, 1), &f);
    *box = {k.width, k.height, 0, 0};
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u)
        if (f.depth.data[static_cast<std::size_t>(v) * k.width + u] > 0)
          *box = {std::min((*box)[0], u), std::min((*box)[1], v), std::max((*box)[2], u + 1),
                  std::max((*box)[3], v + 1)};
    return std::move(f.depth.data);
  };
  std::vector<double> mssd_mm, rot_deg, trans_mm;
  int top1_scenes = 0, top1_ok = 0, empty_scenes = 0, empty_false = 0, distractor_scenes = 0,
      distractor_fp = 0;
  std::vector<double> transfer_mm, g_score, g_success;
  int grasp_offered = 0, grasp_clear = 0;
  int dis_scenes = 0, dis_ok = 0, dis_refusals_ok = 0, dis_place_exists = 0, dis_place_ok = 0;
  std::vector<double> dis_conf;
  std::vector<bool> dis_correct;
  std::vector<double> runtime_ms, dis_runtime_ms;
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<BopResult> results;
  std::vector<SceneDrawing> drawings;
  std::map<std::string, std::pair<int, int>> vis_hist;  // 0.1-bins: targets, found
  int bin_images = 0, discharge_images = 0;

  int done = 0;
  for (int scene_id : scene_ids) {
    const fs::path sdir = ds.SceneDir(split, scene_id);
    json hcm = json::object();
    if (fs::exists(sdir / "scene_hcm.json")) {
      std::ifstream in(sdir / "scene_hcm.json");
      hcm = json::parse(in);
    }
    for (const BopImage& im : ds.ReadScene(split, scene_id)) {
      const std::string key = std::to_string(im.im_id);
      const json h = hcm.contains(key) ? hcm[key] : json::object();
      perception::DepthCapture cap;
      cap.depth = ds.ReadDepth(split, scene_id, im);
      const int width = im.camera.width > 0 ? im.camera.width : 640;
      cap.intrinsics = {im.camera.fx, im.camera.fy, im.camera.cx,
                        im.camera.cy, width,        static_cast<int>(cap.depth.size()) / width};
      if (im.camera.X_CW) {
        cap.X_WS = im.camera.X_CW->inverse();
      } else {  // foreign data: a world with z up = −camera z
        cap.X_WS.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
      }
      Eigen::AlignedBox3d area(Eigen::Vector3d::Constant(-10), Eigen::Vector3d::Constant(10));
      if (h.contains("area_w_mm"))
        area = Eigen::AlignedBox3d(V3(h["area_w_mm"][0], 1e-3), V3(h["area_w_mm"][1], 1e-3));
      const std::string task = h.value("task", "bin");

      if (task == "discharge") {
        ++discharge_images, ++dis_scenes;
        const int target = h.value("target_obj_id", 0);
        const auto t0 = std::chrono::steady_clock::now();
        const perception::DischargeOutcome o =
            discharger.Detect(cap, area, static_cast<std::uint64_t>(target));
        dis_runtime_ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        const bool exists = h.value("valid_place_count", 1) > 0;
        dis_place_exists += exists ? 1 : 0;
        bool ok = false;
        if (o.placement) {
          const auto& fm = h["free_map"];
          const GreyImage free = ReadPng(sdir / fm["file"].get<std::string>());
          const double cell = fm["cell_mm"].get<double>() * 1e-3;
          const Eigen::Vector3d origin = V3(fm["origin_mm"], 1e-3);
          const double floor_z = h.value("floor_z_w_mm", 0.0) * 1e-3;
          const auto& mesh = ds.mesh(target);
          const auto samples = mesh.SampleSurface(1500, 3).points;
          bool inside = true, clear = true;
          double zmin = kInf;
          for (const auto& p : samples) {
            const Eigen::Vector3d w = o.placement->X_WM * p;
            zmin = std::min(zmin, w.z());
            const int i = static_cast<int>(std::floor((w.x() - origin.x()) / cell));
            const int j = static_cast<int>(std::floor((w.y() - origin.y()) / cell));
            if (i < 0 || j < 0 || i >= free.width || j >= free.height) {
              inside = false;
              continue;
            }
            if (free.data[static_cast<std::size_t>(j) * free.width + i] == 0) clear = false;
          }
          const double tilt =
              std::acos(std::clamp(o.placement->X_WM.linear().col(2).z(), -1.0, 1.0)) * 180 / M_PI;
          ok = inside && clear && std::abs(zmin - floor_z) <= 0.003 && tilt <= 5.0;
          dis_conf.push_back(o.placement->confidence);
          dis_correct.push_back(ok);
          if (exists && ok) ++dis_place_ok;
        } else {
          ok = !exists;
          dis_refusals_ok += ok ? 1 : 0;
        }
        dis_ok += ok ? 1 : 0;
        continue;
      }

      ++bin_images;
      std::set<int> target_ids;
      if (h.contains("target_obj_id"))
        target_ids.insert(h["target_obj_id"].get<int>());
      else
        for (const auto& g : im.gt) target_ids.insert(g.obj_id);
      const std::string clutter = h.value("clutter", "none");
      const bool is_empty = h.value("empty", false);
      const bool has_distractor = h.contains("distractors") && !h["distractors"].empty();

      // Estimates.
      std::vector<Estimate> est;
      double scene_ms = 0;
      if (opt.results_in) {
        for (const auto& r : csv[{scene_id, im.im_id}]) {
          est.push_back({r.obj_id, r.score, r.X_CM, 0.0, std::nullopt});
          scene_ms = std::max(scene_ms, r.time_s * 1e3);
        }
      } else {
        for (int obj : target_ids) {
          if (!registry->Find(static_cast<std::uint64_t>(obj))) continue;
          interface::CallOptions co;
          co.timeout_s = 600;
          const auto t0 = std::chrono::steady_clock::now();
          const perception::DetectionOutcome out =
              detector.Detect(cap, static_cast<std::uint64_t>(obj), area, co);
          const double ms =
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          scene_ms += ms;
          for (const auto& [name, v] : out.report.stage_ms) stage_ms[name].push_back(v);
          for (const auto& d : out.report.detections)
            est.push_back({obj, d.support_ratio * d.inlier_fraction, d.X_SM, d.graspability, d.grasp});
        }
        for (const auto& e : est)
          results.push_back({scene_id, im.im_id, e.obj_id, e.score, e.X_CM, scene_ms * 1e-3});
      }
      runtime_ms.push_back(scene_ms);

      // Matching per object id.
      std::vector<int> est_match(est.size(), -1);  // gt index (into im.gt) of the 0.1·d match
      std::vector<bool> gt_found(im.gt.size(), false);
      const PinholeK K{im.camera.fx, im.camera.fy, im.camera.cx, im.camera.cy};
      const double px_scale = width / 640.0;
      for (int obj : target_ids) {
        std::vector<int> ei, gi;
        for (std::size_t e = 0; e < est.size(); ++e)
          if (est[e].obj_id == obj) ei.push_back(static_cast<int>(e));
        for (std::size_t g = 0; g < im.gt.size(); ++g)
          if (im.gt[g].obj_id == obj) gi.push_back(static_cast<int>(g));
        if (!ds.models_info().count(obj)) continue;
        const MetricModel& mm = ds.metric_model(obj);
        const double d = mm.diameter;
        const double cap_mssd = std::max(0.5 * d, 0.010);
        std::vector<std::vector<double>> e_mssd(ei.size(), std::vector<double>(gi.size(), kInf));
        auto e_mspd = e_mssd, e_adds = e_mssd;
        std::vector<double> scores;
        // VSD needs each object rendered alone at both poses (δ = 15 mm, τ = 0.05…0.5·d).
        hw_sim::CameraIntrinsics intr;
        intr.fx = im.camera.fx, intr.fy = im.camera.fy, intr.cx = im.camera.cx, intr.cy = im.camera.cy;
        intr.width = width, intr.height = static_cast<int>(cap.depth.size()) / width;
        std::vector<double> taus;
        for (double f : ar_fracs) taus.push_back(f * d);
        std::vector<std::vector<float>> gt_depth(gi.size()), est_depth(ei.size());
        std::vector<std::array<int, 4>> gt_box(gi.size()), est_box(ei.size());
        std::vector<std::vector<std::vector<double>>> e_vsd(
            10, std::vector<std::vector<double>>(ei.size(), std::vector<double>(gi.size(), kInf)));
        for (std::size_t a = 0; a < ei.size(); ++a) {
          scores.push_back(est[ei[a]].score);
          for (std::size_t b = 0; b < gi.size(); ++b) {
            const auto& Xe = est[ei[a]].X_CM;
            const auto& Xg = im.gt[gi[b]].X_CM;
            if ((Xe.translation() - Xg.translation()).norm() > d) continue;
            e_mssd[a][b] = Mssd(mm, Xe, Xg, cap_mssd);
            if (gt_depth[b].empty()) gt_depth[b] = render_alone(obj, Xg, intr, &gt_box[b]);
            if (est_depth[a].empty()) est_depth[a] = render_alone(obj, Xe, intr, &est_box[a]);
            const std::array<int, 4> roi{
                std::min(gt_box[b][0], est_box[a][0]), std::min(gt_box[b][1], est_box[a][1]),
                std::max(gt_box[b][2], est_box[a][2]), std::max(gt_box[b][3], est_box[a][3])};
            const auto vsd = Vsd(cap.depth, est_depth[a], gt_depth[b], width, roi, 0.015, taus);
            for (int t = 0; t < 10; ++t) e_vsd[t][a][b] = vsd[t];
            e_mspd[a][b] = Mspd(mm, K, Xe, Xg, 50 * px_scale);
            if (e_mssd[a][b] < 0.5 * d) e_adds[a][b] = AddS(mm, Xe, Xg);
          }
        }
        auto visib = [&](int b) { return im.gt_info.empty() ? 1.0 : im.gt_info[gi[b]].visib_fract; };
        auto count_matches = [&](const std::vector<std::vector<double>>& err, double thr) {
          int n = 0;
          for (int m : GreedyMatch(scores, err, thr))
            if (m >= 0 && visib(m) >= 0.1) ++n;
          return n;
        };
        const std::vector<int> match = GreedyMatch(scores, e_mssd, 0.1 * d);
        const std::string cls = registry->Find(static_cast<std::uint64_t>(obj))->name;
        for (std::size_t b = 0; b < gi.size(); ++b) {
          if (visib(static_cast<int>(b)) < 0.1) continue;
          ++targets, ++all.gt, ++by_class[cls].gt, ++by_clutter[clutter].gt, ++by_vis[VisBin(visib(b))].gt;
          if (visib(static_cast<int>(b)) >= 0.5) ++targets_05;
        }
        for (std::size_t a = 0; a < ei.size(); ++a) {
          const int m = match[a];
          if (m >= 0 && visib(m) < 0.1) continue;  // matched a non-target: ignored
          const bool tp = m >= 0;
          hits.push_back({scores[a], tp});
          if (tp) {
            est_match[ei[a]] = gi[m];
            gt_found[gi[m]] = true;
            ++all.tp, ++by_class[cls].tp, ++by_clutter[clutter].tp, ++by_vis[VisBin(visib(m))].tp;
            if (visib(m) >= 0.5) ++tp_05;
            const PoseErrors pe = ComputeErrors(mm, nullptr, est[ei[a]].X_CM, im.gt[gi[m]].X_CM);
            mssd_mm.push_back(pe.mssd * 1e3);
            rot_deg.push_back(pe.rotation_deg);
            trans_mm.push_back(pe.translation * 1e3);
          } else {
            ++all.fp, ++by_class[cls].fp, ++by_clutter[clutter].fp;
            if (has_distractor) ++distractor_fp;
            if (is_empty) ++empty_false;
          }
        }
        adds_tp += count_matches(e_adds, 0.1 * d);
        mssd5_tp += count_matches(e_mssd, 0.005);
        mssd10_tp += count_matches(e_mssd, 0.010);
        for (int k = 0; k < 10; ++k) {
          ar_mssd[k] += count_matches(e_mssd, ar_fracs[k] * d);
          ar_mspd[k] += count_matches(e_mspd, (k + 1) * 5.0 * px_scale);
          for (int t = 0; t < 10; ++t) ar_vsd[10 * k + t] += count_matches(e_vsd[t], ar_fracs[k]);
        }
        for (std::size_t b = 0; b < gi.size(); ++b) {
          const double v = visib(static_cast<int>(b));
          const std::string bin = std::to_string(std::min(9, static_cast<int>(v * 10)));
          ++vis_hist[bin].first;
          vis_hist[bin].second += gt_found[gi[b]] ? 1 : 0;
        }
      }
      empty_scenes += is_empty ? 1 : 0;
      distractor_scenes += has_distractor ? 1 : 0;

      // Grasps against the true scene.
      std::vector<int> grasp_ok(est.size(), -1);  // -1 no grasp, 0 failed, 1 succeeded
      if (!opt.results_in && h.contains("grasps")) {
        TrueScene truth;
        for (const auto& s : h.value("solids", json::array()))
          truth.AddBox(V3(s["size_mm"], 1e-3), PoseW(s["R_w"], s["t_w_mm"]), 0.003);
        for (const auto& g : im.gt) truth.AddMesh(ds.mesh(g.obj_id), cap.X_WS * g.X_CM, 0.002);
        for (const auto& dj : h.value("distractors", json::array())) {
          static std::map<std::string, geometry::TriangleMesh> cache;
          const std::string file = (ds.root() / dj["model"].get<std::string>()).string();
          if (!cache.count(file)) cache[file] = geometry::ReadPly(file, 1e-3);
          truth.AddMesh(cache[file], PoseW(dj["R_w"], dj["t_w_mm"]), 0.002);
        }
        for (std::size_t e = 0; e < est.size(); ++e) {
          if (!est[e].grasp) continue;
          ++grasp_offered;
          const auto& gc = *est[e].grasp;
          const GraspKind kind =
              gc.kind == perception::GraspChoice::Kind::kVacuum ? GraspKind::kVacuum : GraspKind::kJaw;
          const auto* model = registry->Find(static_cast<std::uint64_t>(est[e].obj_id));
          const Eigen::Isometry3d X_WG = cap.X_WS * est[e].X_CM * gc.X_MG;
          const double jaw_width = kind == GraspKind::kJaw ? model->jaw_grasps[gc.index].width : 0.0;
          const bool clear = !GraspBlocked(truth, model->end_effector, kind, jaw_width, X_WG);
          grasp_clear += clear ? 1 : 0;
          std::optional<Transfer> best;
          for (std::size_t g = 0; g < im.gt.size(); ++g) {
            if (im.gt[g].obj_id != est[e].obj_id) continue;
            const auto t =
                TransferError(grasp_sets[est[e].obj_id], kind, (cap.X_WS * im.gt[g].X_CM).inverse() * X_WG);
            if (t && (!best || t->position < best->position)) best = t;
          }
          if (best) transfer_mm.push_back(best->position * 1e3);
          grasp_ok[e] = clear && best && best->position <= 0.005 ? 1 : 0;
          if (debug)
            std::fprintf(stderr,
                         "scene %d est %zu obj %d graspability %.3f pose %s grasp %s%d clear %d transfer "
                         "%.1f mm tilt %.0f deg\n",
                         scene_id, e, est[e].obj_id, est[e].graspability, est_match[e] >= 0 ? "TP" : "FP",
                         kind == GraspKind::kVacuum ? "vac" : "jaw", gc.index, clear,
                         best ? 1e3 * best->position : -1.0, GraspTiltDeg(X_WG, Eigen::Vector3d::UnitZ()));
        }
        bool any_feasible = false;
        for (const auto& list : h["grasps"]) any_feasible = any_feasible || !list.empty();
        if (any_feasible) {
          ++top1_scenes;
          for (std::size_t e = 0; e < est.size(); ++e)  // the detector's order: graspability first
            if (est[e].grasp) {
              top1_ok += grasp_ok[e] == 1 ? 1 : 0;
              if (debug)
                std::fprintf(stderr, "scene %d top-1: est %zu %s\n", scene_id, e,
                             grasp_ok[e] == 1 ? "ok" : "failed");
              break;
            }
        }
        for (std::size_t e = 0; e < est.size(); ++e) {
          g_score.push_back(est[e].graspability);
          g_success.push_back(grasp_ok[e] == 1 ? 1.0 : 0.0);
        }
      }

      // Report drawing for a sample of scenes.
      const int stride = std::max(1, static_cast<int>(scene_ids.size()) / std::max(1, opt.report_scenes));
      if (opt.report_dir && static_cast<int>(drawings.size()) < opt.report_scenes && done % stride == 0) {
        SceneDrawing sd;
        sd.title = split + "/" + SceneFolderName(scene_id) + " " + clutter;
        sd.depth = cap.depth;
        sd.width = width;
        sd.height = static_cast<int>(cap.depth.size()) / width;
        sd.K = K;
        for (std::size_t e = 0; e < est.size(); ++e) {
          DrawnPose p;
          p.mesh = &ds.mesh(est[e].obj_id);
          p.X_CM = est[e].X_CM;
          p.kind = est_match[e] >= 0 ? DrawnPose::kCorrect : DrawnPose::kWrong;
          if (est[e].grasp) p.X_CG = est[e].X_CM * est[e].grasp->X_MG;
          sd.poses.push_back(p);
        }
        for (std::size_t g = 0; g < im.gt.size(); ++g)
          if (!gt_found[g] && target_ids.count(im.gt[g].obj_id) &&
              (im.gt_info.empty() || im.gt_info[g].visib_fract >= 0.1))
            sd.poses.push_back({&ds.mesh(im.gt[g].obj_id), im.gt[g].X_CM, std::nullopt, DrawnPose::kMissed});
        drawings.push_back(std::move(sd));
      }
    }
    ++done;
    if (opt.progress) opt.progress(done, static_cast<int>(scene_ids.size()));
  }

  // Summary.
  EvalSummary s;
  s.scenes = static_cast<int>(scene_ids.size());
  s.precision = Ratio(all.tp, all.tp + all.fp);
  s.recall = Ratio(all.tp, targets);
  s.recall_visib_05 = Ratio(tp_05, targets_05);
  s.f1 = s.precision + s.recall > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
  s.median_mssd_mm = Percentile(mssd_mm, 50);
  s.has_grasps = !opt.results_in;
  s.top1_success = Ratio(top1_ok, top1_scenes);
  s.discharge_success = Ratio(dis_ok, dis_scenes);
  s.discharge_ece = ExpectedCalibrationError(dis_conf, dis_correct);
  s.runtime_p50_ms = Percentile(runtime_ms, 50);
  s.runtime_p95_ms = Percentile(runtime_ms, 95);
  double arm = 0, arp = 0, arv = 0;
  for (int k = 0; k < 10; ++k) arm += Ratio(ar_mssd[k], targets) / 10, arp += Ratio(ar_mspd[k], targets) / 10;
  for (int k = 0; k < 100; ++k) arv += Ratio(ar_vsd[k], targets) / 100;
  json j;
  j["dataset"] = ds.root().string();
  j["split"] = split;
  j["scenes"] = s.scenes;
  j["bin_images"] = bin_images;
  j["discharge_images"] = discharge_images;
  j["source"] = opt.results_in ? "results file " + opt.results_in->string() : "hcm work detector";
  json det = {{"precision", s.precision},
              {"recall", s.recall},
              {"recall_visib_ge_0.5", s.recall_visib_05},
              {"f1", s.f1},
              {"ap", AveragePrecision(hits, targets)},
              {"median_mssd_mm", s.median_mssd_mm},
              {"p90_mssd_mm", Percentile(mssd_mm, 90)},
              {"recall_adds_0.1d", Ratio(adds_tp, targets)},
              {"recall_mssd_5mm", Ratio(mssd5_tp, targets)},
              {"recall_mssd_10mm", Ratio(mssd10_tp, targets)},
              {"rotation_error_deg", Stats(rot_deg)},
              {"translation_error_mm", Stats(trans_mm)},
              {"ar_mssd", arm},
              {"ar_mspd", arp},
              {"ar_vsd", arv},
              {"targets", targets},
              {"targets_visib_ge_0.5", targets_05},
              {"tp", all.tp},
              {"fp", all.fp},
              {"empty_bins", {{"images", empty_scenes}, {"false_detections", empty_false}}},
              {"distractor_bins", {{"images", distractor_scenes}, {"false_positives", distractor_fp}}}};
  for (const auto& [k, c] : by_class) det["by_class"][k] = c.Json();
  for (const auto& [k, c] : by_clutter) det["by_clutter"][k] = c.Json();
  for (const auto& [k, c] : by_vis) {
    json v = c.Json();
    v.erase("fp");
    v.erase("precision");
    det["by_visibility"][k] = v;
  }
  j["detection"] = det;
  const auto rho = Spearman(g_score, g_success);
  j["grasp"] = {{"top1_success", opt.results_in ? json(nullptr) : json(s.top1_success)},
                {"top1_images", top1_scenes},
                {"top1_successes", top1_ok},
                {"grasps_offered", grasp_offered},
                {"collision_free_fraction", Ratio(grasp_clear, grasp_offered)},
                {"transfer_error_mm", Stats(transfer_mm)},
                {"spearman_graspability_success", rho ? json(*rho) : json(nullptr)}};
  j["discharge"] = {
      {"success", s.discharge_success},
      {"ece", s.discharge_ece},
      {"images", dis_scenes},
      {"images_with_a_valid_place", dis_place_exists},
      {"placed_correctly", dis_place_ok},
      {"correct_refusals", dis_refusals_ok},
      {"runtime_ms", {{"p50", Percentile(dis_runtime_ms, 50)}, {"p95", Percentile(dis_runtime_ms, 95)}}}};
  json rt = {{"p50", s.runtime_p50_ms},
             {"p95", s.runtime_p95_ms},
             {"max", Percentile(runtime_ms, 100)},
             {"what", "wall time of work detection per bin image"}};
  for (const auto& [k, v] : stage_ms)
    rt["stages"][k] = {{"p50", Percentile(v, 50)}, {"p95", Percentile(v, 95)}};
  j["runtime_ms"] = rt;
  s.json = j.dump(2);

  if (opt.results_out) {
    if (opt.results_out->has_parent_path()) fs::create_directories(opt.results_out->parent_path());
    WriteResultsCsv(*opt.results_out, results);
  }
  if (opt.report_dir) {
    std::vector<std::pair<double, double>> recall_vs_vis;
    for (int b = 0; b < 10; ++b) {
      const auto it = vis_hist.find(std::to_string(b));
      recall_vs_vis.push_back(it == vis_hist.end() ? std::pair{0.0, 0.0}
                                                   : std::pair{static_cast<double>(it->second.first),
                                                               Ratio(it->second.second, it->second.first)});
    }
    s.markdown = WriteReport(*opt.report_dir, j, drawings, recall_vs_vis, runtime_ms);
  }
  return s;
}

}  // namespace hcm::eval
