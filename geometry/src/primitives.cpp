#include "hcm/geometry/primitives.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace hcm::geometry {
namespace {

using Face = TriangleMesh::Face;
constexpr double kPi = std::numbers::pi;

void RequirePositive(const char* fn, const char* arg, double v) {
  if (!std::isfinite(v) || v <= 0.0) {
    throw std::invalid_argument(std::string(fn) + ": " + arg + " must be finite and > 0, got " +
                                std::to_string(v));
  }
}
void RequireAtLeast(const char* fn, const char* arg, int v, int min) {
  if (v < min) {
    throw std::invalid_argument(std::string(fn) + ": " + arg + " must be >= " + std::to_string(min) +
                                ", got " + std::to_string(v));
  }
}
void RequireLess(const char* fn, const char* a, double va, const char* b, double vb) {
  if (!(va < vb)) {
    throw std::invalid_argument(std::string(fn) + ": " + a + " (" + std::to_string(va) +
                                ") must be less than " + b + " (" + std::to_string(vb) + ")");
  }
}

Face F(int a, int b, int c) { return Face(a, b, c); }

// Tube wall between two equal-size loops of vertex indices; `outward` chooses the side the normal faces
// for loops that run counter-clockwise about +z with `lower` below `upper`.
void Strip(const std::vector<int>& lower, const std::vector<int>& upper, bool outward,
           std::vector<Face>* faces) {
  const std::size_t n = lower.size();
  for (std::size_t j = 0; j < n; ++j) {
    const std::size_t k = (j + 1) % n;
    if (outward) {
      faces->push_back(F(lower[j], lower[k], upper[k]));
      faces->push_back(F(lower[j], upper[k], upper[j]));
    } else {
      faces->push_back(F(lower[j], upper[k], lower[k]));
      faces->push_back(F(lower[j], upper[j], upper[k]));
    }
  }
}

// Annular prism between an outer and an inner loop (same count, both counter-clockwise, vertex j of each at
// the same angle) from z0 to z1.
TriangleMesh AnnularPrism(const std::vector<Eigen::Vector2d>& outer,
                          const std::vector<Eigen::Vector2d>& inner, double z0, double z1) {
  const int n = static_cast<int>(outer.size());
  std::vector<Eigen::Vector3d> v;
  v.reserve(4 * n);
  std::vector<int> ob(n), ot(n), ib(n), it(n);
  for (int j = 0; j < n; ++j) {
    ob[j] = static_cast<int>(v.size());
    v.emplace_back(outer[j].x(), outer[j].y(), z0);
    ot[j] = static_cast<int>(v.size());
    v.emplace_back(outer[j].x(), outer[j].y(), z1);
    ib[j] = static_cast<int>(v.size());
    v.emplace_back(inner[j].x(), inner[j].y(), z0);
    it[j] = static_cast<int>(v.size());
    v.emplace_back(inner[j].x(), inner[j].y(), z1);
  }
  std::vector<Face> f;
  f.reserve(8 * n);
  Strip(ob, ot, true, &f);
  Strip(ib, it, false, &f);
  for (int j = 0; j < n; ++j) {
    const int k = (j + 1) % n;
    f.push_back(F(ot[j], ot[k], it[k]));  // top, +z
    f.push_back(F(ot[j], it[k], it[j]));
    f.push_back(F(ob[j], ib[k], ob[k]));  // bottom, −z
    f.push_back(F(ob[j], ib[j], ib[k]));
  }
  return TriangleMesh(std::move(v), std::move(f));
}

std::vector<Eigen::Vector2d> Circle(double r, int n) {
  std::vector<Eigen::Vector2d> pts(n);
  for (int j = 0; j < n; ++j) {
    const double a = 2.0 * kPi * j / n;
    pts[j] = {r * std::cos(a), r * std::sin(a)};
  }
  return pts;
}

// Closed tube along z: outer and inner cylinders of n segments, z ∈ [z0, z1].
TriangleMesh Tube(double r_out, double r_in, double z0, double z1, int n) {
  return AnnularPrism(Circle(r_out, n), Circle(r_in, n), z0, z1);
}

}  // namespace

TriangleMesh MakeLathe(const std::vector<Eigen::Vector2d>& profile, int segments, bool closed) {
  RequireAtLeast("MakeLathe", "segments", segments, 3);
  const int m = static_cast<int>(profile.size());
  RequireAtLeast("MakeLathe", "profile size", m, closed ? 3 : 3);
  for (const auto& p : profile) {
    if (!p.allFinite() || p.x() < 0.0)
      throw std::invalid_argument("MakeLathe: profile points need finite r >= 0");
  }
  if (!closed && (profile.front().x() != 0.0 || profile.back().x() != 0.0)) {
    throw std::invalid_argument("MakeLathe: an open profile must start and end on the axis (r = 0)");
  }
  const int first_ring = closed ? 0 : 1;
  const int last_ring = closed ? m - 1 : m - 2;
  for (int i = first_ring; i <= last_ring; ++i) {
    if (profile[i].x() <= 0.0) throw std::invalid_argument("MakeLathe: only the poles may lie on the axis");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<std::vector<int>> rings(m);
  int bottom_pole = -1, top_pole = -1;
  if (!closed) {
    bottom_pole = static_cast<int>(v.size());
    v.emplace_back(0.0, 0.0, profile.front().y());
  }
  for (int i = first_ring; i <= last_ring; ++i) {
    rings[i].resize(segments);
    for (int j = 0; j < segments; ++j) {
      const double a = 2.0 * kPi * j / segments;
      rings[i][j] = static_cast<int>(v.size());
      v.emplace_back(profile[i].x() * std::cos(a), profile[i].x() * std::sin(a), profile[i].y());
    }
  }
  if (!closed) {
    top_pole = static_cast<int>(v.size());
    v.emplace_back(0.0, 0.0, profile.back().y());
  }
  std::vector<Face> f;
  // Quad (i, j)-(i, j+1)-(i+1, j+1)-(i+1, j): normal = angular tangent × profile tangent = the solid's
  // outside for a counter-clockwise profile.
  for (int i = first_ring; i < last_ring; ++i) Strip(rings[i], rings[i + 1], true, &f);
  if (closed) {
    Strip(rings[last_ring], rings[first_ring], true, &f);
  } else {
    for (int j = 0; j < segments; ++j) {
      const int k = (j + 1) % segments;
      f.push_back(F(bottom_pole, rings[first_ring][k], rings[first_ring][j]));
      f.push_back(F(rings[last_ring][j], rings[last_ring][k], top_pole));
    }
  }
  return TriangleMesh(std::move(v), std::move(f));
}

TriangleMesh MakePrism(const std::vector<Eigen::Vector2d>& polygon, double z0, double z1) {
  const int n = static_cast<int>(polygon.size());
  RequireAtLeast("MakePrism", "polygon size", n, 3);
  RequireLess("MakePrism", "z0", z0, "z1", z1);
  std::vector<Eigen::Vector3d> v;
  v.reserve(2 * n);
  std::vector<int> b(n), t(n);
  for (int j = 0; j < n; ++j) {
    b[j] = static_cast<int>(v.size());
    v.emplace_back(polygon[j].x(), polygon[j].y(), z0);
    t[j] = static_cast<int>(v.size());
    v.emplace_back(polygon[j].x(), polygon[j].y(), z1);
  }
  std::vector<Face> f;
  Strip(b, t, true, &f);
  for (int j = 1; j + 1 < n; ++j) {
    f.push_back(F(t[0], t[j], t[j + 1]));
    f.push_back(F(b[0], b[j + 1], b[j]));
  }
  return TriangleMesh(std::move(v), std::move(f));
}

TriangleMesh MakeBox(const Eigen::Vector3d& size) {
  RequirePositive("MakeBox", "size.x", size.x());
  RequirePositive("MakeBox", "size.y", size.y());
  RequirePositive("MakeBox", "size.z", size.z());
  const Eigen::Vector3d h = 0.5 * size;
  return MakePrism({{-h.x(), -h.y()}, {h.x(), -h.y()}, {h.x(), h.y()}, {-h.x(), h.y()}}, -h.z(), h.z());
}

TriangleMesh MakeCylinder(double radius, double length, int segments) {
  RequirePositive("MakeCylinder", "radius", radius);
  RequirePositive("MakeCylinder", "length", length);
  RequireAtLeast("MakeCylinder", "segments", segments, 3);
  const double h = 0.5 * length;
  return MakeLathe({{0.0, -h}, {radius, -h}, {radius, h}, {0.0, h}}, segments, false);
}

TriangleMesh MakeSphere(double radius, int segments, int rings) {
  RequirePositive("MakeSphere", "radius", radius);
  RequireAtLeast("MakeSphere", "segments", segments, 3);
  RequireAtLeast("MakeSphere", "rings", rings, 2);
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i <= rings; ++i) {
    const double a = -0.5 * kPi + kPi * i / rings;
    profile.emplace_back(i == 0 || i == rings ? 0.0 : radius * std::cos(a), radius * std::sin(a));
  }
  return MakeLathe(profile, segments, false);
}

TriangleMesh MakeCapsule(double radius, double length, int segments, int rings) {
  RequirePositive("MakeCapsule", "radius", radius);
  if (!std::isfinite(length) || length < 0.0) {
    throw std::invalid_argument("MakeCapsule: length must be finite and >= 0, got " + std::to_string(length));
  }
  RequireAtLeast("MakeCapsule", "segments", segments, 3);
  RequireAtLeast("MakeCapsule", "rings", rings, 1);
  const double h = 0.5 * length;
  std::vector<Eigen::Vector2d> profile;
  for (int i = 0; i <= rings; ++i) {  // bottom hemisphere, pole to equator
    const double a = -0.5 * kPi + 0.5 * kPi * i / rings;
    profile.emplace_back(i == 0 ? 0.0 : radius * std::cos(a), -h + radius * std::sin(a));
  }
  for (int i = length > 0.0 ? 0 : 1; i <= rings; ++i) {  // top hemisphere, equator to pole
    const double a = 0.5 * kPi * i / rings;
    profile.emplace_back(i == rings ? 0.0 : radius * std::cos(a), h + radius * std::sin(a));
  }
  return MakeLathe(profile, segments, false);
}

TriangleMesh MakeWasher(double outer_radius, double inner_radius, double thickness, int segments) {
  RequirePositive("MakeWasher", "outer_radius", outer_radius);
  RequirePositive("MakeWasher", "inner_radius", inner_radius);
  RequirePositive("MakeWasher", "thickness", thickness);
  RequireAtLeast("MakeWasher", "segments", segments, 3);
  RequireLess("MakeWasher", "inner_radius", inner_radius, "outer_radius", outer_radius);
  return Tube(outer_radius, inner_radius, -0.5 * thickness, 0.5 * thickness, segments);
}

TriangleMesh MakeHexNut(double across_flats, double thickness, double hole_radius, int segments_per_side) {
  RequirePositive("MakeHexNut", "across_flats", across_flats);
  RequirePositive("MakeHexNut", "thickness", thickness);
  RequirePositive("MakeHexNut", "hole_radius", hole_radius);
  RequireAtLeast("MakeHexNut", "segments_per_side", segments_per_side, 1);
  RequireLess("MakeHexNut", "hole_radius", hole_radius, "across_flats/2", 0.5 * across_flats);
  const int n = 6 * segments_per_side;
  const double apothem = 0.5 * across_flats;
  std::vector<Eigen::Vector2d> outer(n), inner = Circle(hole_radius, n);
  for (int j = 0; j < n; ++j) {
    // Corners at 0°, 60°, ...; the flat between corners k and k+1 has its normal at 30° + 60°k.
    const double a = 2.0 * kPi * j / n;
    const int side = j / segments_per_side;
    const double flat_normal = kPi / 6.0 + kPi / 3.0 * side;
    const double r = apothem / std::cos(a - flat_normal);
    outer[j] = {r * std::cos(a), r * std::sin(a)};
  }
  return AnnularPrism(outer, inner, -0.5 * thickness, 0.5 * thickness);
}

TriangleMesh MakePin(double radius, double length, double chamfer, int segments) {
  RequirePositive("MakePin", "radius", radius);
  RequirePositive("MakePin", "length", length);
  RequireAtLeast("MakePin", "segments", segments, 3);
  if (!std::isfinite(chamfer) || chamfer < 0.0) {
    throw std::invalid_argument("MakePin: chamfer must be finite and >= 0, got " + std::to_string(chamfer));
  }
  if (chamfer == 0.0) return MakeCylinder(radius, length, segments);
  RequireLess("MakePin", "chamfer", chamfer, "radius", radius);
  RequireLess("MakePin", "chamfer", chamfer, "length/2", 0.5 * length);
  const double h = 0.5 * length;
  return MakeLathe({{0.0, -h},
                    {radius - chamfer, -h},
                    {radius, -h + chamfer},
                    {radius, h - chamfer},
                    {radius - chamfer, h},
                    {0.0, h}},
                   segments, false);
}

TriangleMesh MakeLBracket(double leg_x, double leg_z, double width, double thickness) {
  RequirePositive("MakeLBracket", "leg_x", leg_x);
  RequirePositive("MakeLBracket", "leg_z", leg_z);
  RequirePositive("MakeLBracket", "width", width);
  RequirePositive("MakeLBracket", "thickness", thickness);
  RequireLess("MakeLBracket", "thickness", thickness, "leg_x", leg_x);
  RequireLess("MakeLBracket", "thickness", thickness, "leg_z", leg_z);
  const double t = thickness;
  // The L in the (u, v) plane, counter-clockwise, starting at the reflex corner (sees every other vertex).
  TriangleMesh mesh = MakePrism({{t, t}, {t, leg_z}, {0.0, leg_z}, {0.0, 0.0}, {leg_x, 0.0}, {leg_x, t}},
                                -0.5 * width, 0.5 * width);
  // (u, v, w) → (x, y, z) = (u, −w, v): a +90° rotation about x (proper, keeps the winding outward).
  mesh.Transform(Eigen::Isometry3d(Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitX())));
  return mesh;
}

TriangleMesh MakeTPipe(double outer_radius, double inner_radius, double run_length, double branch_length,
                       int segments) {
  RequirePositive("MakeTPipe", "outer_radius", outer_radius);
  RequirePositive("MakeTPipe", "inner_radius", inner_radius);
  RequirePositive("MakeTPipe", "run_length", run_length);
  RequirePositive("MakeTPipe", "branch_length", branch_length);
  RequireAtLeast("MakeTPipe", "segments", segments, 3);
  RequireLess("MakeTPipe", "inner_radius", inner_radius, "outer_radius", outer_radius);
  RequireLess("MakeTPipe", "outer_radius", outer_radius, "branch_length", branch_length);
  RequireLess("MakeTPipe", "2*outer_radius", 2.0 * outer_radius, "run_length", run_length);
  TriangleMesh run = Tube(outer_radius, inner_radius, -0.5 * run_length, 0.5 * run_length, segments);
  run.Transform(Eigen::Isometry3d(Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitY())));  // z → x
  run.Append(Tube(outer_radius, inner_radius, 0.0, branch_length, segments));
  return run;
}

}  // namespace hcm::geometry
