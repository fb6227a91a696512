// Speed override along the path: area category -> override target, a C¹ shaper of the override k, and the
// arbiter that turns the surrounding subsystem's reports into an effective category (hysteresis + liveness).
//
// The override k is the rate of the path's virtual time τ: dτ/dt = k. k = 1 runs the planned trajectory at
// its planned speed, k = 0 holds the arm still on the path (a category-2 stop: controlled, power kept).
//
// Not a safety function: the speed override is a productivity and comfort layer above a rated safety system
// (safety-rated scanner fields, safety PLC, the robot's own safety limits), which the spec leaves out of
// scope. Nothing here carries or claims a safety rating.
#pragma once

#include <array>
#include <limits>
#include <string>

#include "hcm/interface/types.hpp"

namespace hcm::control {

using interface::AreaCategory;
inline constexpr int kCategoryCount = interface::kAreaCategoryCount;

// What one category asks of the motion. Both limits apply at once (the smaller resulting k wins).
struct CategoryLimit {
  double k = 1.0;  // override in [0, 1]: fraction of the planned path speed
  // Cap on the TCP's linear speed (m/s, in the robot base frame) while in this category; +inf = no cap.
  // Applied through the follower's TCP-speed profile (needs a kinematic model, see TrajectoryFollower).
  double tcp_speed_cap = std::numeric_limits<double>::infinity();
};

// Category -> limits. Defaults follow issue 6: safe 1.0; caution 0.5; warning 0.25 and TCP <= 0.25 m/s
// (ISO 10218-1 reduced speed); danger 0 (stop on the path).
struct OverrideMap {
  std::array<CategoryLimit, kCategoryCount> limits = {{
      {1.0, std::numeric_limits<double>::infinity()},
      {0.5, std::numeric_limits<double>::infinity()},
      {0.25, 0.25},
      {0.0, 0.0},
  }};

  const CategoryLimit& operator[](AreaCategory c) const { return limits[static_cast<int>(c)]; }
  CategoryLimit& operator[](AreaCategory c) { return limits[static_cast<int>(c)]; }

  // k in [0, 1], caps >= 0 (or +inf), and monotone: a riskier category never allows more (k and cap
  // non-increasing from safe to danger), danger must stop (k = 0). On failure writes the reason to *why.
  bool IsValid(std::string* why) const;
};

// Bounds of the override's first and second derivative (1/s and 1/s²).
struct ShaperLimits {
  double kdot_max = 4.0;    // |dk/dt| <= kdot_max
  double kddot_max = 20.0;  // |d²k/dt²| <= kddot_max

  bool IsValid(std::string* why) const;
};

// Minimum time to move the override from rest at k0 to rest at k1 under `limits` (the transition time the
// shaper realises, in seconds):
//   |Δk| >= kdot_max²/kddot_max:  T = |Δk|/kdot_max + kdot_max/kddot_max
//   otherwise:                    T = 2 sqrt(|Δk|/kddot_max)
// With the defaults (4 /s, 20 /s²): 1 -> 0.5 in 0.316 s, 1 -> 0.25 in 0.387 s,
// 1 -> 0 in 0.45 s, 0.5 -> 0 in 0.316 s, 0.25 -> 0 in 0.224 s.
double TransitionTime(double k0, double k1, const ShaperLimits& limits);

// Time-optimal, C¹ shaper of the override: k follows the target with a trapezoidal dk/dt profile (bang-
// coast-bang in d²k/dt²), so k is continuously differentiable, |dk/dt| <= kdot_max and |d²k/dt²| <=
// kddot_max exactly, and a step of the target arrives in TransitionTime() with no overshoot. The profile is
// re-planned from the exact state on every Step(), so a target that changes mid-transition is followed
// time-optimally too. Integration inside a step is exact (piecewise-constant d²k/dt²).
//
// Starts at rest at k = 0 (an arm given a trajectory starts smoothly from standstill).
class OverrideShaper {
 public:
  OverrideShaper() = default;
  explicit OverrideShaper(double k0) : k_(k0) {}

  struct StepResult {
    double dtau = 0.0;  // ∫ k dt over the step: the virtual-time increment (s of path time)
  };

  // Advances by dt (> 0) towards `target` (the caller keeps it in [0, 1]) with `limits`.
  StepResult Step(double target, double dt, const ShaperLimits& limits);

  // Prediction of the motion to rest at `target` from the current state, without changing the state:
  // duration (s) and ∫ k dt over it (path seconds).
  struct Prediction {
    double duration = 0.0;
    double dtau = 0.0;
  };
  Prediction Predict(double target, const ShaperLimits& limits) const;

  double k() const { return k_; }
  double kdot() const { return kdot_; }
  double kddot() const { return kddot_; }  // acceleration in force at the end of the last step

  // Resets the state (e.g. after a fault has been cleared with the arm at rest).
  void Reset(double k, double kdot = 0.0) {
    k_ = k;
    kdot_ = kdot;
    kddot_ = 0.0;
  }

 private:
  double k_ = 0.0;
  double kdot_ = 0.0;
  double kddot_ = 0.0;
};

// Configuration of the arbiter.
struct ArbiterConfig {
  // A report of a lower-risk category takes effect only after no report of the higher category has arrived
  // for this long (s). Escalation to a riskier category is immediate.
  double resume_hold_time = 1.0;
  // No report for longer than this (s) counts as danger: a silent surrounding subsystem stops the arm.
  double liveness_timeout = 0.1;

  bool IsValid(std::string* why) const;
};

// Turns surrounding-subsystem reports into the effective area category.
//
// Rules: (1) escalation is immediate; (2) the effective category is the riskiest one reported (or implied by
// silence) within the last resume_hold_time seconds, so resuming to a lower-risk category waits until the
// riskier one has been clear for the hold time; (3) before the first report, and whenever the last report is
// older than liveness_timeout, the subsystem counts as reporting danger. Time is the caller's monotonic clock
// in seconds (simulated or wall clock); it must not go backwards (asserted).
class AreaArbiter {
 public:
  explicit AreaArbiter(const ArbiterConfig& config = {});

  // A report received at time now: the riskiest category the subsystem currently sees.
  void OnReport(AreaCategory category, double now);
  // Re-evaluates at time now (call once per tick) and returns the effective category.
  AreaCategory Update(double now);

  AreaCategory effective() const { return effective_; }
  // True while the subsystem counts as silent (never reported, or last report older than the timeout).
  bool silent() const { return silent_; }
  double last_report_time() const { return last_report_; }
  // The latest time given to OnReport or Update (reports must not be older).
  double last_time() const { return last_now_; }

 private:
  void Mark(int category_index, double now);

  ArbiterConfig config_;
  // last_at_or_above_[c]: last time a category >= c was reported or implied; -inf = never.
  std::array<double, kCategoryCount> last_at_or_above_;
  double last_report_ = -std::numeric_limits<double>::infinity();
  double last_now_ = -std::numeric_limits<double>::infinity();
  bool has_report_ = false;
  bool silent_ = true;
  AreaCategory effective_ = AreaCategory::kDanger;
};

}  // namespace hcm::control
