// A work command end to end over gRPC: upper application (FunctionClient) → FunctionServer → CommandIntake →
// a test WorkRunner that asks a *remote* work detection (RemoteWorkDetection → SubsystemServer) for
// workpieces. The runner stands in for the function's motion; the transport path is the real one. A work
// detection killed mid-command fails that command naming the subsystem; once it is back, the next command
// succeeds.
#include <gtest/gtest.h>

#include <future>

#include "hcm/manipulation/command_intake.hpp"
#include "hcm/transport/function_client.hpp"
#include "hcm/transport/function_server.hpp"
#include "hcm/transport/remote_subsystems.hpp"
#include "hcm/transport/subsystem_server.hpp"
#include "test_util.hpp"

namespace hi = hcm::interface;

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;
namespace hm = hcm::manipulation;

// "Picks" the best detection: asks work detection, fails naming it when it cannot answer.
class DetectingRunner final : public hm::WorkRunner {
 public:
  explicit DetectingRunner(hi::WorkDetection& detection) : detection_(detection) {}
  hm::WorkOutcome Run(const hm::AcceptedCommand& accepted, const hi::CancellationToken& cancel) override {
    hi::CallOptions options;
    options.timeout_s = 10;
    options.cancel = cancel;
    auto found = detection_.RecognizeWorkpieces(accepted.command.workpiece_type_id,
                                                accepted.command.work_area, options);
    if (!found.ok()) return {false, {{hi::subsystem::kWorkDetection, found.status.message}}, false};
    if (found.value->workpieces.empty()) {
      return {false, {{hi::subsystem::kWorkDetection, "no workpiece found"}}, false};
    }
    return {true, {}, false};
  }

 private:
  hi::WorkDetection& detection_;
};

struct Inbox {
  bool Add(const hi::WorkResult& r) {
    std::lock_guard lock(mutex);
    results.push_back(r);
    return true;
  }
  size_t size() {
    std::lock_guard lock(mutex);
    return results.size();
  }
  hi::WorkResult at(size_t i) {
    std::lock_guard lock(mutex);
    return results.at(i);
  }
  std::mutex mutex;
  std::vector<hi::WorkResult> results;
};

TEST(TransportEndToEnd, PickWithRemoteWorkDetectionAndADetectorKilledMidCommand) {
  TempDir dir;
  // The vision PC.
  FakeWorkDetection detector;
  SubsystemServerConfig subsystem_config;
  subsystem_config.listen.address = "127.0.0.1:0";
  auto vision =
      std::make_unique<SubsystemServer>(subsystem_config, SubsystemPorts{.work_detection = &detector});
  std::string why;
  ASSERT_TRUE(vision->Start(&why)) << why;
  const std::string vision_address = vision->bound_address();

  // The function, using work detection by address.
  RemoteSubsystemsConfig neighbours;
  neighbours.work_detection = Endpoint{};
  neighbours.work_detection->address = vision_address;
  neighbours.work_detection->initial_backoff_s = 0.02;
  neighbours.work_detection->max_backoff_s = 0.1;
  RemoteSubsystems remote = ConnectRemoteSubsystems(neighbours);
  DetectingRunner runner(*remote.work_detection);
  FunctionServerConfig function_config;
  function_config.listen.address = "127.0.0.1:0";
  function_config.journal_path = dir.file("journal");
  FunctionServer server(function_config);
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  hm::CommandIntake intake(hm::IntakeConfig{}, frames, runner, server, clock);
  ASSERT_TRUE(server.Start(intake, &why)) << why;

  // The line controller.
  Endpoint function_endpoint;
  function_endpoint.address = server.bound_address();
  FunctionClient upper(function_endpoint);
  Inbox inbox;
  hi::Subscription watch = upper.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
  hi::CallOptions call;
  call.timeout_s = 5;

  // 1. A pick that works.
  ASSERT_EQ(upper.Send(Command(1), call).value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  EXPECT_TRUE(inbox.at(0).success);
  EXPECT_EQ(detector.last_area, Command(1).work_area);

  // 2. The detector is killed while the command waits for it: the command fails naming work detection.
  detector.hold = true;
  ASSERT_EQ(upper.Send(Command(2), call).value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(detector.WaitEntered());
  auto stopping = std::async(std::launch::async, [&] { vision->Stop(); });
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 2; }));
  detector.Release();
  stopping.get();
  vision.reset();
  const hi::WorkResult failed = inbox.at(1);
  EXPECT_EQ(failed.command_id, 2u);
  EXPECT_FALSE(failed.success);
  ASSERT_EQ(failed.errors.size(), 1u);
  EXPECT_EQ(failed.errors[0].subsystem_id, hi::subsystem::kWorkDetection);
  EXPECT_NE(failed.errors[0].message.find("work-detection at " + vision_address + " is unavailable"),
            std::string::npos)
      << failed.errors[0].message;

  // 3. The vision PC comes back on its address: after reconnection the next pick works again.
  FakeWorkDetection restarted_detector;
  SubsystemServerConfig again = subsystem_config;
  again.listen.address = vision_address;
  SubsystemServer restarted(again, {.work_detection = &restarted_detector});
  ASSERT_TRUE(restarted.Start(&why)) << why;
  bool succeeded = false;
  for (hi::CommandId id = 3; id < 200 && !succeeded; ++id) {
    ASSERT_EQ(upper.Send(Command(id), call).value->response, hi::WorkCommandResponse::kReceived);
    const size_t expected = inbox.size() + 1;
    ASSERT_TRUE(Eventually([&] { return inbox.size() == expected; }));
    succeeded = inbox.at(expected - 1).success;
    if (!succeeded) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(succeeded);
  watch.Reset();
  intake.WaitIdle();
  server.Stop();
}

}  // namespace
}  // namespace hcm::transport
