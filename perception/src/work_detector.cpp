#include "hcm/perception/work_detector.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "kd_tree.hpp"
#include "nearest_grid.hpp"
#include "ppf.hpp"
#include "segmentation.hpp"

namespace hcm::perception {

using interface::CallStatus;
using Code = interface::CallStatus::Code;

bool WorkDetectorConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  const std::pair<const char*, double> positive[] = {{"voxel", voxel},
                                                     {"ppf_step_fraction", ppf_step_fraction},
                                                     {"plane_threshold", plane_threshold},
                                                     {"cluster_tolerance", cluster_tolerance},
                                                     {"verify_depth_tolerance", verify_depth_tolerance},
                                                     {"max_tilt_deg", max_tilt_deg}};
  for (const auto& [name, v] : positive)
    if (!std::isfinite(v) || v <= 0) return fail(std::string(name) + " must be finite and > 0");
  if (model_samples < 100) return fail("model_samples must be >= 100");
  if (ppf_reference_points < 1) return fail("ppf_reference_points must be >= 1");
  if (plane_iterations < 1 || max_planes < 0)
    return fail("plane_iterations >= 1 and max_planes >= 0 required");
  if (!(min_plane_fraction >= 0 && min_plane_fraction <= 1))
    return fail("min_plane_fraction must be in [0, 1]");
  if (min_cluster_points < 3) return fail("min_cluster_points must be >= 3");
  if (!(small_segment_fraction >= 0) || !std::isfinite(small_segment_fraction) ||
      !(skip_explained_fraction >= 0))
    return fail("small_segment_fraction must be finite and >= 0, skip_explained_fraction >= 0");
  if (hypotheses_per_segment < 1 || max_instances_per_segment < 1 || max_windows_per_segment < 0)
    return fail(
        "hypotheses_per_segment and max_instances_per_segment must be >= 1, max_windows_per_segment >= 0");
  if (!(min_support_ratio >= 0 && min_support_ratio <= 1)) return fail("min_support_ratio must be in [0, 1]");
  if (!(coarse_accept_support >= 0) || !(coarse_accept_inliers >= 0))
    return fail("coarse_accept_support and coarse_accept_inliers must be >= 0 (> 1 switches it off)");
  if (!(coarse_keep_fraction >= 0 && coarse_keep_fraction <= 1))
    return fail("coarse_keep_fraction must be in [0, 1]");
  if (!(min_inlier_fraction >= 0 && min_inlier_fraction <= 1))
    return fail("min_inlier_fraction must be in [0, 1]");
  if (world_up.norm() < 1e-9 || !world_up.allFinite()) return fail("world_up must be a non-zero vector");
  if (!(min_rmse_gate > 0) || !(rmse_noise_factor > 0) || !(default_noise > 0))
    return fail("min_rmse_gate, rmse_noise_factor and default_noise must be > 0");
  if (outline_ring_px < 1) return fail("outline_ring_px must be >= 1");
  if (!(strong_fit_max_outline >= 0 && strong_fit_max_outline <= 1) ||
      !(strong_fit_support >= 0 && strong_fit_support <= 1) ||
      !(strong_fit_inliers >= 0 && strong_fit_inliers <= 1))
    return fail("strong_fit_max_outline, strong_fit_support and strong_fit_inliers must be in [0, 1]");
  if (!(max_outline_continuation >= 0 && max_outline_continuation <= 1))
    return fail("max_outline_continuation must be in [0, 1]");
  if (!(tool_margin >= 0) || !(contact_gap >= 0)) return fail("tool_margin and contact_gap must be >= 0");
  if (threads < 1) return fail("threads must be >= 1");
  if (!vacuum_grasps && !jaw_grasps) return fail("at least one of vacuum_grasps and jaw_grasps must be on");
  std::string r;
  if (!refiner.IsValid(&r)) return fail("refiner: " + r);
  if (!polish.IsValid(&r)) return fail("polish: " + r);
  return true;
}

namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
// CPU time of the calling thread, ms (the pose search's stage times: wall time would count the time a
// worker waits for a core on a loaded machine).
double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

struct TypeModel {
  // One refiner pair per worker thread (refiners are not thread-safe).
  struct Worker {
    std::unique_ptr<PoseRefiner> refiner, polish;
  };
  const WorkpieceModel* model = nullptr;
  std::vector<Eigen::Vector3d> dense_points, dense_normals;
  internal::NearestGrid dense_grid;  // nearest dense sample (exact, voxel lookup)
  internal::PpfModel ppf;
  std::vector<std::unique_ptr<Worker>> workers;
  // The first worker's coarse refiner holds the model (and its nearest-point grid); the others share it.
  std::unique_ptr<Worker> MakeWorker(const WorkDetectorConfig& cfg) const {
    auto w = std::make_unique<Worker>();
    w->refiner = std::make_unique<PoseRefiner>(cfg.refiner);
    if (workers.empty())
      w->refiner->SetModel(dense_points, dense_normals);
    else
      w->refiner->ShareModel(*workers.front()->refiner);
    w->polish = std::make_unique<PoseRefiner>(cfg.polish);
    w->polish->ShareModel(*w->refiner);
    return w;
  }
  std::vector<Eigen::Isometry3d> symmetries;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // bounding sphere of the dense samples (model frame)
  double radius = 0.0;
};

struct VerifyResult {
  int facing = 0, supported = 0, violated = 0;
  bool cut = false;  // stopped early: the score cannot exceed `beat` (see Verify)
  double support_ratio = 0.0;
  double visible_fraction = 0.0;
};

}  // namespace

struct WorkDetector::Impl {
  std::map<std::uint64_t, std::unique_ptr<TypeModel>> models;

  TypeModel& Get(const WorkpieceModel& m, const WorkDetectorConfig& cfg) {
    auto& slot = models[m.id];
    if (slot) return *slot;
    auto t = std::make_unique<TypeModel>();
    t->model = &m;
    const auto dense = m.mesh.SampleSurface(static_cast<std::size_t>(cfg.model_samples), 1);
    t->dense_points = dense.points;
    t->dense_normals = dense.normals;
    t->dense_grid.Build(&t->dense_points);
    Eigen::AlignedBox3d box;
    for (const auto& p : t->dense_points) box.extend(p);
    t->center = box.center();
    for (const auto& p : t->dense_points) t->radius = std::max(t->radius, (p - t->center).norm());
    // PPF model: samples thinned to the distance step.
    const double step = cfg.ppf_step_fraction * m.diameter;
    PointCloud pc{dense.points, dense.normals};
    const PointCloud thin = VoxelDownsample(pc, step);
    internal::PpfParams params;
    params.distance_step = step;
    t->ppf.Train(thin.points, thin.normals, m.diameter, params);
    t->workers.push_back(t->MakeWorker(cfg));
    t->symmetries = m.SymmetryTransforms(8);
    slot = std::move(t);
    return *slot;
  }
};

WorkDetector::WorkDetector(std::shared_ptr<const WorkpieceRegistry> registry, WorkDetectorConfig config)
    : registry_(std::move(registry)), config_(std::move(config)), impl_(std::make_unique<Impl>()) {
  if (!registry_) throw std::invalid_argument("WorkDetector: null workpiece registry");
  std::string why;
  if (!config_.IsValid(&why)) throw std::invalid_argument("WorkDetectorConfig: " + why);
  config_.world_up.normalize();
}

WorkDetector::~WorkDetector() = default;

void WorkDetector::Prepare(const std::vector<std::uint64_t>& type_ids) {
  for (auto id : type_ids)
    if (const WorkpieceModel* m = registry_->Find(id)) impl_->Get(*m, config_);
}

namespace {

// Projection test over every `stride`-th dense sample, or over the samples in `subset` when given (its
// indices must include every sample of the stride that faces the sensor at X_SM, see CanFace). With `beat`,
// the test stops (cut = true, counts partial) as soon as the score supported − 2 × violated can no longer
// exceed it, even if every sample left were supported.
VerifyResult Verify(const TypeModel& tm, const Eigen::Isometry3d& X_SM, const DepthCapture& cap, double tol,
                    int stride, const std::vector<int>* subset = nullptr,
                    double beat = -std::numeric_limits<double>::infinity()) {
  VerifyResult v;
  const Intrinsics& k = cap.intrinsics;
  const std::size_t n_samples = subset ? subset->size() : (tm.dense_points.size() + stride - 1) / stride;
  for (std::size_t s = 0; s < n_samples; ++s) {
    if (v.supported - 2.0 * v.violated + static_cast<double>(n_samples - s) <= beat) {
      v.cut = true;
      return v;
    }
    const std::size_t i = subset ? static_cast<std::size_t>((*subset)[s]) : s * stride;
    const Eigen::Vector3d p = X_SM * tm.dense_points[i];
    const Eigen::Vector3d n = X_SM.linear() * tm.dense_normals[i];
    if (p.z() <= 0 || n.dot(-p) / p.norm() < 0.1) continue;
    const int u = static_cast<int>(std::lround(k.fx * p.x() / p.z() + k.cx));
    const int w = static_cast<int>(std::lround(k.fy * p.y() / p.z() + k.cy));
    if (u < 0 || w < 0 || u >= k.width || w >= k.height) continue;
    ++v.facing;
    const float d = cap.depth[static_cast<std::size_t>(w) * k.width + u];
    if (!(d > 0) || !std::isfinite(d)) continue;
    const double diff = d - p.z();
    if (std::abs(diff) < tol)
      ++v.supported;
    else if (diff > tol)
      ++v.violated;
  }
  v.support_ratio =
      (v.supported + v.violated) > 0 ? static_cast<double>(v.supported) / (v.supported + v.violated) : 0;
  v.visible_fraction = v.facing > 0 ? static_cast<double>(v.supported) / v.facing : 0;
  return v;
}

// Render-and-compare in the image plane: surface registration cannot see a part's outline, so a pose can
// slide along a flat face (or a cylinder's axis), or turn about the viewing ray, until the model overhangs
// the part's silhouette. Shifts perpendicular to the viewing ray (2 mm steps to ±6 mm, then 1 mm) and turns
// about the ray through the part's centre (3° steps to ±12°, then 1°), alternated twice, are scored by the
// projection test (supported − 2 × violated samples); the best pose is kept.
//
// The candidates of one block (shifts ≤ `shift`, turns ≤ `turn` about the part's centre) are scored on the
// samples that can face the sensor at any of them (CanFace): the same scores with fewer projections.
std::vector<int> CanFace(const TypeModel& tm, const Eigen::Isometry3d& X, int stride, double turn,
                         double shift) {
  std::vector<int> out;
  const double disp = shift + turn * tm.radius;  // how far any sample can move
  for (std::size_t i = 0; i < tm.dense_points.size(); i += stride) {
    const Eigen::Vector3d p = X * tm.dense_points[i];
    const double r = p.norm();
    if (r <= disp + 1e-3) {
      out.push_back(static_cast<int>(i));
      continue;
    }
    // The normal turns by ≤ turn, the viewing direction by ≤ asin(disp / r) ≤ disp / (r − disp): the
    // facing cosine changes by at most their sum.
    const double margin = turn + disp / (r - disp) + 1e-3;
    if ((X.linear() * tm.dense_normals[i]).dot(-p) / r >= 0.1 - margin) out.push_back(static_cast<int>(i));
  }
  return out;
}

Eigen::Isometry3d SlideToSilhouette(const TypeModel& tm, const Eigen::Isometry3d& X_SM,
                                    const DepthCapture& cap, double tol) {
  std::vector<int> subset;
  // A candidate's score, or −∞ once it is clear that it does not beat the best so far (only strictly
  // higher scores move the pose, so the cut changes no result).
  double best_score = -std::numeric_limits<double>::infinity();
  auto score = [&](const Eigen::Isometry3d& X) {
    const VerifyResult v = Verify(tm, X, cap, tol, 3, subset.empty() ? nullptr : &subset, best_score);
    return v.cut ? -std::numeric_limits<double>::infinity() : v.supported - 2.0 * v.violated;
  };
  Eigen::Isometry3d best = X_SM;
  best_score = score(best);
  for (int round = 0; round < 2; ++round) {
    const double round_start_score = best_score;
    const Eigen::Vector3d c = best * tm.center;
    const Eigen::Vector3d ray = c.normalized();
    const Eigen::Vector3d e1 = ray.unitOrthogonal(), e2 = ray.cross(e1);
    for (const double step : {0.002, 0.001}) {
      const int n = step > 0.0015 ? 3 : 1;
      const Eigen::Isometry3d centre = best;
      subset = CanFace(tm, centre, 3, 0.0, std::sqrt(2.0) * n * step);
      for (int i = -n; i <= n; ++i)
        for (int j = -n; j <= n; ++j) {
          if (i == 0 && j == 0) continue;
          Eigen::Isometry3d X = centre;
          X.pretranslate(step * (i * e1 + j * e2));
          const double sc = score(X);
          if (sc > best_score) best_score = sc, best = X;
        }
    }
    for (const double step_deg : {3.0, 1.0}) {
      const int n = step_deg > 1.5 ? 4 : 1;
      const Eigen::Isometry3d centre = best;
      subset = CanFace(tm, centre, 3, n * step_deg * M_PI / 180.0, 0.0);
      const Eigen::Vector3d pivot = centre * tm.center;
      for (int i = -n; i <= n; ++i) {
        if (i == 0) continue;
        const Eigen::AngleAxisd turn(i * step_deg * M_PI / 180.0, ray);
        const Eigen::Isometry3d X =
            Eigen::Translation3d(pivot) * turn * Eigen::Translation3d(-pivot) * centre;
        const double sc = score(X);
        if (sc > best_score) best_score = sc, best = X;
      }
    }
    // A round that moved nothing would be repeated exactly by the next one (best only changes on a
    // strictly higher score).
    if (best_score == round_start_score) break;
  }
  return best;
}

// Fraction of the ring of pixels just outside the model's projected silhouette (`ring` px wide) where the
// sensor sees a surface within `tol` of the nearest model depth, i.e. where the model's surface continues
// beyond its outline. 0 when the ring has no valid pixels.
double OutlineContinuation(const TypeModel& tm, const Eigen::Isometry3d& X_SM, const DepthCapture& cap,
                           double tol, int ring) {
  const Intrinsics& k = cap.intrinsics;
  std::vector<Eigen::Vector3d> uvz;
  uvz.reserve(tm.dense_points.size());
  int u0 = k.width, v0 = k.height, u1 = -1, v1 = -1;
  for (const auto& pm : tm.dense_points) {
    const Eigen::Vector3d p = X_SM * pm;
    if (p.z() <= 0) continue;
    const double u = k.fx * p.x() / p.z() + k.cx, v = k.fy * p.y() / p.z() + k.cy;
    uvz.emplace_back(u, v, p.z());
    u0 = std::min(u0, static_cast<int>(u)), u1 = std::max(u1, static_cast<int>(u));
    v0 = std::min(v0, static_cast<int>(v)), v1 = std::max(v1, static_cast<int>(v));
  }
  if (uvz.empty()) return 0.0;
  const int m = ring + 3;
  u0 -= m, v0 -= m, u1 += m, v1 += m;
  const int w = u1 - u0 + 1, h = v1 - v0 + 1;
  if (w <= 0 || h <= 0 || w > 4 * k.width || h > 4 * k.height) return 0.0;
  constexpr float kFar = 1e6f;
  cv::Mat mask(h, w, CV_8U, cv::Scalar(0)), depth(h, w, CV_32F, cv::Scalar(kFar));
  for (const auto& q : uvz) {
    const int x = static_cast<int>(std::lround(q.x())) - u0, y = static_cast<int>(std::lround(q.y())) - v0;
    if (x < 0 || y < 0 || x >= w || y >= h) continue;
    mask.at<std::uint8_t>(y, x) = 255;
    float& d = depth.at<float>(y, x);
    d = std::min(d, static_cast<float>(q.z()));
  }
  // Close the gaps between samples, then the ring = dilated silhouette minus the silhouette.
  const cv::Mat k3 = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5));
  cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, k3);
  cv::Mat grown, near_depth;
  const cv::Mat kr = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * ring + 1, 2 * ring + 1));
  cv::dilate(mask, grown, kr);
  cv::erode(depth, near_depth,
            cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * ring + 5, 2 * ring + 5)));
  int valid = 0, continued = 0;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!grown.at<std::uint8_t>(y, x) || mask.at<std::uint8_t>(y, x)) continue;
      const int u = x + u0, v = y + v0;
      if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
      const float d = cap.depth[static_cast<std::size_t>(v) * k.width + u];
      const float z = near_depth.at<float>(y, x);
      if (!(d > 0) || !std::isfinite(d) || z >= kFar) continue;
      ++valid;
      if (std::abs(d - z) < tol) ++continued;
    }
  return valid > 0 ? static_cast<double>(continued) / valid : 0.0;
}

// More than `fraction` of the model's samples lie deeper than `depth` below the plane (sensor side positive).
bool SinksBelow(const TypeModel& tm, const internal::Plane& plane, const Eigen::Isometry3d& X_SM,
                double depth, double fraction) {
  int below = 0, n = 0;
  for (std::size_t i = 0; i < tm.dense_points.size(); i += 4, ++n)
    if (plane.Distance(X_SM * tm.dense_points[i]) < -depth) ++below;
  return below > fraction * n;
}

bool ContactVisible(const Eigen::Vector3d& p_S, const DepthCapture& cap, double tol) {
  const Intrinsics& k = cap.intrinsics;
  if (p_S.z() <= 0) return false;
  const int u = static_cast<int>(std::lround(k.fx * p_S.x() / p_S.z() + k.cx));
  const int v = static_cast<int>(std::lround(k.fy * p_S.y() / p_S.z() + k.cy));
  if (u < 0 || v < 0 || u >= k.width || v >= k.height) return false;
  const float d = cap.depth[static_cast<std::size_t>(v) * k.width + u];
  return d > 0 && std::abs(d - p_S.z()) < tol;
}

}  // namespace

DetectionOutcome WorkDetector::Detect(const DepthCapture& capture, std::uint64_t type_id,
                                      const Eigen::AlignedBox3d& area_W,
                                      const interface::CallOptions& options) {
  DetectionOutcome out;
  DetectionReport& rep = out.report;
  const auto t_start = Clock::now();
  auto fail = [&](Code code, std::string msg) {
    out.status = CallStatus::Error(code, std::move(msg));
    rep.detections.clear();
    return out;
  };
  const WorkpieceModel* model = registry_->Find(type_id);
  if (!model)
    return fail(Code::kNotFound, "unknown workpiece type ID " + std::to_string(type_id) +
                                     " (known: " + registry_->Describe() + ")");
  if (!(config_.vacuum_grasps && !model->vacuum_grasps.empty()) &&
      !(config_.jaw_grasps && !model->jaw_grasps.empty()))
    return fail(Code::kFailed, "workpiece type " + std::to_string(type_id) + " ('" + model->name +
                                   "') has no grasp for this cell's " +
                                   (config_.vacuum_grasps && config_.jaw_grasps ? "tools"
                                    : config_.vacuum_grasps                     ? "vacuum cup"
                                                                                : "parallel jaw") +
                                   ": it cannot be picked here");
  std::string why;
  if (!capture.IsValid(&why, config_.nan_is_no_return))
    return fail(Code::kInvalidArgument, "bad depth capture: " + why);
  if (area_W.isEmpty() || !area_W.min().allFinite() || !area_W.max().allFinite())
    return fail(Code::kInvalidArgument, "the area is empty or not finite");
  auto over_time = [&]() -> std::optional<DetectionOutcome> {
    if (options.cancel.cancelled()) return fail(Code::kCancelled, "work detection cancelled");
    if (MsSince(t_start) > 1000.0 * options.timeout_s)
      return fail(Code::kTimeout,
                  "work detection exceeded its " + std::to_string(options.timeout_s) + " s budget");
    return std::nullopt;
  };
  TypeModel& tm = impl_->Get(*model, config_);
  const double diameter = model->diameter;

  // Back-project and crop.
  auto t0 = Clock::now();
  PointCloud raw = BackProject(capture, 1, false);
  rep.stage_ms["backproject"] = MsSince(t0);
  t0 = Clock::now();
  PointCloud cropped;
  for (const auto& p : raw.points)
    if (area_W.contains(capture.X_WS * p)) cropped.points.push_back(p);
  if (cropped.points.size() < 3)
    return fail(Code::kFailed,
                "no depth points inside the commanded area (" + std::to_string(cropped.points.size()) +
                    " of " + std::to_string(raw.points.size()) +
                    " valid pixels): the area is outside the sensor's view or the image is empty");
  PointCloud scene = VoxelDownsample(cropped, config_.voxel);
  rep.scene_points = static_cast<int>(scene.size());
  rep.stage_ms["crop"] = MsSince(t0);
  if (auto o = over_time()) return *o;

  // Background: big planes (floor, walls) and what lies behind them.
  t0 = Clock::now();
  std::vector<char> background(scene.size(), 0);
  std::optional<internal::Plane> floor;        // the background plane most aligned with world up
  double floor_noise = config_.default_noise;  // RMS residual of the floor's plane fit
  const Eigen::Vector3d up_S0 = capture.X_WS.linear().transpose() * config_.world_up;
  std::vector<int> remaining(scene.size());
  for (std::size_t i = 0; i < scene.size(); ++i) remaining[i] = static_cast<int>(i);
  // Planes are searched among the points not yet removed and not part of a rejected plane; a rejected
  // plane (too small a connected piece: the coplanar tops of parts at one height) stays foreground, and the
  // search goes on, so a bin wall seen at a grazing angle behind such a plane is still found.
  std::vector<int> candidates = remaining;
  int accepted = 0;
  for (int k = 0; accepted < config_.max_planes && k < config_.max_planes + 3 && candidates.size() >= 100;
       ++k) {
    auto plane = internal::FitPlaneRansac(scene.points, candidates, config_.plane_threshold,
                                          config_.plane_iterations, 1234 + k);
    if (!plane) break;
    if (plane->inliers.size() < std::max<std::size_t>(100, config_.min_plane_fraction * remaining.size()))
      break;
    // Background only if one connected piece of the plane is large: the coplanar top faces of several
    // parts lying at one height are as large together, but each piece is only one part's face.
    std::vector<Eigen::Vector3d> in_pts;
    for (int i : plane->inliers) in_pts.push_back(scene.points[i]);
    const Eigen::AlignedBox3d box = internal::LargestClusterBox(in_pts, 3 * config_.voxel);
    std::vector<char> in_plane(scene.size(), 0);
    for (int i : plane->inliers) in_plane[i] = 1;
    // A bin has one floor (the first large plane facing up) and walls (near-vertical planes); a second
    // large horizontal plane, or a slanted one, is the top of touching parts and stays foreground.
    const double up_cos = std::abs(plane->normal.dot(up_S0));
    const bool is_floor = up_cos > 0.9 && !floor, is_wall = up_cos < 0.5;
    if (box.isEmpty() || box.diagonal().norm() < 1.5 * diameter || !(is_floor || is_wall)) {
      std::vector<int> rest;
      for (int i : candidates)
        if (!in_plane[i]) rest.push_back(i);
      candidates.swap(rest);
      continue;
    }
    ++accepted;
    if (plane->d < 0) plane->normal = -plane->normal, plane->d = -plane->d;  // sensor (origin) on the + side
    if (is_floor) {
      floor = *plane;
      double sum2 = 0;
      for (int i : plane->inliers) sum2 += std::pow(plane->Distance(scene.points[i]), 2);
      floor_noise = std::sqrt(sum2 / std::max<std::size_t>(1, plane->inliers.size()));
    }
    std::vector<int> keep, keep_candidates;
    for (int i : remaining) {
      if (plane->Distance(scene.points[i]) < config_.plane_threshold)
        background[i] = 1;
      else
        keep.push_back(i);
    }
    for (int i : candidates)
      if (!background[i]) keep_candidates.push_back(i);
    remaining.swap(keep);
    candidates.swap(keep_candidates);
  }
  // Normals for the foreground only (PCA of neighbours within the foreground, toward the sensor).
  rep.stage_ms["planes"] = MsSince(t0);
  {
    PointCloud fgc;
    for (int i : remaining) fgc.points.push_back(scene.points[i]);
    EstimateNormals(&fgc, 10, Eigen::Vector3d::Zero(), config_.threads);
    scene.normals.assign(scene.size(), Eigen::Vector3d::Zero());
    for (std::size_t j = 0; j < remaining.size(); ++j) scene.normals[remaining[j]] = fgc.normals[j];
  }
  rep.stage_ms["background"] = MsSince(t0);

  // Segmentation.
  t0 = Clock::now();
  std::vector<Eigen::Vector3d> fg;
  std::vector<int> fg_index;
  for (int i : remaining) fg.push_back(scene.points[i]), fg_index.push_back(i);
  const auto clusters =
      internal::EuclideanClusters(fg, config_.cluster_tolerance, config_.min_cluster_points);
  rep.segments = static_cast<int>(clusters.size());
  rep.stage_ms["segment"] = MsSince(t0);
  if (auto o = over_time()) return *o;

  const auto t_pose = Clock::now();
  // Pose per segment, with verification. Work on the foreground cloud: a part whose visible faces split
  // into several segments (an L-bracket's plate and the top of its upright leg, a tee's run and the rim of
  // its branch) votes and refines with all of its points, because PPF pairs and the refinement set come
  // from the foreground near the hypothesis, not from the segment alone. Segments are searched
  // independently (in parallel with config.threads > 1) and merged in segment order, dropping duplicates.
  std::vector<Eigen::Vector3d> fg_normals;
  fg_normals.reserve(fg.size());
  for (int i : fg_index) fg_normals.push_back(scene.normals[i]);
  const internal::KdTree fg_tree(&fg);
  const double ppf_step = config_.ppf_step_fraction * diameter;
  const PointCloud fg_thin = VoxelDownsample(PointCloud{fg, fg_normals}, ppf_step);
  const internal::KdTree thin_tree(&fg_thin.points);
  const double gate = std::max(0.008, 0.1 * diameter);
  const double max_rmse = std::max(config_.min_rmse_gate, config_.rmse_noise_factor * floor_noise);
  const bool debug = std::getenv("HCM_PERCEPTION_DEBUG") != nullptr;
  // Foreground points within this distance of a detection's model are explained by it.
  const double r_explained = std::max(3 * config_.voxel, 0.003);
  struct SegmentResult {
    std::vector<Detection> detections;
    double ppf_ms = 0, refine_ms = 0, verify_ms = 0, coarse_ms = 0, silhouette_ms = 0;
    int rejected = 0, searches = 0, refined = 0;
  };
  std::vector<SegmentResult> results(clusters.size());
  std::atomic<bool> stop{false};
  auto search = [&](std::size_t ci, TypeModel::Worker& wk, std::vector<char>& consumed,
                    std::vector<int>& touched) {
    SegmentResult& res = results[ci];
    std::vector<int> nbr;
    PointCloud support;
    // Foreground points (not yet explained by this segment's detections) within `g` of the model at X_SM.
    auto support_set = [&](const Eigen::Isometry3d& X_SM, double g, PointCloud* set) {
      set->points.clear(), set->normals.clear();
      fg_tree.Radius(X_SM * tm.center, tm.radius + g, &nbr);
      const Eigen::Isometry3d X_MS = X_SM.inverse();
      for (int j : nbr)
        if (!consumed[j] && tm.dense_grid.Nearest(X_MS * fg[j], g * g) >= 0)
          set->points.push_back(fg[j]), set->normals.push_back(fg_normals[j]);
    };
    std::vector<int> seg(clusters[ci].begin(), clusters[ci].end());
    // When a search over the whole (rest of the) segment verifies nothing, the segment may still hold
    // parts whose votes were drowned by its other parts': windows of radius 0.6 × diameter around seeds
    // spread over it (farthest-point order, starting from the point farthest from its centre) are searched
    // one by one with reference points from the window only.
    std::vector<int> window;
    std::vector<Eigen::Vector3d> seeds;
    int windows_tried = 0;
    for (int inst = 0; inst < config_.max_instances_per_segment;) {
      if (static_cast<int>(seg.size()) < config_.min_cluster_points) break;
      if (stop.load()) return;
      const double tp = ThreadCpuMs();
      PointCloud segment;
      Eigen::AlignedBox3d seg_box;
      for (int i : window.empty() ? seg : window) {
        segment.points.push_back(fg[i]), segment.normals.push_back(fg_normals[i]);
        seg_box.extend(fg[i]);
      }
      const PointCloud thin = VoxelDownsample(segment, ppf_step);
      const int stride = std::max(1, static_cast<int>(thin.size()) / config_.ppf_reference_points);
      PointCloud pairs;
      thin_tree.Radius(seg_box.center(), 0.5 * seg_box.diagonal().norm() + diameter, &nbr);
      for (int j : nbr)
        pairs.points.push_back(fg_thin.points[j]), pairs.normals.push_back(fg_thin.normals[j]);
      auto hyps = tm.ppf.Match(thin.points, thin.normals, stride, pairs.points, pairs.normals,
                               3 * config_.hypotheses_per_segment);
      res.ppf_ms += ThreadCpuMs() - tp;
      ++res.searches;
      // Quick verification ranks the hypotheses; the best few are refined.
      const double tv = ThreadCpuMs();
      std::vector<std::pair<double, Eigen::Isometry3d>> ranked;
      // Each hypothesis also in a centroid-corrected variant: shifted so that the centroid of its
      // camera-facing model samples meets the segment's centroid (fixes sliding along flat faces, which
      // surface matching cannot observe).
      Eigen::Vector3d seg_centroid = Eigen::Vector3d::Zero();
      for (const auto& p : segment.points) seg_centroid += p;
      seg_centroid /= static_cast<double>(segment.size());
      const std::size_t n_ppf = hyps.size();
      for (std::size_t hi = 0; hi < n_ppf; ++hi) {
        const Eigen::Isometry3d X = hyps[hi].X_SM;
        Eigen::Vector3d c = Eigen::Vector3d::Zero();
        int n = 0;
        for (std::size_t i = 0; i < tm.dense_points.size(); i += 4) {
          const Eigen::Vector3d p = X * tm.dense_points[i];
          if ((X.linear() * tm.dense_normals[i]).dot(-p) > 0.1 * p.norm()) c += p, ++n;
        }
        if (n == 0) continue;
        internal::PoseHypothesis h2 = hyps[hi];
        h2.X_SM.pretranslate(seg_centroid - c / n);
        hyps.push_back(h2);
      }
      for (const auto& h : hyps) {
        const VerifyResult v = Verify(tm, h.X_SM, capture, 2 * config_.verify_depth_tolerance, 4);
        // Sunk deeper into the floor than refinement could fix (> 10 mm): drop before refining.
        if (floor && SinksBelow(tm, *floor, h.X_SM, 0.010, 0.10)) continue;
        ranked.emplace_back(v.supported - 2.0 * v.violated, h.X_SM);
      }
      std::stable_sort(ranked.begin(), ranked.end(),
                       [](const auto& a, const auto& b) { return a.first > b.first; });
      res.verify_ms += ThreadCpuMs() - tv;
      std::optional<Detection> best;
      double best_score = -1;
      const int n_refine = std::min<int>(static_cast<int>(ranked.size()), config_.hypotheses_per_segment);
      // Coarse pass on the points near each hypothesis, ranked by a quick projection score; hypotheses
      // that score clearly below the best (< coarse_keep_fraction of it) go no further. (Dropping those
      // that converged within 1.5 mm / 3° of an earlier one's pose cost the eval sample 0.2 mm of median
      // MSSD: the polish and the silhouette search end in different places from such close starts.)
      struct Coarse {
        Eigen::Isometry3d X_SM;
        double quick;
      };
      std::vector<Coarse> coarse;
      {
        const double tr = ThreadCpuMs();
        for (int h = 0; h < n_refine; ++h) {
          support_set(ranked[h].second, gate, &support);
          const double tq = ThreadCpuMs();
          const RefineResult r = wk.refiner->Refine(support.points, ranked[h].second, support.normals);
          res.coarse_ms += ThreadCpuMs() - tq;
          const VerifyResult v = Verify(tm, r.X_SM, capture, config_.verify_depth_tolerance, 4);
          coarse.push_back({r.X_SM, v.supported - 2.0 * v.violated});
          // A clear coarse fit ends the coarse pass (the later, lower-ranked hypotheses are rarely better).
          if (v.support_ratio >= config_.coarse_accept_support &&
              r.inlier_fraction >= config_.coarse_accept_inliers)
            break;
        }
        std::stable_sort(coarse.begin(), coarse.end(),
                         [](const Coarse& a, const Coarse& b) { return a.quick > b.quick; });
        res.refine_ms += ThreadCpuMs() - tr;
      }
      for (int h = 0; h < static_cast<int>(coarse.size()); ++h) {
        if (h > 0 && coarse[h].quick < config_.coarse_keep_fraction * coarse[0].quick) break;
        // A short polish on the points near the coarse result (a tighter gate drops the neighbours' points
        // a coarse pose still picks up).
        const double tr = ThreadCpuMs();
        ++res.refined;
        support_set(coarse[h].X_SM, 0.5 * gate, &support);
        RefineResult r = wk.polish->Refine(support.points, coarse[h].X_SM, support.normals);
        res.refine_ms += ThreadCpuMs() - tr;
        // The fit tests read the polish alone (the silhouette search moves the pose, not its fit
        // statistics): a fit that fails them is rejected without the projection tests.
        if (r.inlier_fraction < config_.min_inlier_fraction || r.rmse > max_rmse) {
          if (debug)
            std::fprintf(stderr, "seg %zu hyp %d: %zu pts inliers %.3f rmse %.2f mm: fit rejected\n", ci, h,
                         support.size(), r.inlier_fraction, 1e3 * r.rmse);
          ++res.rejected;
          continue;
        }
        const double tv2 = ThreadCpuMs();
        r.X_SM = SlideToSilhouette(tm, r.X_SM, capture, config_.verify_depth_tolerance);
        res.silhouette_ms += ThreadCpuMs() - tv2;
        const VerifyResult v = Verify(tm, r.X_SM, capture, config_.verify_depth_tolerance, 1);
        bool ok = v.support_ratio >= config_.min_support_ratio && v.supported >= config_.min_supported_points;
        if (ok && floor) {
          // Physically impossible poses (part sunk into the bin floor) are rejected: hidden points are
          // otherwise neutral in the projection test.
          ok = !SinksBelow(tm, *floor, r.X_SM, 2 * config_.plane_threshold, 0.03);
        }
        double outline = 0.0;
        if (ok) {
          outline = OutlineContinuation(tm, r.X_SM, capture, config_.verify_depth_tolerance,
                                        config_.outline_ring_px);
          ok = outline <= config_.max_outline_continuation ||
               (outline <= config_.strong_fit_max_outline && v.support_ratio >= config_.strong_fit_support &&
                r.inlier_fraction >= config_.strong_fit_inliers);
        }
        res.verify_ms += ThreadCpuMs() - tv2;
        if (debug)
          std::fprintf(stderr,
                       "seg %zu hyp %d: %zu pts support %.3f (%d/%d) inliers %.3f rmse %.2f mm outline %.2f "
                       "ok %d\n",
                       ci, h, support.size(), v.support_ratio, v.supported, v.violated, r.inlier_fraction,
                       1e3 * r.rmse, outline, ok);
        if (!ok) {
          ++res.rejected;
          continue;
        }
        const double score = v.supported * v.support_ratio * r.inlier_fraction;
        if (score > best_score) {
          best_score = score;
          Detection d;
          d.workpiece_type_id = type_id;
          d.X_SM = r.X_SM;
          d.visible_fraction = v.visible_fraction;
          d.support_ratio = v.support_ratio;
          d.inlier_fraction = r.inlier_fraction;
          d.rmse = r.rmse;
          d.segment = static_cast<int>(ci);
          d.outline_continuation = outline;
          best = d;
        }
        // A clear fit ends the search for this instance (the next hypotheses are rarely better).
        if (v.support_ratio >= config_.early_accept_support &&
            r.inlier_fraction >= config_.early_accept_inliers)
          break;
      }
      if (debug)
        std::fprintf(stderr, "SEARCH seg %zu inst %d window %d pts %zu diag %.1f found %d\n", ci, inst,
                     window.empty() ? 0 : windows_tried, window.empty() ? seg.size() : window.size(),
                     1e3 * seg_box.diagonal().norm(), best ? 1 : 0);
      if (!best) {
        Eigen::AlignedBox3d all;
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int i : seg) all.extend(fg[i]), centre += fg[i];
        if (all.diagonal().norm() < 1.2 * diameter) break;  // one part's size: no other place to look
        if (seeds.empty()) seeds.push_back(centre / static_cast<double>(seg.size()));
        window.clear();
        while (windows_tried < config_.max_windows_per_segment &&
               static_cast<int>(window.size()) < config_.min_cluster_points) {
          ++windows_tried;
          int far = -1;
          double far_d = -1;
          for (int i : seg) {
            double d = std::numeric_limits<double>::infinity();
            for (const auto& q : seeds) d = std::min(d, (fg[i] - q).squaredNorm());
            if (d > far_d) far_d = d, far = i;
          }
          if (far < 0 || far_d < std::pow(0.3 * diameter, 2)) break;  // the segment is covered
          seeds.push_back(fg[far]);
          window.clear();
          for (int i : seg)
            if ((fg[i] - fg[far]).squaredNorm() < std::pow(0.6 * diameter, 2)) window.push_back(i);
        }
        if (static_cast<int>(window.size()) < config_.min_cluster_points) break;
        continue;
      }
      ++inst;
      window.clear();
      bool duplicate = false;
      for (const auto& d : res.detections)
        if ((d.X_SM.translation() - best->X_SM.translation()).norm() < 0.2 * diameter) duplicate = true;
      if (!duplicate) res.detections.push_back(*best);
      // The points this instance explains are consumed; search the rest of the segment.
      const Eigen::Isometry3d X_MS = best->X_SM.inverse();
      fg_tree.Radius(best->X_SM * tm.center, tm.radius + r_explained, &nbr);
      for (int j : nbr)
        if (!consumed[j] && tm.dense_grid.Nearest(X_MS * fg[j], r_explained * r_explained) >= 0)
          consumed[j] = 1, touched.push_back(j);
      std::vector<int> rest;
      for (int i : seg)
        if (!consumed[i]) rest.push_back(i);
      if (rest.size() == seg.size() || duplicate) break;
      seg.swap(rest);
    }
  };
  {
    const int n_threads = std::max(1, std::min<int>(config_.threads, static_cast<int>(clusters.size())));
    auto& workers = tm.workers;
    while (static_cast<int>(workers.size()) < n_threads) workers.push_back(tm.MakeWorker(config_));
    // Round 1: the large segments; round 2: the small ones not already explained by round 1 (the rounds
    // and the skip test do not depend on the number of threads).
    std::vector<std::size_t> large, small;
    for (std::size_t ci = 0; ci < clusters.size(); ++ci) {
      Eigen::AlignedBox3d box;
      for (int i : clusters[ci]) box.extend(fg[i]);
      (box.diagonal().norm() >= config_.small_segment_fraction * diameter ? large : small).push_back(ci);
    }
    auto run_round = [&](const std::vector<std::size_t>& list) {
      std::atomic<std::size_t> next{0};
      auto run = [&](int w) {
        std::vector<char> consumed(fg.size(), 0);
        std::vector<int> touched;
        for (std::size_t k = next++; k < list.size(); k = next++) {
          if (options.cancel.cancelled() || MsSince(t_start) > 1000.0 * options.timeout_s) {
            stop = true;
            return;
          }
          search(list[k], *workers[w], consumed, touched);
          for (int j : touched) consumed[j] = 0;  // each segment starts from the same foreground
          touched.clear();
        }
      };
      const int n = std::max(1, std::min<int>(n_threads, static_cast<int>(list.size())));
      std::vector<std::thread> pool;
      for (int w = 1; w < n; ++w) pool.emplace_back(run, w);
      run(0);
      for (auto& t : pool) t.join();
    };
    run_round(large);
    if (config_.skip_explained_fraction <= 1.0 && !small.empty()) {
      std::vector<char> explained(fg.size(), 0);
      std::vector<int> nbr;
      for (std::size_t ci : large)
        for (const Detection& d : results[ci].detections) {
          const Eigen::Isometry3d X_MS = d.X_SM.inverse();
          fg_tree.Radius(d.X_SM * tm.center, tm.radius + r_explained, &nbr);
          for (int j : nbr)
            if (!explained[j] && tm.dense_grid.Nearest(X_MS * fg[j], r_explained * r_explained) >= 0)
              explained[j] = 1;
        }
      std::vector<std::size_t> rest;
      for (std::size_t ci : small) {
        std::size_t n = 0;
        for (int i : clusters[ci]) n += explained[i];
        if (static_cast<double>(n) >= config_.skip_explained_fraction * clusters[ci].size())
          ++rep.segments_skipped;
        else
          rest.push_back(ci);
      }
      small.swap(rest);
    }
    run_round(small);
  }
  if (auto o = over_time()) return *o;
  double ppf_ms = 0, refine_ms = 0, verify_ms = 0, coarse_ms = 0, silhouette_ms = 0;
  for (const SegmentResult& res : results) {
    ppf_ms += res.ppf_ms, refine_ms += res.refine_ms, verify_ms += res.verify_ms;
    coarse_ms += res.coarse_ms, silhouette_ms += res.silhouette_ms;
    rep.hypotheses_rejected += res.rejected;
    rep.searches += res.searches, rep.hypotheses_refined += res.refined;
    for (const Detection& d : res.detections) {
      bool duplicate = false;
      for (const auto& e : rep.detections)
        if ((e.X_SM.translation() - d.X_SM.translation()).norm() < 0.2 * diameter) duplicate = true;
      if (debug) std::fprintf(stderr, "MERGE seg %d dup %d\n", d.segment, duplicate ? 1 : 0);
      if (!duplicate) rep.detections.push_back(d);
    }
  }
  // Stage times of the pose search are the worker threads' CPU time, summed; "pose" is its wall time.
  rep.stage_ms["ppf"] = ppf_ms;
  rep.stage_ms["refine"] = refine_ms;
  rep.stage_ms["verify"] = verify_ms;
  rep.stage_ms["refine_coarse"] = coarse_ms;
  rep.stage_ms["verify_silhouette"] = silhouette_ms;
  rep.stage_ms["pose"] = MsSince(t_pose);

  // Grasps and graspability.
  t0 = Clock::now();
  const Eigen::Matrix3d R_WS = capture.X_WS.linear();
  const Eigen::Vector3d up_S = R_WS.transpose() * config_.world_up;
  const double max_tilt = config_.max_tilt_deg * M_PI / 180.0;
  const EndEffectorGeometry& ee = model->end_effector;
  // The tool reaches beyond the commanded area (bin walls, the rim, neighbours outside it): its volume is
  // checked against every valid pixel of the image (every 2nd row and column, ~3 mm apart at 0.6 m), not
  // only the cropped scene.
  std::vector<Eigen::Vector3d> obstacles;
  {
    const int stride = 2;
    const Intrinsics& k = capture.intrinsics;
    obstacles.reserve(raw.points.size() / (stride * stride) + 1);
    for (int v = 0; v < k.height; v += stride)
      for (int u = 0; u < k.width; u += stride) {
        const float d = capture.depth[static_cast<std::size_t>(v) * k.width + u];
        if (!(d > 0) || !std::isfinite(d)) continue;
        obstacles.emplace_back((u - k.cx) / k.fx * d, (v - k.cy) / k.fy * d, d);
      }
  }
  const internal::KdTree obstacle_tree(&obstacles);
  std::vector<int> near_tool;
  double h_min = std::numeric_limits<double>::infinity(), h_max = -h_min;
  for (const auto& d : rep.detections) {
    const double h = up_S.dot(d.X_SM.translation());
    h_min = std::min(h_min, h), h_max = std::max(h_max, h);
  }
  for (auto& det : rep.detections) {
    std::optional<GraspChoice> best;
    double best_score = -1;
    // Why grasps were turned down, for a detection left without one (Detection::no_grasp_reason).
    int tried = 0, too_tilted = 0, contact_hidden = 0, tool_hits = 0, unseen_space = 0;
    auto consider = [&](GraspChoice g, const Eigen::Isometry3d& X_SG, bool vacuum, double jaw_width) {
      ++tried;
      const Eigen::Vector3d a = X_SG.linear().col(2);  // approach, into the part
      g.tilt_rad = std::acos(std::clamp(a.dot(-up_S), -1.0, 1.0));
      if (g.tilt_rad > max_tilt) return void(++too_tilted);
      const Eigen::Vector3d o = X_SG.translation();
      if (vacuum && !ContactVisible(o, capture, config_.verify_depth_tolerance))
        return void(++contact_hidden);
      // A jaw with a fixed opening (EndEffectorGeometry::finger_gap) does not fit around a wider part.
      if (!vacuum && ee.finger_gap > 0 && jaw_width >= ee.finger_gap) return void(++tool_hits);
      double clearance = 0.02;
      const double m = config_.tool_margin;
      const double tool_len = (vacuum ? ee.cup_length : ee.finger_length) + ee.body_length;
      const Eigen::Vector3d cx = X_SG.linear().col(0), cy = X_SG.linear().col(1);
      const double reach_r =
          std::max({ee.body_radius, ee.cup_radius, ee.FingerInner(jaw_width) + ee.finger_width}) + m +
          clearance;
      const double below = std::max(0.0, -ee.finger_tip_height);  // how far the fingers reach past o
      const double half = 0.5 * (tool_len + below);
      obstacle_tree.Radius(o - (0.5 * tool_len - 0.5 * below) * a, std::hypot(half, reach_r), &near_tool);
      for (int qi : near_tool) {
        const Eigen::Vector3d& q = obstacles[qi];
        const Eigen::Vector3d e = q - o;
        const double h = -e.dot(a);  // height above the contact, toward the tool
        if (h > tool_len || h < std::min(0.0, ee.finger_tip_height)) continue;
        if (vacuum) {
          if (h < config_.contact_gap) continue;
          const double r = (e + h * a).norm();
          const double R = (h < ee.cup_length ? ee.cup_radius : ee.body_radius) + m;
          if (r < R) return void(++tool_hits);  // interference
          clearance = std::min(clearance, r - R);
        } else {
          const double x = e.dot(cx), y = e.dot(cy);
          if (h < ee.finger_length) {
            if (h < ee.finger_tip_height || std::abs(y) > ee.finger_depth / 2 + m) continue;
            const double inner = ee.FingerInner(jaw_width), outer = inner + ee.finger_width + m;
            if (std::abs(x) >= inner && std::abs(x) <= outer) return void(++tool_hits);
            if (std::abs(x) > outer) clearance = std::min(clearance, std::abs(x) - outer);
          } else {
            const double r = std::hypot(x, y);
            if (r < ee.body_radius + m) return void(++tool_hits);
            clearance = std::min(clearance, r - ee.body_radius - m);
          }
        }
      }
      // Free space: what the sensor does not see (the far side of a wall, the hidden half of a
      // neighbour) may be solid, so the tool volume must lie in front of the measured surfaces. Samples
      // on the tool's axis and its outline (every 5 mm along it, 8 around) more than
      // `free_space_tolerance` behind the measured depth of their pixel reject the grasp.
      {
        const Intrinsics& k = capture.intrinsics;
        const double start = vacuum ? config_.contact_gap : ee.finger_length;
        for (double h = start; h <= tool_len; h += 0.005) {
          const double R = vacuum && h < ee.cup_length       ? ee.cup_radius
                           : !vacuum && h < ee.finger_length ? 0.0
                                                             : ee.body_radius;
          for (int s = 0; s <= 8; ++s) {
            const double ang = s * M_PI / 4;
            const Eigen::Vector3d p =
                o - h * a + (s == 8 ? 0.0 : R) * (std::cos(ang) * cx + std::sin(ang) * cy);
            if (p.z() <= 0) continue;
            const int u = static_cast<int>(std::lround(k.fx * p.x() / p.z() + k.cx));
            const int v = static_cast<int>(std::lround(k.fy * p.y() / p.z() + k.cy));
            if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
            const float d = capture.depth[static_cast<std::size_t>(v) * k.width + u];
            if (d > 0 && std::isfinite(d) && p.z() > d + config_.free_space_tolerance)
              return void(++unseen_space);
          }
        }
      }
      g.clearance = std::max(0.0, clearance);
      const double score = 0.5 * (1 - g.tilt_rad / max_tilt) + 0.5 * g.clearance / 0.02;
      if (score > best_score) best_score = score, best = g;
    };
    for (const auto& S : tm.symmetries) {
      for (std::size_t gi = 0; config_.vacuum_grasps && gi < model->vacuum_grasps.size(); ++gi) {
        const VacuumGrasp& vg = model->vacuum_grasps[gi];
        const Eigen::Isometry3d X_MG = S * TcpFrameWithZ(vg.point, -vg.normal, Eigen::Vector3d::UnitX());
        GraspChoice g;
        g.kind = GraspChoice::Kind::kVacuum;
        g.index = static_cast<int>(gi);
        g.X_MG = X_MG;
        consider(g, det.X_SM * X_MG, true, 0);
      }
      for (std::size_t gi = 0; config_.jaw_grasps && gi < model->jaw_grasps.size(); ++gi) {
        const ParallelJawGrasp& jg = model->jaw_grasps[gi];
        const Eigen::Isometry3d X_MG = S * TcpFrameWithZ(jg.center, jg.approach, jg.closing_axis);
        GraspChoice g;
        g.kind = GraspChoice::Kind::kParallelJaw;
        g.index = static_cast<int>(gi);
        g.X_MG = X_MG;
        consider(g, det.X_SM * X_MG, false, jg.width);
      }
    }
    det.grasp = best;
    if (!best) {
      det.graspability = 0.0;
      std::ostringstream reason;
      reason << "none of its " << tried << " grasp poses (grasps x symmetries) is feasible: " << too_tilted
             << " tilt more than " << config_.max_tilt_deg << " deg from vertical, " << contact_hidden
             << " have their contact hidden, " << tool_hits << " put the tool into the scene, "
             << unseen_space << " put it into space the camera cannot see";
      det.no_grasp_reason = reason.str();
      continue;
    }
    const double v = std::min(1.0, det.visible_fraction / 0.6);
    const double c = std::min(1.0, best->clearance / 0.02);
    const double t = 1.0 - best->tilt_rad / max_tilt;
    const double span = h_max - h_min;
    const double h = span > 1e-3 ? (up_S.dot(det.X_SM.translation()) - h_min) / span : 1.0;
    const double f = det.support_ratio * det.inlier_fraction;
    det.graspability = std::clamp(0.30 * v + 0.20 * c + 0.15 * t + 0.15 * h + 0.20 * f, 0.0, 1.0);
  }
  {
    // Sort through an index permutation (sorting the optionals in place trips a GCC 12 false warning).
    std::vector<std::size_t> order(rep.detections.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return rep.detections[a].graspability > rep.detections[b].graspability;
    });
    std::vector<Detection> sorted;
    sorted.reserve(order.size());
    for (std::size_t i : order) sorted.push_back(rep.detections[i]);
    rep.detections = std::move(sorted);
  }
  rep.stage_ms["grasp"] = MsSince(t0);
  rep.stage_ms["total"] = MsSince(t_start);
  out.status = CallStatus::Ok();
  return out;
}

Eigen::AlignedBox3d AreaToWorldBox(const interface::FrameRegistry& frames, const interface::Area3D& area) {
  return interface::AreaWorldBox(frames, area);
}

WorkDetectionService::WorkDetectionService(std::shared_ptr<WorkDetector> detector,
                                           std::shared_ptr<DepthSource> source,
                                           interface::FrameRegistry frames, interface::FrameId sensor_frame,
                                           interface::FrameId workpiece_frame)
    : detector_(std::move(detector)),
      source_(std::move(source)),
      frames_(std::move(frames)),
      sensor_frame_(sensor_frame),
      workpiece_frame_(workpiece_frame) {
  if (!detector_ || !source_)
    throw std::invalid_argument("WorkDetectionService: null detector or depth source");
  frames_.Get(sensor_frame_);  // throws FrameError for an unknown FrameId
  frames_.Get(workpiece_frame_);
}

interface::CallResult<interface::WorkpieceRecognitionResultList> WorkDetectionService::RecognizeWorkpieces(
    interface::WorkpieceTypeId type_id, const interface::Area3D& area,
    const interface::CallOptions& options) {
  using Result = interface::CallResult<interface::WorkpieceRecognitionResultList>;
  try {
    if (!detector_->registry().Find(type_id))
      return Result::Error(Code::kNotFound, "unknown workpiece type ID " + std::to_string(type_id) +
                                                " (known: " + detector_->registry().Describe() + ")");
    Eigen::AlignedBox3d box;
    try {
      box = AreaToWorldBox(frames_, area);
    } catch (const interface::FrameError& e) {
      return Result::Error(Code::kInvalidArgument, std::string("area: ") + e.what());
    }
    auto cap = source_->Capture(options);
    if (!cap.ok()) return Result::Error(cap.status.code, "depth capture failed: " + cap.status.message);
    DetectionOutcome o = detector_->Detect(*cap.value, type_id, box, options);
    last_report_ = o.report;
    if (!o.status.ok()) return Result::Error(o.status.code, o.status.message);
    interface::WorkpieceRecognitionResultList list;
    for (const Detection& d : o.report.detections) {
      interface::WorkpieceRecognitionResult r;
      r.workpiece_type_id = d.workpiece_type_id;
      r.pose = frames_.FromIsometry<interface::FrameKind::kSensor>(d.X_SM, sensor_frame_);
      if (d.grasp)
        r.grasp_pose =
            frames_.FromIsometry<interface::FrameKind::kWorkpiece>(d.grasp->X_MG, workpiece_frame_);
      r.graspability = d.graspability;
      list.workpieces.push_back(std::move(r));
    }
    // The list carries no reasons; the status message says why each result has no grasp pose.
    Result result = Result::Ok(std::move(list));
    for (std::size_t i = 0; i < o.report.detections.size(); ++i)
      if (!o.report.detections[i].grasp)
        result.status.message += (result.status.message.empty() ? "" : "; ") + std::string("result ") +
                                 std::to_string(i) + ": " + o.report.detections[i].no_grasp_reason;
    return result;
  } catch (const std::exception& e) {
    return Result::Error(Code::kInternal, std::string("work detection broke: ") + e.what());
  }
}

}  // namespace hcm::perception
