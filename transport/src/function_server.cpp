#include "hcm/transport/function_server.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <iostream>
#include <mutex>

#include "convert.hpp"
#include "grpc_common.hpp"
#include "hcm/interface/subsystem_ids.hpp"
#include "hcm/transport/result_journal.hpp"
#include "hcm/v1/function.grpc.pb.h"

namespace hi = hcm::interface;

namespace hcm::transport {

namespace pb = ::hcm::v1;

void FunctionServerConfig::DefaultLog(const std::string& line) {
  std::cerr << "hcm function server: " << line << std::endl;
}

bool FunctionServerConfig::IsValid(std::string* why) const {
  if (journal_path.empty()) {
    if (why) *why = "the function server needs a journal_path (results must survive a restart)";
    return false;
  }
  return listen.IsValid(why);
}

struct FunctionServer::Impl final : public pb::ManipulationFunction::Service {
  explicit Impl(FunctionServerConfig c) : config(std::move(c)) {}

  grpc::Status SendWorkCommand(grpc::ServerContext* context, const pb::WorkCommand* request,
                               pb::WorkCommandReception* response) override {
    if (grpc::Status auth = detail::CheckAuth(*context, config.listen.bearer_token); !auth.ok()) return auth;
    hi::WorkCommand command;
    hi::ValidationReport report;
    convert::FromProto(*request, &command, report);
    // Shape problems make the message unreadable as a WorkCommand: rejected here. Everything else (FrameIds,
    // areas, properties) is the function's to judge: it receives the command and fails it with a result.
    if (!report.ok()) return detail::InvalidArgument(report);
    hi::ManipulationFunctionPort* port = function.load();
    if (port == nullptr) return {grpc::StatusCode::UNAVAILABLE, "the function is not started"};
    convert::ToProto(Receive(*port, command), response);
    return grpc::Status::OK;
  }

  // The reception is journaled before the function sees the command, so that a `received` answer survives
  // a crash (the restarted server then gives the command its one result); a journal that cannot be written
  // refuses the command rather than promise a result it could lose.
  hi::CommandReception Receive(hi::ManipulationFunctionPort& port, const hi::WorkCommand& command) {
    std::string why;
    if (!journal.RecordReception(command.command_id, &why)) {
      NoteJournalHealth();
      return {hi::WorkCommandResponse::kFatalError,
              "not accepted: the result journal cannot be written (" + why +
                  "); work commands are refused until it can be, so that no result is lost"};
    }
    NoteJournalHealth();
    hi::CommandReception reception = port.SendWorkCommand(command);
    if (reception.response != hi::WorkCommandResponse::kReceived)
      journal.WithdrawReception(command.command_id);
    return reception;
  }

  // Every command an earlier process received and did not finish gets its one result: failed, naming the
  // restart (the work is not resumed: the cell may have changed meanwhile).
  void ResultsForInterruptedCommands() {
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    for (const InterruptedCommand& c : journal.interrupted()) {
      hi::WorkResult result;
      result.command_id = c.command_id;
      result.success = false;
      result.cycle_time = std::max(0.0, now - c.received_unix_s);
      result.errors.push_back(
          {hi::subsystem::kManipulationFunction,
           "the function was restarted before command " + std::to_string(c.command_id) +
               " finished (its process ended); the work was not resumed: check the cell before sending it "
               "again"});
      Publish(result);
    }
  }

  // Logs when the journal stops or starts taking records again.
  void NoteJournalHealth() {
    const JournalHealth health = journal.health();
    if (health.writable == journal_writable.exchange(health.writable)) return;
    if (!config.log) return;
    if (health.writable) {
      config.log("result journal '" + config.journal_path + "' is writable again; accepting work commands");
    } else {
      config.log(health.failure + "; " + std::to_string(health.unwritten) +
                 " record(s) kept in memory, work commands refused until the journal can be written");
    }
  }

  grpc::Status WatchWorkResults(grpc::ServerContext* context, const pb::WatchWorkResultsRequest*,
                                grpc::ServerWriter<pb::WorkResultDelivery>* writer) override {
    if (grpc::Status auth = detail::CheckAuth(*context, config.listen.bearer_token); !auth.ok()) return auth;
    const std::string journal_id = journal.id();
    context->AddInitialMetadata("hcm-journal-id", journal_id);  // tells the client the stream is open
    writer->SendInitialMetadata();
    std::uint64_t sent = 0;
    std::uint64_t seen_version = 0;
    while (true) {
      {
        std::lock_guard lock(mutex);
        seen_version = version;
      }
      for (const JournalEntry& entry : journal.Unacknowledged(sent)) {
        pb::WorkResultDelivery delivery;
        convert::ToProto(entry.result, delivery.mutable_result());
        delivery.set_sequence(entry.sequence);
        delivery.set_journal_id(journal_id);
        if (!writer->Write(delivery)) return {grpc::StatusCode::CANCELLED, "the client went away"};
        sent = entry.sequence;
      }
      std::unique_lock lock(mutex);
      // Woken by a new result or Stop; the timeout only bounds how late a cancelled client is noticed.
      cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return stopping || version != seen_version; });
      if (stopping) return {grpc::StatusCode::UNAVAILABLE, "the function server is shutting down"};
      if (context->IsCancelled()) return {grpc::StatusCode::CANCELLED, "cancelled by the client"};
    }
  }

  grpc::Status AcknowledgeWorkResult(grpc::ServerContext* context,
                                     const pb::AcknowledgeWorkResultRequest* request,
                                     pb::AcknowledgeWorkResultResponse* response) override {
    if (grpc::Status auth = detail::CheckAuth(*context, config.listen.bearer_token); !auth.ok()) return auth;
    response->set_acknowledged(journal.Acknowledge(request->command_id()));
    NoteJournalHealth();
    return grpc::Status::OK;
  }

  grpc::Status Recover(grpc::ServerContext* context, const pb::RecoverRequest*,
                       pb::RecoverResponse* response) override {
    if (grpc::Status auth = detail::CheckAuth(*context, config.listen.bearer_token); !auth.ok()) return auth;
    hi::ManipulationFunctionPort* port = function.load();
    if (port == nullptr) return {grpc::StatusCode::UNAVAILABLE, "the function is not started"};
    const hi::RecoveryOutcome outcome = port->RequestRecovery();
    response->set_recovered(outcome.recovered);
    response->set_message(outcome.message);
    return grpc::Status::OK;
  }

  void Publish(const hi::WorkResult& result) {
    journal.Append(result);
    if (journal.health().writable) {
      ++journaled;
    } else {
      ++failures;
    }
    NoteJournalHealth();
    {
      std::lock_guard lock(mutex);
      ++version;
    }
    cv.notify_all();
  }

  FunctionServerConfig config;
  ResultJournal journal;
  std::atomic<hi::ManipulationFunctionPort*> function{nullptr};
  std::unique_ptr<grpc::Server> server;
  std::string bound;
  std::mutex mutex;
  std::condition_variable cv;
  std::uint64_t version = 0;
  bool stopping = false;
  std::atomic<std::uint64_t> journaled{0};
  std::atomic<std::uint64_t> failures{0};
  std::atomic<bool> journal_writable{true};
};

FunctionServer::FunctionServer(FunctionServerConfig config)
    : impl_(std::make_unique<Impl>(std::move(config))) {}

FunctionServer::~FunctionServer() { Stop(); }

bool FunctionServer::Start(hi::ManipulationFunctionPort& function, std::string* why) {
  if (impl_->server) {
    if (why) *why = "the function server is already running on " + impl_->bound;
    return false;
  }
  if (!impl_->config.IsValid(why)) return false;
  if (!impl_->journal.is_open()) {
    if (!impl_->journal.Open(impl_->config.journal_path, why)) return false;
    impl_->ResultsForInterruptedCommands();
  }
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = false;
  }
  impl_->function = &function;
  impl_->server = detail::StartServer(impl_->config.listen, {impl_.get()}, &impl_->bound, why);
  if (!impl_->server) {
    impl_->function = nullptr;
    return false;
  }
  return true;
}

void FunctionServer::Stop() {
  if (!impl_->server) return;
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stopping = true;
  }
  impl_->cv.notify_all();
  impl_->server->Shutdown(std::chrono::system_clock::now() + std::chrono::milliseconds(200));
  impl_->server->Wait();
  impl_->server.reset();
  impl_->function = nullptr;
  impl_->bound.clear();
}

std::string FunctionServer::bound_address() const { return impl_->bound; }

void FunctionServer::SendWorkResult(const hi::WorkResult& result) { impl_->Publish(result); }

std::uint64_t FunctionServer::results_journaled() const { return impl_->journaled; }
std::uint64_t FunctionServer::journal_failures() const { return impl_->failures; }

}  // namespace hcm::transport
