#include "hcm/robot/collision.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "hcm/robot/model.hpp"

namespace hcm::robot {

std::vector<Sphere> SpheresCovering(const CollisionShape& shape, const SphereCoverOptions& mesh_options) {
  std::vector<Sphere> out;
  const Eigen::Isometry3d& X = shape.X_link_shape;
  switch (shape.type) {
    case ShapeType::kSphere:
      out.push_back({X.translation(), shape.radius});
      break;
    case ShapeType::kCylinder:
    case ShapeType::kCapsule: {
      // Spheres along z, spaced s <= radius apart, of radius sqrt(r² + (s/2)²): every point of the cylinder
      // (radial <= r, within s/2 of a centre along z) is inside one; the end spheres also contain a capsule's
      // caps. Conservative by at most ~12 % of the radius (and past a cylinder's flat ends).
      const double half = 0.5 * shape.length;
      const int count = std::max(1, static_cast<int>(std::ceil(shape.length / shape.radius)) + 1);
      const double spacing = count == 1 ? 0.0 : shape.length / (count - 1);
      const double radius = std::hypot(shape.radius, 0.5 * spacing);
      for (int k = 0; k < count; ++k) {
        const double z = count == 1 ? 0.0 : -half + spacing * k;
        out.push_back({X * Eigen::Vector3d(0.0, 0.0, z), radius});
      }
      break;
    }
    case ShapeType::kBox: {
      // Cubic-ish cells whose edge is the smallest box edge; each cell gets its circumscribed sphere.
      const Eigen::Vector3d size = shape.box_size;
      const double edge = size.minCoeff();
      Eigen::Vector3i cells;
      for (int a = 0; a < 3; ++a) cells(a) = std::max(1, static_cast<int>(std::ceil(size(a) / edge - 1e-9)));
      const Eigen::Vector3d cell = size.cwiseQuotient(cells.cast<double>());
      const double radius = 0.5 * cell.norm();
      for (int i = 0; i < cells.x(); ++i) {
        for (int j = 0; j < cells.y(); ++j) {
          for (int k = 0; k < cells.z(); ++k) {
            const Eigen::Vector3d centre =
                -0.5 * size + cell.cwiseProduct(Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5));
            out.push_back({X * centre, radius});
          }
        }
      }
      break;
    }
    case ShapeType::kMesh: {
      if (!shape.mesh) {
        throw std::invalid_argument("SpheresCovering: mesh '" + shape.mesh_filename +
                                    "' has not been loaded");
      }
      for (const Sphere& s : CoverMeshWithSpheres(*shape.mesh, mesh_options).spheres)
        out.push_back({X * s.centre_in_link, s.radius});
      break;
    }
  }
  return out;
}

namespace {
LinkPair Ordered(const std::string& a, const std::string& b) {
  return a < b ? LinkPair{a, b} : LinkPair{b, a};
}
}  // namespace

std::vector<LinkPair> ReadSrdfDisabledPairs(const std::string& srdf_path, const RobotModel& model) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(srdf_path.c_str()) != tinyxml2::XML_SUCCESS) {
    throw std::runtime_error("SRDF '" + srdf_path + "': " + doc.ErrorStr());
  }
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) throw std::runtime_error("SRDF '" + srdf_path + "': no <robot> element");
  std::vector<LinkPair> pairs;
  for (const tinyxml2::XMLElement* e = robot->FirstChildElement("disable_collisions"); e;
       e = e->NextSiblingElement("disable_collisions")) {
    const char* a = e->Attribute("link1");
    const char* b = e->Attribute("link2");
    if (a == nullptr || b == nullptr) {
      throw std::runtime_error("SRDF '" + srdf_path + "': <disable_collisions> needs link1 and link2 (line " +
                               std::to_string(e->GetLineNum()) + ")");
    }
    if (model.FindLink(a) < 0 || model.FindLink(b) < 0) continue;
    pairs.push_back(Ordered(a, b));
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

std::vector<LinkPair> DisabledCollisionPairs(const RobotModel& model, const SelfCollisionOptions& options,
                                             const std::vector<LinkPair>& extra) {
  std::set<LinkPair> pairs(extra.begin(), extra.end());
  const auto& links = model.links();
  for (size_t i = 0; i < links.size(); ++i) {
    for (size_t j = i + 1; j < links.size(); ++j) {
      // Bodies are numbered along the chain, the base is -1: joints apart = |difference|.
      const int apart = std::abs(links[i].body - links[j].body);
      const bool skip = (apart == 0 && options.skip_same_body) || (apart == 1 && options.skip_adjacent) ||
                        (apart == 2 && options.skip_two_joints_apart);
      if (skip) pairs.insert(Ordered(links[i].name, links[j].name));
    }
  }
  return {pairs.begin(), pairs.end()};
}

std::vector<std::pair<int, int>> SelfCollisionCheckPairs(const RobotModel& model,
                                                         const std::vector<LinkPair>& disabled) {
  std::set<LinkPair> skip(disabled.begin(), disabled.end());
  std::vector<std::pair<int, int>> out;
  const auto& links = model.links();
  for (size_t i = 0; i < links.size(); ++i) {
    if (links[i].spheres.empty()) continue;
    for (size_t j = i + 1; j < links.size(); ++j) {
      if (links[j].spheres.empty()) continue;
      if (skip.count(Ordered(links[i].name, links[j].name))) continue;
      out.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  }
  return out;
}

int TotalSphereCount(const RobotModel& model) {
  int count = 0;
  for (const LinkFrame& link : model.links()) count += static_cast<int>(link.spheres.size());
  return count;
}

}  // namespace hcm::robot
