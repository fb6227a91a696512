#include "hcm/planning/sphere_checker.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace hcm::planning {

bool CheckerOptions::IsValid(std::string* why) const {
  if (!(world_margin >= 0.0) || !std::isfinite(world_margin)) {
    if (why) *why = "CheckerOptions.world_margin must be finite and >= 0";
    return false;
  }
  if (!(self_margin >= 0.0) || !std::isfinite(self_margin)) {
    if (why) *why = "CheckerOptions.self_margin must be finite and >= 0";
    return false;
  }
  return true;
}

SphereChecker::SphereChecker(const robot::RobotModel& model,
                             const std::vector<robot::LinkPair>& disabled_pairs,
                             const CheckerOptions& options)
    : dof_(model.dof()), options_(options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SphereChecker: " + why);
  for (int k = 0; k < dof_; ++k) {
    const auto& body = model.bodies()[k];
    BodyFk fk;
    fk.R0 = body.X_parent_body0.linear();
    fk.t0 = body.X_parent_body0.translation();
    fk.prismatic = model.joints()[k].type == robot::JointType::kPrismatic;
    bodies_.push_back(fk);
  }
  // Spheres grouped by body.
  const int groups = dof_ + 1;
  std::vector<std::vector<std::pair<int, Eigen::Vector4d>>> by_group(groups);
  const auto& links = model.links();
  for (int l = 0; l < static_cast<int>(links.size()); ++l) {
    const int g = links[l].body + 1;
    for (const auto& s : links[l].spheres) {
      const Eigen::Vector3d c = links[l].X_body_link * s.centre_in_link;
      by_group[g].push_back({l, Eigen::Vector4d(c.x(), c.y(), c.z(), s.radius)});
    }
  }
  std::vector<int> first_sphere_of_link(links.size(), -1);
  group_begin_.push_back(0);
  for (int g = 0; g < groups; ++g) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const auto& [l, s] : by_group[g]) {
      sphere_link_.push_back(l);
      sphere_group_.push_back(g);
      bx_.push_back(s[0]);
      by_.push_back(s[1]);
      bz_.push_back(s[2]);
      sr_.push_back(s[3]);
      lo = lo.cwiseMin(s.head<3>());
      hi = hi.cwiseMax(s.head<3>());
    }
    Eigen::Vector3d centre = by_group[g].empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(0.5 * (lo + hi));
    double radius = 0.0;
    for (const auto& [l, s] : by_group[g]) radius = std::max(radius, (s.head<3>() - centre).norm() + s[3]);
    group_centre_.push_back(centre);
    group_radius_.push_back(radius);
    group_begin_.push_back(static_cast<int>(sphere_link_.size()));
  }
  if (sphere_link_.empty())
    throw std::invalid_argument("SphereChecker: the robot model '" + model.name() +
                                "' has no collision spheres (use a spherized URDF)");
  // Bounding sphere of every link's spheres, in its body frame.
  link_centre_.assign(links.size(), Eigen::Vector3d::Zero());
  link_radius_.assign(links.size(), 0.0);
  link_group_.assign(links.size(), 0);
  for (int l = 0; l < static_cast<int>(links.size()); ++l) {
    link_group_[l] = links[l].body + 1;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    int count = 0;
    for (int i = 0; i < num_spheres(); ++i) {
      if (sphere_link_[i] != l) continue;
      const Eigen::Vector3d c(bx_[i], by_[i], bz_[i]);
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
      ++count;
    }
    if (count == 0) continue;
    link_centre_[l] = 0.5 * (lo + hi);
    for (int i = 0; i < num_spheres(); ++i)
      if (sphere_link_[i] == l)
        link_radius_[l] = std::max(
            link_radius_[l], (Eigen::Vector3d(bx_[i], by_[i], bz_[i]) - link_centre_[l]).norm() + sr_[i]);
  }
  group_links_.assign(groups, {});
  link_world_.assign(links.size(), Eigen::Vector3d::Zero());
  for (int l = 0; l < static_cast<int>(links.size()); ++l) {
    if (link_radius_[l] <= 0.0) continue;
    group_links_[link_group_[l]].push_back(l);
    if (link_group_[l] == 0) link_world_[l] = link_centre_[l];
  }
  // Self pairs: every sphere pair of every checked link pair, in blocks per link pair, blocks grouped by the
  // later group.
  const auto link_pairs = robot::SelfCollisionCheckPairs(model, disabled_pairs);
  std::vector<std::vector<std::pair<int, int>>> link_pairs_by_group(groups);
  for (const auto& [la, lb] : link_pairs)
    link_pairs_by_group[std::max(link_group_[la], link_group_[lb])].push_back({la, lb});
  block_begin_.push_back(0);
  for (int g = 0; g < groups; ++g) {
    for (const auto& [la, lb] : link_pairs_by_group[g]) {
      SelfBlock block;
      block.la = la;
      block.lb = lb;
      block.begin = static_cast<int>(self_a_.size());
      for (int i = 0; i < num_spheres(); ++i) {
        if (sphere_link_[i] != la) continue;
        for (int j = 0; j < num_spheres(); ++j) {
          if (sphere_link_[j] != lb) continue;
          self_a_.push_back(i);
          self_b_.push_back(j);
          const double r = sr_[i] + sr_[j] + options_.self_margin;
          self_r2_.push_back(r * r);
        }
      }
      block.end = static_cast<int>(self_a_.size());
      blocks_.push_back(block);
    }
    block_begin_.push_back(static_cast<int>(blocks_.size()));
  }
  R_.assign(dof_, Eigen::Matrix3d::Identity());
  t_.assign(dof_, Eigen::Vector3d::Zero());
  wx_.assign(num_spheres(), 0.0);
  wy_.assign(num_spheres(), 0.0);
  wz_.assign(num_spheres(), 0.0);
  PlaceBodySpheres(0);
}

void SphereChecker::set_options(const CheckerOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("SphereChecker: " + why);
  options_ = options;
  for (size_t p = 0; p < self_a_.size(); ++p) {
    const double r = sr_[self_a_[p]] + sr_[self_b_[p]] + options_.self_margin;
    self_r2_[p] = r * r;
  }
  SetWorld(CollisionWorld(world_));
}

void SphereChecker::SetWorld(const CollisionWorld& world) {
  world_ = world;
  const int n = world.size();
  ob_type_.resize(n);
  ob_rt_.resize(9 * n);
  ob_t_.resize(3 * n);
  ob_p_.resize(3 * n);
  ob_bound_.resize(n);
  for (int o = 0; o < n; ++o) {
    const Primitive& p = world.primitives()[o];
    ob_type_[o] = static_cast<int>(p.type);
    const Eigen::Matrix3d Rt = p.X_WO.linear().transpose();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) ob_rt_[9 * o + 3 * r + c] = Rt(r, c);
    for (int i = 0; i < 3; ++i) ob_t_[3 * o + i] = p.X_WO.translation()[i];
    switch (p.type) {
      case PrimitiveType::kBox:
        for (int i = 0; i < 3; ++i) ob_p_[3 * o + i] = 0.5 * p.size[i];
        break;
      case PrimitiveType::kCylinder:
        ob_p_[3 * o] = p.radius;
        ob_p_[3 * o + 1] = 0.5 * p.length;
        ob_p_[3 * o + 2] = 0.0;
        break;
      case PrimitiveType::kSphere:
        ob_p_[3 * o] = p.radius;
        ob_p_[3 * o + 1] = 0.0;
        ob_p_[3 * o + 2] = 0.0;
        break;
    }
    ob_bound_[o] = p.BoundingRadius();
  }
  PlaceBodySpheres(0);
  base_hits_world_ = BodyHitsWorld(0);
}

void SphereChecker::ComputeBody(int k, double qk) const {
  const BodyFk& b = bodies_[k];
  Eigen::Matrix3d R_parent_body;
  Eigen::Vector3d t_parent_body = b.t0;
  if (b.prismatic) {
    R_parent_body = b.R0;
    t_parent_body += qk * b.R0.col(2);
  } else {
    const double c = std::cos(qk), s = std::sin(qk);
    R_parent_body.col(0) = c * b.R0.col(0) + s * b.R0.col(1);
    R_parent_body.col(1) = -s * b.R0.col(0) + c * b.R0.col(1);
    R_parent_body.col(2) = b.R0.col(2);
  }
  if (k == 0) {
    R_[0] = R_parent_body;
    t_[0] = t_parent_body;
  } else {
    R_[k].noalias() = R_[k - 1] * R_parent_body;
    t_[k].noalias() = R_[k - 1] * t_parent_body;
    t_[k] += t_[k - 1];
  }
}

void SphereChecker::PlaceBodySpheres(int group) const {
  const int begin = group_begin_[group], end = group_begin_[group + 1];
  if (group == 0) {
    for (int i = begin; i < end; ++i) {
      wx_[i] = bx_[i];
      wy_[i] = by_[i];
      wz_[i] = bz_[i];
    }
    return;
  }
  const Eigen::Matrix3d& R = R_[group - 1];
  const Eigen::Vector3d& t = t_[group - 1];
  const double r00 = R(0, 0), r01 = R(0, 1), r02 = R(0, 2), r10 = R(1, 0), r11 = R(1, 1), r12 = R(1, 2),
               r20 = R(2, 0), r21 = R(2, 1), r22 = R(2, 2);
  const double* __restrict bx = bx_.data();
  const double* __restrict by = by_.data();
  const double* __restrict bz = bz_.data();
  double* __restrict wx = wx_.data();
  double* __restrict wy = wy_.data();
  double* __restrict wz = wz_.data();
  for (int i = begin; i < end; ++i) {
    wx[i] = r00 * bx[i] + r01 * by[i] + r02 * bz[i] + t.x();
    wy[i] = r10 * bx[i] + r11 * by[i] + r12 * bz[i] + t.y();
    wz[i] = r20 * bx[i] + r21 * by[i] + r22 * bz[i] + t.z();
  }
}

bool SphereChecker::BodyHitsWorld(int group) const {
  const int begin = group_begin_[group], end = group_begin_[group + 1];
  if (begin == end) return false;
  Eigen::Vector3d gc = group_centre_[group];
  if (group > 0) gc = R_[group - 1] * gc + t_[group - 1];
  const double m = options_.world_margin;
  const double gr = group_radius_[group] + m;
  const int n = static_cast<int>(ob_type_.size());
  const double* __restrict wx = wx_.data();
  const double* __restrict wy = wy_.data();
  const double* __restrict wz = wz_.data();
  const double* __restrict sr = sr_.data();
  for (int o = 0; o < n; ++o) {
    const double* t = &ob_t_[3 * o];
    const double dx = gc.x() - t[0], dy = gc.y() - t[1], dz = gc.z() - t[2];
    const double reach = gr + ob_bound_[o];
    if (dx * dx + dy * dy + dz * dz >= reach * reach) continue;
    const double* rt = &ob_rt_[3 * 3 * o];
    const double* p = &ob_p_[3 * o];
    bool hit = false;
    switch (ob_type_[o]) {
      case static_cast<int>(PrimitiveType::kBox):
        for (int i = begin; i < end; ++i) {
          const double px = wx[i] - t[0], py = wy[i] - t[1], pz = wz[i] - t[2];
          const double lx = std::abs(rt[0] * px + rt[1] * py + rt[2] * pz) - p[0];
          const double ly = std::abs(rt[3] * px + rt[4] * py + rt[5] * pz) - p[1];
          const double lz = std::abs(rt[6] * px + rt[7] * py + rt[8] * pz) - p[2];
          const double ox = std::max(lx, 0.0), oy = std::max(ly, 0.0), oz = std::max(lz, 0.0);
          const double r = sr[i] + m;
          hit |= (ox * ox + oy * oy + oz * oz) < r * r;
        }
        break;
      case static_cast<int>(PrimitiveType::kCylinder):
        for (int i = begin; i < end; ++i) {
          const double px = wx[i] - t[0], py = wy[i] - t[1], pz = wz[i] - t[2];
          const double lx = rt[0] * px + rt[1] * py + rt[2] * pz;
          const double ly = rt[3] * px + rt[4] * py + rt[5] * pz;
          const double lz = rt[6] * px + rt[7] * py + rt[8] * pz;
          const double dr = std::max(std::sqrt(lx * lx + ly * ly) - p[0], 0.0);
          const double da = std::max(std::abs(lz) - p[1], 0.0);
          const double r = sr[i] + m;
          hit |= (dr * dr + da * da) < r * r;
        }
        break;
      default:
        for (int i = begin; i < end; ++i) {
          const double px = wx[i] - t[0], py = wy[i] - t[1], pz = wz[i] - t[2];
          const double r = sr[i] + m + p[0];
          hit |= (px * px + py * py + pz * pz) < r * r;
        }
        break;
    }
    if (hit) return true;
  }
  return false;
}

bool SphereChecker::IsValid(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  assert(q.size() == dof_);
  ++checks_;
  if (base_hits_world_) return false;
  const bool self = options_.self_collision;
  for (int k = 0; k < dof_; ++k) {
    ComputeBody(k, q[k]);
    const int g = k + 1;
    PlaceBodySpheres(g);
    if (BodyHitsWorld(g)) return false;
    for (int l : group_links_[g]) link_world_[l] = R_[k] * link_centre_[l] + t_[k];
    if (self) {
      const double* wx = wx_.data();
      const double* wy = wy_.data();
      const double* wz = wz_.data();
      for (int bi = block_begin_[g]; bi < block_begin_[g + 1]; ++bi) {
        const SelfBlock& block = blocks_[bi];
        const Eigen::Vector3d& ca = link_world_[block.la];
        const Eigen::Vector3d& cb = link_world_[block.lb];
        const double reach = link_radius_[block.la] + link_radius_[block.lb] + options_.self_margin;
        if ((ca - cb).squaredNorm() >= reach * reach) continue;
        bool hit = false;
        for (int p = block.begin; p < block.end; ++p) {
          const int a = self_a_[p], b = self_b_[p];
          const double dx = wx[a] - wx[b], dy = wy[a] - wy[b], dz = wz[a] - wz[b];
          hit |= (dx * dx + dy * dy + dz * dz) < self_r2_[p];
        }
        if (hit) return false;
      }
    }
  }
  return true;
}

Eigen::Vector3d SphereChecker::LinkCentre(int link) const {
  const int g = link_group_[link];
  if (g == 0) return link_centre_[link];
  return R_[g - 1] * link_centre_[link] + t_[g - 1];
}

void SphereChecker::PlaceAll(const Eigen::Ref<const Eigen::VectorXd>& q) const {
  assert(q.size() == dof_);
  for (int k = 0; k < dof_; ++k) {
    ComputeBody(k, q[k]);
    PlaceBodySpheres(k + 1);
  }
}

void SphereChecker::Contacts(const Eigen::Ref<const Eigen::VectorXd>& q, double activation,
                             std::vector<Contact>* out) const {
  out->clear();
  PlaceAll(q);
  Eigen::Vector3d g;
  for (int o = 0; o < world_.size(); ++o) {
    const Primitive& prim = world_.primitives()[o];
    const Eigen::Vector3d t = prim.X_WO.translation();
    const double reach = prim.BoundingRadius() + activation;
    for (int i = 0; i < num_spheres(); ++i) {
      const Eigen::Vector3d c = SphereCentre(i);
      if ((c - t).norm() - sr_[i] >= reach) continue;
      const double d = SignedDistance(prim, c, &g) - sr_[i];
      if (d < activation) out->push_back({false, i, o, d, g});
    }
  }
  if (!options_.self_collision) return;
  for (size_t p = 0; p < self_a_.size(); ++p) {
    const int a = self_a_[p], b = self_b_[p];
    const Eigen::Vector3d v = SphereCentre(a) - SphereCentre(b);
    const double n = v.norm();
    const double d = n - sr_[a] - sr_[b];
    if (d < activation)
      out->push_back({true, a, b, d, n > 1e-12 ? Eigen::Vector3d(v / n) : Eigen::Vector3d::UnitX()});
  }
}

double SphereChecker::WorldClearancePlaced(Contact* worst) const {
  double best = std::numeric_limits<double>::infinity();
  Eigen::Vector3d g;
  for (int o = 0; o < world_.size(); ++o) {
    const Primitive& prim = world_.primitives()[o];
    for (int i = 0; i < num_spheres(); ++i) {
      const double d = SignedDistance(prim, SphereCentre(i), worst ? &g : nullptr) - sr_[i];
      if (d < best) {
        best = d;
        if (worst) *worst = {false, i, o, d, g};
      }
    }
  }
  return best;
}

double SphereChecker::SelfClearancePlaced(Contact* worst) const {
  double best = std::numeric_limits<double>::infinity();
  if (!options_.self_collision) return best;
  for (size_t p = 0; p < self_a_.size(); ++p) {
    const int a = self_a_[p], b = self_b_[p];
    const Eigen::Vector3d v = SphereCentre(a) - SphereCentre(b);
    const double d = v.norm() - sr_[a] - sr_[b];
    if (d < best) {
      best = d;
      if (worst) *worst = {true, a, b, d, v.normalized()};
    }
  }
  return best;
}

double SphereChecker::WorldClearance(const Eigen::Ref<const Eigen::VectorXd>& q, Contact* worst) const {
  PlaceAll(q);
  return WorldClearancePlaced(worst);
}

double SphereChecker::SelfClearance(const Eigen::Ref<const Eigen::VectorXd>& q, Contact* worst) const {
  PlaceAll(q);
  return SelfClearancePlaced(worst);
}

double SphereChecker::Clearance(const Eigen::Ref<const Eigen::VectorXd>& q, Contact* worst) const {
  PlaceAll(q);
  Contact w, s;
  const double dw = WorldClearancePlaced(worst ? &w : nullptr);
  const double ds = SelfClearancePlaced(worst ? &s : nullptr);
  if (worst) *worst = dw <= ds ? w : s;
  return std::min(dw, ds);
}

void SphereChecker::PointGradient(int group, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                                  Eigen::Ref<Eigen::VectorXd> g, double sign) const {
  // Body k (group k + 1) moves with joints 0..k.
  for (int j = 0; j < group; ++j) {
    const Eigen::Vector3d axis = R_[j].col(2);
    if (bodies_[j].prismatic) {
      g[j] += sign * n.dot(axis);
    } else {
      g[j] += sign * n.dot(axis.cross(p - t_[j]));
    }
  }
}

void SphereChecker::ContactGradient(const Contact& contact, Eigen::Ref<Eigen::VectorXd> gradient) const {
  gradient.setZero();
  PointGradient(sphere_group_[contact.a], SphereCentre(contact.a), contact.normal_W, gradient, 1.0);
  if (contact.self)
    PointGradient(sphere_group_[contact.b], SphereCentre(contact.b), contact.normal_W, gradient, -1.0);
}

}  // namespace hcm::planning
