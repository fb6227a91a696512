#include "hcm/transport/function_client.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "convert.hpp"
#include "grpc_common.hpp"
#include "hcm/v1/function.grpc.pb.h"

namespace hi = hcm::interface;

namespace hcm::transport {

namespace pb = ::hcm::v1;

struct FunctionClient::Impl {
  Endpoint endpoint;
  std::string who;
  std::shared_ptr<grpc::Channel> channel;
  std::unique_ptr<pb::ManipulationFunction::Stub> stub;

  std::mutex dedup_mutex;
  std::map<std::string, std::set<std::uint64_t>> delivered;  // journal id → sequences taken by a callback
  std::atomic<std::uint64_t> connects{0};
  std::atomic<std::uint64_t> duplicates{0};

  bool Delivered(const std::string& journal_id, std::uint64_t sequence) {
    std::lock_guard lock(dedup_mutex);
    return delivered[journal_id].count(sequence) != 0;
  }
  void MarkDelivered(const std::string& journal_id, std::uint64_t sequence) {
    std::lock_guard lock(dedup_mutex);
    delivered[journal_id].insert(sequence);
  }

  void Acknowledge(hi::CommandId id) {
    grpc::ClientContext context;
    detail::PrepareContext(context, endpoint, 5.0);
    pb::AcknowledgeWorkResultRequest request;
    request.set_command_id(id);
    pb::AcknowledgeWorkResultResponse response;
    // A lost acknowledgement is harmless: the server resends the result and Claim() drops it, then it is
    // acknowledged again.
    (void)stub->AcknowledgeWorkResult(&context, request, &response);
  }
};

namespace {

// One WatchResults subscription: a thread that keeps the stream open.
struct Watch {
  std::shared_ptr<FunctionClient::Impl> client;
  WorkResultCallback callback;
  WatchRefusedCallback on_refused;
  std::mutex mutex;
  std::condition_variable cv;
  bool stop = false;
  grpc::ClientContext* context = nullptr;  // the open stream's, for cancellation
  std::thread thread;

  // Refusals that retrying cannot change (a wrong or missing token, not a function server).
  static bool Refused(const grpc::Status& status) {
    const grpc::StatusCode code = status.error_code();
    return code == grpc::StatusCode::UNAUTHENTICATED || code == grpc::StatusCode::PERMISSION_DENIED ||
           code == grpc::StatusCode::UNIMPLEMENTED;
  }

  void Run() {
    double backoff = client->endpoint.initial_backoff_s;
    while (true) {
      grpc::ClientContext context;
      if (!client->endpoint.bearer_token.empty()) {
        context.AddMetadata("authorization", "Bearer " + client->endpoint.bearer_token);
      }
      context.set_wait_for_ready(true);  // wait for the server to come (back) instead of failing at once
      {
        std::lock_guard lock(mutex);
        if (stop) return;
        this->context = &context;
      }
      auto reader = client->stub->WatchWorkResults(&context, pb::WatchWorkResultsRequest());
      reader->WaitForInitialMetadata();
      if (context.GetServerInitialMetadata().count("hcm-journal-id") != 0) ++client->connects;
      pb::WorkResultDelivery delivery;
      while (reader->Read(&delivery)) {
        hi::WorkResult result;
        hi::ValidationReport report;
        convert::FromProto(delivery.result(), &result, report, "/result");
        if (client->Delivered(delivery.journal_id(), delivery.sequence())) {
          ++client->duplicates;
        } else if (callback(result)) {
          client->MarkDelivered(delivery.journal_id(), delivery.sequence());
        } else {
          continue;  // declined: stays unacknowledged
        }
        client->Acknowledge(result.command_id);
        backoff = client->endpoint.initial_backoff_s;
      }
      const grpc::Status status = reader->Finish();
      std::unique_lock lock(mutex);
      this->context = nullptr;  // this stream's context ends with this iteration: Cancel must not touch it
      if (Refused(status)) {
        lock.unlock();
        if (on_refused) on_refused(detail::FromGrpc(status, client->who, 0.0, false));
        return;
      }
      if (stop) return;
      cv.wait_for(lock, std::chrono::duration<double>(backoff), [&] { return stop; });
      if (stop) return;
      backoff = std::min(backoff * 1.6, client->endpoint.max_backoff_s);
    }
  }

  void Cancel() {
    {
      std::lock_guard lock(mutex);
      stop = true;
      if (context) context->TryCancel();
    }
    cv.notify_all();
    if (thread.joinable()) thread.join();
  }
};

}  // namespace

FunctionClient::FunctionClient(Endpoint endpoint) : impl_(std::make_shared<Impl>()) {
  std::string why;
  if (!endpoint.IsValid(&why)) throw std::invalid_argument("FunctionClient: " + why);
  impl_->endpoint = std::move(endpoint);
  impl_->who = "the function at " + impl_->endpoint.address;
  impl_->channel = detail::MakeChannel(impl_->endpoint, &why);
  if (!impl_->channel) throw std::invalid_argument("FunctionClient: " + why);
  impl_->stub = pb::ManipulationFunction::NewStub(impl_->channel);
}

FunctionClient::~FunctionClient() = default;

hi::CallResult<hi::CommandReception> FunctionClient::Send(const hi::WorkCommand& command,
                                                          const hi::CallOptions& options) {
  using R = hi::CallResult<hi::CommandReception>;
  if (options.cancel.cancelled())
    return R::Error(hi::CallStatus::Code::kCancelled, "cancelled by the caller");
  pb::WorkCommand request;
  convert::ToProto(command, &request);
  pb::WorkCommandReception response;
  grpc::ClientContext context;
  detail::PrepareContext(context, impl_->endpoint, options.timeout_s);
  const detail::CancelWatch watch(context, options.cancel);
  const grpc::Status status = impl_->stub->SendWorkCommand(&context, request, &response);
  if (!status.ok()) {
    hi::CallStatus s = detail::FromGrpc(status, impl_->who, options.timeout_s, options.cancel.cancelled());
    // Whether the command may have reached the function: a deadline with the connection up may come after
    // the server took it; a call that never had a connection (or that the server refused) did not.
    const bool connected = impl_->channel->GetState(false) == GRPC_CHANNEL_READY;
    if (s.code == hi::CallStatus::Code::kTimeout && !connected) {
      s.code = hi::CallStatus::Code::kUnavailable;
      s.message += " (no connection: command " + std::to_string(command.command_id) + " was not sent)";
    } else if (s.code == hi::CallStatus::Code::kTimeout) {
      s.message += "; the function may have received command " + std::to_string(command.command_id) +
                   ": its result, if any, comes on the result stream";
    } else if (s.code == hi::CallStatus::Code::kUnavailable) {
      s.message += " (command " + std::to_string(command.command_id) + " was not received)";
    }
    return {std::move(s), std::nullopt};
  }
  hi::CommandReception reception;
  hi::ValidationReport report;
  convert::FromProto(response, &reception, report);
  if (!report.ok()) {
    return R::Error(hi::CallStatus::Code::kInternal,
                    impl_->who + " sent an invalid answer: " + report.ToString());
  }
  return R::Ok(std::move(reception));
}

hi::CommandReception FunctionClient::SendWorkCommand(const hi::WorkCommand& command) {
  hi::CallResult<hi::CommandReception> result = Send(command, hi::CallOptions{});
  if (result.ok()) return *result.value;
  return {hi::WorkCommandResponse::kFatalError,
          std::string(hi::ToString(result.status.code)) + ": " + result.status.message,
          result.status.code == hi::CallStatus::Code::kTimeout};
}

hi::CallResult<hi::RecoveryOutcome> FunctionClient::Recover(const hi::CallOptions& options) {
  using R = hi::CallResult<hi::RecoveryOutcome>;
  if (options.cancel.cancelled())
    return R::Error(hi::CallStatus::Code::kCancelled, "cancelled by the caller");
  grpc::ClientContext context;
  detail::PrepareContext(context, impl_->endpoint, options.timeout_s);
  const detail::CancelWatch watch(context, options.cancel);
  pb::RecoverResponse response;
  const grpc::Status status = impl_->stub->Recover(&context, pb::RecoverRequest(), &response);
  if (!status.ok())
    return {detail::FromGrpc(status, impl_->who, options.timeout_s, options.cancel.cancelled()),
            std::nullopt};
  return R::Ok({response.recovered(), response.message()});
}

hi::RecoveryOutcome FunctionClient::RequestRecovery() {
  hi::CallResult<hi::RecoveryOutcome> result = Recover(hi::CallOptions{});
  if (result.ok()) return *result.value;
  return {false, std::string(hi::ToString(result.status.code)) + ": " + result.status.message};
}

hi::Subscription FunctionClient::WatchResults(WorkResultCallback callback, WatchRefusedCallback on_refused) {
  auto watch = std::make_shared<Watch>();
  watch->client = impl_;
  watch->callback = std::move(callback);
  watch->on_refused = std::move(on_refused);
  watch->thread = std::thread([raw = watch.get()] { raw->Run(); });
  return hi::Subscription([watch] { watch->Cancel(); });
}

std::uint64_t FunctionClient::stream_connects() const { return impl_->connects; }
std::uint64_t FunctionClient::duplicates_dropped() const { return impl_->duplicates; }

}  // namespace hcm::transport
