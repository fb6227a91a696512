// StreamPublisher: the subscriber list behind the simulated sensor streams (WsRecognition,
// SurroundingMonitor). Subscribe() returns an interface::Subscription that removes the callback when
// destroyed; Publish() calls every callback in subscription order. One mutex guards the list and is held
// while callbacks run, so destroying a Subscription waits for a running callback to return (ports.hpp).
// Callbacks must not subscribe or unsubscribe from inside a callback (they must not call into the port).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>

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

}  // namespace hcm::hw_sim
