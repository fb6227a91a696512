// SubsystemServer + the Remote* clients over real loopback sockets: calls with deadlines, a server killed and
// restarted mid-call, request validation, and the streams.
#include "hcm/transport/subsystem_server.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <future>

#include "hcm/transport/remote_subsystems.hpp"
#include "test_util.hpp"

namespace hi = hcm::interface;

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;
using Code = hi::CallStatus::Code;

SubsystemServerConfig Loopback(const std::string& address = "127.0.0.1:0") {
  SubsystemServerConfig c;
  c.listen.address = address;
  return c;
}

RemoteConfig Remote(const std::string& address) {
  RemoteConfig c;
  c.endpoint.address = address;
  c.endpoint.initial_backoff_s = 0.02;
  c.endpoint.max_backoff_s = 0.1;
  return c;
}

hi::CallOptions Timeout(double s) {
  hi::CallOptions o;
  o.timeout_s = s;
  return o;
}

TEST(TransportSubsystemServer, RemoteWorkDetectionAnswersLikeTheLocalOneWithinTheDeadline) {
  FakeWorkDetection local;
  SubsystemServer server(Loopback(), {.work_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteWorkDetection remote(Remote(server.bound_address()));
  auto result = remote.RecognizeWorkpieces(2, Box(), Timeout(5));
  ASSERT_TRUE(result.ok()) << result.status.message;
  EXPECT_EQ(*result.value, Detections());
  EXPECT_EQ(local.last_area, Box());
  // The caller's deadline reaches the local port as its timeout (what is left of 5 s; gRPC rounds the
  // timeout it sends up to its unit, hence the small allowance).
  EXPECT_GT(local.last_timeout_s, 0.0);
  EXPECT_LE(local.last_timeout_s, 5.01);

  auto unknown = remote.RecognizeWorkpieces(99, Box(), Timeout(5));
  EXPECT_EQ(unknown.status.code, Code::kNotFound);
  EXPECT_NE(unknown.status.message.find("no model for workpiece type 99"), std::string::npos);
}

TEST(TransportSubsystemServer, SlowDetectorIsATimeoutNamingTheSubsystem) {
  FakeWorkDetection local;
  local.hold = true;  // never answers before its timeout
  SubsystemServer server(Loopback(), {.work_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteWorkDetection remote(Remote(server.bound_address()));
  auto result = remote.RecognizeWorkpieces(2, Box(), Timeout(0.2));
  EXPECT_EQ(result.status.code, Code::kTimeout);
  EXPECT_EQ(result.status.message,
            "work-detection at " + server.bound_address() + " timed out: no answer within 0.2 s");
}

TEST(TransportSubsystemServer, KilledAndRestartedMidCallIsUnavailableThenRecovers) {
  FakeWorkDetection held;
  held.hold = true;
  auto server = std::make_unique<SubsystemServer>(Loopback(), SubsystemPorts{.work_detection = &held});
  std::string why;
  ASSERT_TRUE(server->Start(&why)) << why;
  const std::string address = server->bound_address();
  RemoteWorkDetection remote(Remote(address));

  auto call =
      std::async(std::launch::async, [&] { return remote.RecognizeWorkpieces(2, Box(), Timeout(20)); });
  ASSERT_TRUE(held.WaitEntered());
  // Kill the server while the call is in flight.
  auto stopping = std::async(std::launch::async, [&] { server->Stop(); });
  const auto result = call.get();
  held.Release();  // lets the local call return so that the server can finish stopping
  stopping.get();
  server.reset();
  EXPECT_EQ(result.status.code, Code::kUnavailable) << result.status.message;
  EXPECT_NE(result.status.message.find("work-detection at " + address + " is unavailable"), std::string::npos)
      << result.status.message;

  // While it is down: unavailable at once, naming it.
  auto down = remote.RecognizeWorkpieces(2, Box(), Timeout(2));
  EXPECT_EQ(down.status.code, Code::kUnavailable);

  // Restarted on the same address: the client's channel reconnects (backoff) and calls succeed again.
  FakeWorkDetection fresh;
  SubsystemServer restarted(Loopback(address), {.work_detection = &fresh});
  ASSERT_TRUE(restarted.Start(&why)) << why;
  bool recovered = false;
  for (int attempt = 0; attempt < 200 && !recovered; ++attempt) {
    recovered = remote.RecognizeWorkpieces(2, Box(), Timeout(2)).ok();
    if (!recovered) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(recovered);
}

TEST(TransportSubsystemServer, MalformedRequestIsInvalidArgumentNamingTheField) {
  FakeWorkDetection local;
  FakeSurrounding surrounding;
  SubsystemServer server(Loopback(), {.work_detection = &local, .surrounding = &surrounding});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteWorkDetection remote(Remote(server.bound_address()));
  hi::Area3D area = Box();
  area.start.position[1] = std::nan("");
  auto result = remote.RecognizeWorkpieces(2, area, Timeout(5));
  EXPECT_EQ(result.status.code, Code::kInvalidArgument);
  EXPECT_NE(result.status.message.find("/area/start/position/1: NaN is not a coordinate"), std::string::npos)
      << result.status.message;
  EXPECT_EQ(local.calls, 0) << "an invalid request never reaches the port";

  RemoteSurroundingMonitor monitor(Remote(server.bound_address()));
  hi::AreaSettingList flat{{{hi::Area3D{{0, {0, 0, 0}}, {0, {1, 1, 0}}}, hi::AreaCategory::kDanger}}};
  auto set = monitor.SetMonitoringAreas(flat, Timeout(5));
  EXPECT_EQ(set.status.code, Code::kInvalidArgument);
  EXPECT_NE(set.status.message.find("/settings/0/area: degenerate area"), std::string::npos)
      << set.status.message;
}

TEST(TransportSubsystemServer, UnservedSubsystemIsUnavailableNamingIt) {
  FakeWorkDetection local;
  SubsystemServer server(Loopback(), {.work_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteDischargeDetection discharge(Remote(server.bound_address()));
  auto result = discharge.DetectDischargePosition(Box(), std::nullopt, Timeout(5));
  EXPECT_EQ(result.status.code, Code::kUnavailable);
  EXPECT_NE(result.status.message.find("this server does not host discharge-detection"), std::string::npos)
      << result.status.message;
}

TEST(TransportSubsystemServer, DischargeDetectionPassesTheTypeAndItsFailures) {
  FakeDischarge local;
  SubsystemServer server(Loopback(), {.discharge_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteDischargeDetection remote(Remote(server.bound_address()));
  auto placed = remote.DetectDischargePosition(Box(), 5, Timeout(5));
  ASSERT_TRUE(placed.ok()) << placed.status.message;
  EXPECT_EQ(placed.value->confidence, 0.8);
  EXPECT_EQ(local.last_type, std::optional<hi::WorkpieceTypeId>(5));
  (void)remote.DetectDischargePosition(Box(), std::nullopt, Timeout(5));
  EXPECT_EQ(local.last_type, std::nullopt);
  local.full = true;
  auto full = remote.DetectDischargePosition(Box(), 5, Timeout(5));
  EXPECT_EQ(full.status.code, Code::kFailed);
  EXPECT_NE(full.status.message.find("no free place in the tray"), std::string::npos);
}

TEST(TransportSubsystemServer, SurroundingAreasAndStreamReachTheRemoteSide) {
  FakeSurrounding local;
  SubsystemServer server(Loopback(), {.surrounding = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteSurroundingMonitor remote(Remote(server.bound_address()));
  hi::AreaSettingList areas{{{Box(), hi::AreaCategory::kDanger}, {Box(), hi::AreaCategory::kCaution}}};
  auto set = remote.SetMonitoringAreas(areas, Timeout(5));
  ASSERT_TRUE(set.ok()) << set.status.message;
  EXPECT_EQ(*set.value, hi::SetResult::kSucceeded);
  {
    std::lock_guard lock(local.mutex);
    EXPECT_EQ(local.last_areas, areas);
  }

  std::mutex mutex;
  std::vector<std::pair<hi::SurroundingRecognitionResult, double>> received;
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult& r, double stamp) {
        std::lock_guard lock(mutex);
        received.emplace_back(r, stamp);
      });
  ASSERT_TRUE(Eventually([&] { return local.stream.subscribers() == 1; }));
  const hi::SurroundingRecognitionResult intruded{{{hi::AreaCategory::kDanger, true}}};
  for (int i = 0; i < 10; ++i) local.stream.Publish(intruded, 0.001 * i);
  ASSERT_TRUE(Eventually([&] {
    std::lock_guard lock(mutex);
    return received.size() == 10;
  }));
  EXPECT_EQ(received[9].first, intruded);
  EXPECT_DOUBLE_EQ(received[9].second, 0.009);
  EXPECT_EQ(remote.stream_stats().gaps, 0u);
  subscription.Reset();
  EXPECT_TRUE(Eventually([&] { return local.stream.subscribers() == 0; }));
}

TEST(TransportSubsystemServer, SurroundingBurstArrivesCompleteAndInOrder) {
  FakeSurrounding local;
  SubsystemServer server(Loopback(), {.surrounding = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteSurroundingMonitor remote(Remote(server.bound_address()));
  std::mutex mutex;
  std::vector<double> stamps;
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult&, double stamp) {
        std::lock_guard lock(mutex);
        stamps.push_back(stamp);
      });
  ASSERT_TRUE(Eventually([&] { return local.stream.subscribers() == 1; }));
  constexpr int kMessages = 3000;  // as fast as the publisher can: no pacing at all
  const hi::SurroundingRecognitionResult clear{{{hi::AreaCategory::kDanger, false}}};
  for (int i = 0; i < kMessages; ++i) local.stream.Publish(clear, i);
  ASSERT_TRUE(Eventually([&] {
    std::lock_guard lock(mutex);
    return stamps.size() == kMessages;
  }));
  for (int i = 0; i < kMessages; ++i) ASSERT_EQ(stamps[i], i);
  EXPECT_EQ(remote.stream_stats().gaps, 0u);
  EXPECT_EQ(server.stream_drops(), 0u);
}

TEST(TransportSubsystemServer, InvalidStreamMessagesAreDroppedAndCounted) {
  FakeSurrounding local;
  SubsystemServer server(Loopback(), {.surrounding = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  const hi::FrameRegistry frames = hi::FrameRegistry::Default();
  RemoteConfig config = Remote(server.bound_address());
  config.frames = &frames;  // full validation of what arrives
  RemoteSurroundingMonitor remote(config);
  std::atomic<int> received{0};
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult&, double) { ++received; });
  ASSERT_TRUE(Eventually([&] { return local.stream.subscribers() == 1; }));
  local.stream.Publish(hi::SurroundingRecognitionResult{}, 1.0);  // 0 intrusions: no liveness, invalid
  local.stream.Publish(hi::SurroundingRecognitionResult{{{hi::AreaCategory::kSafe, false}}}, 2.0);
  ASSERT_TRUE(Eventually([&] { return received == 1; }));
  EXPECT_EQ(remote.stream_stats().invalid, 1u);
  EXPECT_EQ(remote.stream_stats().messages, 1u);
}

// Spec §2.4.2: a surrounding message without any IntrusionInfo shows nothing alive. The remote client
// drops it even without the cell's FrameIds (as `hcm serve --role function --surrounding ADDR` runs it).
TEST(TransportSubsystemServer, SurroundingRecognitionResult_EmptyMessageDroppedWithoutAFrameRegistry) {
  FakeSurrounding local;
  SubsystemServer server(Loopback(), {.surrounding = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteConfig config = Remote(server.bound_address());
  ASSERT_EQ(config.frames, nullptr);
  RemoteSurroundingMonitor remote(config);
  std::atomic<int> received{0};
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult&, double) { ++received; });
  ASSERT_TRUE(Eventually([&] { return local.stream.subscribers() == 1; }));
  local.stream.Publish(hi::SurroundingRecognitionResult{}, 1.0);
  local.stream.Publish(hi::SurroundingRecognitionResult{{{hi::AreaCategory::kSafe, false}}}, 2.0);
  ASSERT_TRUE(Eventually([&] { return received == 1; }));
  EXPECT_EQ(remote.stream_stats().invalid, 1u);
}

TEST(TransportSubsystemServer, WsStreamReconnectsAfterTheServerRestarts) {
  FakeWs first;
  auto server = std::make_unique<SubsystemServer>(Loopback(), SubsystemPorts{.ws = &first});
  std::string why;
  ASSERT_TRUE(server->Start(&why)) << why;
  const std::string address = server->bound_address();
  RemoteWsRecognition remote(Remote(address));
  std::atomic<int> received{0};
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::WsRecognitionResult&, double) { ++received; });
  ASSERT_TRUE(Eventually([&] { return first.stream.subscribers() == 1; }));
  hi::WsRecognitionResult ws;
  ws.items.push_back(hi::PointInfo{{0, {0.1, 0.2, 0.3}}});
  first.stream.Publish(ws, 1.0);
  ASSERT_TRUE(Eventually([&] { return received == 1; }));
  server->Stop();
  server.reset();

  FakeWs second;
  SubsystemServer restarted(Loopback(address), {.ws = &second});
  ASSERT_TRUE(restarted.Start(&why)) << why;
  ASSERT_TRUE(Eventually([&] { return second.stream.subscribers() == 1; }));
  second.stream.Publish(ws, 2.0);
  ASSERT_TRUE(Eventually([&] { return received == 2; }));
  EXPECT_EQ(remote.stream_stats().connects, 2u);
}

TEST(TransportSubsystemServer, CancellingTheTokenEndsARunningCall) {
  FakeWorkDetection held;
  held.hold = true;
  SubsystemServer server(Loopback(), {.work_detection = &held});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteWorkDetection remote(Remote(server.bound_address()));
  hi::CallOptions options = Timeout(30);
  auto call = std::async(std::launch::async, [&] { return remote.RecognizeWorkpieces(2, Box(), options); });
  ASSERT_TRUE(held.WaitEntered());
  options.cancel.Cancel();
  const auto result = call.get();
  held.Release();
  EXPECT_EQ(result.status.code, Code::kCancelled) << result.status.message;
  EXPECT_EQ(result.status.message, "cancelled by the caller");
}

TEST(TransportSubsystemServer, CancelledTokenIsNotSent) {
  FakeWorkDetection local;
  SubsystemServer server(Loopback(), {.work_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteWorkDetection remote(Remote(server.bound_address()));
  hi::CallOptions options = Timeout(5);
  options.cancel.Cancel();
  EXPECT_EQ(remote.RecognizeWorkpieces(2, Box(), options).status.code, Code::kCancelled);
  EXPECT_EQ(local.calls, 0);
}

}  // namespace
}  // namespace hcm::transport

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;

TEST(TransportRemoteSubsystems, ConnectsTheGivenAddressesAndLeavesTheOthersAbsent) {
  FakeWorkDetection local;
  SubsystemServerConfig config;
  config.listen.address = "127.0.0.1:0";
  SubsystemServer server(config, {.work_detection = &local});
  std::string why;
  ASSERT_TRUE(server.Start(&why)) << why;
  RemoteSubsystemsConfig remote;
  EXPECT_FALSE(remote.IsValid(&why));
  EXPECT_EQ(why, "work detection is mandatory: give its address");
  remote.work_detection = Endpoint{};
  remote.work_detection->address = server.bound_address();
  remote.ws = Endpoint{};
  remote.ws->address = "";
  EXPECT_FALSE(remote.IsValid(&why));
  EXPECT_EQ(why, "ws-recognition: the server address is empty (expected host:port, e.g. 127.0.0.1:50051)");
  remote.ws.reset();
  RemoteSubsystems subsystems = ConnectRemoteSubsystems(remote);
  ASSERT_NE(subsystems.work_detection, nullptr);
  EXPECT_EQ(subsystems.discharge_detection, nullptr);
  EXPECT_EQ(subsystems.surrounding, nullptr);
  EXPECT_EQ(subsystems.ws, nullptr);
  hi::CallOptions options;
  options.timeout_s = 5;
  EXPECT_TRUE(subsystems.work_detection->RecognizeWorkpieces(2, Box(), options).ok());
}

}  // namespace
}  // namespace hcm::transport
