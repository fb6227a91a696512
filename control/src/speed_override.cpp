#include "hcm/control/speed_override.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <sstream>

namespace hcm::control {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

// One constant-acceleration piece of the planned override profile.
struct Piece {
  double duration;
  double accel;
};

// Time-optimal rest-to-target profile from (k0, v0) to (kf, 0) with |v| <= vmax, |a| <= amax: accelerate
// towards the target, coast at vmax if reached, brake to arrive with zero velocity. Writes 3 pieces.
void PlanProfile(double k0, double v0, double kf, double vmax, double amax, std::array<Piece, 3>& out) {
  out = {{{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}}};
  v0 = std::clamp(v0, -vmax, vmax);
  const double stop_point = k0 + v0 * std::abs(v0) / (2.0 * amax);
  const double miss = kf - stop_point;
  // On the braking curve (up to rounding): brake only.
  const double tol = 1e-12 * std::max(1.0, std::abs(kf));
  if (std::abs(miss) <= tol) {
    out[2] = {std::abs(v0) / amax, v0 > 0.0 ? -amax : amax};
    return;
  }
  const double sigma = miss > 0.0 ? 1.0 : -1.0;
  const double w0 = sigma * v0;           // velocity towards the target
  const double dist = sigma * (kf - k0);  // signed distance towards the target
  double vpeak = std::sqrt(std::max(0.0, (2.0 * amax * dist + w0 * w0) / 2.0));
  double coast = 0.0;
  if (vpeak > vmax) {
    vpeak = vmax;
    const double d_coast = dist - (vmax * vmax - w0 * w0) / (2.0 * amax) - vmax * vmax / (2.0 * amax);
    coast = std::max(0.0, d_coast / vmax);
  }
  out[0] = {std::max(0.0, (vpeak - w0) / amax), sigma * amax};
  out[1] = {coast, 0.0};
  out[2] = {vpeak / amax, -sigma * amax};
}

}  // namespace

bool OverrideMap::IsValid(std::string* why) const {
  static constexpr const char* kNames[kCategoryCount] = {"safe", "caution", "warning", "danger"};
  for (int c = 0; c < kCategoryCount; ++c) {
    const CategoryLimit& l = limits[c];
    if (!(l.k >= 0.0 && l.k <= 1.0)) {
      std::ostringstream os;
      os << "override." << kNames[c] << ".k must be in [0, 1], got " << l.k;
      return Fail(why, os.str());
    }
    if (!(l.tcp_speed_cap >= 0.0)) {
      std::ostringstream os;
      os << "override." << kNames[c] << ".tcp_speed_cap must be >= 0 m/s (or .inf for none), got "
         << l.tcp_speed_cap;
      return Fail(why, os.str());
    }
    if (c > 0 && (l.k > limits[c - 1].k || l.tcp_speed_cap > limits[c - 1].tcp_speed_cap)) {
      std::ostringstream os;
      os << "override." << kNames[c] << " allows more speed than the lower-risk category " << kNames[c - 1]
         << " (k " << l.k << " vs " << limits[c - 1].k << ", tcp_speed_cap " << l.tcp_speed_cap << " vs "
         << limits[c - 1].tcp_speed_cap << "); limits must not increase with risk";
      return Fail(why, os.str());
    }
  }
  if (limits[kCategoryCount - 1].k != 0.0) {
    std::ostringstream os;
    os << "override.danger.k must be 0 (danger is a stop on the path), got " << limits[kCategoryCount - 1].k;
    return Fail(why, os.str());
  }
  return true;
}

bool ShaperLimits::IsValid(std::string* why) const {
  if (!(kdot_max > 0.0 && std::isfinite(kdot_max))) {
    return Fail(why,
                "shaper kdot_max must be a positive finite number (1/s), got " + std::to_string(kdot_max));
  }
  if (!(kddot_max > 0.0 && std::isfinite(kddot_max))) {
    return Fail(
        why, "shaper kddot_max must be a positive finite number (1/s^2), got " + std::to_string(kddot_max));
  }
  return true;
}

double TransitionTime(double k0, double k1, const ShaperLimits& limits) {
  const double dk = std::abs(k1 - k0);
  const double v = limits.kdot_max;
  const double a = limits.kddot_max;
  if (dk >= v * v / a) return dk / v + v / a;
  return 2.0 * std::sqrt(dk / a);
}

OverrideShaper::StepResult OverrideShaper::Step(double target, double dt, const ShaperLimits& limits) {
  assert(dt > 0.0);
  std::array<Piece, 3> plan;
  PlanProfile(k_, kdot_, target, limits.kdot_max, limits.kddot_max, plan);
  double k = k_;
  double v = std::clamp(kdot_, -limits.kdot_max, limits.kdot_max);
  double integral = 0.0;
  double left = dt;
  double accel_at_end = 0.0;
  bool finished = true;
  for (const Piece& p : plan) {
    if (p.duration <= 0.0) continue;
    const double t = std::min(p.duration, left);
    integral += k * t + 0.5 * v * t * t + p.accel * t * t * t / 6.0;
    k += v * t + 0.5 * p.accel * t * t;
    v += p.accel * t;
    left -= t;
    if (t < p.duration) {
      accel_at_end = p.accel;
      finished = false;
      break;
    }
  }
  if (finished) {
    // The profile ended inside this step: arrive exactly (kills rounding drift) and rest.
    integral += target * left;
    k = target;
    v = 0.0;
  }
  k_ = k;
  kdot_ = v;
  kddot_ = accel_at_end;
  return {integral};
}

OverrideShaper::Prediction OverrideShaper::Predict(double target, const ShaperLimits& limits) const {
  std::array<Piece, 3> plan;
  PlanProfile(k_, kdot_, target, limits.kdot_max, limits.kddot_max, plan);
  Prediction out;
  double k = k_;
  double v = std::clamp(kdot_, -limits.kdot_max, limits.kdot_max);
  for (const Piece& p : plan) {
    const double t = p.duration;
    out.duration += t;
    out.dtau += k * t + 0.5 * v * t * t + p.accel * t * t * t / 6.0;
    k += v * t + 0.5 * p.accel * t * t;
    v += p.accel * t;
  }
  return out;
}

bool ArbiterConfig::IsValid(std::string* why) const {
  if (!(resume_hold_time >= 0.0 && std::isfinite(resume_hold_time))) {
    return Fail(
        why, "arbiter resume_hold_time must be >= 0 s and finite, got " + std::to_string(resume_hold_time));
  }
  if (!(liveness_timeout > 0.0 && std::isfinite(liveness_timeout))) {
    return Fail(why,
                "arbiter liveness_timeout must be > 0 s and finite, got " + std::to_string(liveness_timeout));
  }
  return true;
}

AreaArbiter::AreaArbiter(const ArbiterConfig& config) : config_(config) {
  last_at_or_above_.fill(-std::numeric_limits<double>::infinity());
}

void AreaArbiter::Mark(int category_index, double now) {
  for (int c = 0; c <= category_index; ++c) last_at_or_above_[c] = std::max(last_at_or_above_[c], now);
}

void AreaArbiter::OnReport(AreaCategory category, double now) {
  assert(now >= last_now_ && "AreaArbiter: time went backwards");
  last_now_ = std::max(last_now_, now);
  // Silence up to this report counts as danger (even if Update() was not called during it).
  if (!has_report_ || now - last_report_ > config_.liveness_timeout) Mark(kCategoryCount - 1, now);
  has_report_ = true;
  last_report_ = now;
  Mark(static_cast<int>(category), now);
}

AreaCategory AreaArbiter::Update(double now) {
  assert(now >= last_now_ && "AreaArbiter: time went backwards");
  last_now_ = std::max(last_now_, now);
  silent_ = !has_report_ || (now - last_report_) > config_.liveness_timeout;
  if (silent_) Mark(kCategoryCount - 1, now);
  int effective = 0;
  for (int c = kCategoryCount - 1; c > 0; --c) {
    if (now - last_at_or_above_[c] < config_.resume_hold_time || last_at_or_above_[c] == now) {
      effective = c;
      break;
    }
  }
  effective_ = static_cast<AreaCategory>(effective);
  return effective_;
}

}  // namespace hcm::control
