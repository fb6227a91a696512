// Time as every component sees it. The simulator drives a deterministic simulated clock so that end-to-end
// runs are reproducible and faster than real time; served cells use the wall clock. Components take a Clock
// instead of reading std::chrono directly.
#pragma once

namespace hcm::interface {

class Clock {
 public:
  virtual ~Clock() = default;
  // Seconds since an arbitrary fixed epoch of this clock; monotonic non-decreasing. Thread-safe.
  virtual double Now() const = 0;
};

// std::chrono::steady_clock in seconds since the clock object was created.
class SteadyClock final : public Clock {
 public:
  SteadyClock();
  double Now() const override;

 private:
  long long origin_ns_;
};

}  // namespace hcm::interface
