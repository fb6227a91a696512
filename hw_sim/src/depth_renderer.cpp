#include "hcm/hw_sim/depth_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace hcm::hw_sim {

bool RenderOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& msg) {
    if (why) *why = msg;
    return false;
  };
  if (!std::isfinite(near_m) || near_m <= 0.0)
    return fail("near_m must be finite and > 0, got " + std::to_string(near_m));
  if (!std::isfinite(far_m) || far_m <= near_m) {
    return fail("far_m must be finite and > near_m, got " + std::to_string(far_m));
  }
  return true;
}

DepthRenderer::DepthRenderer(RenderOptions options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("DepthRenderer: " + why);
}

void DepthRenderer::Render(const geometry::CameraIntrinsics& intrinsics, const Eigen::Isometry3d& X_WC,
                           std::span<const SceneObject> scene, RenderedFrame* out) {
  std::string why;
  if (!intrinsics.IsValid(&why)) throw std::invalid_argument("DepthRenderer::Render: intrinsics: " + why);
  k_ = intrinsics;
  const std::size_t num_pixels = static_cast<std::size_t>(k_.width) * static_cast<std::size_t>(k_.height);
  inv_z_.assign(num_pixels, 0.0f);
  winner_.assign(num_pixels, 0u);
  planes_.clear();

  const Eigen::Isometry3d X_CW = X_WC.inverse();
  const double near = options_.near_m, far = options_.far_m;
  for (std::size_t o = 0; o < scene.size(); ++o) {
    const SceneObject& obj = scene[o];
    if (!obj.mesh) {
      throw std::invalid_argument("DepthRenderer::Render: scene object " + std::to_string(o) +
                                  " has no mesh");
    }
    const geometry::TriangleMesh& mesh = *obj.mesh;
    const Eigen::Isometry3d X_CM = X_CW * obj.X_WM;
    const Eigen::Matrix3d R = X_CM.linear();
    const Eigen::Vector3d t = X_CM.translation();
    vertices_C_.resize(mesh.num_vertices());
    double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min;
    for (std::size_t i = 0; i < mesh.num_vertices(); ++i) {
      vertices_C_[i] = R * mesh.vertices()[i] + t;
      z_min = std::min(z_min, vertices_C_[i].z());
      z_max = std::max(z_max, vertices_C_[i].z());
    }
    if (z_max < near || z_min > far) continue;

    for (const auto& f : mesh.faces()) {
      const Eigen::Vector3d& a = vertices_C_[f[0]];
      const Eigen::Vector3d& b = vertices_C_[f[1]];
      const Eigen::Vector3d& c = vertices_C_[f[2]];
      if (a.z() < near && b.z() < near && c.z() < near) continue;
      if (a.z() > far && b.z() > far && c.z() > far) continue;
      Eigen::Vector3d n = (b - a).cross(c - a);
      const double side = n.dot(a);  // < 0: the face looks at the camera (which sits at the origin of C)
      if (side == 0.0 || (options_.cull_back_faces && side > 0.0)) continue;
      const double len = n.norm();
      if (!(len > 0.0)) continue;
      n /= (side > 0.0 ? -len : len);
      planes_.push_back(Plane{n, n.dot(a), obj.instance_id});
      const auto id = static_cast<std::uint32_t>(planes_.size());
      if (a.z() >= near && b.z() >= near && c.z() >= near) {
        RasterTriangle(a, b, c, id);
        continue;
      }
      // Clip against z = near (Sutherland–Hodgman on one plane): at most 4 corners, then a fan.
      std::array<Eigen::Vector3d, 4> poly;
      int count = 0;
      const std::array<const Eigen::Vector3d*, 3> tri = {&a, &b, &c};
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d& p = *tri[k];
        const Eigen::Vector3d& q = *tri[(k + 1) % 3];
        const bool p_in = p.z() >= near, q_in = q.z() >= near;
        if (p_in) poly[count++] = p;
        if (p_in != q_in) {
          const double s = (near - p.z()) / (q.z() - p.z());
          poly[count] = p + s * (q - p);
          poly[count].z() = near;
          ++count;
        }
      }
      for (int k = 1; k + 1 < count; ++k) RasterTriangle(poly[0], poly[k], poly[k + 1], id);
    }
  }

  // Resolve: exact depth from the winning plane along each pixel's ray, incidence, instance. Every pixel is
  // written below, so the images are only resized here, not cleared.
  out->depth.width = out->instance.width = out->cos_incidence.width = k_.width;
  out->depth.height = out->instance.height = out->cos_incidence.height = k_.height;
  out->depth.data.resize(num_pixels);
  out->instance.data.resize(num_pixels);
  out->cos_incidence.data.resize(num_pixels);
  const double inv_fx = 1.0 / k_.fx, inv_fy = 1.0 / k_.fy;
  if (inv_ray_norm_.size() != num_pixels || table_k_.fx != k_.fx || table_k_.fy != k_.fy ||
      table_k_.cx != k_.cx || table_k_.cy != k_.cy || table_k_.width != k_.width) {
    inv_ray_norm_.resize(num_pixels);
    for (int v = 0; v < k_.height; ++v) {
      const double ry = (v - k_.cy) * inv_fy;
      for (int u = 0; u < k_.width; ++u) {
        const double rx = (u - k_.cx) * inv_fx;
        inv_ray_norm_[static_cast<std::size_t>(v) * k_.width + u] = 1.0 / std::sqrt(rx * rx + ry * ry + 1.0);
      }
    }
    table_k_ = k_;
  }
  for (int v = 0; v < k_.height; ++v) {
    const double ry = (v - k_.cy) * inv_fy;
    const std::size_t row = static_cast<std::size_t>(v) * k_.width;
    for (int u = 0; u < k_.width; ++u) {
      const std::uint32_t w = winner_[row + u];
      out->depth.data[row + u] = 0.0f;
      out->instance.data[row + u] = 0;
      out->cos_incidence.data[row + u] = 0.0f;
      if (w == 0) continue;
      const Plane& pl = planes_[w - 1];
      const double rx = (u - k_.cx) * inv_fx;
      const double nr = pl.n.x() * rx + pl.n.y() * ry + pl.n.z();  // n·r with r = (rx, ry, 1)
      if (!(nr < 0.0)) continue;                                   // grazing: the ray does not meet the plane
      const double z = pl.d / nr;
      if (!(z >= near && z <= far)) continue;
      out->depth.data[row + u] = static_cast<float>(z);
      out->instance.data[row + u] = pl.instance;
      out->cos_incidence.data[row + u] = static_cast<float>(-nr * inv_ray_norm_[row + u]);
    }
  }
}

void DepthRenderer::RasterTriangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c, std::uint32_t id) {
  const double iza = 1.0 / a.z(), izb = 1.0 / b.z(), izc = 1.0 / c.z();
  const double xa = k_.fx * a.x() * iza + k_.cx, ya = k_.fy * a.y() * iza + k_.cy;
  const double xb = k_.fx * b.x() * izb + k_.cx, yb = k_.fy * b.y() * izb + k_.cy;
  const double xc = k_.fx * c.x() * izc + k_.cx, yc = k_.fy * c.y() * izc + k_.cy;
  const double area = (xb - xa) * (yc - ya) - (yb - ya) * (xc - xa);
  if (!(std::abs(area) > 1e-12)) return;  // edge-on or degenerate on screen
  // Pixel centres inside the bounding box (integer coordinates), clamped to the image.
  constexpr double kTol = 1e-7;
  const double min_x = std::min({xa, xb, xc}), max_x = std::max({xa, xb, xc});
  const double min_y = std::min({ya, yb, yc}), max_y = std::max({ya, yb, yc});
  if (max_x < -0.5 || max_y < -0.5 || min_x > k_.width || min_y > k_.height) return;
  const int u0 = std::max(0, static_cast<int>(std::ceil(min_x - kTol)));
  const int u1 = std::min(k_.width - 1, static_cast<int>(std::floor(max_x + kTol)));
  const int v0 = std::max(0, static_cast<int>(std::ceil(min_y - kTol)));
  const int v1 = std::min(k_.height - 1, static_cast<int>(std::floor(max_y + kTol)));
  if (u0 > u1 || v0 > v1) return;
  // Barycentric coordinates as affine functions of the pixel position (the sign of `area` cancels).
  const double inv_area = 1.0 / area;
  const double l0u = -(yc - yb) * inv_area, l0v = (xc - xb) * inv_area;
  const double l1u = -(ya - yc) * inv_area, l1v = (xa - xc) * inv_area;
  const double l2u = -(yb - ya) * inv_area, l2v = (xb - xa) * inv_area;
  // 1/z is affine in screen space: exactly perspective-correct.
  const double izu = l0u * iza + l1u * izb + l2u * izc;
  constexpr double kEps =
      -1e-9;  // accept centres on (or a hair outside) an edge: no cracks between triangles
  float* const zbuf = inv_z_.data();
  std::uint32_t* const win = winner_.data();
  // Wide triangles: per row, solve λ_k(u) ≥ 0 for the covered span (widened by one pixel each side, so the
  // exact per-pixel test below still decides); narrow ones just scan their bounding box.
  const bool spans = u1 - u0 > 8;
  for (int v = v0; v <= v1; ++v) {
    int ua = u0, ub = u1;
    if (spans) {
      const double c0 = l0u * (u0 - xb) + l0v * (v - yb);
      const double c1 = l1u * (u0 - xc) + l1v * (v - yc);
      const double c2 = l2u * (u0 - xa) + l2v * (v - ya);
      double lo = 0.0, hi = u1 - u0;
      for (const auto& [e, du] : {std::pair{c0, l0u}, std::pair{c1, l1u}, std::pair{c2, l2u}}) {
        if (du > 0.0) {
          lo = std::max(lo, -e / du);
        } else if (du < 0.0) {
          hi = std::min(hi, -e / du);
        } else if (e < kEps) {
          hi = -1e300;  // parallel to this edge and outside it: nothing on this row
        }
      }
      if (!(lo <= hi + 2.0)) continue;
      const double width = u1 - u0;
      lo = std::clamp(lo, 0.0, width);  // also keeps the int conversions below in range
      hi = std::clamp(hi, 0.0, width);
      ua = std::max(u0, u0 + static_cast<int>(std::floor(lo)) - 1);
      ub = std::min(u1, u0 + static_cast<int>(std::ceil(hi)) + 1);
      if (ua > ub) continue;
    }
    double l0 = l0u * (ua - xb) + l0v * (v - yb);
    double l1 = l1u * (ua - xc) + l1v * (v - yc);
    double l2 = l2u * (ua - xa) + l2v * (v - ya);
    double iz = l0 * iza + l1 * izb + l2 * izc;
    const std::size_t row = static_cast<std::size_t>(v) * k_.width;
    for (int u = ua; u <= ub; ++u) {
      if (l0 >= kEps && l1 >= kEps && l2 >= kEps) {
        const float izf = static_cast<float>(iz);
        if (izf > zbuf[row + u]) {
          zbuf[row + u] = izf;
          win[row + u] = id;
        }
      }
      l0 += l0u;
      l1 += l1u;
      l2 += l2u;
      iz += izu;
    }
  }
}

}  // namespace hcm::hw_sim
