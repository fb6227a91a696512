// SimClock: the deterministic simulated clock of the cell (implements hcm::interface::Clock).
//
// Time is kept as an integer count of nanoseconds so that N steps of dt always land on exactly N·dt (no
// floating-point drift over long runs) and two runs with the same inputs see bit-identical stamps. Only the
// world (World::Step) advances it; every simulated component and the function under test read it.
// Thread safety: Now() may be called from any thread while the owner advances the clock (atomic).
#pragma once

#include <atomic>
#include <cstdint>

#include "hcm/interface/clock.hpp"

namespace hcm::hw_sim {

class SimClock final : public interface::Clock {
 public:
  // Starts at start_s (seconds, rounded to the nanosecond).
  explicit SimClock(double start_s = 0.0) : ns_(ToNs(start_s)) {}

  double Now() const override { return static_cast<double>(ns_.load(std::memory_order_acquire)) * 1e-9; }
  std::int64_t NowNs() const { return ns_.load(std::memory_order_acquire); }

  // Advances by dt_ns (≥ 0; negative values are ignored so the clock stays monotonic).
  void AdvanceNs(std::int64_t dt_ns) {
    if (dt_ns > 0) ns_.fetch_add(dt_ns, std::memory_order_acq_rel);
  }
  void Advance(double dt_s) { AdvanceNs(ToNs(dt_s)); }

  static std::int64_t ToNs(double seconds) {
    return static_cast<std::int64_t>(seconds * 1e9 + (seconds >= 0 ? 0.5 : -0.5));
  }

 private:
  std::atomic<std::int64_t> ns_;
};

}  // namespace hcm::hw_sim
