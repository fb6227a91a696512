#include "hcm/transport/remote_subsystems.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "convert.hpp"
#include "grpc_common.hpp"
#include "hcm/interface/validation.hpp"
#include "hcm/v1/subsystems.grpc.pb.h"

namespace hi = hcm::interface;

namespace hcm::transport {

namespace pb = ::hcm::v1;
using Code = hi::CallStatus::Code;

class RemoteChannel {
 public:
  RemoteChannel(const RemoteConfig& config, const char* subsystem) : endpoint(config.endpoint) {
    std::string why;
    if (!config.IsValid(&why)) throw std::invalid_argument(std::string(subsystem) + " client: " + why);
    channel = detail::MakeChannel(endpoint, &why);
    if (!channel) throw std::invalid_argument(std::string(subsystem) + " client: " + why);
    who = std::string(subsystem) + " at " + endpoint.address;
  }
  Endpoint endpoint;
  std::string who;
  std::shared_ptr<grpc::Channel> channel;
};

struct RemoteSurroundingMonitor::StreamState {
  std::atomic<std::uint64_t> connects{0};
  std::atomic<std::uint64_t> messages{0};
  std::atomic<std::uint64_t> gaps{0};
  std::atomic<std::uint64_t> invalid{0};
  StreamStats Snapshot() const { return {connects.load(), messages.load(), gaps.load(), invalid.load()}; }
};

namespace {

// A unary call to a subsystem. A call the caller has already cancelled is not sent; otherwise it runs under
// the caller's deadline and cancellation, and `decode` turns the response into the port's answer.
template <class Value, class Service, class Response, class Request, class Invoke, class DecodeFn>
hi::CallResult<Value> CallUnary(const RemoteChannel& channel, const hi::CallOptions& options,
                                const Request& request, Invoke&& invoke, DecodeFn&& decode) {
  if (options.cancel.cancelled())
    return {hi::CallStatus::Error(Code::kCancelled, "cancelled by the caller"), std::nullopt};
  Response response;
  grpc::ClientContext context;
  detail::PrepareContext(context, channel.endpoint, options.timeout_s);
  const detail::CancelWatch watch(context, options.cancel);
  auto stub = Service::NewStub(channel.channel);
  const grpc::Status status = invoke(*stub, &context, request, &response);
  if (!status.ok()) {
    return {detail::FromGrpc(status, channel.who, options.timeout_s, options.cancel.cancelled()),
            std::nullopt};
  }
  return decode(response);
}

// A subsystem's answer decoded and, when the client has a frame registry, validated against it.
template <class Value, class Proto>
hi::CallResult<Value> DecodeAnswer(const Proto& response, const RemoteChannel& channel,
                                   const RemoteConfig& config, const char* path = "") {
  Value value{};
  hi::ValidationReport report;
  convert::FromProto(response, &value, report, path);
  hi::ValidationContext context;
  context.frames = config.frames;
  if constexpr (requires { hi::Validate(value, context); }) {
    if (report.ok() && config.frames != nullptr) report.Append(hi::Validate(value, context));
  }
  if (!report.ok()) {
    return hi::CallResult<Value>::Error(Code::kInternal,
                                        channel.who + " sent an invalid answer: " + report.ToString());
  }
  return hi::CallResult<Value>::Ok(std::move(value));
}

// A stream message's meaning. The surrounding result's rules need no FrameIds (at least one IntrusionInfo,
// no contradicting categories): always checked, so an empty message never counts as a sign of life. A WS
// result's positions are checked against the registry when the client has one.
hi::ValidationReport ValidateStreamMessage(const hi::SurroundingRecognitionResult& result,
                                           const hi::FrameRegistry* frames) {
  hi::ValidationContext context;
  context.frames = frames;
  return hi::Validate(result, context);
}
hi::ValidationReport ValidateStreamMessage(const hi::WsRecognitionResult& result,
                                           const hi::FrameRegistry* frames) {
  if (frames == nullptr) return {};
  hi::ValidationContext context;
  context.frames = frames;
  return hi::Validate(result, context);
}

// One stream subscription: a thread that keeps the stream open and reconnects with backoff.
template <class Service, class Update, class Result>
class StreamWorker {
 public:
  using Callback = std::function<void(const Result&, double)>;
  StreamWorker(std::shared_ptr<RemoteChannel> channel, const hi::FrameRegistry* frames, Callback callback,
               std::shared_ptr<RemoteSurroundingMonitor::StreamState> stats)
      : channel_(std::move(channel)),
        frames_(frames),
        callback_(std::move(callback)),
        stats_(std::move(stats)),
        stub_(Service::NewStub(channel_->channel)) {}

  void Start() {
    thread_ = std::thread([this] { Run(); });
  }

  void Cancel() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
      if (context_) context_->TryCancel();
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

 private:
  void Run() {
    double backoff = channel_->endpoint.initial_backoff_s;
    while (true) {
      grpc::ClientContext context;
      if (!channel_->endpoint.bearer_token.empty()) {
        context.AddMetadata("authorization", "Bearer " + channel_->endpoint.bearer_token);
      }
      context.set_wait_for_ready(true);
      {
        std::lock_guard lock(mutex_);
        if (stop_) return;
        context_ = &context;
      }
      auto reader = stub_->Subscribe(&context, pb::SubscribeRequest());
      Update update;
      std::uint64_t last_sequence = 0;
      bool counted = false;
      while (reader->Read(&update)) {
        if (!counted) {
          counted = true;
          ++stats_->connects;
        }
        if (last_sequence != 0 && update.sequence() > last_sequence + 1) {
          stats_->gaps += update.sequence() - last_sequence - 1;
        }
        last_sequence = update.sequence();
        Result result;
        hi::ValidationReport report;
        convert::FromProto(update.result(), &result, report, "/result");
        if (report.ok()) report.Append(ValidateStreamMessage(result, frames_));
        if (!report.ok()) {
          ++stats_->invalid;
          continue;
        }
        ++stats_->messages;
        callback_(result, update.stamp_s());
        backoff = channel_->endpoint.initial_backoff_s;
      }
      (void)reader->Finish();
      std::unique_lock lock(mutex_);
      context_ = nullptr;
      if (stop_) return;
      cv_.wait_for(lock, std::chrono::duration<double>(backoff), [&] { return stop_; });
      if (stop_) return;
      backoff = std::min(backoff * 1.6, channel_->endpoint.max_backoff_s);
    }
  }

  std::shared_ptr<RemoteChannel> channel_;
  const hi::FrameRegistry* frames_;
  Callback callback_;
  std::shared_ptr<RemoteSurroundingMonitor::StreamState> stats_;
  std::unique_ptr<typename Service::Stub> stub_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  grpc::ClientContext* context_ = nullptr;
  std::thread thread_;
};

template <class Service, class Update, class Result, class Callback>
hi::Subscription StartStream(std::shared_ptr<RemoteChannel> channel, const hi::FrameRegistry* frames,
                             Callback callback,
                             std::shared_ptr<RemoteSurroundingMonitor::StreamState> stats) {
  auto worker = std::make_shared<StreamWorker<Service, Update, Result>>(
      std::move(channel), frames, std::move(callback), std::move(stats));
  worker->Start();
  return hi::Subscription([worker] { worker->Cancel(); });
}

}  // namespace

// ---- work detection

RemoteWorkDetection::RemoteWorkDetection(RemoteConfig config)
    : config_(std::move(config)), channel_(std::make_shared<RemoteChannel>(config_, "work-detection")) {}
RemoteWorkDetection::~RemoteWorkDetection() = default;

hi::CallResult<hi::WorkpieceRecognitionResultList> RemoteWorkDetection::RecognizeWorkpieces(
    hi::WorkpieceTypeId workpiece_type_id, const hi::Area3D& area, const hi::CallOptions& options) {
  pb::RecognizeWorkpiecesRequest request;
  request.set_workpiece_type_id(workpiece_type_id);
  convert::ToProto(area, request.mutable_area());
  return CallUnary<hi::WorkpieceRecognitionResultList, pb::WorkDetection, pb::WorkpieceRecognitionResultList>(
      *channel_, options, request,
      [](auto& stub, auto* context, const auto& req, auto* response) {
        return stub.RecognizeWorkpieces(context, req, response);
      },
      [&](const auto& response) {
        return DecodeAnswer<hi::WorkpieceRecognitionResultList>(response, *channel_, config_);
      });
}

// ---- discharge detection

RemoteDischargeDetection::RemoteDischargeDetection(RemoteConfig config)
    : config_(std::move(config)), channel_(std::make_shared<RemoteChannel>(config_, "discharge-detection")) {}
RemoteDischargeDetection::~RemoteDischargeDetection() = default;

hi::CallResult<hi::DischargePositionResult> RemoteDischargeDetection::DetectDischargePosition(
    const hi::Area3D& candidate_area, std::optional<hi::WorkpieceTypeId> workpiece_type_id,
    const hi::CallOptions& options) {
  pb::DetectDischargePositionRequest request;
  convert::ToProto(candidate_area, request.mutable_candidate_area());
  if (workpiece_type_id) request.set_workpiece_type_id(*workpiece_type_id);
  return CallUnary<hi::DischargePositionResult, pb::DischargeDetection, pb::DischargePositionResult>(
      *channel_, options, request,
      [](auto& stub, auto* context, const auto& req, auto* response) {
        return stub.DetectDischargePosition(context, req, response);
      },
      [&](const auto& response) {
        return DecodeAnswer<hi::DischargePositionResult>(response, *channel_, config_);
      });
}

// ---- surrounding recognition

RemoteSurroundingMonitor::RemoteSurroundingMonitor(RemoteConfig config)
    : config_(std::move(config)),
      channel_(std::make_shared<RemoteChannel>(config_, "surrounding-recognition")),
      stats_(std::make_shared<StreamState>()) {}
RemoteSurroundingMonitor::~RemoteSurroundingMonitor() = default;

hi::CallResult<hi::SetResult> RemoteSurroundingMonitor::SetMonitoringAreas(const hi::AreaSettingList& areas,
                                                                           const hi::CallOptions& options) {
  pb::AreaSettingList request;
  convert::ToProto(areas, &request);
  return CallUnary<hi::SetResult, pb::SurroundingRecognition, pb::SetMonitoringAreasResponse>(
      *channel_, options, request,
      [](auto& stub, auto* context, const auto& req, auto* response) {
        return stub.SetMonitoringAreas(context, req, response);
      },
      [&](const auto& response) {
        return DecodeAnswer<hi::SetResult>(response.result(), *channel_, config_, "/result");
      });
}

hi::Subscription RemoteSurroundingMonitor::Subscribe(hi::SurroundingCallback callback) {
  return StartStream<pb::SurroundingRecognition, pb::SurroundingRecognitionUpdate,
                     hi::SurroundingRecognitionResult>(channel_, config_.frames, std::move(callback), stats_);
}

StreamStats RemoteSurroundingMonitor::stream_stats() const { return stats_->Snapshot(); }

// ---- WS recognition

RemoteWsRecognition::RemoteWsRecognition(RemoteConfig config)
    : config_(std::move(config)),
      channel_(std::make_shared<RemoteChannel>(config_, "ws-recognition")),
      stats_(std::make_shared<RemoteSurroundingMonitor::StreamState>()) {}
RemoteWsRecognition::~RemoteWsRecognition() = default;

hi::Subscription RemoteWsRecognition::Subscribe(hi::WsCallback callback) {
  return StartStream<pb::WsRecognition, pb::WsRecognitionUpdate, hi::WsRecognitionResult>(
      channel_, config_.frames, std::move(callback), stats_);
}

StreamStats RemoteWsRecognition::stream_stats() const { return stats_->Snapshot(); }

// ---- by address

bool RemoteSubsystemsConfig::IsValid(std::string* why) const {
  if (!work_detection && work_detection_required) {
    if (why) *why = "work detection is mandatory: give its address";
    return false;
  }
  const std::pair<const char*, const std::optional<Endpoint>*> all[] = {
      {"work-detection", &work_detection},
      {"discharge-detection", &discharge_detection},
      {"surrounding-recognition", &surrounding},
      {"ws-recognition", &ws}};
  for (const auto& [name, endpoint] : all) {
    std::string reason;
    if (*endpoint && !(*endpoint)->IsValid(&reason)) {
      if (why) *why = std::string(name) + ": " + reason;
      return false;
    }
  }
  return true;
}

RemoteSubsystems ConnectRemoteSubsystems(const RemoteSubsystemsConfig& config) {
  std::string why;
  if (!config.IsValid(&why)) throw std::invalid_argument("remote subsystems: " + why);
  RemoteSubsystems out;
  auto remote = [&](const Endpoint& endpoint) {
    RemoteConfig c;
    c.endpoint = endpoint;
    c.frames = config.frames;
    return c;
  };
  if (config.work_detection)
    out.work_detection = std::make_unique<RemoteWorkDetection>(remote(*config.work_detection));
  if (config.discharge_detection) {
    out.discharge_detection = std::make_unique<RemoteDischargeDetection>(remote(*config.discharge_detection));
  }
  if (config.surrounding)
    out.surrounding = std::make_unique<RemoteSurroundingMonitor>(remote(*config.surrounding));
  if (config.ws) out.ws = std::make_unique<RemoteWsRecognition>(remote(*config.ws));
  return out;
}

}  // namespace hcm::transport
