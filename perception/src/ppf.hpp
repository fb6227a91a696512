// Point-pair-feature (Drost et al. 2010) model and voting, hcm's own implementation (internal).
//
// A model is trained once per workpiece type (points + normals sampled at `distance_step`); detection votes
// over (model reference point, rotation angle α) for scene reference points paired with every scene point
// within the model diameter, and returns pose hypotheses X_SM with their vote counts, clustered.
// Pairs whose normals are (anti)parallel and both perpendicular to the connecting line — points on one
// plane — carry little information and dominate flat parts; they vote with `coplanar_weight`.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "kd_tree.hpp"

namespace hcm::perception::internal {

struct PpfParams {
  double distance_step = 0.004;   // m (≈ 0.05 × diameter)
  int angle_bins = 15;            // over [0, π] for the three feature angles
  int alpha_bins = 30;            // over [0, 2π) for the in-plane rotation
  double coplanar_weight = 0.25;  // vote weight of coplanar pairs
  double coplanar_cos = 0.985;
  // Entries kept per feature bucket (weights rescaled); 0 = all. Capping speeds up flat parts but starves
  // the votes of their faces (measured: a box seen face-on was no longer found at 48), so it is off.
  int max_bucket = 300;  // |n1·n2| above this and both ⟂ d within asin(1 − this) → coplanar
};

struct PoseHypothesis {
  Eigen::Isometry3d X_SM = Eigen::Isometry3d::Identity();
  double votes = 0.0;
};

class PpfModel {
 public:
  void Train(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector3d>& normals,
             double diameter, const PpfParams& params);
  bool trained() const { return !points_.empty(); }
  double diameter() const { return diameter_; }
  const PpfParams& params() const { return params_; }

  // Scene points/normals (already subsampled at about distance_step); every `ref_stride`-th point is a
  // reference. Returns up to `max_hypotheses` clustered hypotheses, most votes first.
  std::vector<PoseHypothesis> Match(const std::vector<Eigen::Vector3d>& points,
                                    const std::vector<Eigen::Vector3d>& normals, int ref_stride,
                                    int max_hypotheses) const;
  // The same with reference points from one cloud (a segment) paired with the points of another (the
  // segment's neighbourhood, e.g. the whole foreground near it: parts whose visible faces split into
  // several segments still vote with all of them).
  std::vector<PoseHypothesis> Match(const std::vector<Eigen::Vector3d>& ref_points,
                                    const std::vector<Eigen::Vector3d>& ref_normals, int ref_stride,
                                    const std::vector<Eigen::Vector3d>& pair_points,
                                    const std::vector<Eigen::Vector3d>& pair_normals,
                                    int max_hypotheses) const;

 private:
  struct Entry {
    int i;        // model reference point
    float alpha;  // its α for this pair, in [0, 2π)
    float weight;
  };
  // A trained entry as the voting loop reads it.
  struct FlatEntry {
    int cell;         // i × alpha_bins: the model point's row of the accumulator
    float alpha_bin;  // α in units of alpha bins, in [0, alpha_bins)
    float weight;
  };
  std::uint32_t Key(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                    const Eigen::Vector3d& n2, bool* coplanar) const;
  int AngleBin(double c) const;
  PpfParams params_;
  double diameter_ = 0.0;
  std::vector<double> bin_cos_;  // cos(kπ / angle_bins), k = 1 .. angle_bins − 1: the angle bins' edges
  std::vector<Eigen::Vector3d> points_, normals_;
  std::vector<Eigen::Isometry3d> T_mg_;  // per model point: maps it to the origin with its normal on +x
  // The hash table flattened: entries of key k are flat_[offset_[k] .. offset_[k + 1]) (every key below
  // offset_.size() − 1; larger keys have none).
  std::vector<std::uint32_t> offset_;
  std::vector<FlatEntry> flat_;
};

// Rigid transform taking p to the origin and n onto +x.
Eigen::Isometry3d AlignToX(const Eigen::Vector3d& p, const Eigen::Vector3d& n);

}  // namespace hcm::perception::internal
