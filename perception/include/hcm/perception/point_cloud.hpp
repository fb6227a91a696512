// Point clouds and depth captures as perception/ sees them, and the cloud operations the pipeline uses.
//
// Units and frames: metres; a cloud's frame is whatever its producer says (the pipeline works in the sensor
// frame S: x right, y down, z forward, OpenCV convention). X_AB is the pose of frame B in frame A.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "hcm/geometry/camera_intrinsics.hpp"

namespace hcm::perception {

struct PointCloud {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;  // empty, or one unit normal per point
  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_normals() const { return !normals.empty() && normals.size() == points.size(); }
};

// One depth image as delivered by a sensor: float metres along the optical axis, 0 = no return, row-major
// (depth[v·width + u]), with the intrinsics and the sensor pose in the world at capture time.
struct DepthCapture {
  std::vector<float> depth;
  geometry::CameraIntrinsics intrinsics;
  Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
  // Checks the size against the intrinsics and that every value is finite and ≥ 0. With
  // `nan_is_no_return`, NaN pixels are accepted (and read as 0) — some real sensors report misses so.
  bool IsValid(std::string* why = nullptr, bool nan_is_no_return = false) const;
};

// Points of every pixel with depth in (0, max_depth] in the sensor frame, taking every `stride`-th pixel in
// u and v. Normals (when `with_normals`) come from the image neighbourhood (cross product of the central
// differences), oriented toward the sensor; pixels without valid neighbours are dropped.
PointCloud BackProject(const DepthCapture& capture, int stride = 1, bool with_normals = true,
                       double max_depth = 10.0);

// One point per occupied voxel of edge `voxel` (the centroid of the voxel's points; normals averaged and
// renormalised).
PointCloud VoxelDownsample(const PointCloud& cloud, double voxel);

// Normals by PCA of the k nearest neighbours, oriented toward `viewpoint`. `threads` > 1 splits the points
// over that many threads (the same normals).
void EstimateNormals(PointCloud* cloud, int k, const Eigen::Vector3d& viewpoint, int threads = 1);

// Applies X_BA to a cloud in A: the result is in B.
PointCloud Transformed(const PointCloud& cloud, const Eigen::Isometry3d& X_BA);

}  // namespace hcm::perception
