// Pose-error and scoring metrics for offline evaluation (the BOP challenge definitions plus hcm's grasp and
// discharge scores).
//
// Units: metres and radians unless a name says otherwise (…_mm, …_deg, …_px). Poses X_CM are the model
// frame M in the camera frame C (BOP's cam_R_m2c / cam_t_m2c, converted to metres).
//
// Symmetries (BOP models_info.json semantics): a model has a finite group D of discrete symmetries (identity
// included) and at most one continuous rotational symmetry (axis a through point o). The symmetric
// equivalents of a pose X are X·C(φ)·D_k for all φ and k, C(φ) the rotation by φ about the axis. Errors are
// minimised over that set: over D exactly, over φ by a 72-step scan refined by golden-section search around
// the best step (exact to ~1e-9 rad on the error's V-shaped minimum).
//
// Definitions (Hodaň et al., "BOP Challenge 2020 on 6D object localization", ECCV-W 2020):
//   MSSD = min_S max_v |X_est S v − X_gt v|                  (v: model vertices; exact: a maximum of a
//                                                              convex function over the hull is at a vertex)
//   MSPD = min_S max_v |π(X_est S v) − π(X_gt v)|            (pixels; π the pinhole projection)
//   ADD-S = mean_v min_w |X_est v − X_gt w|                   (v, w: surface samples)
//   AR_MSSD = mean over θ ∈ {0.05, 0.10, …, 0.50}·diameter of the recall at MSSD < θ;
//   AR_MSPD = mean over θ ∈ {5, 10, …, 50}·(width/640) px of the recall at MSPD < θ;
//   AR_VSD = mean over τ ∈ {0.05, …, 0.50}·diameter and θ ∈ {0.05, …, 0.50} of the recall at VSD_τ < θ
//   (δ = 15 mm).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "hcm/geometry/camera_intrinsics.hpp"

namespace hcm::eval {

struct ContinuousAxis {
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();   // unit, model frame
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // a point on the axis, m
};

// A model as the metrics see it: vertices (for MSSD/MSPD), surface samples (for ADD-S), diameter and
// symmetries.
struct MetricModel {
  std::vector<Eigen::Vector3d> vertices;  // m, model frame
  std::vector<Eigen::Vector3d> samples;   // m, area-uniform surface samples (ADD-S); vertices when empty
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  // mean of `vertices` (for early-outs)
  double diameter = 0.0;                               // m
  std::vector<Eigen::Isometry3d> discrete;             // closed group, identity first
  std::optional<ContinuousAxis> continuous;

  // Builds the closed group from any generating set (identity added; products deduplicated at 1e-6).
  // Throws std::invalid_argument when the closure exceeds 1024 elements (not a finite symmetry group).
  static std::vector<Eigen::Isometry3d> CloseGroup(const std::vector<Eigen::Isometry3d>& generators);
  // Every symmetry with the continuous one discretised into `steps` rotations: |D|·steps transforms.
  std::vector<Eigen::Isometry3d> Enumerate(int continuous_steps = 36) const;
};

// Rotation by `angle` about `axis` through `offset` (model frame).
Eigen::Isometry3d AxisRotation(const ContinuousAxis& axis, double angle);

struct PoseErrors {
  double mssd = 0.0;          // m
  double mspd_px = 0.0;       // px (only when intrinsics were given; else 0)
  double adds = 0.0;          // m
  double rotation_deg = 0.0;  // rotation error under the MSSD-best symmetry
  double translation = 0.0;   // m, |t_est·S − t_gt| under the MSSD-best symmetry
};

// MSSD with an early-out: returns a value ≥ `cap` (not necessarily the exact error) as soon as the error is
// known to be at least `cap`. cap = +inf gives the exact error.
double Mssd(const MetricModel& model, const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt,
            double cap = std::numeric_limits<double>::infinity());
double Mspd(const MetricModel& model, const geometry::CameraIntrinsics& K, const Eigen::Isometry3d& X_est,
            const Eigen::Isometry3d& X_gt, double cap = std::numeric_limits<double>::infinity());
// ADD-S (symmetric, no symmetry list needed): brute-force nearest neighbours over `samples`.
double AddS(const MetricModel& model, const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt);
// All of the above; the symmetry that minimises MSSD gives the rotation and translation errors.
PoseErrors ComputeErrors(const MetricModel& model, const geometry::CameraIntrinsics* K,
                         const Eigen::Isometry3d& X_est, const Eigen::Isometry3d& X_gt);

// Visible Surface Discrepancy (BOP 2019 variant) for several misalignment tolerances τ at once.
// d_test: the test depth image; d_est / d_gt: the object rendered alone at the estimated / true pose (0 =
// no surface), all metres, row-major, same size. Visibility: V_gt = d_gt > 0 and (d_test = 0 or
// d_gt − d_test ≤ δ); V_est likewise with d_est, united with V_gt ∩ (d_est > 0). Over U = V_gt ∪ V_est a
// pixel costs 0 when it is in both and |d_est − d_gt| < τ, else 1; e_τ = mean cost over U (1 when U is
// empty). `roi` = [u0, v0, u1, v1) limits the pixels looked at (where d_est or d_gt can be nonzero).
std::vector<double> Vsd(const std::vector<float>& d_test, const std::vector<float>& d_est,
                        const std::vector<float>& d_gt, int width, const std::array<int, 4>& roi,
                        double delta, const std::vector<double>& taus);

// Angle between two rotations, degrees, in [0, 180].
double RotationAngleDeg(const Eigen::Matrix3d& R_a, const Eigen::Matrix3d& R_b);

// ---- Ranking and detection statistics ----

// One scored detection after matching: `true_positive` or not, with its score.
struct ScoredHit {
  double score = 0.0;
  bool true_positive = false;
};
// Average precision (all-point interpolated, PASCAL VOC 2010+ / COCO style: the area under the precision
// envelope) of hits against `num_ground_truth` instances. 0 when num_ground_truth is 0.
double AveragePrecision(std::vector<ScoredHit> hits, int num_ground_truth);

// Greedy matching of one image's estimates to its ground truths (BOP procedure): estimates in decreasing
// score order each take the still-unmatched ground truth with the lowest error below `threshold`.
// errors[e][g] = error of estimate e against ground truth g (+inf when not comparable). Returns for every
// estimate the matched ground-truth index or -1.
std::vector<int> GreedyMatch(const std::vector<double>& scores,
                             const std::vector<std::vector<double>>& errors, double threshold);

// Spearman rank correlation (ties get their average rank). nullopt when fewer than 2 values or a constant
// sequence (the correlation is undefined).
std::optional<double> Spearman(const std::vector<double>& x, const std::vector<double>& y);

// Expected calibration error: `bins` equal-width confidence bins on [0, 1],
// ECE = Σ_b (n_b/N)·|mean correct_b − mean confidence_b|. 0 for no samples.
double ExpectedCalibrationError(const std::vector<double>& confidence, const std::vector<bool>& correct,
                                int bins = 10);

// Linear-interpolated percentile (q in [0, 100]) of `values`; 0 for an empty list.
double Percentile(std::vector<double> values, double q);

}  // namespace hcm::eval
