// PoseRefiner: robust point-to-plane registration of a scene segment onto a model, on SE(3), with Ceres.
//
// Model: points with unit outward normals in the model frame M (metres). Scene: points in a frame S. The
// refiner finds X_SM (pose of the model in S) minimising Σ ρ((n_j · e_ij)² + w²|e_ij|²), e_ij = X_MS s_i −
// m_j, where m_j is the model point nearest to X_MS s_i (a k-d tree over the model, built once by SetModel)
// and ρ a robust loss (Tukey by default) whose scale shrinks over the iterations. Correspondences run scene →
// model, so a partial view of the part (one side only) registers correctly.
//
// One Ceres problem is built per refiner (sized to `max_scene_points`) and reused across iterations and
// calls: each residual block reads its correspondence from a buffer that is rewritten per iteration, and the
// pose is a 6-vector increment (angle-axis ω, translation v) composed onto the estimate after each solve.
// Scene clouds larger than max_scene_points are subsampled deterministically (every k-th point).
//
// Not thread-safe (one refiner per thread).
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

namespace hcm::perception {

struct PoseRefinerConfig {
  enum class Loss { kTukey, kHuber, kSquared };
  // How the fixed-correspondence problem of one outer iteration is solved: Ceres Levenberg–Marquardt on the
  // reusable problem (autodiff), or hcm's own iteratively reweighted Gauss–Newton on the 6 × 6 normal
  // equations with analytic Jacobians (the same residuals and robust weights ρ'(s) of the same loss; no
  // Ceres call, about an order of magnitude less CPU per step). Both minimise the same cost; the refiner
  // test checks that they agree.
  enum class Solver { kCeres, kGaussNewton };
  Loss loss = Loss::kTukey;
  Solver solver = Solver::kCeres;
  int max_iterations = 30;              // outer iterations (re-matching correspondences)
  int solver_iterations = 4;            // LM (Ceres) or IRLS Gauss–Newton steps per outer iteration
  int schedule_iterations = 15;         // the distance gate and loss scale shrink over this many iterations
  double initial_max_distance = 0.025;  // m: correspondences farther than this are ignored at first ...
  double final_max_distance = 0.004;    // ... shrinking geometrically to this
  double initial_loss_scale =
      0.012;  // m: robust loss scale (Tukey c / Huber δ) upper bound, shrinking to ...
  double final_loss_scale =
      0.0015;  // ... this lower bound; in between it adapts to 4.7·1.48·MAD of residuals
  // A model point can match only if, under the current estimate, it faces the scene frame's origin (the
  // sensor): a one-sided view cannot see back faces. Switch off for clouds not seen from S's origin.
  bool cull_back_faces = true;
  // With scene normals: a match needs cos(angle between model and scene normal) ≥ this.
  double normal_compatibility_cos = 0.5;
  // Weight of a point-to-point term added to each point-to-plane residual: it pins the tangential sliding
  // that point-to-plane leaves free on views of one flat face (0 = pure point-to-plane).
  double point_to_point_weight = 0.05;
  int candidates = 6;              // nearest model points examined per scene point for the two tests above
  double inlier_distance = 0.002;  // m: for the reported inlier fraction and RMSE
  double convergence_rotation = 1e-6;     // rad: stop when an iteration moves less than this ...
  double convergence_translation = 1e-7;  // m: ... and this
  int max_scene_points = 800;
  bool IsValid(std::string* why = nullptr) const;
};

struct RefineResult {
  Eigen::Isometry3d X_SM = Eigen::Isometry3d::Identity();
  int iterations = 0;
  double inlier_fraction = 0.0;  // of the (subsampled) scene points within inlier_distance of the model
  double rmse = 0.0;             // m, point-to-plane, over those inliers
  bool converged = false;
};

class PoseRefiner {
 public:
  // Throws std::invalid_argument if the config is invalid.
  explicit PoseRefiner(PoseRefinerConfig config = {});
  ~PoseRefiner();
  PoseRefiner(const PoseRefiner&) = delete;
  PoseRefiner& operator=(const PoseRefiner&) = delete;

  const PoseRefinerConfig& config() const { return config_; }
  void set_config(const PoseRefinerConfig& config);  // throws std::invalid_argument if invalid

  // Model points and unit normals (model frame, metres), copied. Throws std::invalid_argument if empty or
  // sizes differ.
  void SetModel(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals);
  // Uses the model of `other` (shared, not copied: the model and its lookup structures are immutable once
  // set, so refiners on several threads may share one). Throws std::invalid_argument if `other` has none.
  void ShareModel(const PoseRefiner& other);

  // Refines X_SM from `X_SM_init` using `scene` points (frame S). Throws std::logic_error without a model.
  // An empty scene returns the initial pose with zero inliers.
  // `scene_normals` may be empty (no normal test) or hold one unit normal per scene point.
  RefineResult Refine(const std::vector<Eigen::Vector3d>& scene, const Eigen::Isometry3d& X_SM_init,
                      const std::vector<Eigen::Vector3d>& scene_normals = {});

 private:
  struct Impl;
  PoseRefinerConfig config_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::perception
