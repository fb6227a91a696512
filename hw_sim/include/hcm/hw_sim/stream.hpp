// StreamPublisher: the subscriber list behind the simulated sensor streams (WsRecognition,
// SurroundingMonitor). Subscribe() returns an interface::Subscription that removes the callback when
// destroyed; Publish() calls every callback in subscription order. One mutex guards the list and is held
// while callbacks run, so destroying a Subscription waits for a running callback to return (ports.hpp).
// Callbacks must not subscribe or unsubscribe from inside a callback (they must not call into the port).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "hcm/interface/ports.hpp"

namespace hcm::hw_sim {

template <class Message>
class StreamPublisher {
 public:
  using Callback = std::function<void(const Message&, double)>;

  StreamPublisher() : state_(std::make_shared<State>()) {}

  // A null callback gives an inactive subscription.
  interface::Subscription Subscribe(Callback callback) {
    if (!callback) return {};
    std::lock_guard lock(state_->mutex);
    const std::uint64_t id = state_->next_id++;
    state_->callbacks.emplace(id, std::move(callback));
    std::weak_ptr<State> weak = state_;
    return interface::Subscription([weak, id] {
      if (auto s = weak.lock()) {
        std::lock_guard inner(s->mutex);
        s->callbacks.erase(id);
      }
    });
  }

  void Publish(const Message& message, double stamp_s) {
    std::lock_guard lock(state_->mutex);
    for (auto& [id, callback] : state_->callbacks) callback(message, stamp_s);
  }

  std::size_t subscriber_count() const {
    std::lock_guard lock(state_->mutex);
    return state_->callbacks.size();
  }

 private:
  struct State {
    mutable std::mutex mutex;
    std::map<std::uint64_t, Callback> callbacks;
    std::uint64_t next_id = 0;
  };
  std::shared_ptr<State> state_;  // shared with the Subscriptions, which may outlive the publisher
};

// The timing of a simulated periodic sensor: measurement instants on the grid index / rate_hz (so that they
// do not drift with the caller's tick), and the messages in flight, delivered in order of delivery time.
// Not thread-safe: the sensor calls it under its own lock.
template <class Message>
class SampledDelivery {
 public:
  struct InFlight {
    double deliver_s = 0.0;  // when the subscribers get it
    double stamp_s = 0.0;    // when it was measured
    Message message;
  };

  // rate_hz > 0 (the sensors' configs check it).
  explicit SampledDelivery(double rate_hz) : rate_hz_(rate_hz) {}

  // Calls measure(stamp_s) for every measurement instant up to now_s not taken before, oldest first. The
  // first call starts the grid at now_s.
  template <class Measure>
  void SampleUntil(double now_s, Measure&& measure) {
    const double period = 1.0 / rate_hz_;
    if (next_index_ < 0) next_index_ = static_cast<std::int64_t>(std::ceil(now_s * rate_hz_ - 1e-9));
    while (static_cast<double>(next_index_) * period <= now_s + 1e-9) {
      const double stamp = static_cast<double>(next_index_) * period;
      ++next_index_;
      measure(stamp);
    }
  }

  // Puts a message in flight; equal delivery times keep the order they were sent in.
  void Send(InFlight message) {
    const auto at = std::upper_bound(in_flight_.begin(), in_flight_.end(), message.deliver_s,
                                     [](double t, const InFlight& q) { return t < q.deliver_s; });
    in_flight_.insert(at, std::move(message));
  }

  // The messages due by now_s, in delivery order, taken out of flight.
  std::vector<InFlight> TakeDue(double now_s) {
    std::size_t n = 0;
    while (n < in_flight_.size() && in_flight_[n].deliver_s <= now_s + 1e-9) ++n;
    std::vector<InFlight> due(std::make_move_iterator(in_flight_.begin()),
                              std::make_move_iterator(in_flight_.begin() + n));
    in_flight_.erase(in_flight_.begin(), in_flight_.begin() + n);
    return due;
  }

 private:
  double rate_hz_;
  std::int64_t next_index_ = -1;     // index of the next measurement (time = index / rate)
  std::vector<InFlight> in_flight_;  // sorted by deliver_s
};

}  // namespace hcm::hw_sim
