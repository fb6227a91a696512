#include "hcm/geometry/ray.hpp"

#include <cmath>
#include <limits>

namespace hcm::geometry {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

RayHit MakeHit(const Ray& ray, double t, const Eigen::Vector3d& normal, int face = -1) {
  return RayHit{t, ray.origin + t * ray.direction, normal, face};
}

// Ray in a local frame L given X_WL.
Ray ToLocal(const Ray& ray, const Eigen::Isometry3d& X_WL) {
  const Eigen::Isometry3d X_LW = X_WL.inverse();
  return Ray{X_LW * ray.origin, X_LW.linear() * ray.direction, ray.t_min};
}

}  // namespace

std::optional<RayHit> IntersectRayTriangle(const Ray& ray, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = ray.direction.cross(e2);
  const double det = e1.dot(p);
  const double scale = e1.norm() * e2.norm() * ray.direction.norm();
  if (!(std::abs(det) > 1e-14 * scale)) return std::nullopt;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = ray.origin - a;
  const double u = s.dot(p) * inv;
  if (u < 0.0 || u > 1.0) return std::nullopt;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = ray.direction.dot(q) * inv;
  if (v < 0.0 || u + v > 1.0) return std::nullopt;
  const double t = e2.dot(q) * inv;
  if (t < ray.t_min) return std::nullopt;
  return MakeHit(ray, t, e1.cross(e2).normalized());
}

std::optional<RayHit> IntersectRayMesh(const Ray& ray, const TriangleMesh& mesh,
                                       const Eigen::Isometry3d& X_WM) {
  const Ray local = ToLocal(ray, X_WM);
  std::optional<RayHit> best;
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    auto hit = IntersectRayTriangle(local, mesh.Corner(f, 0), mesh.Corner(f, 1), mesh.Corner(f, 2));
    if (hit && (!best || hit->t < best->t)) {
      best = hit;
      best->face = static_cast<int>(f);
    }
  }
  if (best) {
    best->point = ray.origin + best->t * ray.direction;
    best->normal = X_WM.linear() * best->normal;
  }
  return best;
}

std::optional<RayHit> IntersectRaySphere(const Ray& ray, const Eigen::Vector3d& center, double radius) {
  const Eigen::Vector3d oc = ray.origin - center;
  const double a = ray.direction.squaredNorm();
  const double half_b = oc.dot(ray.direction);
  const double c = oc.squaredNorm() - radius * radius;
  const double disc = half_b * half_b - a * c;
  if (disc < 0.0) return std::nullopt;
  const double sq = std::sqrt(disc);
  // Numerically stable roots.
  const double q = -(half_b + std::copysign(sq, half_b));
  double t0 = q / a, t1 = (q != 0.0) ? c / q : t0;
  if (t0 > t1) std::swap(t0, t1);
  const double t = t0 >= ray.t_min ? t0 : t1;
  if (t < ray.t_min) return std::nullopt;
  const Eigen::Vector3d p = ray.origin + t * ray.direction;
  return MakeHit(ray, t, (p - center) / radius);
}

std::optional<RayHit> IntersectRayBox(const Ray& ray, const Eigen::Isometry3d& X_WB,
                                      const Eigen::Vector3d& size) {
  const Ray r = ToLocal(ray, X_WB);
  const Eigen::Vector3d h = 0.5 * size;
  double t_enter = -kInf, t_exit = kInf;
  int axis_enter = -1, axis_exit = -1;
  for (int k = 0; k < 3; ++k) {
    if (r.direction[k] == 0.0) {
      if (std::abs(r.origin[k]) > h[k]) return std::nullopt;
      continue;
    }
    double t0 = (-h[k] - r.origin[k]) / r.direction[k];
    double t1 = (h[k] - r.origin[k]) / r.direction[k];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_enter) {
      t_enter = t0;
      axis_enter = k;
    }
    if (t1 < t_exit) {
      t_exit = t1;
      axis_exit = k;
    }
  }
  if (t_enter > t_exit) return std::nullopt;
  double t;
  int axis;
  if (t_enter >= r.t_min) {
    t = t_enter;
    axis = axis_enter;
  } else if (t_exit >= r.t_min) {
    t = t_exit;
    axis = axis_exit;
  } else {
    return std::nullopt;
  }
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  const Eigen::Vector3d p = r.origin + t * r.direction;
  n[axis] = p[axis] > 0.0 ? 1.0 : -1.0;
  return MakeHit(ray, t, X_WB.linear() * n);
}

std::optional<RayHit> IntersectRayCylinder(const Ray& ray, const Eigen::Isometry3d& X_WC, double radius,
                                           double length) {
  const Ray r = ToLocal(ray, X_WC);
  const double h = 0.5 * length;
  std::optional<RayHit> best;
  auto consider = [&](double t, const Eigen::Vector3d& n_local) {
    if (t >= r.t_min && (!best || t < best->t)) best = MakeHit(ray, t, X_WC.linear() * n_local);
  };
  // Lateral surface: x² + y² = R², |z| ≤ h.
  const double a = r.direction.x() * r.direction.x() + r.direction.y() * r.direction.y();
  if (a > 0.0) {
    const double half_b = r.origin.x() * r.direction.x() + r.origin.y() * r.direction.y();
    const double c = r.origin.x() * r.origin.x() + r.origin.y() * r.origin.y() - radius * radius;
    const double disc = half_b * half_b - a * c;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      for (double t : {(-half_b - sq) / a, (-half_b + sq) / a}) {
        const Eigen::Vector3d p = r.origin + t * r.direction;
        if (std::abs(p.z()) <= h) consider(t, Eigen::Vector3d(p.x() / radius, p.y() / radius, 0.0));
      }
    }
  }
  // Caps: z = ±h, x² + y² ≤ R².
  if (r.direction.z() != 0.0) {
    for (double zc : {-h, h}) {
      const double t = (zc - r.origin.z()) / r.direction.z();
      const Eigen::Vector3d p = r.origin + t * r.direction;
      if (p.x() * p.x() + p.y() * p.y() <= radius * radius)
        consider(t, Eigen::Vector3d(0.0, 0.0, zc > 0 ? 1 : -1));
    }
  }
  return best;
}

}  // namespace hcm::geometry
