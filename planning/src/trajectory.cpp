#include "hcm/planning/trajectory.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace hcm::planning {

bool KinematicLimits::IsValid(int dof, std::string* why) const {
  const Eigen::VectorXd* vecs[3] = {&velocity, &acceleration, &jerk};
  const char* names[3] = {"velocity", "acceleration", "jerk"};
  for (int k = 0; k < 3; ++k) {
    if (vecs[k]->size() != dof) {
      if (why)
        *why = std::string("KinematicLimits.") + names[k] + " must have " + std::to_string(dof) + " entries";
      return false;
    }
    for (int i = 0; i < dof; ++i) {
      const double x = (*vecs[k])[i];
      if (!(x > 0.0) || !std::isfinite(x)) {
        if (why) {
          std::ostringstream msg;
          msg << "KinematicLimits." << names[k] << "[" << i << "] must be > 0 and finite, got " << x;
          *why = msg.str();
        }
        return false;
      }
    }
  }
  return true;
}

KinematicLimits LimitsFromModel(const robot::RobotModel& model, const Eigen::VectorXd& fallback_acceleration,
                                const Eigen::VectorXd& fallback_jerk) {
  const int n = model.dof();
  KinematicLimits out;
  out.velocity.resize(n);
  out.acceleration.resize(n);
  out.jerk.resize(n);
  for (int i = 0; i < n; ++i) {
    const auto& l = model.joints()[i].limits;
    auto pick = [&](double model_value, const Eigen::VectorXd& fallback, const char* what) {
      if (std::isfinite(model_value) && model_value > 0.0) return model_value;
      if (fallback.size() != n)
        throw std::invalid_argument(std::string("LimitsFromModel: joint '") + model.joints()[i].name +
                                    "' has no " + what + " limit and no fallback was given");
      return fallback[i];
    };
    out.velocity[i] = pick(l.velocity, Eigen::VectorXd(), "velocity");
    out.acceleration[i] = pick(l.acceleration, fallback_acceleration, "acceleration");
    out.jerk[i] = pick(l.jerk, fallback_jerk, "jerk");
  }
  return out;
}

RestToRestProfile::RestToRestProfile(double distance, double v, double a, double j) : distance_(distance) {
  assert(distance >= 0.0 && v > 0.0 && a > 0.0 && j > 0.0);
  double tj = 0.0, ta = 0.0, tv = 0.0;  // jerk phase, whole acceleration phase, cruise
  if (distance > 0.0) {
    // Acceleration phase that reaches v.
    if (v * j >= a * a) {
      tj = a / j;
      ta = tj + v / a;
    } else {
      tj = std::sqrt(v / j);
      ta = 2.0 * tj;
    }
    if (distance >= v * ta) {
      tv = (distance - v * ta) / v;
    } else {
      // v is not reached.
      tj = a / j;
      ta = 0.5 * (tj + std::sqrt(tj * tj + 4.0 * distance / a));
      if (ta < 2.0 * tj) {
        tj = std::cbrt(distance / (2.0 * j));
        ta = 2.0 * tj;
      }
      tv = 0.0;
    }
  }
  const double durations[7] = {tj, ta - 2.0 * tj, tj, tv, tj, ta - 2.0 * tj, tj};
  const double jerks[7] = {j, 0.0, -j, 0.0, -j, 0.0, j};
  double s = 0.0, sd = 0.0, sdd = 0.0, t = 0.0;
  for (int k = 0; k < 7; ++k) {
    const double d = std::max(durations[k], 0.0);
    jerk_[k] = distance > 0.0 ? jerks[k] : 0.0;
    s0_[k] = s;
    v0_[k] = sd;
    a0_[k] = sdd;
    s += sd * d + 0.5 * sdd * d * d + jerk_[k] * d * d * d / 6.0;
    sd += sdd * d + 0.5 * jerk_[k] * d * d;
    sdd += jerk_[k] * d;
    t += d;
    t_end_[k] = t;
  }
}

void RestToRestProfile::Evaluate(double t, double* s, double* sd, double* sdd, double* sddd) const {
  if (t >= t_end_[6]) {
    if (s) *s = distance_;
    if (sd) *sd = 0.0;
    if (sdd) *sdd = 0.0;
    if (sddd) *sddd = 0.0;
    return;
  }
  t = std::max(t, 0.0);
  int k = 0;
  while (k < 6 && t >= t_end_[k]) ++k;
  const double d = t - (k == 0 ? 0.0 : t_end_[k - 1]);
  const double jk = jerk_[k];
  if (s) *s = s0_[k] + v0_[k] * d + 0.5 * a0_[k] * d * d + jk * d * d * d / 6.0;
  if (sd) *sd = v0_[k] + a0_[k] * d + 0.5 * jk * d * d;
  if (sdd) *sdd = a0_[k] + jk * d;
  if (sddd) *sddd = jk;
}

double MinimumRestToRestTime(double distance, double v, double a, double j) {
  return RestToRestProfile(std::abs(distance), v, a, j).duration();
}

double JerkLimitedLowerBound(const Eigen::VectorXd& start, const Eigen::VectorXd& goal,
                             const KinematicLimits& limits) {
  double t = 0.0;
  for (int i = 0; i < start.size(); ++i)
    t = std::max(t, MinimumRestToRestTime(goal[i] - start[i], limits.velocity[i], limits.acceleration[i],
                                          limits.jerk[i]));
  return t;
}

PolylineTrajectory::PolylineTrajectory(std::vector<Eigen::VectorXd> waypoints, const KinematicLimits& limits)
    : waypoints_(std::move(waypoints)) {
  if (waypoints_.empty()) throw std::invalid_argument("PolylineTrajectory: needs at least one waypoint");
  dof_ = static_cast<int>(waypoints_.front().size());
  std::string why;
  if (!limits.IsValid(dof_, &why)) throw std::invalid_argument("PolylineTrajectory: " + why);
  segment_start_.push_back(0.0);
  for (size_t i = 0; i + 1 < waypoints_.size(); ++i) {
    if (waypoints_[i + 1].size() != dof_)
      throw std::invalid_argument("PolylineTrajectory: waypoint " + std::to_string(i + 1) +
                                  " has the wrong size");
    const Eigen::VectorXd delta = (waypoints_[i + 1] - waypoints_[i]).cwiseAbs();
    double v = 1e300, a = 1e300, j = 1e300;
    for (int k = 0; k < dof_; ++k) {
      if (delta[k] <= 0.0) continue;
      v = std::min(v, limits.velocity[k] / delta[k]);
      a = std::min(a, limits.acceleration[k] / delta[k]);
      j = std::min(j, limits.jerk[k] / delta[k]);
    }
    profiles_.emplace_back(delta.maxCoeff() > 0.0 ? 1.0 : 0.0, v, a, j);
    segment_start_.push_back(segment_start_.back() + profiles_.back().duration());
  }
}

void PolylineTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                  Eigen::VectorXd* qddd) const {
  if (profiles_.empty()) {
    if (q) *q = waypoints_.front();
    if (qd) qd->setZero(dof_);
    if (qdd) qdd->setZero(dof_);
    if (qddd) qddd->setZero(dof_);
    return;
  }
  t = std::clamp(t, 0.0, duration());
  const auto it = std::upper_bound(segment_start_.begin(), segment_start_.end(), t);
  size_t i = static_cast<size_t>(std::max<std::ptrdiff_t>(0, (it - segment_start_.begin()) - 1));
  i = std::min(i, profiles_.size() - 1);
  double s = 0, sd = 0, sdd = 0, sddd = 0;
  profiles_[i].Evaluate(t - segment_start_[i], &s, &sd, &sdd, &sddd);
  const Eigen::VectorXd delta = waypoints_[i + 1] - waypoints_[i];
  if (q) *q = waypoints_[i] + s * delta;
  if (qd) *qd = sd * delta;
  if (qdd) *qdd = sdd * delta;
  if (qddd) *qddd = sddd * delta;
}

SequenceTrajectory::SequenceTrajectory(std::vector<std::shared_ptr<const Trajectory>> pieces)
    : pieces_(std::move(pieces)) {
  if (pieces_.empty()) throw std::invalid_argument("SequenceTrajectory: no pieces");
  start_.push_back(0.0);
  Eigen::VectorXd end, begin;
  for (std::size_t i = 0; i < pieces_.size(); ++i) {
    if (!pieces_[i])
      throw std::invalid_argument("SequenceTrajectory: piece " + std::to_string(i) + " is null");
    if (pieces_[i]->dof() != pieces_[0]->dof())
      throw std::invalid_argument("SequenceTrajectory: piece " + std::to_string(i) + " has another dof");
    begin.resize(pieces_[i]->dof());
    pieces_[i]->Evaluate(0.0, &begin, nullptr, nullptr, nullptr);
    if (i > 0 && (begin - end).cwiseAbs().maxCoeff() > 1e-6)
      throw std::invalid_argument("SequenceTrajectory: piece " + std::to_string(i) +
                                  " does not start where the previous one ends");
    end.resize(pieces_[i]->dof());
    pieces_[i]->Evaluate(pieces_[i]->duration(), &end, nullptr, nullptr, nullptr);
    start_.push_back(start_.back() + pieces_[i]->duration());
  }
}

void SequenceTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                  Eigen::VectorXd* qddd) const {
  t = std::clamp(t, 0.0, duration());
  std::size_t i = 0;
  while (i + 1 < pieces_.size() && t >= start_[i + 1]) ++i;
  pieces_[i]->Evaluate(t - start_[i], q, qd, qdd, qddd);
}

OverlapTrajectory::OverlapTrajectory(std::shared_ptr<const Trajectory> first,
                                     std::shared_ptr<const Trajectory> second, double offset)
    : first_(std::move(first)), second_(std::move(second)), offset_(offset) {
  if (!first_ || !second_) throw std::invalid_argument("OverlapTrajectory: a piece is null");
  if (first_->dof() != second_->dof())
    throw std::invalid_argument("OverlapTrajectory: the pieces' dof differ");
  if (!(offset_ >= 0.0 && offset_ <= first_->duration()))
    throw std::invalid_argument("OverlapTrajectory: offset " + std::to_string(offset_) +
                                " s is outside [0, " + std::to_string(first_->duration()) + "]");
  join_.resize(first_->dof());
  first_->Evaluate(first_->duration(), &join_, nullptr, nullptr, nullptr);
  Eigen::VectorXd begin(second_->dof());
  second_->Evaluate(0.0, &begin, nullptr, nullptr, nullptr);
  if ((begin - join_).cwiseAbs().maxCoeff() > 1e-6)
    throw std::invalid_argument("OverlapTrajectory: the second piece does not start where the first ends");
}

void OverlapTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                 Eigen::VectorXd* qddd) const {
  t = std::clamp(t, 0.0, duration());
  const int n = dof();
  const double T1 = first_->duration();
  if (t <= T1) {
    first_->Evaluate(t, q, qd, qdd, qddd);
  } else {
    if (q) *q = join_;
    for (Eigen::VectorXd* d : {qd, qdd, qddd})
      if (d) d->setZero(n);
  }
  if (t < offset_) return;
  Eigen::VectorXd q2(n), qd2(n), qdd2(n), qddd2(n);
  second_->Evaluate(t - offset_, q ? &q2 : nullptr, qd ? &qd2 : nullptr, qdd ? &qdd2 : nullptr,
                    qddd ? &qddd2 : nullptr);
  if (q) *q += q2 - join_;
  if (qd) *qd += qd2;
  if (qdd) *qdd += qdd2;
  if (qddd) *qddd += qddd2;
}

double PathLength(const std::vector<Eigen::VectorXd>& waypoints) {
  double length = 0.0;
  for (size_t i = 0; i + 1 < waypoints.size(); ++i) length += (waypoints[i + 1] - waypoints[i]).norm();
  return length;
}

}  // namespace hcm::planning
