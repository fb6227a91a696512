// Images and back-projection of depth images to points (the pinhole model: geometry::CameraIntrinsics).
//
// Frames and image conventions (OpenCV): the camera frame C has x right, y down, z forward (the optical
// axis). Pixel (u, v) is column u, row v; its centre is at integer coordinates, so pixel (0, 0) covers
// [−0.5, 0.5]². A point p_C projects to u = fx·x/z + cx, v = fy·y/z + cy. Images are row-major:
// data[v·width + u].
//
// Depth images hold float metres along the optical axis (the z coordinate of the surface point in C, not
// the range along the ray); 0 means "no return".
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "hcm/geometry/camera_intrinsics.hpp"

namespace hcm::hw_sim {

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;

  /// Resizes (keeping capacity) and fills every pixel with `fill`.
  void Reset(int w, int h, T fill = T{}) {
    width = w;
    height = h;
    data.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), fill);
  }
  T& at(int u, int v) { return data[static_cast<std::size_t>(v) * width + u]; }
  const T& at(int u, int v) const { return data[static_cast<std::size_t>(v) * width + u]; }
  std::size_t size() const { return data.size(); }
};

using DepthImage = Image<float>;            // metres along z, 0 = no return
using InstanceMask = Image<std::uint16_t>;  // 0 = background

/// Points (in C, metres) of every pixel with depth > 0, in row-major pixel order; if `pixels` is given it
/// receives each point's (u, v). Throws std::invalid_argument if the image size differs from the
/// intrinsics'.
std::vector<Eigen::Vector3d> BackProject(const DepthImage& depth,
                                         const geometry::CameraIntrinsics& intrinsics,
                                         std::vector<Eigen::Vector2i>* pixels = nullptr);

/// Debug output for viewing (e.g. `convert depth.pgm depth.png`): a 16-bit binary PGM with
/// round(depth · units_per_metre) per pixel (default 1 unit = 0.1 mm, so 6.5 m fits), clamped to 65535.
/// Throws std::runtime_error naming the file if it cannot be written.
void WriteDepthPgm(const std::filesystem::path& path, const DepthImage& depth, double units_per_metre = 1e4);
/// A 16-bit binary PGM of the instance ids.
void WriteMaskPgm(const std::filesystem::path& path, const InstanceMask& mask);

}  // namespace hcm::hw_sim
