// Pinhole camera intrinsics: the one type the simulator, perception and evaluation share.
//
// Conventions (OpenCV): the camera frame C has x right, y down, z forward (the optical axis). Pixel (u, v)
// is column u, row v; its centre is at integer coordinates, so pixel (0, 0) covers [−0.5, 0.5]². A point
// p_C projects to u = fx·x/z + cx, v = fy·y/z + cy. Images are row-major: data[v·width + u].
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

namespace hcm::geometry {

struct CameraIntrinsics {
  /// Focal lengths in pixels. The defaults are the nominal Kinect v1 / PrimeSense depth camera values at
  /// 640×480 (≈ 62.7° × 49.1° field of view).
  double fx = 525.0;
  double fy = 525.0;
  /// Principal point in pixels (default: the image centre, 319.5, 239.5).
  double cx = 319.5;
  double cy = 239.5;
  int width = 640;
  int height = 480;

  /// False, with a reason naming the field, unless focal lengths are finite and > 0, the size is in
  /// [1, 16384] and the principal point is finite.
  bool IsValid(std::string* why = nullptr) const;

  /// Direction in C (not normalised, z = 1) of the ray through pixel position (u, v).
  Eigen::Vector3d RayThrough(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  /// Pixel position of a point in C; nullopt for points with z ≤ 0.
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& p_C) const;
};

}  // namespace hcm::geometry
