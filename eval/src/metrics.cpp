#include "hcm/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace hcm::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool SameTransform(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.linear() - b.linear()).cwiseAbs().maxCoeff() < 1e-6 &&
         (a.translation() - b.translation()).cwiseAbs().maxCoeff() < 1e-6;
}

// Minimises f over the continuous angle (or evaluates f(0) without a continuous symmetry): a 72-step scan,
// then golden-section search in the bracket around the best step.
template <typename F>
double MinOverAngle(const std::optional<ContinuousAxis>& axis, F&& f, double* best_angle = nullptr) {
  if (!axis) {
    if (best_angle) *best_angle = 0.0;
    return f(0.0);
  }
  constexpr int kSteps = 72;
  const double step = 2.0 * M_PI / kSteps;
  double best = kInf, best_phi = 0.0;
  for (int i = 0; i < kSteps; ++i) {
    const double e = f(i * step);
    if (e < best) best = e, best_phi = i * step;
  }
  double a = best_phi - step, b = best_phi + step;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = f(c), fd = f(d);
  for (int it = 0; it < 60 && b - a > 1e-10; ++it) {
    if (fc < fd) {
      b = d, d = c, fd = fc, c = b - g * (b - a), fc = f(c);
    } else {
      a = c, c = d, fc = fd, d = a + g * (b - a), fd = f(d);
    }
  }
  const double phi = fc < fd ? c : d;
  const double e = std::min(fc, fd);
  if (e < best) best = e, best_phi = phi;
  if (best_angle) *best_angle = best_phi;
  return best;
}

// max_v |A v + b| with early exit above `cap`.
double MaxDistance(const std::vector<Eigen::Vector3d>& v, const Eigen::Matrix3d& A, const Eigen::Vector3d& b,
                   double cap) {
  const double cap2 = cap * cap;
  double m = 0.0;
  for (const auto& p : v) {
    const double d2 = (A * p + b).squaredNorm();
    if (d2 > m) {
      m = d2;
      if (m >= cap2) return std::sqrt(m);
    }
  }
  return std::sqrt(m);
}

const std::vector<Eigen::Isometry3d>& DiscreteOrIdentity(const MetricModel& model) {
  static const std::vector<Eigen::Isometry3d> identity{Eigen::Isometry3d::Identity()};
  return model.discrete.empty() ? identity : model.discrete;
}

// The symmetry-minimised error of `per_symmetry(S)` (S = C(φ)·D_k); returns the best S too.
template <typename F>
double MinOverSymmetries(const MetricModel& model, F&& per_symmetry, Eigen::Isometry3d* best_S = nullptr) {
  double best = kInf;
  for (const auto& D : DiscreteOrIdentity(model)) {
    double phi = 0.0;
    const double e = MinOverAngle(
        model.continuous,
        [&](double angle) {
          return per_symmetry(model.continuous ? AxisRotation(*model.continuous, angle) * D : D, best);
        },
        &phi);
    if (e < best) {
      best = e;
      if (best_S) *best_S = model.continuous ? AxisRotation(*model.continuous, phi) * D : D;
    }
  }
  return best;
}

}  // namespace

std::vector<Eigen::Isometry3d> MetricModel::CloseGroup(const std::vector<Eigen::Isometry3d>& generators) {
  std::vector<Eigen::Isometry3d> group{Eigen::Isometry3d::Identity()};
  auto contains = [&](const Eigen::Isometry3d& x) {
    return std::any_of(group.begin(), group.end(), [&](const auto& g) { return SameTransform(g, x); });
  };
  for (const auto& g : generators)
    if (!contains(g)) group.push_back(g);
  for (std::size_t i = 0; i < group.size(); ++i) {
    for (std::size_t j = 0; j <= i; ++j) {
      for (const Eigen::Isometry3d& p : {group[i] * group[j], group[j] * group[i]}) {
        if (!contains(p)) {
          group.push_back(p);
          if (group.size() > 1024)
            throw std::invalid_argument(
                "symmetry closure exceeds 1024 elements: not a finite symmetry group");
        }
      }
    }
  }
  return group;
}

std::vector<Eigen::Isometry3d> MetricModel::Enumerate(int continuous_steps) const {
  std::vector<Eigen::Isometry3d> out;
  const int steps = continuous ? std::max(1, continuous_steps) : 1;
  for (int i = 0; i < steps; ++i)
    for (const auto& D : DiscreteOrIdentity(*this))
      out.push_back(continuous ? AxisRotation(*continuous, 2.0 * M_PI * i / steps) * D : D);
  return out;
}

Eigen::Isometry3d AxisRotation(const ContinuousAxis& axis, double angle) {
  Eigen::Isometry3d R = Eigen::Isometry3d::Identity();
  R.linear() = Eigen::AngleAxisd(angle, axis.axis.normalized()).toRotationMatrix();
  R.translation() = axis.offset - R.linear() * axis.offset;
  return R;
}

double Mssd(const MetricModel& model, const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt,
            double cap) {
  const MetricModel* m = &model;
  return MinOverSymmetries(*m, [&](const Eigen::Isometry3d& S, double best) {
    // |X_est S v − X_gt v| = |(X_est S − X_gt) v|: A = R_est R_S − R_gt, b = R_est t_S + t_est − t_gt.
    const Eigen::Isometry3d XS = X_est * S;
    const Eigen::Matrix3d A = XS.linear() - X_gt.linear();
    const Eigen::Vector3d b = XS.translation() - X_gt.translation();
    // The centroid gives a lower bound (a maximum is at least the distance of the mean).
    const double lower = (A * m->centroid + b).norm();
    if (lower >= std::min(best, cap)) return lower;
    return MaxDistance(m->vertices, A, b, std::min(best, cap));
  });
}

double Mspd(const MetricModel& model, const geometry::CameraIntrinsics& K, const Eigen::Isometry3d& X_est,
            const Eigen::Isometry3d& X_gt, double cap) {
  std::vector<Eigen::Vector2d> gt_px(model.vertices.size());
  auto project = [&](const Eigen::Vector3d& p) {
    const double z = std::max(p.z(), 1e-9);
    return Eigen::Vector2d(K.fx * p.x() / z + K.cx, K.fy * p.y() / z + K.cy);
  };
  for (std::size_t i = 0; i < model.vertices.size(); ++i) gt_px[i] = project(X_gt * model.vertices[i]);
  const MetricModel* m = &model;
  return MinOverSymmetries(*m, [&](const Eigen::Isometry3d& S, double best) {
    const Eigen::Isometry3d XS = X_est * S;
    const double c = std::min(best, cap);
    double worst = 0.0;
    for (std::size_t i = 0; i < m->vertices.size(); ++i) {
      worst = std::max(worst, (project(XS * m->vertices[i]) - gt_px[i]).norm());
      if (worst >= c) return worst;
    }
    return worst;
  });
}

double AddS(const MetricModel& model, const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt) {
  const auto& pts = model.samples.empty() ? model.vertices : model.samples;
  if (pts.empty()) return 0.0;
  std::vector<Eigen::Vector3d> gt(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) gt[i] = X_gt * pts[i];
  double sum = 0.0;
  for (const auto& p : pts) {
    const Eigen::Vector3d q = X_est * p;
    double best = kInf;
    for (const auto& g : gt) best = std::min(best, (q - g).squaredNorm());
    sum += std::sqrt(best);
  }
  return sum / static_cast<double>(pts.size());
}

std::vector<double> Vsd(const std::vector<float>& d_test, const std::vector<float>& d_est,
                        const std::vector<float>& d_gt, int width, const std::array<int, 4>& roi,
                        double delta, const std::vector<double>& taus) {
  std::vector<double> cost(taus.size(), 0.0);
  std::size_t uni = 0;
  for (int v = roi[1]; v < roi[3]; ++v)
    for (int u = roi[0]; u < roi[2]; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * width + u;
      const double t = d_test[i], e = d_est[i], g = d_gt[i];
      const bool vg = g > 0 && (t == 0 || g - t <= delta);
      const bool ve = (e > 0 && (t == 0 || e - t <= delta)) || (vg && e > 0);
      if (!vg && !ve) continue;
      ++uni;
      for (std::size_t k = 0; k < taus.size(); ++k)
        if (!(vg && ve && std::abs(e - g) < taus[k])) cost[k] += 1.0;
    }
  for (auto& c : cost) c = uni > 0 ? c / static_cast<double>(uni) : 1.0;
  return cost;
}

double RotationAngleDeg(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b) {
  const double c = std::clamp(((R_a.transpose() * R_b).trace() - 1.0) / 2.0, -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

PoseErrors ComputeErrors(const MetricModel& model, const geometry::CameraIntrinsics* K,
                         const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt) {
  PoseErrors e;
  const MetricModel& m = model;
  Eigen::Isometry3d best_S = Eigen::Isometry3d::Identity();
  e.mssd = MinOverSymmetries(
      m,
      [&](const Eigen::Isometry3d& S, double best) {
        const Eigen::Isometry3d XS = X_est * S;
        return MaxDistance(m.vertices, XS.linear() - X_gt.linear(), XS.translation() - X_gt.translation(),
                           best);
      },
      &best_S);
  const Eigen::Isometry3d XS = X_est * best_S;
  e.rotation_deg = RotationAngleDeg(XS.linear(), X_gt.linear());
  e.translation = (XS.translation() - X_gt.translation()).norm();
  if (K) e.mspd_px = Mspd(m, *K, X_est, X_gt);
  e.adds = AddS(m, X_est, X_gt);
  return e;
}

double AveragePrecision(std::vector<ScoredHit> hits, int num_ground_truth) {
  if (num_ground_truth <= 0) return 0.0;
  std::stable_sort(hits.begin(), hits.end(), [](const auto& a, const auto& b) { return a.score > b.score; });
  std::vector<double> precision, recall;
  int tp = 0;
  for (std::size_t i = 0; i < hits.size(); ++i) {
    tp += hits[i].true_positive ? 1 : 0;
    precision.push_back(static_cast<double>(tp) / static_cast<double>(i + 1));
    recall.push_back(static_cast<double>(tp) / num_ground_truth);
  }
  // Precision envelope (monotone from the right), then the area under the step curve.
  for (int i = static_cast<int>(precision.size()) - 2; i >= 0; --i)
    precision[i] = std::max(precision[i], precision[i + 1]);
  double ap = 0.0, prev_recall = 0.0;
  for (std::size_t i = 0; i < hits.size(); ++i) {
    ap += (recall[i] - prev_recall) * precision[i];
    prev_recall = recall[i];
  }
  return ap;
}

std::vector<int> GreedyMatch(const std::vector<double>& scores,
                             const std::vector<std::vector<double>>& errors, double threshold) {
  std::vector<int> order(scores.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<int> match(scores.size(), -1);
  std::vector<bool> taken;
  for (int e : order) {
    const auto& row = errors[e];
    if (taken.size() < row.size()) taken.resize(row.size(), false);
    int best = -1;
    double best_err = threshold;
    for (std::size_t g = 0; g < row.size(); ++g)
      if (!taken[g] && row[g] < best_err) best_err = row[g], best = static_cast<int>(g);
    if (best >= 0) taken[best] = true, match[e] = best;
  }
  return match;
}

namespace {
std::vector<double> Ranks(const std::vector<double>& x) {
  std::vector<int> order(x.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return x[a] < x[b]; });
  std::vector<double> rank(x.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && x[order[j + 1]] == x[order[i]]) ++j;
    const double r = 0.5 * static_cast<double>(i + j) + 1.0;
    for (std::size_t k = i; k <= j; ++k) rank[order[k]] = r;
    i = j + 1;
  }
  return rank;
}
}  // namespace

std::optional<double> Spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size() || x.size() < 2) return std::nullopt;
  const auto rx = Ranks(x), ry = Ranks(y);
  const double n = static_cast<double>(x.size());
  const double mx = std::accumulate(rx.begin(), rx.end(), 0.0) / n;
  const double my = std::accumulate(ry.begin(), ry.end(), 0.0) / n;
  double sxy = 0, sxx = 0, syy = 0;
  for (std::size_t i = 0; i < rx.size(); ++i) {
    sxy += (rx[i] - mx) * (ry[i] - my);
    sxx += (rx[i] - mx) * (rx[i] - mx);
    syy += (ry[i] - my) * (ry[i] - my);
  }
  if (sxx <= 0 || syy <= 0) return std::nullopt;
  return sxy / std::sqrt(sxx * syy);
}

double ExpectedCalibrationError(const std::vector<double>& confidence, const std::vector<bool>& correct,
                                int bins) {
  if (confidence.empty() || bins <= 0) return 0.0;
  std::vector<double> sum_conf(bins, 0.0), sum_correct(bins, 0.0);
  std::vector<int> count(bins, 0);
  for (std::size_t i = 0; i < confidence.size(); ++i) {
    const double c = std::clamp(confidence[i], 0.0, 1.0);
    const int b = std::min(bins - 1, static_cast<int>(c * bins));
    sum_conf[b] += c;
    sum_correct[b] += correct[i] ? 1.0 : 0.0;
    ++count[b];
  }
  double ece = 0.0;
  for (int b = 0; b < bins; ++b)
    if (count[b] > 0) ece += std::abs(sum_correct[b] - sum_conf[b]) / static_cast<double>(confidence.size());
  return ece;
}

double Percentile(std::vector<double> values, double q) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const double pos = std::clamp(q, 0.0, 100.0) / 100.0 * static_cast<double>(values.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (pos - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

}  // namespace hcm::eval
