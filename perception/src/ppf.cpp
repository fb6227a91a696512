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
// atan2 to about 1e-5 rad (a minimax polynomial for atan on [0, 1] and octant reduction): α is binned in
// 12° steps, and libm's atan2 took a fifth of the voting time.
double FastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double mx = std::max(ax, ay);
  if (mx == 0.0) return 0.0;
  const double t = std::min(ax, ay) / mx;
  const double t2 = t * t;
  double a =
      t * (0.99997726 + t2 * (-0.33262347 +
                              t2 * (0.19354346 + t2 * (-0.11643287 + t2 * (0.05265332 + t2 * -0.01172120)))));
  if (ay > ax) a = M_PI_2 - a;
  if (x < 0) a = M_PI - a;
  return y < 0 ? -a : a;
}
// Rotation angle about +x of a point already expressed in the aligned frame.
double AlphaOf(const Eigen::Vector3d& q) { return FastAtan2(q.z(), q.y()); }
// α in [0, 2π).
float Wrap2Pi(double alpha) { return static_cast<float>(alpha < 0 ? alpha + 2 * M_PI : alpha); }
// Bin of the angle acos(c) over [0, π] in nb bins (c a cosine of unit vectors).
int AcosBin(double c, int nb) {
  return std::min(nb - 1, static_cast<int>(std::acos(std::clamp(c, -1.0, 1.0)) / M_PI * nb));
}
}  // namespace

// AcosBin without acos: the bin decreases with c, so it is the number of k in 1 .. nb − 1 with c ≤ t_k, t_k
// the largest double whose AcosBin is ≥ k (found by bisection at training: the bins are bit for bit those of
// AcosBin, whose rounding at the bin edges the detector's results depend on).
int PpfModel::AngleBin(double c) const {
  int bin = 0;
  for (const double t : bin_cos_) bin += c <= t;
  return bin;
}

std::uint32_t PpfModel::Key(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                            const Eigen::Vector3d& n2, bool* coplanar) const {
  const Eigen::Vector3d d = p2 - p1;
  const double len = d.norm();
  const Eigen::Vector3d dn = d / len;
  const double c1 = n1.dot(dn), c2 = n2.dot(dn), c3 = n1.dot(n2);
  const double s = 1.0 - params_.coplanar_cos;
  *coplanar = std::abs(c3) > params_.coplanar_cos && std::abs(c1) < s * 4 && std::abs(c2) < s * 4;
  const auto nb = static_cast<std::uint32_t>(params_.angle_bins);
  const auto dq = static_cast<std::uint32_t>(std::min(1023.0, len / params_.distance_step));
  return ((dq * nb + AngleBin(c1)) * nb + AngleBin(c2)) * nb + AngleBin(c3);
}

void PpfModel::Train(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
                     double diameter, const PpfParams& params) {
  params_ = params;
  diameter_ = diameter;
  bin_cos_.clear();
  for (int k = 1; k < params_.angle_bins; ++k) {
    double lo = -1.0, hi = 1.0;  // AcosBin(lo) ≥ k > AcosBin(hi)
    while (true) {
      const double mid = 0.5 * (lo + hi);
      if (mid <= lo || mid >= hi) break;
      (AcosBin(mid, params_.angle_bins) >= k ? lo : hi) = mid;
    }
    bin_cos_.push_back(lo);
  }
  points_ = points;
  normals_ = normals;
  std::unordered_map<std::uint32_t, std::vector<Entry>> table;
  T_mg_.resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) T_mg_[i] = AlignToX(points[i], normals[i]);
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (i == j) continue;
      if ((points[j] - points[i]).norm() < 1e-9) continue;
      bool cop = false;
      const std::uint32_t k = Key(points[i], normals[i], points[j], normals[j], &cop);
      table[k].push_back({static_cast<int>(i), Wrap2Pi(AlphaOf(T_mg_[i] * points[j])),
                          static_cast<float>(cop ? params_.coplanar_weight : 1.0)});
    }
  }
  // Cap each bucket (flat and symmetric parts make a few huge ones): keep an evenly strided subset and scale
  // its weights so the bucket's total vote mass is unchanged.
  for (auto& [key, entries] : table) {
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
  std::uint32_t max_key = 0;
  for (const auto& kv : table) max_key = std::max(max_key, kv.first);
  offset_.assign(table.empty() ? 1 : max_key + 2, 0);
  for (const auto& [key, entries] : table) offset_[key + 1] = static_cast<std::uint32_t>(entries.size());
  for (std::size_t k = 1; k < offset_.size(); ++k) offset_[k] += offset_[k - 1];
  flat_.assign(offset_.back(), FlatEntry{});
  const double to_bin = params_.alpha_bins / (2 * M_PI);
  for (const auto& [key, entries] : table)
    for (std::size_t j = 0; j < entries.size(); ++j) {
      const Entry& e = entries[j];
      flat_[offset_[key] + j] = {
          e.i * params_.alpha_bins,
          std::min(static_cast<float>(params_.alpha_bins) - 1e-3f, static_cast<float>(e.alpha * to_bin)),
          e.weight};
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
  const float to_bin = static_cast<float>(nab / (2 * M_PI)), fnab = static_cast<float>(nab);
  for (std::size_t r = 0; r < refs.size(); r += std::max(1, ref_stride)) {
    std::fill(acc.begin(), acc.end(), 0.0f);
    const Eigen::Isometry3d T_s = AlignToX(refs[r], ref_normals[r]);
    tree.Radius(refs[r], diameter_, &nbr);
    for (int j : nbr) {
      if ((points[j] - refs[r]).norm() < 1e-9) continue;
      bool cop = false;
      const std::uint32_t k = Key(refs[r], ref_normals[r], points[j], normals[j], &cop);
      if (k + 1 >= offset_.size() || offset_[k] == offset_[k + 1]) continue;
      // α_m − α_s in bins, wrapped into [0, nab) without fmod (both in [0, nab)).
      const float as = Wrap2Pi(AlphaOf(T_s * points[j])) * to_bin;
      const float w_s = cop ? static_cast<float>(params_.coplanar_weight) : 1.0f;
      const FlatEntry* end = flat_.data() + offset_[k + 1];
      for (const FlatEntry* e = flat_.data() + offset_[k]; e != end; ++e) {
        float a = e->alpha_bin - as;
        if (a < 0) a += fnab;
        const int b = std::min(nab - 1, static_cast<int>(a));
        acc[static_cast<std::size_t>(e->cell + b)] += w_s * e->weight;
      }
    }
    // The best few peaks of this reference point become hypotheses: the top candidates in one pass, then
    // each peak suppresses its α neighbours (the same model point, α ± 1 bin) among the rest.
    constexpr int kTop = 9, kPeaks = 3;
    std::pair<float, int> top[kTop];
    int n_top = 0;
    // Blocks of cells none of which beats the list's entry bar (0, or the last entry of a full list) are
    // skipped after a branch-free maximum: the same cells the per-cell test skips, in the same order.
    constexpr int kBlock = 16;
    const int n_acc = static_cast<int>(acc.size());
    for (int b0 = 0; b0 < n_acc; b0 += kBlock) {
      const int b1 = std::min(n_acc, b0 + kBlock);
      float block_max = 0.0f;
      for (int idx = b0; idx < b1; ++idx) block_max = std::max(block_max, acc[static_cast<std::size_t>(idx)]);
      if (block_max <= (n_top == kTop ? top[kTop - 1].first : 0.0f)) continue;
      for (int idx = b0; idx < b1; ++idx) {
        const float v = acc[static_cast<std::size_t>(idx)];
        if (v <= 0 || (n_top == kTop && v <= top[kTop - 1].first)) continue;
        int pos = n_top < kTop ? n_top++ : kTop - 1;
        while (pos > 0 && top[pos - 1].first < v) top[pos] = top[pos - 1], --pos;
        top[pos] = {v, idx};
      }
    }
    int peaks = 0;
    for (int t = 0; t < n_top && peaks < kPeaks; ++t) {
      const int idx = top[t].second;
      const int mi = idx / nab, bi = idx % nab;
      bool suppressed = false;
      for (int u = 0; u < t; ++u) {
        if (top[u].first < 0) continue;  // itself suppressed
        const int mu = top[u].second / nab, bu = top[u].second % nab;
        const int db = std::abs(bu - bi);
        if (mu == mi && (db <= 1 || db == nab - 1)) suppressed = true;
      }
      if (suppressed) {
        top[t].first = -1;
        continue;
      }
      ++peaks;
      const double alpha = (bi + 0.5) * 2 * M_PI / nab;
      PoseHypothesis h;
      // m ≈ T_m⁻¹ R_x(α) T_s s  ⇒  X_MS = T_m⁻¹ R_x(α) T_s.
      Eigen::Isometry3d Rx = Eigen::Isometry3d::Identity();
      Rx.linear() = Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix();
      h.X_SM = (T_mg_[mi].inverse() * Rx * T_s).inverse();
      h.votes = top[t].first;
      raw.push_back(h);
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
