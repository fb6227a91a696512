#include "hcm/geometry/camera_intrinsics.hpp"

#include <cmath>

namespace hcm::geometry {

bool CameraIntrinsics::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!std::isfinite(fx) || fx <= 0.0) return fail("fx must be finite and > 0, got " + std::to_string(fx));
  if (!std::isfinite(fy) || fy <= 0.0) return fail("fy must be finite and > 0, got " + std::to_string(fy));
  if (!std::isfinite(cx) || !std::isfinite(cy)) return fail("cx and cy must be finite");
  if (width < 1 || width > 16384) return fail("width must be in [1, 16384], got " + std::to_string(width));
  if (height < 1 || height > 16384)
    return fail("height must be in [1, 16384], got " + std::to_string(height));
  return true;
}

std::optional<Eigen::Vector2d> CameraIntrinsics::Project(const Eigen::Vector3d& p_C) const {
  if (!(p_C.z() > 0.0)) return std::nullopt;
  return Eigen::Vector2d(fx * p_C.x() / p_C.z() + cx, fy * p_C.y() / p_C.z() + cy);
}

}  // namespace hcm::geometry
