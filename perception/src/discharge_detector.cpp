#include "hcm/perception/discharge_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "segmentation.hpp"

namespace hcm::perception {

using Code = interface::CallStatus::Code;

bool DischargeConfig::IsValid(std::string* why) const {
  const std::pair<const char*, double> positive[] = {{"cell", cell},
                                                     {"plane_threshold", plane_threshold},
                                                     {"occupied_height", occupied_height},
                                                     {"default_footprint_radius", default_footprint_radius}};
  for (const auto& [name, v] : positive)
    if (!std::isfinite(v) || v <= 0) {
      if (why) *why = std::string(name) + " must be finite and > 0";
      return false;
    }
  if (!(margin >= 0) || world_up.norm() < 1e-9) {
    if (why) *why = "margin must be >= 0 and world_up non-zero";
    return false;
  }
  return true;
}

DischargeDetector::DischargeDetector(std::shared_ptr<const WorkpieceRegistry> registry,
                                     DischargeConfig config)
    : registry_(std::move(registry)), config_(std::move(config)) {
  if (!registry_) throw std::invalid_argument("DischargeDetector: null workpiece registry");
  std::string why;
  if (!config_.IsValid(&why)) throw std::invalid_argument("DischargeConfig: " + why);
  config_.world_up.normalize();
}

DischargeOutcome DischargeDetector::Detect(const DepthCapture& capture, const Eigen::AlignedBox3d& area,
                                           std::optional<std::uint64_t> type_id) const {
  DischargeOutcome out;
  auto fail = [&](Code c, std::string m) {
    out.status = interface::CallStatus::Error(c, std::move(m));
    return out;
  };
  const WorkpieceModel* model = nullptr;
  if (type_id) {
    model = registry_->Find(*type_id);
    if (!model)
      return fail(Code::kNotFound, "unknown workpiece type ID " + std::to_string(*type_id) +
                                       " (known: " + registry_->Describe() + ")");
  }
  std::string why;
  if (!capture.IsValid(&why)) return fail(Code::kInvalidArgument, "bad depth capture: " + why);
  if (area.isEmpty()) return fail(Code::kInvalidArgument, "the candidate area is empty");
  if (std::abs(config_.world_up.z()) < 0.99)
    return fail(Code::kInvalidArgument, "discharge detection supports world_up = ±z only");
  const PointCloud raw = BackProject(capture, 1, false);
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : raw.points) {
    const Eigen::Vector3d w = capture.X_WS * p;
    if (area.contains(w)) pts.push_back(w);
  }
  if (pts.size() < 50)
    return fail(Code::kFailed, "only " + std::to_string(pts.size()) +
                                   " depth points inside the candidate area: outside the view or empty");
  // Floor: the lowest of the large planes roughly perpendicular to up (the tops of parts filling a tray are
  // up-facing planes too, and can be larger than the floor still visible).
  std::vector<int> subset(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) subset[i] = static_cast<int>(i);
  std::optional<internal::Plane> floor;
  double floor_height = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4 && subset.size() >= 50; ++k) {
    auto plane = internal::FitPlaneRansac(pts, subset, config_.plane_threshold, 300, 99 + k);
    if (!plane || plane->inliers.size() < 50) break;
    if (plane->normal.dot(config_.world_up) < 0) plane->normal = -plane->normal, plane->d = -plane->d;
    if (plane->normal.dot(config_.world_up) > 0.95) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int i : plane->inliers) mean += pts[i];
      const double height = config_.world_up.dot(mean / static_cast<double>(plane->inliers.size()));
      if (height < floor_height) floor_height = height, floor = plane;
    }
    std::vector<char> in(pts.size(), 0);
    for (int i : plane->inliers) in[i] = 1;
    std::vector<int> next;
    for (int i : subset)
      if (!in[i]) next.push_back(i);
    subset.swap(next);
  }
  if (!floor) return fail(Code::kFailed, "no floor plane found in the candidate area");

  // Occupancy image over the area's x-y extent (plus a 1-cell occupied border).
  const double c = config_.cell;
  const int w = static_cast<int>(std::ceil((area.max().x() - area.min().x()) / c)) + 2;
  const int h = static_cast<int>(std::ceil((area.max().y() - area.min().y()) / c)) + 2;
  if (static_cast<long>(w) * h > 25'000'000L)
    return fail(Code::kInvalidArgument, "candidate area too large for the cell size");
  cv::Mat floor_seen(h, w, CV_8U, cv::Scalar(0)), occupied(h, w, CV_8U, cv::Scalar(0));
  for (const auto& p : pts) {
    const int u = 1 + static_cast<int>((p.x() - area.min().x()) / c);
    const int v = 1 + static_cast<int>((p.y() - area.min().y()) / c);
    if (u < 1 || v < 1 || u >= w - 1 || v >= h - 1) continue;
    const double height = floor->Distance(p);
    if (height > config_.occupied_height)
      occupied.at<std::uint8_t>(v, u) = 1;
    else if (std::abs(height) <= config_.plane_threshold)
      floor_seen.at<std::uint8_t>(v, u) = 1;
  }
  // Close one-cell gaps in the floor observation (sampling holes), then free = seen floor and not occupied.
  cv::dilate(floor_seen, floor_seen, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat occ_grown;
  cv::dilate(occupied, occ_grown, cv::Mat::ones(3, 3, CV_8U));
  cv::Mat free_mask(h, w, CV_8U, cv::Scalar(0));
  for (int v = 1; v < h - 1; ++v)
    for (int u = 1; u < w - 1; ++u)
      if (floor_seen.at<std::uint8_t>(v, u) && !occ_grown.at<std::uint8_t>(v, u))
        free_mask.at<std::uint8_t>(v, u) = 255;
  cv::Mat dist;
  cv::distanceTransform(free_mask, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  double max_val = 0;
  cv::Point max_loc;
  cv::minMaxLoc(dist, nullptr, &max_val, nullptr, &max_loc);
  const double clearance = max_val * c;

  double radius = config_.default_footprint_radius, rest = 0.0;
  if (model) {
    double zmin = std::numeric_limits<double>::infinity();
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (const auto& v : model->mesh.vertices())
      zmin = std::min(zmin, v.z()), lo = lo.cwiseMin(v.head<2>()), hi = hi.cwiseMax(v.head<2>());
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    radius = 0;
    for (const auto& v : model->mesh.vertices()) radius = std::max(radius, (v.head<2>() - centre).norm());
    rest = -zmin;
  }
  const double needed = radius + config_.margin;
  if (clearance < needed) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "no free place: the largest free clearance in the area is %.1f mm, the part needs %.1f mm "
                  "(footprint radius %.1f mm + margin %.1f mm)",
                  1e3 * clearance, 1e3 * needed, 1e3 * radius, 1e3 * config_.margin);
    return fail(Code::kFailed, buf);
  }
  DischargePlacement pl;
  const double x = area.min().x() + (max_loc.x - 1 + 0.5) * c, y = area.min().y() + (max_loc.y - 1 + 0.5) * c;
  // Floor height at (x, y): n·p + d = 0.
  const double z = -(floor->d + floor->normal.x() * x + floor->normal.y() * y) / floor->normal.z();
  pl.X_WM = Eigen::Isometry3d::Identity();
  if (model) {
    Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
    for (const auto& v : model->mesh.vertices()) lo = lo.cwiseMin(v.head<2>()), hi = hi.cwiseMax(v.head<2>());
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    pl.X_WM.translation() = Eigen::Vector3d(x - centre.x(), y - centre.y(), z + rest);
  } else {
    pl.X_WM.translation() = Eigen::Vector3d(x, y, z);
  }
  pl.X_SM = capture.X_WS.inverse() * pl.X_WM;
  pl.clearance = clearance;
  pl.needed = needed;
  pl.confidence = std::clamp(0.5 + 0.5 * (clearance - needed) / needed, 0.5, 1.0);
  out.status = interface::CallStatus::Ok();
  out.placement = pl;
  return out;
}

DischargeDetectionService::DischargeDetectionService(std::shared_ptr<DischargeDetector> detector,
                                                     std::shared_ptr<DepthSource> source,
                                                     interface::FrameRegistry frames,
                                                     interface::FrameId sensor_frame)
    : detector_(std::move(detector)),
      source_(std::move(source)),
      frames_(std::move(frames)),
      sensor_frame_(sensor_frame) {
  if (!detector_ || !source_)
    throw std::invalid_argument("DischargeDetectionService: null detector or depth source");
  frames_.Get(sensor_frame_);
}

interface::CallResult<interface::DischargePositionResult> DischargeDetectionService::DetectDischargePosition(
    const interface::Area3D& candidate_area, std::optional<interface::WorkpieceTypeId> type_id,
    const interface::CallOptions& options) {
  using Result = interface::CallResult<interface::DischargePositionResult>;
  try {
    if (options.cancel.cancelled()) return Result::Error(Code::kCancelled, "discharge detection cancelled");
    Eigen::AlignedBox3d box;
    try {
      box = AreaToWorldBox(frames_, candidate_area);
    } catch (const interface::FrameError& e) {
      return Result::Error(Code::kInvalidArgument, std::string("candidate area: ") + e.what());
    }
    auto cap = source_->Capture(options);
    if (!cap.ok()) return Result::Error(cap.status.code, "depth capture failed: " + cap.status.message);
    const DischargeOutcome o = detector_->Detect(*cap.value, box, type_id);
    if (!o.status.ok()) return Result::Error(o.status.code, o.status.message);
    interface::DischargePositionResult r;
    r.discharge_pose = frames_.FromIsometry<interface::FrameKind::kSensor>(o.placement->X_SM, sensor_frame_);
    r.confidence = o.placement->confidence;
    return Result::Ok(std::move(r));
  } catch (const std::exception& e) {
    return Result::Error(Code::kInternal, std::string("discharge detection broke: ") + e.what());
  }
}

}  // namespace hcm::perception
