#include "hcm/control/trajectory_follower.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <deque>
#include <sstream>
#include <stdexcept>

namespace hcm::control {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

// out[i] = min (or max) of v over the samples [i, i + window] (clamped to the end).
Eigen::VectorXd WindowExtreme(const Eigen::VectorXd& v, int window, bool take_min) {
  const int n = static_cast<int>(v.size());
  Eigen::VectorXd out(n);
  std::deque<int> idx;  // candidate indices, values monotone from front to back
  auto better = [&](double a, double b) { return take_min ? a <= b : a >= b; };
  for (int i = n - 1; i >= 0; --i) {
    while (!idx.empty() && better(v[i], v[idx.back()])) idx.pop_back();
    idx.push_back(i);
    while (idx.front() > i + window) idx.pop_front();
    out[i] = v[idx.front()];
  }
  return out;
}

}  // namespace

bool FollowerConfig::IsValid(std::string* why) const {
  if (!override_map.IsValid(why)) return false;
  std::string inner;
  if (!shaper.IsValid(&inner)) return Fail(why, "follower.shaper: " + inner);
  if (!stop_shaper.IsValid(&inner)) return Fail(why, "follower.stop_shaper: " + inner);
  if (!(tcp_cap_margin > 0.0 && tcp_cap_margin <= 1.0)) {
    return Fail(why, "follower.tcp_cap_margin must be in (0, 1], got " + std::to_string(tcp_cap_margin));
  }
  if (!(start_position_tolerance > 0.0)) {
    return Fail(why, "follower.start_position_tolerance must be > 0 rad, got " +
                         std::to_string(start_position_tolerance));
  }
  if (!(start_velocity_tolerance > 0.0)) {
    return Fail(why, "follower.start_velocity_tolerance must be > 0 rad/s, got " +
                         std::to_string(start_velocity_tolerance));
  }
  return true;
}

bool PathSpeedProfile::IsValid(int samples, std::string* why) const {
  if (k_max.size() != 0) {
    if (k_max.size() != samples) {
      return Fail(why, "path profile k_max has " + std::to_string(k_max.size()) +
                           " entries, the trajectory " + std::to_string(samples) + " samples");
    }
    if (!(k_max.array() >= 0.0).all() || k_max.hasNaN()) {
      return Fail(why, "path profile k_max must be >= 0 everywhere");
    }
  }
  if (tcp_speed_per_k.size() != 0) {
    if (tcp_speed_per_k.size() != samples) {
      return Fail(why, "path profile tcp_speed_per_k has " + std::to_string(tcp_speed_per_k.size()) +
                           " entries, the trajectory " + std::to_string(samples) + " samples");
    }
    if (!tcp_speed_per_k.allFinite() || !(tcp_speed_per_k.array() >= 0.0).all()) {
      return Fail(why, "path profile tcp_speed_per_k must be finite and >= 0 m/s everywhere");
    }
  }
  return true;
}

TrajectoryFollower::TrajectoryFollower(const FollowerConfig& config, int dof) : config_(config), dof_(dof) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("TrajectoryFollower: invalid config: " + why);
  if (dof < 1)
    throw std::invalid_argument("TrajectoryFollower: dof must be >= 1, got " + std::to_string(dof));
  ref_.q = Eigen::VectorXd::Zero(dof);
  ref_.qd = Eigen::VectorXd::Zero(dof);
  ref_.qdd = Eigen::VectorXd::Zero(dof);
  ref_.dq_ds = Eigen::VectorXd::Zero(dof);
  ddq_ds2_ = Eigen::VectorXd::Zero(dof);
}

void TrajectoryFollower::Hold(const Eigen::VectorXd& q) {
  if (q.size() != dof_) {
    throw std::invalid_argument("TrajectoryFollower::Hold: q has " + std::to_string(q.size()) +
                                " entries, expected " + std::to_string(dof_));
  }
  has_trajectory_ = false;
  has_reference_ = true;
  shaper_.Reset(0.0);
  ref_.q = q;
  ref_.qd.setZero();
  ref_.qdd.setZero();
  ref_.dq_ds.setZero();
  ref_.tau = 0.0;
  ref_.k = ref_.kdot = ref_.kddot = ref_.k_target = 0.0;
  ref_.finished = true;
}

void TrajectoryFollower::SetTrajectory(JointTrajectory trajectory, PathSpeedProfile profile) {
  std::string why;
  if (!trajectory.IsValid(&why, dof_))
    throw std::invalid_argument("TrajectoryFollower::SetTrajectory: " + why);
  if (!profile.IsValid(trajectory.size(), &why)) {
    throw std::invalid_argument("TrajectoryFollower::SetTrajectory: " + why);
  }
  const bool moving = ref_.qd.cwiseAbs().maxCoeff() > 0.0 || ref_.qdd.cwiseAbs().maxCoeff() > 0.0;
  if (has_reference_) {
    const double dq = (trajectory.positions.col(0) - ref_.q).cwiseAbs().maxCoeff();
    if (dq > config_.start_position_tolerance) {
      std::ostringstream os;
      os << "TrajectoryFollower::SetTrajectory: the trajectory starts " << dq
         << " rad (max over joints) away from the current reference, more than start_position_tolerance "
         << config_.start_position_tolerance << " rad; plan from the current reference position";
      throw std::invalid_argument(os.str());
    }
    if (moving) {
      const double dv = (trajectory.velocities.col(0) * shaper_.k() - ref_.qd).cwiseAbs().maxCoeff();
      if (dv > config_.start_velocity_tolerance) {
        std::ostringstream os;
        os << "TrajectoryFollower::SetTrajectory: the reference is moving and the trajectory's start "
              "velocity "
              "times the override differs from it by "
           << dv << " rad/s (> start_velocity_tolerance " << config_.start_velocity_tolerance
           << "); plan a continuation of the current motion or stop first";
        throw std::invalid_argument(os.str());
      }
    }
  }
  // From rest, a trajectory that starts with an acceleration ramps in from k = 0 so q̈_d stays continuous.
  if (!moving && trajectory.accelerations.col(0).cwiseAbs().maxCoeff() > 1e-3) shaper_.Reset(0.0);

  traj_ = std::move(trajectory);
  sampler_ = TrajectorySampler(&traj_);
  const int n = traj_.size();
  const int window = static_cast<int>(std::ceil(WorstCaseStopTime() / traj_.dt)) + 1;
  kmax_ahead_ = profile.k_max.size() ? WindowExtreme(profile.k_max, window, true) : Eigen::VectorXd();
  tcp_ahead_ = profile.tcp_speed_per_k.size() ? WindowExtreme(profile.tcp_speed_per_k, window, false)
                                              : Eigen::VectorXd();

  cum_joint_.resize(n);
  cum_joint_abs_.resize(dof_, n);
  cum_joint_[0] = 0.0;
  cum_joint_abs_.col(0).setZero();
  for (int i = 1; i < n; ++i) {
    const Eigen::VectorXd d = traj_.positions.col(i) - traj_.positions.col(i - 1);
    cum_joint_[i] = cum_joint_[i - 1] + d.norm();
    cum_joint_abs_.col(i) = cum_joint_abs_.col(i - 1) + d.cwiseAbs();
  }
  if (profile.tcp_speed_per_k.size()) {
    cum_tcp_.resize(n);
    cum_tcp_[0] = 0.0;
    for (int i = 1; i < n; ++i) {
      cum_tcp_[i] =
          cum_tcp_[i - 1] + 0.5 * (profile.tcp_speed_per_k[i - 1] + profile.tcp_speed_per_k[i]) * traj_.dt;
    }
  } else {
    cum_tcp_.resize(0);
  }

  has_trajectory_ = true;
  has_reference_ = true;
  ref_.tau = 0.0;
  ref_.finished = false;
  sampler_.Sample(0.0, ref_.q, ref_.dq_ds, ddq_ds2_);
  ref_.k = shaper_.k();
  ref_.kdot = shaper_.kdot();
  ref_.kddot = shaper_.kddot();
  ref_.qd = ref_.dq_ds * ref_.k;
  ref_.qdd = ddq_ds2_ * (ref_.k * ref_.k) + ref_.dq_ds * ref_.kdot;
}

int TrajectoryFollower::SampleIndex(double tau) const {
  const int i = static_cast<int>(std::floor(tau / traj_.dt));
  return std::clamp(i, 0, traj_.size() - 1);
}

double TrajectoryFollower::Interp(const Eigen::VectorXd& cumulative, double tau) const {
  const double x = std::clamp(tau, 0.0, traj_.duration()) / traj_.dt;
  const int i = std::clamp(static_cast<int>(std::floor(x)), 0, traj_.size() - 2);
  const double f = x - i;
  return cumulative[i] * (1.0 - f) + cumulative[i + 1] * f;
}

double TrajectoryFollower::TargetOverride(AreaCategory category) const {
  const CategoryLimit& lim = config_.override_map[category];
  double k = lim.k;
  if (has_trajectory_) {
    const int i = SampleIndex(ref_.tau);
    if (kmax_ahead_.size()) k = std::min(k, kmax_ahead_[i]);
    if (std::isfinite(lim.tcp_speed_cap) && tcp_ahead_.size() && tcp_ahead_[i] > 0.0) {
      k = std::min(k, config_.tcp_cap_margin * lim.tcp_speed_cap / tcp_ahead_[i]);
    }
  }
  return std::max(0.0, k);
}

void TrajectoryFollower::SetMaxOverride(double k_max) {
  if (!(k_max > 0.0 && k_max <= 1.0))
    throw std::invalid_argument("TrajectoryFollower::SetMaxOverride: k_max must be in (0, 1], got " +
                                std::to_string(k_max));
  max_override_ = k_max;
}

const JointReference& TrajectoryFollower::Step(AreaCategory category, double dt, double extra_k_limit) {
  assert(dt > 0.0);
  const double target =
      (stop_commanded_ || !has_trajectory_)
          ? 0.0
          : std::max(0.0, std::min({TargetOverride(category), extra_k_limit, max_override_}));
  const ShaperLimits& limits = stop_commanded_ ? config_.stop_shaper : config_.shaper;
  const OverrideShaper::StepResult step = shaper_.Step(target, dt, limits);
  ref_.k = shaper_.k();
  ref_.kdot = shaper_.kdot();
  ref_.kddot = shaper_.kddot();
  ref_.k_target = target;
  if (!has_trajectory_) return ref_;  // holding: q_d fixed, zero velocity and acceleration
  ref_.tau = std::min(ref_.tau + step.dtau, traj_.duration());
  ref_.finished = ref_.tau >= traj_.duration();
  sampler_.Sample(ref_.tau, ref_.q, ref_.dq_ds, ddq_ds2_);
  ref_.qd.noalias() = ref_.dq_ds * ref_.k;
  ref_.qdd.noalias() = ddq_ds2_ * (ref_.k * ref_.k) + ref_.dq_ds * ref_.kdot;
  return ref_;
}

StopPrediction TrajectoryFollower::PredictStop(bool fault_stop) const {
  const ShaperLimits& limits = (fault_stop || stop_commanded_) ? config_.stop_shaper : config_.shaper;
  const OverrideShaper::Prediction p = shaper_.Predict(0.0, limits);
  StopPrediction out;
  out.time = p.duration;
  if (!has_trajectory_) {
    out.tcp_distance = 0.0;
    return out;
  }
  const double tau0 = ref_.tau;
  const double tau1 = std::min(tau0 + p.dtau, traj_.duration());
  out.path_time = tau1 - tau0;
  out.joint_distance = Interp(cum_joint_, tau1) - Interp(cum_joint_, tau0);
  const double x0 = std::clamp(tau0, 0.0, traj_.duration()) / traj_.dt;
  const double x1 = std::clamp(tau1, 0.0, traj_.duration()) / traj_.dt;
  const int i0 = std::clamp(static_cast<int>(std::floor(x0)), 0, traj_.size() - 2);
  const int i1 = std::clamp(static_cast<int>(std::floor(x1)), 0, traj_.size() - 2);
  const double f0 = x0 - i0, f1 = x1 - i1;
  for (int j = 0; j < dof_; ++j) {
    const double a = cum_joint_abs_(j, i0) * (1.0 - f0) + cum_joint_abs_(j, i0 + 1) * f0;
    const double b = cum_joint_abs_(j, i1) * (1.0 - f1) + cum_joint_abs_(j, i1 + 1) * f1;
    out.max_joint_travel = std::max(out.max_joint_travel, b - a);
  }
  out.tcp_distance = cum_tcp_.size() ? Interp(cum_tcp_, tau1) - Interp(cum_tcp_, tau0)
                                     : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace hcm::control
