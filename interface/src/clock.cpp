#include "hcm/interface/clock.hpp"

#include <chrono>

namespace hcm::interface {

namespace {
long long SteadyNanoseconds() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

SteadyClock::SteadyClock() : origin_ns_(SteadyNanoseconds()) {}

double SteadyClock::Now() const { return static_cast<double>(SteadyNanoseconds() - origin_ns_) * 1e-9; }

}  // namespace hcm::interface
