#include "hcm/planning/dynamic_limits.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "hcm/robot/data.hpp"
#include "hcm/robot/dynamics.hpp"

namespace hcm::planning {

namespace {

// Effort budget per joint (+inf where the model has no effort limit).
Eigen::VectorXd EffortBudget(const robot::RobotModel& model, const TorqueBudget& budget) {
  Eigen::VectorXd out(model.dof());
  for (int j = 0; j < model.dof(); ++j) {
    const robot::Joint& joint = model.joints()[j];
    double friction = std::abs(joint.friction.phi1);
    if (std::isfinite(joint.limits.velocity))
      friction += std::abs(joint.friction.viscous) * joint.limits.velocity;
    out[j] = std::isfinite(joint.limits.effort) ? budget.effort_fraction * joint.limits.effort - friction
                                                : std::numeric_limits<double>::infinity();
  }
  return out;
}

Eigen::VectorXd RateBudget(const robot::RobotModel& model, const TorqueBudget& budget) {
  Eigen::VectorXd out(model.dof());
  for (int j = 0; j < model.dof(); ++j) {
    const double r = model.joints()[j].limits.effort_rate;
    out[j] = std::isfinite(r) ? budget.rate_fraction * r : std::numeric_limits<double>::infinity();
  }
  return out;
}

robot::RobotData DataWith(const robot::RobotModel& model, const robot::Payload& payload) {
  robot::RobotData data(model);
  if (payload.mass > 0.0) data.AttachPayload(model, payload);
  return data;
}

// Smallest σ >= 1 with a/σ + b/σ³ <= limit (a, b >= 0); +inf when even σ → ∞ needs more than 0 (never: the
// left side tends to 0).
double RateStretch(double a, double b, double limit) {
  if (a + b <= limit) return 1.0;
  double lo = 1.0, hi = 2.0;
  while (a / hi + b / (hi * hi * hi) > limit) hi *= 2.0;
  for (int i = 0; i < 50; ++i) {
    const double mid = 0.5 * (lo + hi);
    (a / mid + b / (mid * mid * mid) > limit ? lo : hi) = mid;
  }
  return hi;
}

}  // namespace

bool TorqueBudget::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (!(effort_fraction > 0.0 && effort_fraction <= 1.0)) return fail("effort_fraction must be in (0, 1]");
  if (!(rate_fraction > 0.0 && rate_fraction <= 1.0)) return fail("rate_fraction must be in (0, 1]");
  if (!(sample_step > 0.0 && std::isfinite(sample_step))) return fail("sample_step must be > 0 s");
  if (samples < 1) return fail("samples must be >= 1");
  return true;
}

KinematicLimits DynamicKinematicLimits(const robot::RobotModel& model, const robot::Payload& payload,
                                       const KinematicLimits& limits, const TorqueBudget& budget) {
  std::string why;
  if (!budget.IsValid(&why)) throw std::invalid_argument("DynamicKinematicLimits: " + why);
  if (!limits.IsValid(model.dof(), &why)) throw std::invalid_argument("DynamicKinematicLimits: " + why);
  robot::RobotData data = DataWith(model, payload);
  const int n = model.dof();
  Eigen::VectorXd lo = model.PositionMin(), hi = model.PositionMax();
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(lo[j])) lo[j] = -M_PI;
    if (!std::isfinite(hi[j])) hi[j] = M_PI;
  }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Eigen::VectorXd max_inertia = Eigen::VectorXd::Zero(n), max_gravity = Eigen::VectorXd::Zero(n);
  Eigen::VectorXd q(n);
  for (int s = 0; s < budget.samples; ++s) {
    for (int j = 0; j < n; ++j) q[j] = lo[j] + unit(rng) * (hi[j] - lo[j]);
    max_inertia = max_inertia.cwiseMax(robot::Crba(model, data, q).diagonal());
    max_gravity = max_gravity.cwiseMax(robot::Gravity(model, data, q).cwiseAbs());
  }
  const Eigen::VectorXd effort = EffortBudget(model, budget), rate = RateBudget(model, budget);
  KinematicLimits out = limits;
  for (int j = 0; j < n; ++j) {
    if (!(max_inertia[j] > 0.0)) continue;
    if (std::isfinite(rate[j])) out.jerk[j] = std::min(out.jerk[j], rate[j] / max_inertia[j]);
    // Where gravity alone may take the whole budget somewhere in the range, keep the kinematic limit: the
    // trajectory check decides on the actual path.
    const double spare = effort[j] - max_gravity[j];
    if (std::isfinite(effort[j]) && spare > 0.0)
      out.acceleration[j] = std::min(out.acceleration[j], spare / max_inertia[j]);
  }
  return out;
}

StretchedTrajectory::StretchedTrajectory(std::shared_ptr<const Trajectory> base, double stretch)
    : base_(std::move(base)), stretch_(stretch) {
  if (!base_) throw std::invalid_argument("StretchedTrajectory: no trajectory");
  if (!(stretch_ >= 1.0 && std::isfinite(stretch_)))
    throw std::invalid_argument("StretchedTrajectory: the stretch must be >= 1 and finite");
}

void StretchedTrajectory::Evaluate(double t, Eigen::VectorXd* q, Eigen::VectorXd* qd, Eigen::VectorXd* qdd,
                                   Eigen::VectorXd* qddd) const {
  base_->Evaluate(t / stretch_, q, qd, qdd, qddd);
  if (qd) *qd /= stretch_;
  if (qdd) *qdd /= stretch_ * stretch_;
  if (qddd) *qddd /= stretch_ * stretch_ * stretch_;
}

const char* ToString(TorqueTimingStatus status) {
  switch (status) {
    case TorqueTimingStatus::kWithinBudget:
      return "within_budget";
    case TorqueTimingStatus::kStretched:
      return "stretched";
    case TorqueTimingStatus::kInfeasible:
      return "infeasible";
  }
  return "unknown";
}

TorqueTiming TorqueFeasibleTiming(const robot::RobotModel& model, const robot::Payload& payload,
                                  std::shared_ptr<const Trajectory> trajectory, const TorqueBudget& budget) {
  std::string why;
  if (!budget.IsValid(&why)) throw std::invalid_argument("TorqueFeasibleTiming: " + why);
  if (!trajectory) throw std::invalid_argument("TorqueFeasibleTiming: no trajectory");
  const int n = model.dof();
  if (trajectory->dof() != n) throw std::invalid_argument("TorqueFeasibleTiming: dof mismatch");
  robot::RobotData data = DataWith(model, payload);
  const Eigen::VectorXd effort = EffortBudget(model, budget), rate = RateBudget(model, budget);
  const double T = trajectory->duration();
  const int samples = std::max(2, static_cast<int>(std::ceil(T / budget.sample_step)) + 1);
  const double h = T / (samples - 1);
  // Per sample: gravity g and the motion part d = τ₁ − g.
  Eigen::MatrixXd g(n, samples), d(n, samples);
  Eigen::VectorXd q(n), qd(n), qdd(n);
  for (int i = 0; i < samples; ++i) {
    trajectory->Evaluate(i * h, &q, &qd, &qdd, nullptr);
    g.col(i) = robot::Gravity(model, data, q);
    d.col(i) = robot::Rnea(model, data, q, qd, qdd) - g.col(i);
  }
  TorqueTiming out;
  out.trajectory = trajectory;
  double stretch = 1.0;
  for (int i = 0; i < samples; ++i) {
    for (int j = 0; j < n; ++j) {
      const double G = std::abs(g(j, i)), D = std::abs(d(j, i));
      if (std::isfinite(effort[j])) {
        if (G >= effort[j]) {
          std::ostringstream os;
          os << "joint " << j << " ('" << model.joints()[j].name << "') needs " << G
             << " N*m to hold still at t = " << i * h << " s, more than its budget " << effort[j]
             << " N*m (effort_fraction * effort - friction): the motion is outside what the arm can carry";
          out.status = TorqueTimingStatus::kInfeasible;
          out.joint = j;
          out.time = i * h;
          out.peak_torque = G;
          out.message = os.str();
          return out;
        }
        const double s = G + D > effort[j] ? std::sqrt(D / (effort[j] - G)) : 1.0;
        if (s > stretch) {
          stretch = s, out.joint = j, out.time = i * h, out.by_rate = false;
          out.peak_torque = std::abs(g(j, i) + d(j, i));
        }
      }
      if (std::isfinite(rate[j]) && h > 0.0) {
        const int a = std::max(0, i - 1), b = std::min(samples - 1, i + 1);
        if (a == b) continue;
        const double span = (b - a) * h;
        const double g_rate = std::abs(g(j, b) - g(j, a)) / span;
        const double d_rate = std::abs(d(j, b) - d(j, a)) / span;
        const double s = RateStretch(g_rate, d_rate, rate[j]);
        if (s > stretch) {
          stretch = s, out.joint = j, out.time = i * h, out.by_rate = true;
          out.peak_torque = std::abs(g(j, i) + d(j, i));
        }
      }
    }
  }
  if (stretch > 1.0) {
    // A little more than the samples asked for: what lies between them.
    out.stretch = stretch * 1.01;
    out.status = TorqueTimingStatus::kStretched;
    out.trajectory = std::make_shared<StretchedTrajectory>(std::move(trajectory), out.stretch);
  }
  return out;
}

}  // namespace hcm::planning
