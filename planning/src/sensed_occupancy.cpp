#include "hcm/planning/sensed_occupancy.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace hcm::planning {

bool SensedOccupancyOptions::IsValid(std::string* why) const {
  std::string m;
  if (!(resolution > 0.0) || !std::isfinite(resolution))
    m = "resolution must be > 0 m and finite";
  else if (!(memory_s > 0.0) || !std::isfinite(memory_s))
    m = "memory_s must be > 0 s and finite";
  else if (!(probability_hit > 0.5 && probability_hit < 1.0))
    m = "probability_hit must be in (0.5, 1)";
  else if (!(probability_miss > 0.0 && probability_miss < 0.5))
    m = "probability_miss must be in (0, 0.5)";
  else if (!std::isfinite(max_range))
    m = "max_range must be finite (<= 0 for no limit)";
  if (m.empty()) return true;
  if (why) *why = "SensedOccupancyOptions." + m;
  return false;
}

struct SensedOccupancy::Impl {
  SensedOccupancyOptions options;
  octomap::OcTree tree;
  std::unordered_map<octomap::OcTreeKey, double, octomap::OcTreeKey::KeyHash> last_hit;

  explicit Impl(const SensedOccupancyOptions& o) : options(o), tree(o.resolution) {
    tree.setProbHit(o.probability_hit);
    tree.setProbMiss(o.probability_miss);
  }
};

SensedOccupancy::SensedOccupancy(const SensedOccupancyOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SensedOccupancy: " + why);
  impl_ = std::make_unique<Impl>(options);
}
SensedOccupancy::~SensedOccupancy() = default;
SensedOccupancy::SensedOccupancy(SensedOccupancy&&) noexcept = default;
SensedOccupancy& SensedOccupancy::operator=(SensedOccupancy&&) noexcept = default;

const SensedOccupancyOptions& SensedOccupancy::options() const { return impl_->options; }
int SensedOccupancy::tracked_cells() const { return static_cast<int>(impl_->last_hit.size()); }

void SensedOccupancy::Insert(const std::vector<Eigen::Vector3d>& points_W, const Eigen::Vector3d& origin_W,
                             double stamp_s) {
  Impl& im = *impl_;
  octomap::Pointcloud cloud;
  cloud.reserve(points_W.size());
  const double range = im.options.max_range;
  for (const Eigen::Vector3d& p : points_W) {
    if (!p.allFinite() || (range > 0.0 && (p - origin_W).norm() > range)) continue;
    cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  if (cloud.size() == 0) return;
  const octomap::point3d origin(static_cast<float>(origin_W.x()), static_cast<float>(origin_W.y()),
                                static_cast<float>(origin_W.z()));
  if (im.options.clear_along_rays) {
    im.tree.insertPointCloud(cloud, origin);
  } else {
    for (size_t i = 0; i < cloud.size(); ++i) im.tree.updateNode(cloud[i], true);
  }
  for (size_t i = 0; i < cloud.size(); ++i) {
    octomap::OcTreeKey key;
    if (!im.tree.coordToKeyChecked(cloud[i], key)) continue;
    double& stamp = im.last_hit.try_emplace(key, stamp_s).first->second;
    stamp = std::max(stamp, stamp_s);
  }
}

int SensedOccupancy::Expire(double now_s) {
  Impl& im = *impl_;
  int removed = 0;
  for (auto it = im.last_hit.begin(); it != im.last_hit.end();) {
    if (now_s - it->second > im.options.memory_s) {
      // Set to free (OctoMap's clamping minimum) rather than deleteNode: Debian's OctoMap 1.9.7 asserts
      // (~OcTreeDataNode: children == NULL) when deleteNode removes the last child of a node it expanded
      // from a pruned cube.
      im.tree.setNodeValue(it->first, im.tree.getClampingThresMinLog());
      it = im.last_hit.erase(it);
      ++removed;
    } else {
      ++it;
    }
  }
  return removed;
}

std::vector<OccupiedCell> SensedOccupancy::OccupiedCells(double now_s) {
  Expire(now_s);
  Impl& im = *impl_;
  std::vector<OccupiedCell> out;
  for (auto it = im.tree.begin_leafs(), end = im.tree.end_leafs(); it != end; ++it) {
    if (!im.tree.isNodeOccupied(*it)) continue;
    OccupiedCell c;
    const octomap::point3d p = it.getCoordinate();
    c.centre_W = Eigen::Vector3d(p.x(), p.y(), p.z());
    c.size = it.getSize();
    out.push_back(c);
  }
  return out;
}

CollisionWorld SensedOccupancy::Obstacles(double now_s, const Eigen::Isometry3d& X_FW,
                                          const std::string& prefix) {
  CollisionWorld world;
  int k = 0;
  for (const OccupiedCell& c : OccupiedCells(now_s))
    world.Add(Primitive::Box(prefix + std::to_string(++k), X_FW * Eigen::Translation3d(c.centre_W),
                             Eigen::Vector3d::Constant(c.size)));
  return world;
}

void SensedOccupancy::Clear() {
  impl_->tree.clear();
  impl_->last_hit.clear();
}

}  // namespace hcm::planning
