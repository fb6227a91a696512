// Joint trajectories and jerk-limited time parameterisation.
//
// Units: rad (m for prismatic joints), s. A trajectory q(t) is defined on [0, duration()]; Evaluate outside
// that range clamps t. Limits are per joint and symmetric (|qd| <= velocity, |qdd| <= acceleration,
// |qddd| <= jerk), all > 0 and finite.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "hcm/robot/model.hpp"

namespace hcm::planning {

struct KinematicLimits {
  Eigen::VectorXd velocity;      // rad/s
  Eigen::VectorXd acceleration;  // rad/s²
  Eigen::VectorXd jerk;          // rad/s³
  // All three have `dof` entries, each > 0 and finite; *why names the joint and the limit otherwise.
  bool IsValid(int dof, std::string* why) const;
};

// The model's limits where finite; `fallback_*` (one value per joint) where the model has none (URDFs carry
// no acceleration or jerk limits). Throws std::invalid_argument when a needed fallback is missing.
KinematicLimits LimitsFromModel(const robot::RobotModel& model, const Eigen::VectorXd& fallback_acceleration,
                                const Eigen::VectorXd& fallback_jerk);

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  virtual int dof() const = 0;
  virtual double duration() const = 0;
  // Any output pointer may be null. Each non-null output must have dof() entries.
  virtual void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                        Eigen::VectorXd* qddd) const = 0;
};

// Scalar rest-to-rest jerk-limited ("double S", 7-phase) minimum-time profile over a distance d >= 0 with
// peak velocity v, acceleration a and jerk j (> 0). Time-optimal among rest-to-rest profiles with those
// bounds (zero velocity and acceleration at both ends).
class RestToRestProfile {
 public:
  RestToRestProfile() = default;
  RestToRestProfile(double distance, double v, double a, double j);
  double duration() const { return t_end_[6]; }
  double distance() const { return distance_; }
  // s(t), s'(t), s''(t), s'''(t) for t clamped to [0, duration()].
  void Evaluate(double t, double* s, double* sd, double* sdd, double* sddd) const;

 private:
  double distance_ = 0.0;
  double jerk_[7] = {0, 0, 0, 0, 0, 0, 0};
  double t_end_[7] = {0, 0, 0, 0, 0, 0, 0};
  // State at the start of each phase: s, sd, sdd.
  double s0_[7] = {0, 0, 0, 0, 0, 0, 0};
  double v0_[7] = {0, 0, 0, 0, 0, 0, 0};
  double a0_[7] = {0, 0, 0, 0, 0, 0, 0};
};

// Minimum time of a rest-to-rest motion of one joint over |d| (the RestToRestProfile duration).
double MinimumRestToRestTime(double distance, double v, double a, double j);

// Lower bound on the duration of any rest-to-rest motion from `start` to `goal` within the limits: the
// maximum over joints of MinimumRestToRestTime(|goal_i - start_i|, limits_i).
double JerkLimitedLowerBound(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                             const KinematicLimits& limits);

// A piecewise-linear joint path executed segment by segment, stopping at every waypoint: each segment is a
// straight line in joint space timed by a RestToRestProfile whose limits are the tightest joint's (so every
// joint stays within its limits). This is the baseline parameterisation of a sampling planner's polyline.
class PolylineTrajectory : public Trajectory {
 public:
  // Throws std::invalid_argument for fewer than one waypoint, mismatched sizes or invalid limits.
  PolylineTrajectory(std::vector<Eigen::VectorXd> waypoints, const KinematicLimits& limits);
  int dof() const override { return dof_; }
  double duration() const override { return segment_start_.back(); }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;
  const std::vector<Eigen::VectorXd>& waypoints() const { return waypoints_; }

 private:
  int dof_ = 0;
  std::vector<Eigen::VectorXd> waypoints_;
  std::vector<RestToRestProfile> profiles_;  // profile i on s in [0, 1] from waypoint i to i + 1
  std::vector<double> segment_start_;        // size = segments + 1
};

// Trajectories played one after the other (each must start where the previous one ends; at rest there, as
// rest-to-rest pieces are). Throws std::invalid_argument for none, a null one, mismatched dof, or a piece
// that does not start within 1e-6 rad of the previous one's end.
class SequenceTrajectory : public Trajectory {
 public:
  explicit SequenceTrajectory(std::vector<std::shared_ptr<const Trajectory>> pieces);
  int dof() const override { return pieces_.front()->dof(); }
  double duration() const override { return start_.back(); }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;

 private:
  std::vector<std::shared_ptr<const Trajectory>> pieces_;
  std::vector<double> start_;  // size = pieces + 1
};

// Two motions overlapped in time (motion superposition, as a controller's approximate positioning blends
// one motion into the next): `first` ends at rest at p and `second` starts at rest at p; `second` starts
// `offset` s after `first` did (0 <= offset <= first's duration) and the displacements add:
//   q(t) = first(min(t, T1)) + second(t - offset) - p   for t >= offset,   first(t) before,
// with first's derivatives taken as zero after T1 and second's before offset. duration() = offset + T2. q,
// qd and qdd are continuous when both pieces are C² and rest with zero acceleration where they meet p (the
// jerk may jump at t = offset and t = T1). In the overlap the velocities, accelerations and jerks add, so the
// caller checks the limits (ValidateTrajectory); offset = T1 is the two in sequence. Throws
// std::invalid_argument for a null piece, mismatched dof, offset outside [0, T1], or a second piece that does
// not start within 1e-6 rad of where the first ends.
class OverlapTrajectory : public Trajectory {
 public:
  OverlapTrajectory(std::shared_ptr<const Trajectory> first, std::shared_ptr<const Trajectory> second,
                    double offset);
  int dof() const override { return first_->dof(); }
  double duration() const override { return offset_ + second_->duration(); }
  void Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                Eigen::VectorXd* qddd) const override;
  double offset() const { return offset_; }

 private:
  std::shared_ptr<const Trajectory> first_, second_;
  double offset_;
  Eigen::VectorXd join_;  // p: where first ends and second starts
};

// Path length in joint space (sum of Euclidean segment lengths), rad.
double PathLength(const std::vector<Eigen::VectorXd>& waypoints);

}  // namespace hcm::planning
