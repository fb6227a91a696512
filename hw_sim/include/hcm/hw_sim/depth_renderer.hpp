// Deterministic z-buffer rasteriser for depth cameras: renders posed triangle meshes into a depth image,
// an instance mask and the per-pixel incidence angle (which the noise models need).
//
// What a pixel means: the surface seen along the ray through the pixel's centre (one sample per pixel, no
// anti-aliasing), exactly as a ray cast would: depth is recomputed in double precision from the plane of the
// winning triangle, so it agrees with a ray–triangle intersection of the same mesh to ~1e-7 m (float
// storage). A pixel centre exactly on a shared edge is covered by both triangles (no cracks).
//
// Single-threaded, no allocation once the buffers have grown to the largest scene/image seen.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "hcm/geometry/triangle_mesh.hpp"
#include "hcm/hw_sim/camera_model.hpp"

namespace hcm::hw_sim {

/// One mesh in the rendered scene. The mesh is shared (many parts use the same model).
struct SceneObject {
  std::shared_ptr<const geometry::TriangleMesh> mesh;
  /// Pose of the mesh frame M in the world W.
  Eigen::Isometry3d X_WM = Eigen::Isometry3d::Identity();
  /// Written into the instance mask where this object is visible; 0 = "background" (tables, bins, …:
  /// they occlude and return depth but are not labelled).
  std::uint16_t instance_id = 0;
};

struct RenderOptions {
  /// Surfaces nearer than near_m (along z) are clipped away; farther than far_m give no return.
  double near_m = 0.05;
  double far_m = 10.0;
  /// Skip triangles facing away from the camera. Correct (and faster) for closed, outward-oriented meshes;
  /// switch off to see open meshes (a single-sided plane) from behind.
  bool cull_back_faces = true;

  bool IsValid(std::string* why = nullptr) const;
};

/// What the rasteriser produces (all images share the intrinsics' size).
struct RenderedFrame {
  DepthImage depth;            // metres along z, 0 = no return
  InstanceMask instance;       // instance_id of the visible object, 0 = background / no return
  Image<float> cos_incidence;  // cos θ, θ = angle between the surface normal and the reverse viewing ray; 0 =
                               // no return
};

class DepthRenderer {
 public:
  /// Throws std::invalid_argument if the options are invalid.
  explicit DepthRenderer(RenderOptions options = {});

  const RenderOptions& options() const { return options_; }

  /// Renders `scene` as seen by a camera with `intrinsics` at pose X_WC (camera frame C in the world W,
  /// OpenCV convention: x right, y down, z forward). Throws std::invalid_argument for invalid intrinsics or
  /// an object without a mesh. Meshes are used in place (not copied); they must outlive the call.
  void Render(const geometry::CameraIntrinsics& intrinsics, const Eigen::Isometry3d& X_WC,
              std::span<const SceneObject> scene, RenderedFrame* out);

  /// Triangles rasterised by the last Render call (after culling and near-plane clipping).
  std::size_t last_triangle_count() const { return planes_.size(); }

 private:
  struct Plane {  // triangle's plane in C: n·p = d, n unit, facing the camera
    Eigen::Vector3d n;
    double d;
    std::uint16_t instance;
  };
  void RasterTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                      std::uint32_t id);

  RenderOptions options_;
  geometry::CameraIntrinsics k_;
  std::vector<Eigen::Vector3d> vertices_C_;  // per-object scratch
  std::vector<Plane> planes_;                // per visible triangle of this frame
  std::vector<float> inv_z_;                 // z-buffer of 1/z (0 = empty)
  std::vector<std::uint32_t> winner_;        // planes_ index + 1 per pixel (0 = empty)
  std::vector<double> inv_ray_norm_;         // 1/|r(u, v)| for table_k_
  geometry::CameraIntrinsics table_k_;
};

}  // namespace hcm::hw_sim
