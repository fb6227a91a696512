// FunctionServer + FunctionClient over real loopback sockets, with the real CommandIntake in front of a test
// WorkRunner: commands in, results streamed back exactly once (journal), busy under concurrency.
#include "hcm/transport/function_server.hpp"

#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <barrier>
#include <cmath>
#include <filesystem>
#include <map>

#include "hcm/manipulation/command_intake.hpp"
#include "hcm/transport/function_client.hpp"
#include "hcm/transport/result_journal.hpp"
#include "hcm/v1/function.grpc.pb.h"
#include "test_util.hpp"

namespace hi = hcm::interface;

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;
namespace hm = hcm::manipulation;
namespace pb = ::hcm::v1;

// Succeeds every command; can hold the worker until released.
class TestRunner final : public hm::WorkRunner {
 public:
  hm::WorkOutcome Run(const hm::AcceptedCommand&, const hi::CancellationToken& cancel) override {
    std::unique_lock lock(mutex_);
    running_ = true;
    cv_.notify_all();
    cv_.wait(lock, [&] { return !hold_ || cancel.cancelled(); });
    running_ = false;
    return {true, {}, false};
  }
  void Hold() {
    std::lock_guard lock(mutex_);
    hold_ = true;
  }
  void Release() {
    std::lock_guard lock(mutex_);
    hold_ = false;
    cv_.notify_all();
  }
  bool WaitRunning() {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(20), [&] { return running_; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool hold_ = false;
  bool running_ = false;
};

// Collects results handed to a callback, thread-safely.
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
  std::vector<hi::CommandId> ids() {
    std::lock_guard lock(mutex);
    std::vector<hi::CommandId> out;
    for (const auto& r : results) out.push_back(r.command_id);
    return out;
  }
  std::mutex mutex;
  std::vector<hi::WorkResult> results;
};

// A function server with an intake behind it, on a free loopback port (or the given address).
struct Cell {
  explicit Cell(const std::string& journal, const std::string& address = "127.0.0.1:0")
      : server(Config(journal, address)), intake(hm::IntakeConfig{}, frames, runner, server, clock) {
    std::string why;
    started = server.Start(intake, &why);
    EXPECT_TRUE(started) << why;
  }
  ~Cell() {
    runner.Release();
    intake.WaitIdle();
    server.Stop();
  }
  static FunctionServerConfig Config(const std::string& journal, const std::string& address) {
    FunctionServerConfig c;
    c.listen.address = address;
    c.journal_path = journal;
    return c;
  }
  Endpoint endpoint() const {
    Endpoint e;
    e.address = server.bound_address();
    e.initial_backoff_s = 0.02;
    e.max_backoff_s = 0.2;
    return e;
  }

  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  TestRunner runner;
  FunctionServer server;
  hm::CommandIntake intake;
  bool started = false;
};

hi::CallOptions Timeout(double s) {
  hi::CallOptions o;
  o.timeout_s = s;
  return o;
}

TEST(TransportFunctionServer, CommandOverGrpcIsReceivedAndItsResultStreamedBack) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  FunctionClient client(cell.endpoint());
  Inbox inbox;
  hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });

  auto reception = client.Send(Command(7), Timeout(5));
  ASSERT_TRUE(reception.ok()) << reception.status.message;
  EXPECT_EQ(reception.value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  EXPECT_EQ(inbox.results[0].command_id, 7u);
  EXPECT_TRUE(inbox.results[0].success);
  EXPECT_GE(inbox.results[0].cycle_time, 0.0);
  watch.Reset();
  EXPECT_EQ(cell.server.results_journaled(), 1u);
  EXPECT_EQ(cell.server.journal_failures(), 0u);
}

TEST(TransportFunctionServer, UnreadableCommandIsInvalidArgumentNamingTheField) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  auto stub = pb::ManipulationFunction::NewStub(
      grpc::CreateChannel(cell.server.bound_address(), grpc::InsecureChannelCredentials()));
  pb::WorkCommand request;
  request.set_command_id(4);
  request.set_workpiece_type_id(2);
  pb::WorkCommandReception response;
  grpc::ClientContext context;
  const grpc::Status status = stub->SendWorkCommand(&context, request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(status.error_message(), "/workArea: missing mandatory field 'workArea'");
  EXPECT_FALSE(cell.intake.busy());
}

TEST(TransportFunctionServer, ReadableButInvalidCommandIsReceivedAndFailedListingTheProblem) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  FunctionClient client(cell.endpoint());
  Inbox inbox;
  hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
  hi::WorkCommand command = Command(11);
  command.work_area.start.position[1] = std::nan("");
  auto reception = client.Send(command, Timeout(5));
  ASSERT_TRUE(reception.ok()) << reception.status.message;
  EXPECT_EQ(reception.value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  const hi::WorkResult& r = inbox.results[0];
  EXPECT_FALSE(r.success);
  ASSERT_FALSE(r.errors.empty());
  EXPECT_EQ(r.errors[0].subsystem_id, hi::subsystem::kUpperApplication);
  EXPECT_NE(r.errors[0].message.find("/workArea/start/position/1: NaN is not a coordinate"),
            std::string::npos)
      << r.errors[0].message;
}

TEST(TransportFunctionServer, ClientThatReconnectsReceivesEveryResultExactlyOnce) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  FunctionClient first(cell.endpoint());
  Inbox seen_first;
  {
    hi::Subscription watch = first.WatchResults([&](const hi::WorkResult& r) { return seen_first.Add(r); });
    for (hi::CommandId id = 1; id <= 3; ++id) {
      ASSERT_EQ(first.Send(Command(id), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
      cell.intake.WaitIdle();
    }
    ASSERT_TRUE(Eventually([&] { return seen_first.size() == 3; }));
  }  // disconnects
  // Results produced while no client listens wait in the journal.
  for (hi::CommandId id = 4; id <= 6; ++id) {
    ASSERT_EQ(first.Send(Command(id), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
    cell.intake.WaitIdle();
  }
  Inbox seen_again;
  hi::Subscription watch = first.WatchResults([&](const hi::WorkResult& r) { return seen_again.Add(r); });
  ASSERT_TRUE(Eventually([&] { return seen_again.size() == 3; }));
  // One more, live, on the reconnected stream.
  ASSERT_EQ(first.Send(Command(7), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(Eventually([&] { return seen_again.size() == 4; }));
  watch.Reset();
  EXPECT_EQ(seen_first.ids(), (std::vector<hi::CommandId>{1, 2, 3}));
  EXPECT_EQ(seen_again.ids(), (std::vector<hi::CommandId>{4, 5, 6, 7}));
  EXPECT_EQ(first.duplicates_dropped(), 0u);
  EXPECT_EQ(first.stream_connects(), 2u);
}

TEST(TransportFunctionServer, UnacknowledgedResultIsResentAndDeduplicatedByTheClient) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  FunctionClient client(cell.endpoint());
  ASSERT_EQ(client.Send(Command(21), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  cell.intake.WaitIdle();
  // A raw reader that reads without acknowledging, twice: the server resends the same journal entry.
  auto stub = pb::ManipulationFunction::NewStub(
      grpc::CreateChannel(cell.server.bound_address(), grpc::InsecureChannelCredentials()));
  std::uint64_t sequences[2] = {0, 0};
  for (auto& sequence : sequences) {
    grpc::ClientContext context;
    auto reader = stub->WatchWorkResults(&context, pb::WatchWorkResultsRequest());
    pb::WorkResultDelivery delivery;
    ASSERT_TRUE(reader->Read(&delivery));
    EXPECT_EQ(delivery.result().command_id(), 21u);
    sequence = delivery.sequence();
    context.TryCancel();
    (void)reader->Finish();
  }
  EXPECT_EQ(sequences[0], sequences[1]);
  // The library client sees it once and acknowledges it.
  Inbox inbox;
  {
    hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
    ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  }
  grpc::ClientContext context;
  pb::AcknowledgeWorkResultRequest ack;
  ack.set_command_id(21);
  pb::AcknowledgeWorkResultResponse acked;
  ASSERT_TRUE(stub->AcknowledgeWorkResult(&context, ack, &acked).ok());
  EXPECT_FALSE(acked.acknowledged()) << "the client library had acknowledged it already";
}

TEST(TransportFunctionServer, RestartedServerDeliversJournaledResultsExactlyOnce) {
  TempDir dir;
  const std::string journal = dir.file("journal");
  std::string address;
  {
    Cell cell(journal);
    address = cell.server.bound_address();
    FunctionClient client(cell.endpoint());
    for (hi::CommandId id = 31; id <= 33; ++id) {
      ASSERT_EQ(client.Send(Command(id), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
      cell.intake.WaitIdle();
    }
  }  // the server goes down with three results nobody has seen
  Cell restarted(journal, address);
  ASSERT_TRUE(restarted.started);
  FunctionClient client(restarted.endpoint());
  Inbox inbox;
  {
    hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
    ASSERT_TRUE(Eventually([&] { return inbox.size() == 3; }));
  }
  EXPECT_EQ(inbox.ids(), (std::vector<hi::CommandId>{31, 32, 33}));
  // All acknowledged: a third server on the journal has nothing to deliver.
  ResultJournal reread;
  restarted.server.Stop();
  std::string why;
  // The journal file is still held open by `restarted`'s server; a second reader only replays it.
  ASSERT_TRUE(reread.Open(journal, &why)) << why;
  EXPECT_TRUE(reread.Unacknowledged().empty());
  EXPECT_EQ(reread.last_sequence(), 3u);
}

TEST(TransportFunctionServer, FiftyConcurrentClientsGetExactlyOneReceivedAndTheRestBusy) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  cell.runner.Hold();
  constexpr int kClients = 50;
  std::vector<std::unique_ptr<FunctionClient>> clients;
  for (int i = 0; i < kClients; ++i) clients.push_back(std::make_unique<FunctionClient>(cell.endpoint()));
  std::vector<hi::CallResult<hi::CommandReception>> answers(kClients);
  std::barrier start(kClients);
  std::vector<std::thread> threads;
  for (int i = 0; i < kClients; ++i) {
    threads.emplace_back([&, i] {
      start.arrive_and_wait();
      answers[i] = clients[i]->Send(Command(100 + i), Timeout(10));
    });
  }
  for (auto& t : threads) t.join();  // no deadlock: every call returns
  int received = 0, busy = 0;
  hi::CommandId accepted = 0;
  for (int i = 0; i < kClients; ++i) {
    ASSERT_TRUE(answers[i].ok()) << answers[i].status.message;
    if (answers[i].value->response == hi::WorkCommandResponse::kReceived) {
      ++received;
      accepted = 100 + i;
    } else if (answers[i].value->response == hi::WorkCommandResponse::kBusy) {
      ++busy;
      EXPECT_FALSE(answers[i].value->message.empty());
    }
  }
  EXPECT_EQ(received, 1);
  EXPECT_EQ(busy, kClients - 1);
  Inbox inbox;
  hi::Subscription watch = clients[0]->WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
  cell.runner.Release();
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  EXPECT_EQ(inbox.results[0].command_id, accepted);
  // Idle again: the next command is received.
  EXPECT_EQ(clients[1]->Send(Command(200), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
}

TEST(TransportFunctionServer, UnreachableFunctionIsUnavailableAndThePortSaysFatal) {
  Endpoint endpoint;
  endpoint.address = "127.0.0.1:1";  // nothing listens on port 1
  FunctionClient client(endpoint);
  auto result = client.Send(Command(1), Timeout(2));
  EXPECT_EQ(result.status.code, hi::CallStatus::Code::kUnavailable);
  EXPECT_NE(result.status.message.find("the function at 127.0.0.1:1 is unavailable"), std::string::npos)
      << result.status.message;
  const hi::CommandReception reception = client.SendWorkCommand(Command(1));
  EXPECT_EQ(reception.response, hi::WorkCommandResponse::kFatalError);
  EXPECT_NE(reception.message.find("unavailable"), std::string::npos);
}

// Issue: `received`, then kill -9 two seconds later: after the restart the command's result never came.
TEST(TransportFunctionServer, CommandReceivedBeforeACrashGetsOneFailedResultAfterTheRestart) {
  TempDir dir;
  const std::string journal = dir.file("journal");
  const std::string at_crash = dir.file("journal-at-crash");
  {
    Cell cell(journal);
    cell.runner.Hold();
    FunctionClient client(cell.endpoint());
    ASSERT_EQ(client.Send(Command(201), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
    ASSERT_TRUE(cell.runner.WaitRunning());
    // What the disk holds when the process is killed now.
    std::filesystem::copy_file(journal, at_crash);
  }
  Cell restarted(at_crash);
  ASSERT_TRUE(restarted.started);
  FunctionClient client(restarted.endpoint());
  Inbox inbox;
  hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  const hi::WorkResult& r = inbox.results[0];
  EXPECT_EQ(r.command_id, 201u);
  EXPECT_FALSE(r.success);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].subsystem_id, hi::subsystem::kManipulationFunction);
  EXPECT_EQ(r.errors[0].message,
            "the function was restarted before command 201 finished (its process ended); the work was not "
            "resumed: check the cell before sending it again");
  EXPECT_GE(r.cycle_time, 0.0);
  // Busy answers promise nothing: withdrawn, so no restart result for them.
  restarted.runner.Hold();
  ASSERT_EQ(client.Send(Command(202), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(restarted.runner.WaitRunning());
  EXPECT_EQ(client.Send(Command(203), Timeout(5)).value->response, hi::WorkCommandResponse::kBusy);
  restarted.runner.Release();
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 2; }));
  watch.Reset();
  restarted.server.Stop();
  ResultJournal reread;
  ASSERT_TRUE(reread.Open(at_crash, nullptr));
  EXPECT_TRUE(reread.interrupted().empty());
  EXPECT_EQ(inbox.ids(), (std::vector<hi::CommandId>{201, 202}));
}

// Issue: 200,000 duplicate properties made a 25.7 MB result that no client could receive (RESOURCE_EXHAUSTED)
// and the next results never arrived.
TEST(TransportFunctionServer, AHugeFailedResultIsBoundedAndTheNextResultsStillArrive) {
  TempDir dir;
  Cell cell(dir.file("journal"));
  FunctionClient client(cell.endpoint());
  Inbox inbox;
  hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
  hi::WorkCommand hostile = Command(301);
  hostile.properties.assign(200000, {"grasp", "vacuum"});
  ASSERT_EQ(client.Send(hostile, Timeout(30)).value->response, hi::WorkCommandResponse::kReceived);
  cell.intake.WaitIdle();
  for (hi::CommandId id = 302; id <= 304; ++id) {
    ASSERT_EQ(client.Send(Command(id), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
    cell.intake.WaitIdle();
  }
  ASSERT_TRUE(Eventually([&] { return inbox.size() == 4; }));
  EXPECT_EQ(inbox.ids(), (std::vector<hi::CommandId>{301, 302, 303, 304}));
  const hi::WorkResult& r = inbox.results[0];
  EXPECT_FALSE(r.success);
  ASSERT_FALSE(r.errors.empty());
  EXPECT_LE(r.errors.size(), ResultLimits{}.max_errors);
  for (const hi::ErrorInfo& e : r.errors) EXPECT_LE(e.message.size(), ResultLimits{}.max_message_bytes);
}

// Issue: with the journal on a full disk, results silently went to memory only, acknowledgements were lost
// and the journal was left torn.
TEST(TransportFunctionServer, AFullDiskRefusesNewCommandsUntilTheJournalHasRoomAgain) {
  TempDir dir;
  const std::string journal = dir.file("journal");
  std::vector<std::string> log;
  std::mutex log_mutex;
  FunctionServerConfig config = Cell::Config(journal, "127.0.0.1:0");
  config.log = [&](const std::string& line) {
    std::lock_guard lock(log_mutex);
    log.push_back(line);
  };
  FunctionServer server(config);
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  TestRunner runner;
  hm::CommandIntake intake(hm::IntakeConfig{}, frames, runner, server, clock);
  std::string why;
  ASSERT_TRUE(server.Start(intake, &why)) << why;
  Endpoint endpoint;
  endpoint.address = server.bound_address();
  FunctionClient client(endpoint);
  runner.Hold();
  ASSERT_EQ(client.Send(Command(1), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  ASSERT_TRUE(runner.WaitRunning());
  Inbox inbox;
  {
    FileSizeLimit full(std::filesystem::file_size(journal) + 10);
    runner.Release();  // its result does not fit
    ASSERT_TRUE(Eventually([&] { return server.journal_failures() == 1u; }));
    const auto refused = client.Send(Command(2), Timeout(5));
    ASSERT_TRUE(refused.ok()) << refused.status.message;
    EXPECT_EQ(refused.value->response, hi::WorkCommandResponse::kFatalError);
    EXPECT_EQ(refused.value->message,
              "not accepted: the result journal cannot be written (cannot write journal '" + journal +
                  "': File too large); work commands are refused until it can be, so "
                  "that no result is lost");
    // The result is still delivered (from memory) and its acknowledgement kept.
    hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) { return inbox.Add(r); });
    ASSERT_TRUE(Eventually([&] { return inbox.size() == 1; }));
  }  // room again
  ASSERT_EQ(client.Send(Command(3), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  server.Stop();
  {
    std::lock_guard lock(log_mutex);
    ASSERT_EQ(log.size(), 2u);
    EXPECT_EQ(log[0],
              "cannot write journal '" + journal +
                  "': File too large; 1 record(s) kept in memory, work commands refused until the journal "
                  "can be written");
    EXPECT_EQ(log[1], "result journal '" + journal + "' is writable again; accepting work commands");
  }
  ResultJournal reread;
  ASSERT_TRUE(reread.Open(journal, &why)) << why;
  const auto pending = reread.Unacknowledged();
  ASSERT_EQ(pending.size(), 1u) << "1 was acknowledged (durably, once there was room); 3 was not";
  EXPECT_EQ(pending[0].result.command_id, 3u);
  EXPECT_TRUE(reread.interrupted().empty());
  EXPECT_EQ(inbox.ids(), (std::vector<hi::CommandId>{1}));
}

// A transport failure before the command left says it was not received; the port form is fatalError
// without maybe_received.
TEST(TransportFunctionServer, SendWorkCommand_UnreachableFunctionSaysTheCommandWasNotReceived) {
  Endpoint endpoint;
  endpoint.address = "127.0.0.1:1";
  FunctionClient client(endpoint);
  auto result = client.Send(Command(4), Timeout(2));
  EXPECT_EQ(result.status.code, hi::CallStatus::Code::kUnavailable);
  EXPECT_NE(result.status.message.find("command 4 was not"), std::string::npos) << result.status.message;
  EXPECT_FALSE(client.SendWorkCommand(Command(4)).maybe_received);
}

// A function that takes the command but answers after the deadline: the client says the command may have
// been received (its result comes on the stream), not that the function is broken.
class SlowPort final : public hi::ManipulationFunctionPort {
 public:
  hi::CommandReception SendWorkCommand(const hi::WorkCommand&) override {
    ++calls;
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    return {};
  }
  std::atomic<int> calls{0};
};

TEST(TransportFunctionServer, SendWorkCommand_DeadlineAfterReceiptSaysItMayHaveBeenReceived) {
  TempDir dir;
  FunctionServer server(Cell::Config(dir.file("journal"), "127.0.0.1:0"));
  SlowPort port;
  std::string why;
  ASSERT_TRUE(server.Start(port, &why)) << why;
  Endpoint endpoint;
  endpoint.address = server.bound_address();
  FunctionClient client(endpoint);
  auto result = client.Send(Command(5), Timeout(0.3));
  EXPECT_EQ(result.status.code, hi::CallStatus::Code::kTimeout);
  EXPECT_NE(result.status.message.find("the function may have received command 5"), std::string::npos)
      << result.status.message;
  EXPECT_EQ(port.calls, 1);
  server.Stop();
}

// hcm's recovery operation over the network: fatal after a hardware fault until the cause is gone.
class FaultyRunner final : public hm::WorkRunner {
 public:
  hm::WorkOutcome Run(const hm::AcceptedCommand&, const hi::CancellationToken&) override {
    return {false, {{6, "the arm reported emergency-stop"}}, true};
  }
  bool Recover(std::string* why) override {
    if (!cleared) *why = "the arm still reports emergency-stop";
    return cleared;
  }
  std::atomic<bool> cleared{false};
};

TEST(TransportFunctionServer, RecoverLeavesTheFatalStateOverTheNetwork) {
  TempDir dir;
  FunctionServer server(Cell::Config(dir.file("journal"), "127.0.0.1:0"));
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  FaultyRunner runner;
  hm::CommandIntake intake(hm::IntakeConfig{}, frames, runner, server, clock);
  std::string why;
  ASSERT_TRUE(server.Start(intake, &why)) << why;
  Endpoint endpoint;
  endpoint.address = server.bound_address();
  FunctionClient client(endpoint);
  EXPECT_EQ(client.Send(Command(1), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  EXPECT_EQ(client.Send(Command(2), Timeout(5)).value->response, hi::WorkCommandResponse::kFatalError);
  auto recovery = client.Recover(Timeout(5));
  ASSERT_TRUE(recovery.ok()) << recovery.status.message;
  EXPECT_FALSE(recovery.value->recovered);
  EXPECT_EQ(recovery.value->message, "the arm still reports emergency-stop");
  runner.cleared = true;
  recovery = client.Recover(Timeout(5));
  ASSERT_TRUE(recovery.ok()) << recovery.status.message;
  EXPECT_TRUE(recovery.value->recovered);
  EXPECT_EQ(client.Send(Command(3), Timeout(5)).value->response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  server.Stop();
}

TEST(TransportFunctionServer, StartWithoutJournalIsRefused) {
  FunctionServer server(FunctionServerConfig{});
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  TestRunner runner;
  hm::CommandIntake intake(hm::IntakeConfig{}, frames, runner, server, clock);
  std::string why;
  EXPECT_FALSE(server.Start(intake, &why));
  EXPECT_EQ(why, "the function server needs a journal_path (results must survive a restart)");
}

}  // namespace
}  // namespace hcm::transport
