// Inverse kinematics of the TCP: poses X_base_tcp in the base frame, joint vectors of model.dof().
//  * NumericIk: damped least squares (Levenberg–Marquardt with damping λ = error_damping·|e|² + λ₀, after
//  Sugihara 2011)
//    with joint limits (clamping), several seeds; for any chain. Residual e = PoseError (kinematics.hpp).
//  * UrAnalyticIk: closed form for UR-type 6R arms (all 8 branches), from standard DH parameters in the
//    limits YAML ("analytic_ik: {type: ur6r, d1, a2, a3, d4, d5, d6}"); the model's base link must be DH
//    frame 0 and the tip rigidly attached to DH frame 6 (checked at construction).
//  * ScaraAnalyticIk: closed form for a 4-axis SCARA (two elbow branches) ("analytic_ik: {type: scara,
//    a1, a2}"); the pose's tool axis must match the arm's (a vertical tool), else kUnreachable.
//  * ChooseSolution: the solution within limits closest to a reference (using 2π-shifted copies of joints
//    whose range allows it).
// The solvers keep a reference to the model: it must outlive them. NumericIk is not thread-safe (it owns a
// RobotData and a random generator); the analytic solvers are const and may be shared.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::robot {

enum class IkStatus {
  kSuccess,        // at least one solution within limits and tolerances
  kNoConvergence,  // numeric: no seed converged within the iteration budget
  kUnreachable,    // analytic: the pose is outside the workspace (or only reachable outside limits)
  kInvalidInput,   // e.g. a seed of the wrong size or a non-finite pose
};

const char* ToString(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::kNoConvergence;
  std::string message;                     // why, when not kSuccess
  std::vector<Eigen::VectorXd> solutions;  // distinct solutions within limits (first = best / first found)
  int iterations = 0;                      // numeric: total iterations over all seeds
  double position_error = 0.0;             // of solutions[0], m
  double orientation_error = 0.0;          // of solutions[0], rad
  bool ok() const { return status == IkStatus::kSuccess; }
};

struct NumericIkOptions {
  int max_iterations = 100;             // per seed (a seed also ends when 10 iterations gain < 10 %)
  int max_seeds = 100;                  // the given seed first, then uniform random seeds within limits
  int max_solutions = 1;                // stop after this many distinct solutions
  double position_tolerance = 1e-9;     // m
  double orientation_tolerance = 1e-9;  // rad
  double damping = 1e-9;                // λ₀
  double error_damping = 0.1;           // λ = error_damping·|e|² + λ₀
  double max_step = 0.5;                // largest joint step per iteration (rad or m)
  double distinct_tolerance = 1e-3;     // solutions closer than this (max-abs, rad or m) count as one
  unsigned random_seed = 1;
  bool IsValid(std::string* why) const;
};

class NumericIk {
 public:
  // Throws std::invalid_argument if options are invalid (message says which).
  explicit NumericIk(const RobotModel& model, NumericIkOptions options = {});
  IkResult Solve(const Eigen::Isometry3d& X_base_tcp_target, const Eigen::VectorXd& q_seed);
  const NumericIkOptions& options() const { return options_; }

 private:
  bool Descend(const Eigen::Isometry3d& target, Eigen::VectorXd& q, int& iterations, double& ep, double& er);
  const RobotModel& model_;
  NumericIkOptions options_;
  RobotData data_;
  std::mt19937 rng_;
  Eigen::VectorXd lower_, upper_, q_, dq_;
};

class UrAnalyticIk {
 public:
  // Throws std::invalid_argument if the model has no ur6r parameters or its kinematics differ from them.
  explicit UrAnalyticIk(const RobotModel& model);
  // All 8 branches (some may be missing at singular or unreachable poses), angles wrapped to (−π, π], not
  // filtered by limits. Returns the count written to out (at most 8). Allocation-free.
  int SolveAllBranches(const Eigen::Isometry3d& X_base_tcp_target, Eigen::Matrix<double, 6, 8>& out) const;
  // Branches within the model's limits.
  IkResult Solve(const Eigen::Isometry3d& X_base_tcp_target) const;

 private:
  const RobotModel& model_;
  double d1_, a2_, a3_, d4_, d5_, d6_;
  Eigen::Isometry3d X_tcp_flange_;  // DH frame 6 in the TCP frame
};

class ScaraAnalyticIk {
 public:
  explicit ScaraAnalyticIk(const RobotModel& model);
  IkResult Solve(const Eigen::Isometry3d& X_base_tcp_target) const;

 private:
  const RobotModel& model_;
  double a1_, a2_;
  double prismatic_sign_;        // +1 if q3 raises the TCP, −1 if it lowers it
  Eigen::Isometry3d K_inverse_;  // inverse of the constant tool part (see ik.cpp)
};

// The solution within limits closest (Euclidean, joint space) to reference, with each joint shifted by
// multiples of 2π where its range allows; nullopt if none is within limits.
std::optional<Eigen::VectorXd> ChooseSolution(const RobotModel& model,
                                              const std::vector<Eigen::VectorXd>& solutions,
                                              const Eigen::VectorXd& reference);

}  // namespace hcm::robot
