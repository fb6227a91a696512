#include "hcm/apps/capture_input.hpp"

#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "hcm/eval/bop.hpp"

namespace hcm::apps {

namespace {

using Json = nlohmann::json;

[[noreturn]] void Fail(const std::string& file, const std::string& what) {
  throw std::runtime_error(file + ": " + what);
}

double NumberAt(const Json& j, const char* key, const std::string& file) {
  if (!j.contains(key) || !j[key].is_number()) Fail(file, std::string("'") + key + "': expected a number");
  return j[key].get<double>();
}

// The camera entry: the file's top level, or the scene_camera.json entry of the PNG's image number.
Json CameraEntry(const Json& root, const std::string& file, const std::string& png) {
  if (root.contains("fx") || root.contains("cam_K")) return root;
  std::string stem = std::filesystem::path(png).stem().string();
  stem.erase(0, std::min(stem.find_first_not_of('0'), stem.size() - 1));
  if (root.contains(stem)) return root[stem];
  if (root.size() == 1) return root.begin().value();
  Fail(file, "no camera for image '" + stem +
                 "' (expected fx/fy/cx/cy, cam_K, or an entry named by the "
                 "PNG's number)");
}

}  // namespace

perception::DepthCapture ReadDepthCapture(const std::string& depth_png, const std::string& camera_json) {
  std::ifstream in(camera_json);
  if (!in) Fail(camera_json, "cannot open");
  Json root;
  try {
    root = Json::parse(in);
  } catch (const Json::exception& e) {
    Fail(camera_json, std::string("not JSON: ") + e.what());
  }
  const Json cam = CameraEntry(root, camera_json, depth_png);
  eval::GreyImage image;
  try {
    image = eval::ReadPng(depth_png);
  } catch (const std::exception& e) {
    throw std::runtime_error(e.what());
  }
  if (image.bit_depth != 16) Fail(depth_png, "expected a 16-bit depth PNG (depth in mm x depth_scale)");
  perception::DepthCapture capture;
  geometry::CameraIntrinsics& k = capture.intrinsics;
  if (cam.contains("cam_K")) {
    if (!cam["cam_K"].is_array() || cam["cam_K"].size() != 9)
      Fail(camera_json, "'cam_K': expected 9 numbers");
    k.fx = cam["cam_K"][0].get<double>();
    k.cx = cam["cam_K"][2].get<double>();
    k.fy = cam["cam_K"][4].get<double>();
    k.cy = cam["cam_K"][5].get<double>();
  } else {
    k.fx = NumberAt(cam, "fx", camera_json);
    k.fy = NumberAt(cam, "fy", camera_json);
    k.cx = NumberAt(cam, "cx", camera_json);
    k.cy = NumberAt(cam, "cy", camera_json);
  }
  k.width = image.width;
  k.height = image.height;
  if (cam.contains("width") && cam["width"].get<int>() != image.width)
    Fail(depth_png, "is " + std::to_string(image.width) + " px wide, the camera says " +
                        std::to_string(cam["width"].get<int>()));
  const double depth_scale = cam.contains("depth_scale") ? NumberAt(cam, "depth_scale", camera_json) : 1.0;
  std::string why;
  if (!k.IsValid(&why)) Fail(camera_json, why);
  capture.depth.resize(image.data.size());
  for (std::size_t i = 0; i < image.data.size(); ++i)
    capture.depth[i] = static_cast<float>(image.data[i] * depth_scale * 1e-3);
  if (cam.contains("cam_R_w2c") && cam.contains("cam_t_w2c")) {
    Eigen::Isometry3d X_CW = Eigen::Isometry3d::Identity();
    for (int i = 0; i < 9; ++i) X_CW.linear()(i / 3, i % 3) = cam["cam_R_w2c"][i].get<double>();
    for (int i = 0; i < 3; ++i) X_CW.translation()[i] = cam["cam_t_w2c"][i].get<double>() * 1e-3;
    capture.X_WS = X_CW.inverse();
  }
  return capture;
}

perception::WorkDetectorConfig DetectorPreset(const std::string& name) {
  perception::WorkDetectorConfig c;
  if (name == "scan") {
    c.refiner.max_scene_points = 1500;
    c.refiner.final_max_distance = 0.003;
    c.min_support_ratio = 0.6;
    c.min_inlier_fraction = 0.2;
    c.max_outline_continuation = 1.0;
    c.max_tilt_deg = 180;
  } else if (name == "bin") {
    c.max_tilt_deg = 40.0;  // as the simulated cell's detector
  } else {
    throw std::invalid_argument("detector preset '" + name + "': expected bin or scan");
  }
  return c;
}

CloudCapture ReadCloudCapture(const std::string& cloud_ply, double unit_scale) {
  if (!std::filesystem::exists(cloud_ply)) Fail(cloud_ply, "cannot open");
  pcl::PointCloud<pcl::PointNormal> raw;
  pcl::PLYReader reader;
  if (reader.read(cloud_ply, raw) < 0) Fail(cloud_ply, "not a readable PLY point cloud");
  CloudCapture out;
  out.organised = raw.height > 1;
  out.organised_width = static_cast<int>(raw.width);
  out.organised_height = static_cast<int>(raw.height);
  int negative = 0;
  for (const pcl::PointNormal& p : raw.points) {
    const Eigen::Vector3d q(p.x, p.y, p.z);
    if (!q.allFinite() || q.norm() == 0) continue;
    out.cloud_W.points.push_back(q * unit_scale);
    Eigen::Vector3d n(p.normal_x, p.normal_y, p.normal_z);
    if (!n.allFinite() || n.norm() < 1e-9) n = -q.normalized();
    n.normalize();
    if (n.dot(q) > 0) n = -n;  // toward the sensor at the origin
    out.cloud_W.normals.push_back(n);
    negative += q.z() < 0;
  }
  if (out.cloud_W.points.size() < 100)
    Fail(cloud_ply, std::to_string(out.cloud_W.points.size()) + " finite points: too few to detect anything");
  // The virtual camera S: at the origin, z forward along the side most points lie on.
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  if (2 * negative > static_cast<int>(out.cloud_W.points.size()))
    X_WS.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // 180° about x
  const Eigen::Isometry3d X_SW = X_WS.inverse();
  std::vector<Eigen::Vector3d> in_S;
  double max_tx = 0, max_ty = 0;
  for (const Eigen::Vector3d& q : out.cloud_W.points) {
    const Eigen::Vector3d s = X_SW * q;
    if (s.z() <= 0) continue;
    in_S.push_back(s);
    max_tx = std::max(max_tx, std::abs(s.x() / s.z()));
    max_ty = std::max(max_ty, std::abs(s.y() / s.z()));
  }
  if (in_S.size() < 100) Fail(cloud_ply, "too few points in front of the virtual camera");
  // About one point per pixel over the cloud's angular extent.
  const double angular_area = 4 * std::max(max_tx, 1e-3) * std::max(max_ty, 1e-3);
  double f = std::sqrt(static_cast<double>(in_S.size()) / angular_area);
  f = std::min(f, 1000.0 / std::max(max_tx, max_ty));  // at most 2048 px a side
  geometry::CameraIntrinsics& k = out.capture.intrinsics;
  k.width = std::max(64, static_cast<int>(std::ceil(2 * f * max_tx)) + 8);
  k.height = std::max(64, static_cast<int>(std::ceil(2 * f * max_ty)) + 8);
  k.fx = k.fy = f;
  k.cx = 0.5 * (k.width - 1);
  k.cy = 0.5 * (k.height - 1);
  out.capture.depth.assign(static_cast<std::size_t>(k.width) * k.height, 0.0f);
  for (const Eigen::Vector3d& s : in_S) {
    const int u = static_cast<int>(std::lround(k.fx * s.x() / s.z() + k.cx));
    const int v = static_cast<int>(std::lround(k.fy * s.y() / s.z() + k.cy));
    if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
    float& d = out.capture.depth[static_cast<std::size_t>(v) * k.width + u];
    if (d == 0 || s.z() < d) d = static_cast<float>(s.z());
  }
  out.capture.X_WS = X_WS;
  return out;
}

}  // namespace hcm::apps
