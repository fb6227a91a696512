#include "hcm/interface/ports.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "hcm/interface/clock.hpp"

namespace hcm::interface {
namespace {

// A minimal in-process surrounding monitor: enough to check the Subscription contract.
class FakeMonitor final : public SurroundingMonitor {
 public:
  CallResult<SetResult> SetMonitoringAreas(const AreaSettingList& areas, const CallOptions&) override {
    last_ = areas;
    return CallResult<SetResult>::Ok(SetResult::kSucceeded);
  }
  Subscription Subscribe(SurroundingCallback callback) override {
    const int id = next_id_++;
    callbacks_.emplace_back(id, std::move(callback));
    return Subscription(
        [this, id] { std::erase_if(callbacks_, [id](const auto& c) { return c.first == id; }); });
  }
  void Publish(const SurroundingRecognitionResult& r, double t) {
    for (auto& [_, cb] : callbacks_) cb(r, t);
  }
  size_t subscribers() const { return callbacks_.size(); }

 private:
  AreaSettingList last_;
  int next_id_ = 0;
  std::vector<std::pair<int, SurroundingCallback>> callbacks_;
};

TEST(Ports, CallResultCarriesStatusAndValue) {
  auto ok = CallResult<SetResult>::Ok(SetResult::kSucceeded);
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(ok.value, SetResult::kSucceeded);
  auto timeout = CallResult<SetResult>::Error(CallStatus::Code::kTimeout, "no answer within 0.5 s");
  EXPECT_FALSE(timeout.ok());
  EXPECT_FALSE(timeout.value.has_value());
  EXPECT_EQ(ToString(timeout.status.code), "timeout");
  EXPECT_EQ(timeout.status.message, "no answer within 0.5 s");
}

TEST(Ports, StatusNames) {
  EXPECT_EQ(ToString(CallStatus::Code::kNotFound), "not-found");
  EXPECT_EQ(ToString(CallStatus::Code::kUnavailable), "unavailable");
  EXPECT_EQ(ToString(HardwareStatus::kEmergencyStop), "emergency-stop");
}

TEST(Ports, SubscriptionEndsWhenDestroyedOrMoved) {
  FakeMonitor monitor;
  int received = 0;
  {
    Subscription s = monitor.Subscribe([&](const SurroundingRecognitionResult&, double) { ++received; });
    EXPECT_TRUE(s.active());
    monitor.Publish({{{AreaCategory::kSafe, false}}}, 0.0);
    Subscription moved = std::move(s);
    EXPECT_FALSE(s.active());  // NOLINT(bugprone-use-after-move): the moved-from handle is inert
    EXPECT_EQ(monitor.subscribers(), 1u);
  }
  EXPECT_EQ(monitor.subscribers(), 0u);
  monitor.Publish({{{AreaCategory::kSafe, false}}}, 0.1);
  EXPECT_EQ(received, 1);
}

TEST(Ports, CancellationIsSharedBetweenCopies) {
  CallOptions options;
  CallOptions copy = options;
  EXPECT_FALSE(copy.cancel.cancelled());
  options.cancel.Cancel();
  EXPECT_TRUE(copy.cancel.cancelled());
}

TEST(Clock, SteadyClockIsMonotonic) {
  SteadyClock clock;
  const double a = clock.Now();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double b = clock.Now();
  EXPECT_GE(a, 0.0);
  EXPECT_GT(b, a);
}

}  // namespace
}  // namespace hcm::interface
