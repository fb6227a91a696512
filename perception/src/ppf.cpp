#include "ppf.hpp"

#include <algorithm>
#include <cmath>

namespace hcm::perception::internal {

Eigen::Isometry3d AlignToX(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = -T.linear() * p;
  return T;
}

namespace {
double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}
// Rotation angle about +x of a point already expressed in the aligned frame.
double AlphaOf(const Eigen::Vector3d& q) { return std::atan2(q.z(), q.y()); }
// α in [0, 2π).
float Wrap2Pi(double alpha) { return static_cast<float>(alpha < 0 ? alpha + 2 * M_PI : alpha); }
}  // namespace

std::uint32_t PpfModel::Key(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                            const Eigen::Vector3d& n2, bool* coplanar) const {
  const Eigen::Vector3d d = p2 - p1;
  const double len = d.norm();
  const Eigen::Vector3d dn = d / len;
  const double a1 = Angle(n1, dn), a2 = Angle(n2, dn), a3 = Angle(n1, n2);
  const double s = 1.0 - params_.coplanar_cos;
  *coplanar = std::abs(n1.dot(n2)) > params_.coplanar_cos && std::abs(n1.dot(dn)) < s * 4 &&
              std::abs(n2.dot(dn)) < s * 4;
  const int nb = params_.angle_bins;
  auto q = [&](double a) { return std::min(nb - 1, static_cast<int>(a / M_PI * nb)); };
  const auto dq = static_cast<std::uint32_t>(std::min(1023.0, len / params_.distance_step));
  return ((dq * nb + q(a1)) * nb + q(a2)) * nb + q(a3);
}

void PpfModel::Train(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                     double diameter, const PpfParams& params) {
  params_ = params;
  diameter_ = diameter;
  points_ = points;
  normals_ = normals;
  table_.clear();
  T_mg_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) T_mg_[i] = AlignToX(points[i], normals[i]);
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (i == j) continue;
      if ((points[j] - points[i]).norm() < 1e-9) continue;
      bool cop = false;
      const std::uint32_t k = Key(points[i], normals[i], points[j], normals[j], &cop);
      table_[k].push_back({static_cast<int>(i), Wrap2Pi(AlphaOf(T_mg_[i] * points[j])),
                           static_cast<float>(cop ? params_.coplanar_weight : 1.0)});
    }
  }
  // Cap each bucket (flat and symmetric parts make a few huge ones): keep an evenly strided subset and scale
  // its weights so the bucket's total vote mass is unchanged.
  for (auto& [key, entries] : table_) {
    const std::size_t cap = static_cast<std::size_t>(params_.max_bucket);
    if (cap == 0 || entries.size() <= cap) continue;
    const double scale = static_cast<double>(entries.size()) / cap;
    std::vector<Entry> kept;
    kept.reserve(cap);
    for (std::size_t j = 0; j < cap; ++j) {
      Entry e = entries[static_cast<std::size_t>(j * scale)];
      e.weight = static_cast<float>(e.weight * scale);
      kept.push_back(e);
    }
    entries.swap(kept);
  }
}

std::vector<PoseHypothesis> PpfModel::Match(const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<Eigen::Vector3d>& normals, int ref_stride,
                                            int max_hypotheses) const {
  return Match(points, normals, ref_stride, points, normals, max_hypotheses);
}

std::vector<PoseHypothesis> PpfModel::Match(const std::vector<Eigen::Vector3d>& refs,
                                            const std::vector<Eigen::Vector3d>& ref_normals, int ref_stride,
                                            const std::vector<Eigen::Vector3d>& points,
                                            const std::vector<Eigen::Vector3d>& normals,
                                            int max_hypotheses) const {
  std::vector<PoseHypothesis> raw;
  if (refs.empty() || points.size() < 3 || !trained()) return {};
  KdTree tree(&points);
  const int nm = static_cast<int>(points_.size());
  const int nab = params_.alpha_bins;
  std::vector<float> acc(static_cast<std::size_t>(nm) * nab);
  std::vector<int> nbr;
  for (std::size_t r = 0; r < refs.size(); r += std::max(1, ref_stride)) {
    std::fill(acc.begin(), acc.end(), 0.0f);
    const Eigen::Isometry3d T_s = AlignToX(refs[r], ref_normals[r]);
    tree.Radius(refs[r], diameter_, &nbr);
    for (int j : nbr) {
      if ((points[j] - refs[r]).norm() < 1e-9) continue;
      bool cop = false;
      const std::uint32_t k = Key(refs[r], ref_normals[r], points[j], normals[j], &cop);
      auto it = table_.find(k);
      if (it == table_.end()) continue;
      // α_m − α_s wrapped into [0, 2π) without fmod (both in [0, 2π)), then binned.
      const float as = Wrap2Pi(AlphaOf(T_s * points[j]));
      const float w_s = cop ? static_cast<float>(params_.coplanar_weight) : 1.0f;
      const float to_bin = static_cast<float>(nab / (2 * M_PI));
      for (const Entry& e : it->second) {
        float a = e.alpha - as;
        if (a < 0) a += static_cast<float>(2 * M_PI);
        const int b = std::min(nab - 1, static_cast<int>(a * to_bin));
        acc[static_cast<std::size_t>(e.i) * nab + b] += w_s * e.weight;
      }
    }
    // The best few peaks of this reference point become hypotheses.
    for (int peak = 0; peak < 3; ++peak) {
      const auto best = std::max_element(acc.begin(), acc.end());
      if (*best <= 0) break;
      const auto idx = static_cast<int>(best - acc.begin());
      const int mi = idx / nab, bi = idx % nab;
      const double alpha = (bi + 0.5) * 2 * M_PI / nab;
      PoseHypothesis h;
      // m ≈ T_m⁻¹ R_x(α) T_s s  ⇒  X_MS = T_m⁻¹ R_x(α) T_s.
      Eigen::Isometry3d Rx = Eigen::Isometry3d::Identity();
      Rx.linear() = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
      h.X_SM = (T_mg_[mi].inverse() * Rx * T_s).inverse();
      h.votes = *best;
      raw.push_back(h);
      // Suppress this peak and its α neighbours.
      for (int d = -1; d <= 1; ++d) acc[static_cast<std::size_t>(mi) * nab + (bi + d + nab) % nab] = 0;
    }
  }
  // Greedy pose clustering: most-voted first; join a cluster if rotation and translation are close.
  std::sort(raw.begin(), raw.end(), [](const auto& a, const auto& b) { return a.votes > b.votes; });
  struct Cluster {
    PoseHypothesis best;
    double votes = 0;
  };
  std::vector<Cluster> clusters;
  const double max_t = 0.1 * diameter_, max_r = 15.0 * M_PI / 180.0;
  for (const auto& h : raw) {
    bool joined = false;
    for (auto& c : clusters) {
      const Eigen::Isometry3d E = c.best.X_SM.inverse() * h.X_SM;
      if (E.translation().norm() < max_t && Eigen::AngleAxisd(E.linear()).angle() < max_r) {
        c.votes += h.votes;
        joined = true;
        break;
      }
    }
    if (!joined) clusters.push_back({h, h.votes});
    if (clusters.size() > 200) break;
  }
  std::sort(clusters.begin(), clusters.end(), [](const auto& a, const auto& b) { return a.votes > b.votes; });
  std::vector<PoseHypothesis> out;
  for (const auto& c : clusters) {
    if (static_cast<int>(out.size()) >= max_hypotheses) break;
    out.push_back({c.best.X_SM, c.votes});
  }
  return out;
}

}  // namespace hcm::perception::internal
