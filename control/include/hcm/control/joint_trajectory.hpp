// A planned joint trajectory as the planner outputs it: positions, velocities and accelerations sampled at a
// fixed time step, and its C² interpolation (quintic Hermite between samples).
#pragma once

#include <Eigen/Core>
#include <string>

namespace hcm::control {

// Samples of q(s), q'(s), q''(s) at s_i = i * dt, i = 0 .. size()-1 (s is the trajectory's own time, which
// the follower runs through as its virtual time τ). Column i of each matrix is sample i; rows are joints.
// Units: rad (or m for prismatic joints), rad/s, rad/s², dt in s.
struct JointTrajectory {
  double dt = 1e-3;
  Eigen::MatrixXd positions;      // dof x N
  Eigen::MatrixXd velocities;     // dof x N, dq/ds
  Eigen::MatrixXd accelerations;  // dof x N, d²q/ds²

  int dof() const { return static_cast<int>(positions.rows()); }
  int size() const { return static_cast<int>(positions.cols()); }
  double duration() const { return size() > 1 ? dt * (size() - 1) : 0.0; }

  // Checks the shape (>= 2 samples, equal dimensions, dof >= 1), dt > 0, finite values, and that the
  // trajectory ends at rest (|q'| <= 1e-6, |q''| <= 1e-3 at the last sample), which the follower needs to
  // hold the end point without a jump. `expected_dof` < 0 skips the dof check. Writes the first problem to
  // *why.
  bool IsValid(std::string* why, int expected_dof = -1) const;
};

// Evaluates the quintic Hermite interpolant of a JointTrajectory: on each interval [s_i, s_i+1] the unique
// quintic matching q, q', q'' at both ends, so q is C² across samples and exact at the samples. s outside
// [0, duration] is clamped. Outputs are written into caller-owned vectors of size dof (no allocation once
// they have that size).
class TrajectorySampler {
 public:
  TrajectorySampler() = default;
  // Keeps a reference to `trajectory`; it must outlive the sampler (and stay unchanged).
  explicit TrajectorySampler(const JointTrajectory* trajectory) : traj_(trajectory) {}

  void Sample(double s, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
              Eigen::Ref<Eigen::VectorXd> ddq) const;
  // Third derivative d³q/ds³ as well (for torque-rate estimates and tests).
  void Sample(double s, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> dq,
              Eigen::Ref<Eigen::VectorXd> ddq, Eigen::Ref<Eigen::VectorXd> dddq) const;

  const JointTrajectory* trajectory() const { return traj_; }

 private:
  const JointTrajectory* traj_ = nullptr;
};

}  // namespace hcm::control
