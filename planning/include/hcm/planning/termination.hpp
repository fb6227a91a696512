// Termination: when a planning call must stop — a wall-clock deadline and, optionally, the caller's
// cancellation (OMPL's PlannerTerminationCondition idea). Every planner takes one: the loops that can run
// long (RRTConnect's sampling, the simplifier, the shortcuts, the optimiser's Ipopt iterations through its
// intermediate callback, the 1 kHz and exact validations) poll it, so a cancelled command stops its planning
// within about one iteration of the loop it is in (a few ms; motion_planner_test measures it).
//
// The cancellation is a callable the caller owns (e.g. `[token] { return token.cancelled(); }` on a
// command's cancellation token): it is called from the planning thread, may be called often (keep it to an
// atomic load) and must stay callable for the whole planning call. Copies share it.
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <utility>

namespace hcm::planning {

class Termination {
 public:
  using Clock = std::chrono::steady_clock;

  // Never terminates: no deadline, no cancellation.
  Termination() = default;
  // At `deadline`, or as soon as `cancelled` returns true (empty: never cancelled).
  explicit Termination(Clock::time_point deadline, std::function<bool()> cancelled = {})
      : deadline_(deadline),
        cancelled_(cancelled ? std::make_shared<const std::function<bool()>>(std::move(cancelled))
                             : nullptr) {}
  // `seconds` from now (a non-finite or huge value: no deadline; <= 0: already reached).
  static Termination After(double seconds, std::function<bool()> cancelled = {}) {
    return Termination(DeadlineAfter(seconds), std::move(cancelled));
  }

  // The caller's cancellation says stop (evaluated now).
  bool Cancelled() const { return cancelled_ && (*cancelled_)(); }
  // The deadline has passed or the caller cancelled.
  bool Reached() const { return Clock::now() >= deadline_ || Cancelled(); }
  Clock::time_point deadline() const { return deadline_; }
  // s until the deadline (<= 0 once passed; very large without one).
  double RemainingSeconds() const {
    if (deadline_ == Clock::time_point::max()) return kNoDeadlineSeconds;
    return std::chrono::duration<double>(deadline_ - Clock::now()).count();
  }
  // The same cancellation with the earlier of this deadline and `deadline`.
  Termination Until(Clock::time_point deadline) const {
    Termination t = *this;
    if (deadline < t.deadline_) t.deadline_ = deadline;
    return t;
  }
  // The same cancellation with `deadline` instead of this one.
  Termination WithDeadline(Clock::time_point deadline) const {
    Termination t = *this;
    t.deadline_ = deadline;
    return t;
  }
  // The same cancellation without a deadline (for work that must finish once begun unless cancelled, e.g.
  // the validation of a trajectory found just before the deadline).
  Termination CancellationOnly() const {
    Termination t = *this;
    t.deadline_ = Clock::time_point::max();
    return t;
  }
  // The same cancellation, at most `seconds` from now.
  Termination Within(double seconds) const { return Until(DeadlineAfter(seconds)); }

  static Clock::time_point DeadlineAfter(double seconds) {
    if (!(seconds < kNoDeadlineSeconds)) return Clock::time_point::max();  // also NaN
    const auto now = Clock::now();
    if (seconds <= 0.0) return now;
    return now + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  }

 private:
  // s; a limit beyond this (about 31 years) means no deadline.
  static constexpr double kNoDeadlineSeconds = 1e9;
  Clock::time_point deadline_ = Clock::time_point::max();
  std::shared_ptr<const std::function<bool()>> cancelled_;
};

}  // namespace hcm::planning
