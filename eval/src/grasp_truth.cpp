#include "hcm/eval/grasp_truth.hpp"

#include <algorithm>
#include <cmath>

#include "hcm/geometry/primitives.hpp"

namespace hcm::eval {

std::vector<ModelGrasp> GraspSet(const perception::WorkpieceModel& model, const MetricModel& symmetries) {
  std::vector<ModelGrasp> out;
  const auto syms = symmetries.Enumerate(kGraspSymmetrySteps);
  for (std::size_t s = 0; s < syms.size(); ++s) {
    for (std::size_t i = 0; i < model.vacuum_grasps.size(); ++i) {
      const auto& g = model.vacuum_grasps[i];
      out.push_back({interface::GripperKind::kVacuum, static_cast<int>(i), static_cast<int>(s),
                     syms[s] * perception::TcpFrameWithZ(g.point, -g.normal, Eigen::Vector3d::UnitX()), 0.0});
    }
    for (std::size_t i = 0; i < model.jaw_grasps.size(); ++i) {
      const auto& g = model.jaw_grasps[i];
      out.push_back({interface::GripperKind::kParallelJaw, static_cast<int>(i), static_cast<int>(s),
                     syms[s] * perception::TcpFrameWithZ(g.center, g.approach, g.closing_axis), g.width});
    }
  }
  return out;
}

void TrueScene::AddMesh(const geometry::TriangleMesh& mesh, const Eigen::Isometry3d& X_WM, double spacing) {
  if (mesh.empty()) return;
  const auto n =
      static_cast<std::size_t>(std::clamp(mesh.SurfaceArea() / (spacing * spacing), 64.0, 20000.0));
  for (const auto& p : mesh.SampleSurface(n, 11).points) points_W.push_back(X_WM * p);
  for (const auto& v : mesh.vertices()) points_W.push_back(X_WM * v);
}

void TrueScene::AddBox(const Eigen::Vector3d& size, const Eigen::Isometry3d& X_WB, double spacing) {
  // A regular grid on each face (no randomness: solids are large and flat).
  for (int axis = 0; axis < 3; ++axis) {
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    const int na = std::max(1, static_cast<int>(std::ceil(size[a] / spacing)));
    const int nb = std::max(1, static_cast<int>(std::ceil(size[b] / spacing)));
    for (double side : {-0.5, 0.5})
      for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
          Eigen::Vector3d p;
          p[axis] = side * size[axis];
          p[a] = (static_cast<double>(i) / na - 0.5) * size[a];
          p[b] = (static_cast<double>(j) / nb - 0.5) * size[b];
          points_W.push_back(X_WB * p);
        }
  }
}

double GraspTiltDeg(const Eigen::Isometry3d& X_WG, const Eigen::Vector3d& world_up) {
  const double c = std::clamp((-X_WG.linear().col(2)).dot(world_up.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

bool GraspBlocked(const TrueScene& scene, const perception::EndEffectorGeometry& ee,
                  interface::GripperKind kind, double width, const Eigen::Isometry3d& X_WG,
                  const GraspCheckOptions& o) {
  if (GraspTiltDeg(X_WG, o.world_up) > o.max_tilt_deg) return true;
  const Eigen::Isometry3d X_GW = X_WG.inverse();
  const double reach =
      (kind == interface::GripperKind::kVacuum ? ee.cup_length : ee.finger_length) + ee.body_length;
  const double radius = std::max({ee.body_radius, ee.cup_radius, width / 2 + ee.finger_width}) + o.margin;
  const double bound2 = reach * reach + radius * radius;
  const Eigen::Vector3d origin = X_WG.translation();
  for (const auto& pw : scene.points_W) {
    if ((pw - origin).squaredNorm() > bound2) continue;
    const Eigen::Vector3d p = X_GW * pw;
    const double z = -p.z();  // distance along the outward axis
    const double r = std::hypot(p.x(), p.y());
    if (kind == interface::GripperKind::kVacuum) {
      if (z >= o.gap && z <= ee.cup_length && r <= ee.cup_radius + o.margin) return true;
      if (z > ee.cup_length && z <= ee.cup_length + ee.body_length && r <= ee.body_radius + o.margin)
        return true;
    } else {
      // Open fingers (pre-grasp: `gap` wider than the part on each side) centred on the TCP along z.
      if (z >= -0.5 * ee.finger_length && z <= 0.5 * ee.finger_length) {
        const double ax = std::abs(p.x());
        if (ax >= width / 2 + o.gap && ax <= width / 2 + o.gap + ee.finger_width + o.margin &&
            std::abs(p.y()) <= ee.finger_depth / 2 + o.margin)
          return true;
      }
      if (z > ee.finger_length * 0.5 && z <= ee.finger_length * 0.5 + ee.body_length &&
          r <= ee.body_radius + o.margin)
        return true;
    }
  }
  return false;
}

std::optional<Transfer> TransferError(const std::vector<ModelGrasp>& set, interface::GripperKind kind,
                                      const Eigen::Isometry3d& X_MG_exec, double max_angle_deg) {
  std::optional<Transfer> best;
  const double cos_max = std::cos(max_angle_deg * M_PI / 180.0);
  for (std::size_t i = 0; i < set.size(); ++i) {
    const ModelGrasp& g = set[i];
    if (g.kind != kind) continue;
    const double cz = X_MG_exec.linear().col(2).dot(g.X_MG.linear().col(2));
    if (cz < cos_max) continue;
    if (kind == interface::GripperKind::kParallelJaw &&
        std::abs(X_MG_exec.linear().col(0).dot(g.X_MG.linear().col(0))) < cos_max)
      continue;
    const double pos = (X_MG_exec.translation() - g.X_MG.translation()).norm();
    if (!best || pos < best->position)
      best = Transfer{pos, std::acos(std::clamp(cz, -1.0, 1.0)) * 180.0 / M_PI, static_cast<int>(i)};
  }
  return best;
}

}  // namespace hcm::eval
