#include "hcm/perception/pose_refiner.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "kd_tree.hpp"
#include "nearest_grid.hpp"

namespace hcm::perception {

bool PoseRefinerConfig::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  if (solver_iterations < 1) return fail("solver_iterations must be >= 1");
  if (!(initial_max_distance > 0) || !(final_max_distance > 0) || final_max_distance > initial_max_distance)
    return fail("need 0 < final_max_distance <= initial_max_distance");
  if (!(initial_loss_scale > 0) || !(final_loss_scale > 0) || final_loss_scale > initial_loss_scale)
    return fail("need 0 < final_loss_scale <= initial_loss_scale");
  if (!(inlier_distance > 0)) return fail("inlier_distance must be > 0");
  if (!(convergence_rotation >= 0) || !(convergence_translation >= 0))
    return fail("convergence thresholds must be >= 0");
  if (max_scene_points < 6) return fail("max_scene_points must be >= 6");
  if (!(point_to_point_weight >= 0)) return fail("point_to_point_weight must be >= 0");
  if (schedule_iterations < 1) return fail("schedule_iterations must be >= 1");
  if (candidates < 1) return fail("candidates must be >= 1");
  if (!(normal_compatibility_cos >= -1 && normal_compatibility_cos <= 1))
    return fail("normal_compatibility_cos must be in [-1, 1]");
  return true;
}

namespace {

struct Correspondence {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();   // scene point mapped into the model frame by the estimate
  Eigen::Vector3d m = Eigen::Vector3d::Zero();   // matched model point
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();  // its normal
  double w = 0.0;                                // 1 active, 0 inactive
};

// r = w · n · (exp(δ) p − m), δ = (ω, v): rotation by angle-axis ω, then translation v.
struct PointToPlaneCost {
  PointToPlaneCost(const Correspondence* c, double w_point) : c_(c), wp_(w_point) {}
  template <typename T>
  bool operator()(const T* delta, T* residual) const {
    const T p[3] = {T(c_->p.x()), T(c_->p.y()), T(c_->p.z())};
    T q[3];
    ceres::AngleAxisRotatePoint(delta, p, q);
    const T e[3] = {q[0] + delta[3] - T(c_->m.x()), q[1] + delta[4] - T(c_->m.y()),
                    q[2] + delta[5] - T(c_->m.z())};
    residual[0] = T(c_->w) * (T(c_->n.x()) * e[0] + T(c_->n.y()) * e[1] + T(c_->n.z()) * e[2]);
    residual[1] = T(c_->w * wp_) * e[0];
    residual[2] = T(c_->w * wp_) * e[1];
    residual[3] = T(c_->w * wp_) * e[2];
    return true;
  }
  const Correspondence* c_;
  double wp_;
};

ceres::LossFunction* MakeLoss(PoseRefinerConfig::Loss loss, double scale) {
  switch (loss) {
    case PoseRefinerConfig::Loss::kTukey:
      return new ceres::TukeyLoss(scale);
    case PoseRefinerConfig::Loss::kHuber:
      return new ceres::HuberLoss(scale);
    case PoseRefinerConfig::Loss::kSquared:
      return nullptr;
  }
  return nullptr;
}

Eigen::Isometry3d FromDelta(const double* d) {
  const Eigen::Vector3d w(d[0], d[1], d[2]);
  const double angle = w.norm();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (angle > 0) X.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
  X.translation() = Eigen::Vector3d(d[3], d[4], d[5]);
  return X;
}

// Robust weight ρ'(s) of the loss at squared residual norm s (Ceres' definitions of Tukey and Huber).
double RobustWeight(PoseRefinerConfig::Loss loss, double scale, double s) {
  switch (loss) {
    case PoseRefinerConfig::Loss::kTukey: {
      const double a2 = scale * scale;
      if (s >= a2) return 0.0;
      const double u = 1.0 - s / a2;
      return u * u;
    }
    case PoseRefinerConfig::Loss::kHuber:
      return s <= scale * scale ? 1.0 : scale / std::sqrt(s);
    case PoseRefinerConfig::Loss::kSquared:
      return 1.0;
  }
  return 1.0;
}

// Iteratively reweighted Gauss–Newton on the fixed correspondences of one outer iteration: the same
// residual as PointToPlaneCost (plane term n·e and point term w_p·e, e = exp(δ) p − m), the increment
// δ = (ω, v) composed on the left; each step solves (Σ w JᵀJ) ξ = −Σ w Jᵀr with w = ρ'(|r|²) and
// J = ∂r/∂ξ at the current δ. Writes the total increment (angle-axis, translation) to delta[6].
void SolveGaussNewton(const std::vector<Correspondence>& corr, int n, PoseRefinerConfig::Loss loss,
                      double scale, double w_point, int steps, double* delta) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  const double wp2 = w_point * w_point;
  for (int step = 0; step < steps; ++step) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    int used = 0;
    for (int i = 0; i < n; ++i) {
      const Correspondence& c = corr[i];
      if (c.w == 0.0) continue;
      const Eigen::Vector3d q = D * c.p;
      const Eigen::Vector3d e = q - c.m;
      const double rn = c.n.dot(e);
      const double w = RobustWeight(loss, scale, rn * rn + wp2 * e.squaredNorm());
      if (w <= 0.0) continue;
      ++used;
      // Plane term: J = [(q × n)ᵀ, nᵀ].
      Eigen::Matrix<double, 6, 1> jp;
      jp << q.cross(c.n), c.n;
      H.noalias() += w * jp * jp.transpose();
      g.noalias() += w * rn * jp;
      // Point term: J = w_p [−[q]×, I], r = w_p e.
      if (wp2 > 0) {
        Eigen::Matrix3d qx;
        qx << 0, -q.z(), q.y(), q.z(), 0, -q.x(), -q.y(), q.x(), 0;
        H.topLeftCorner<3, 3>().noalias() += w * wp2 * (qx.transpose() * qx);
        H.topRightCorner<3, 3>().noalias() -= w * wp2 * qx.transpose();
        H.bottomRightCorner<3, 3>().diagonal().array() += w * wp2;
        g.head<3>().noalias() -= w * wp2 * qx.transpose() * e;
        g.tail<3>().noalias() += w * wp2 * e;
      }
    }
    if (used < 6) break;
    H.bottomLeftCorner<3, 3>() = H.topRightCorner<3, 3>().transpose();
    H.diagonal().array() += 1e-12 + 1e-9 * H.diagonal().array();  // tiny damping: rank-deficient views
    const Eigen::Matrix<double, 6, 1> xi = -H.ldlt().solve(g);
    if (!xi.allFinite()) break;
    Eigen::Isometry3d step_X = Eigen::Isometry3d::Identity();
    const double angle = xi.head<3>().norm();
    if (angle > 0) step_X.linear() = Eigen::AngleAxisd(angle, xi.head<3>() / angle).toRotationMatrix();
    step_X.translation() = xi.tail<3>();
    D = step_X * D;
    if (angle < 1e-9 && xi.tail<3>().norm() < 1e-10) break;
  }
  const Eigen::AngleAxisd aa(D.linear());
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  delta[0] = w.x(), delta[1] = w.y(), delta[2] = w.z();
  delta[3] = D.translation().x(), delta[4] = D.translation().y(), delta[5] = D.translation().z();
}

}  // namespace

struct PoseRefiner::Impl {
  // The model, immutable once set (shared by refiners through ShareModel).
  struct Model {
    std::vector<Eigen::Vector3d> points, normals;
    internal::NearestGrid grid;  // exact nearest model point by a voxel lookup (its k-d tree for k nearest)
  };
  std::shared_ptr<const Model> model;
  // The reusable problem: capacity residual blocks over one 6-vector increment.
  std::vector<Correspondence> corr;
  double delta[6] = {0, 0, 0, 0, 0, 0};
  std::unique_ptr<ceres::LossFunctionWrapper> loss;
  std::unique_ptr<ceres::Problem> problem;
  int capacity = 0;

  void BuildProblem(int n, PoseRefinerConfig::Loss loss_kind, double scale, double w_point) {
    corr.assign(n, Correspondence{});
    loss = std::make_unique<ceres::LossFunctionWrapper>(MakeLoss(loss_kind, scale), ceres::TAKE_OWNERSHIP);
    ceres::Problem::Options opts;
    opts.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    problem = std::make_unique<ceres::Problem>(opts);
    problem->AddParameterBlock(delta, 6);
    for (int i = 0; i < n; ++i) {
      problem->AddResidualBlock(
          new ceres::AutoDiffCostFunction<PointToPlaneCost, 4, 6>(new PointToPlaneCost(&corr[i], w_point)),
          loss.get(), delta);
    }
    capacity = n;
  }
};

PoseRefiner::PoseRefiner(PoseRefinerConfig config) : impl_(std::make_unique<Impl>()) { set_config(config); }
PoseRefiner::~PoseRefiner() = default;

void PoseRefiner::set_config(const PoseRefinerConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("PoseRefinerConfig: " + why);
  config_ = config;
  impl_->problem.reset();
  impl_->capacity = 0;
}

void PoseRefiner::SetModel(const std::vector<Eigen::Vector3d>& points,
                           const std::vector<Eigen::Vector3d>& normals) {
  if (points.empty()) throw std::invalid_argument("PoseRefiner::SetModel: no model points");
  if (points.size() != normals.size())
    throw std::invalid_argument("PoseRefiner::SetModel: " + std::to_string(points.size()) + " points but " +
                                std::to_string(normals.size()) + " normals");
  auto m = std::make_shared<Impl::Model>();
  m->points = points;
  m->normals = normals;
  m->grid.Build(&m->points);
  impl_->model = std::move(m);
}

void PoseRefiner::ShareModel(const PoseRefiner& other) {
  if (!other.impl_->model)
    throw std::invalid_argument("PoseRefiner::ShareModel: the other refiner has no model");
  impl_->model = other.impl_->model;
}

RefineResult PoseRefiner::Refine(const std::vector<Eigen::Vector3d>& scene,
                                 const Eigen::Isometry3d& X_SM_init,
                                 const std::vector<Eigen::Vector3d>& scene_normals) {
  if (!impl_->model) throw std::logic_error("PoseRefiner::Refine: SetModel was not called");
  RefineResult result;
  result.X_SM = X_SM_init;
  if (scene.empty()) return result;
  Impl& im = *impl_;
  const Impl::Model& model = *im.model;
  const int cap = config_.max_scene_points;
  const bool use_ceres = config_.solver == PoseRefinerConfig::Solver::kCeres;
  if (use_ceres && (!im.problem || im.capacity != cap))
    im.BuildProblem(cap, config_.loss, config_.initial_loss_scale, config_.point_to_point_weight);
  if (!use_ceres && static_cast<int>(im.corr.size()) != cap) im.corr.assign(cap, Correspondence{});

  // Deterministic subsample.
  const bool use_normals = scene_normals.size() == scene.size();
  std::vector<const Eigen::Vector3d*> pts, nrm;
  const std::size_t step = (scene.size() + cap - 1) / cap;
  for (std::size_t i = 0; i < scene.size() && static_cast<int>(pts.size()) < cap; i += step) {
    pts.push_back(&scene[i]);
    if (use_normals) nrm.push_back(&scene_normals[i]);
  }
  std::vector<int> knn;
  std::vector<double> abs_res;
  // Best admissible model point for scene point i mapped to p (model frame), or -1.
  auto match = [&](std::size_t i, const Eigen::Vector3d& p, const Eigen::Isometry3d& X_MS_now,
                   double max_d2) {
    const bool filter = config_.cull_back_faces || use_normals;
    // The nearest model point first (most often admissible; the same answer as the first of the k
    // nearest), the k nearest within the gate only when it is not.
    const int nearest = model.grid.Nearest(p, max_d2);
    if (!filter || nearest < 0) return nearest;
    const Eigen::Vector3d eye = X_MS_now.translation();  // sensor origin in M
    const Eigen::Vector3d n_scene =
        use_normals ? Eigen::Vector3d(X_MS_now.linear() * *nrm[i]) : Eigen::Vector3d();
    auto admissible = [&](int j) {
      const Eigen::Vector3d& nm = model.normals[j];
      if (config_.cull_back_faces && nm.dot(eye - model.points[j]) <= 0) return false;
      return !use_normals || nm.dot(n_scene) >= config_.normal_compatibility_cos;
    };
    if (admissible(nearest)) return nearest;
    model.grid.tree().KNearest(p, config_.candidates, &knn, max_d2);
    for (int j : knn)
      if (j != nearest && admissible(j)) return j;
    return -1;
  };

  ceres::Solver::Options opts;
  opts.linear_solver_type = ceres::DENSE_QR;
  opts.max_num_iterations = config_.solver_iterations;
  opts.logging_type = ceres::SILENT;
  opts.minimizer_progress_to_stdout = false;
  opts.num_threads = 1;
  ceres::Solver::Summary summary;

  Eigen::Isometry3d X_MS = X_SM_init.inverse();
  const int schedule = std::max(1, std::min(config_.schedule_iterations, config_.max_iterations - 1));
  for (int it = 0; it < config_.max_iterations; ++it) {
    const double a = std::min(1.0, static_cast<double>(it) / schedule);
    const double max_d =
        config_.initial_max_distance * std::pow(config_.final_max_distance / config_.initial_max_distance, a);
    const double scale =
        config_.initial_loss_scale * std::pow(config_.final_loss_scale / config_.initial_loss_scale, a);
    int active = 0;
    const double max_d2 = max_d * max_d;
    abs_res.clear();
    for (int i = 0; i < cap; ++i) {
      Correspondence& c = im.corr[i];
      c.w = 0.0;
      if (i >= static_cast<int>(pts.size())) continue;
      c.p = X_MS * *pts[i];
      const int j = match(i, c.p, X_MS, max_d2);
      if (j < 0) continue;
      c.m = model.points[j];
      c.n = model.normals[j];
      c.w = 1.0;
      const Eigen::Vector3d e = c.p - c.m;
      const double wp = config_.point_to_point_weight;
      abs_res.push_back(std::sqrt(std::pow(c.n.dot(e), 2) + wp * wp * e.squaredNorm()));
      ++active;
    }
    double loss_scale = scale;
    if (config_.loss != PoseRefinerConfig::Loss::kSquared && !abs_res.empty()) {
      std::nth_element(abs_res.begin(), abs_res.begin() + abs_res.size() / 2, abs_res.end());
      const double adaptive = 4.685 * 1.4826 * abs_res[abs_res.size() / 2];
      loss_scale = std::clamp(adaptive, config_.final_loss_scale, scale);
      if (use_ceres) im.loss->Reset(MakeLoss(config_.loss, loss_scale), ceres::TAKE_OWNERSHIP);
    }
    result.iterations = it + 1;
    if (active < 6) break;
    if (use_ceres) {
      std::fill(std::begin(im.delta), std::end(im.delta), 0.0);
      ceres::Solve(opts, im.problem.get(), &summary);
    } else {
      SolveGaussNewton(im.corr, static_cast<int>(pts.size()), config_.loss, loss_scale,
                       config_.point_to_point_weight, config_.solver_iterations, im.delta);
    }
    X_MS = FromDelta(im.delta) * X_MS;
    const double rot = Eigen::Vector3d(im.delta[0], im.delta[1], im.delta[2]).norm();
    const double trans = Eigen::Vector3d(im.delta[3], im.delta[4], im.delta[5]).norm();
    if (a >= 1.0 && rot < config_.convergence_rotation && trans < config_.convergence_translation) {
      result.converged = true;
      break;
    }
  }
  result.X_SM = X_MS.inverse();
  // Final statistics.
  int inliers = 0;
  double sum2 = 0.0;
  const double in2 = config_.inlier_distance * config_.inlier_distance;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d p = X_MS * *pts[i];
    const int j = match(i, p, X_MS, in2);
    if (j < 0) continue;
    ++inliers;
    const double r = model.normals[j].dot(p - model.points[j]);
    sum2 += r * r;
  }
  result.inlier_fraction = static_cast<double>(inliers) / static_cast<double>(pts.size());
  result.rmse = inliers > 0 ? std::sqrt(sum2 / inliers) : 0.0;
  return result;
}

}  // namespace hcm::perception
