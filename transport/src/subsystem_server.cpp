#include "hcm/transport/subsystem_server.hpp"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>

#include "convert.hpp"
#include "grpc_common.hpp"
#include "hcm/interface/validation.hpp"
#include "hcm/v1/subsystems.grpc.pb.h"

namespace hi = hcm::interface;

namespace hcm::transport {

namespace pb = ::hcm::v1;

bool SubsystemServerConfig::IsValid(std::string* why) const {
  if (stream_queue_capacity == 0) {
    if (why) *why = "stream_queue_capacity must be at least 1";
    return false;
  }
  return listen.IsValid(why);
}

namespace {

// Messages of one local subscription waiting to be written to one remote subscriber.
template <class Result>
class StreamQueue {
 public:
  explicit StreamQueue(size_t capacity, std::atomic<std::uint64_t>* drops)
      : capacity_(capacity), drops_(drops) {}

  void Push(const Result& result, double stamp_s) {
    {
      std::lock_guard lock(mutex_);
      if (items_.size() >= capacity_) {
        items_.pop_front();
        ++*drops_;
      }
      items_.push_back({result, stamp_s, ++pushed_});
    }
    cv_.notify_one();
  }

  struct Item {
    Result result;
    double stamp_s;
    std::uint64_t sequence;
  };
  // The next item, or nullopt after `wait` without one.
  std::optional<Item> Pop(std::chrono::milliseconds wait) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, wait, [&] { return !items_.empty(); })) return std::nullopt;
    Item item = std::move(items_.front());
    items_.pop_front();
    return item;
  }

 private:
  const size_t capacity_;
  std::atomic<std::uint64_t>* drops_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> items_;
  std::uint64_t pushed_ = 0;
};

}  // namespace

struct SubsystemServer::Impl {
  Impl(SubsystemServerConfig c, SubsystemPorts p)
      : config(std::move(c)), ports(p), work(this), discharge(this), surrounding(this), ws(this) {}

  hi::ValidationContext Context() const {
    hi::ValidationContext context;
    context.frames = config.frames;
    return context;
  }

  grpc::Status Check(const grpc::ServerContext& context, const void* port, const char* name) const {
    if (grpc::Status auth = detail::CheckAuth(context, config.listen.bearer_token); !auth.ok()) return auth;
    if (port == nullptr) {
      return {grpc::StatusCode::UNIMPLEMENTED, std::string("this server does not host ") + name};
    }
    return grpc::Status::OK;
  }

  hi::CallOptions Options(const grpc::ServerContext& context) const {
    hi::CallOptions options;
    options.timeout_s = detail::RemainingSeconds(context);
    return options;
  }

  // Writes the local port's stream to one remote subscriber until it or the server goes away.
  template <class Update, class Result, class Port>
  grpc::Status Serve(grpc::ServerContext* context, Port* port, grpc::ServerWriter<Update>* writer) {
    auto queue = std::make_shared<StreamQueue<Result>>(config.stream_queue_capacity, &drops);
    hi::Subscription subscription =
        port->Subscribe([queue](const Result& result, double stamp_s) { queue->Push(result, stamp_s); });
    writer->SendInitialMetadata();
    while (!stopping.load() && !context->IsCancelled()) {
      auto item = queue->Pop(std::chrono::milliseconds(50));
      if (!item) continue;
      Update update;
      convert::ToProto(item->result, update.mutable_result());
      update.set_stamp_s(item->stamp_s);
      update.set_sequence(item->sequence);
      if (!writer->Write(update)) break;
    }
    if (stopping.load()) return {grpc::StatusCode::UNAVAILABLE, "the subsystem server is shutting down"};
    return grpc::Status::OK;
  }

  struct WorkService final : public pb::WorkDetection::Service {
    explicit WorkService(Impl* i) : impl(i) {}
    grpc::Status RecognizeWorkpieces(grpc::ServerContext* context,
                                     const pb::RecognizeWorkpiecesRequest* request,
                                     pb::WorkpieceRecognitionResultList* response) override {
      hi::WorkDetection* port = impl->ports.work_detection;
      if (grpc::Status s = impl->Check(*context, port, "work-detection"); !s.ok()) return s;
      hi::ValidationReport report;
      hi::Area3D area;
      if (!request->has_area())
        report.Add("/area", "missing mandatory field 'area'");
      else
        convert::FromProto(request->area(), &area, report, "/area");
      if (report.ok()) report.Append(convert::Prefixed(hi::Validate(area, impl->Context()), "/area"));
      if (!report.ok()) return detail::InvalidArgument(report);
      auto result = port->RecognizeWorkpieces(request->workpiece_type_id(), area, impl->Options(*context));
      if (!result.ok()) return detail::ToGrpc(result.status);
      convert::ToProto(*result.value, response);
      return grpc::Status::OK;
    }
    Impl* impl;
  };

  struct DischargeService final : public pb::DischargeDetection::Service {
    explicit DischargeService(Impl* i) : impl(i) {}
    grpc::Status DetectDischargePosition(grpc::ServerContext* context,
                                         const pb::DetectDischargePositionRequest* request,
                                         pb::DischargePositionResult* response) override {
      hi::DischargeDetection* port = impl->ports.discharge_detection;
      if (grpc::Status s = impl->Check(*context, port, "discharge-detection"); !s.ok()) return s;
      hi::ValidationReport report;
      hi::Area3D area;
      if (!request->has_candidate_area())
        report.Add("/candidateArea", "missing mandatory field 'candidateArea'");
      else
        convert::FromProto(request->candidate_area(), &area, report, "/candidateArea");
      if (report.ok())
        report.Append(convert::Prefixed(hi::Validate(area, impl->Context()), "/candidateArea"));
      if (!report.ok()) return detail::InvalidArgument(report);
      std::optional<hi::WorkpieceTypeId> type;
      if (request->has_workpiece_type_id()) type = request->workpiece_type_id();
      auto result = port->DetectDischargePosition(area, type, impl->Options(*context));
      if (!result.ok()) return detail::ToGrpc(result.status);
      convert::ToProto(*result.value, response);
      return grpc::Status::OK;
    }
    Impl* impl;
  };

  struct SurroundingService final : public pb::SurroundingRecognition::Service {
    explicit SurroundingService(Impl* i) : impl(i) {}
    grpc::Status SetMonitoringAreas(grpc::ServerContext* context, const pb::AreaSettingList* request,
                                    pb::SetMonitoringAreasResponse* response) override {
      hi::SurroundingMonitor* port = impl->ports.surrounding;
      if (grpc::Status s = impl->Check(*context, port, "surrounding-recognition"); !s.ok()) return s;
      hi::ValidationReport report;
      hi::AreaSettingList areas;
      convert::FromProto(*request, &areas, report);
      if (report.ok()) report.Append(hi::Validate(areas, impl->Context()));
      if (!report.ok()) return detail::InvalidArgument(report);
      auto result = port->SetMonitoringAreas(areas, impl->Options(*context));
      if (!result.ok()) return detail::ToGrpc(result.status);
      response->set_result(convert::ToProto(*result.value));
      return grpc::Status::OK;
    }
    grpc::Status Subscribe(grpc::ServerContext* context, const pb::SubscribeRequest*,
                           grpc::ServerWriter<pb::SurroundingRecognitionUpdate>* writer) override {
      hi::SurroundingMonitor* port = impl->ports.surrounding;
      if (grpc::Status s = impl->Check(*context, port, "surrounding-recognition"); !s.ok()) return s;
      return impl->Serve<pb::SurroundingRecognitionUpdate, hi::SurroundingRecognitionResult>(context, port,
                                                                                             writer);
    }
    Impl* impl;
  };

  struct WsService final : public pb::WsRecognition::Service {
    explicit WsService(Impl* i) : impl(i) {}
    grpc::Status Subscribe(grpc::ServerContext* context, const pb::SubscribeRequest*,
                           grpc::ServerWriter<pb::WsRecognitionUpdate>* writer) override {
      hi::WsRecognition* port = impl->ports.ws;
      if (grpc::Status s = impl->Check(*context, port, "ws-recognition"); !s.ok()) return s;
      return impl->Serve<pb::WsRecognitionUpdate, hi::WsRecognitionResult>(context, port, writer);
    }
    Impl* impl;
  };

  SubsystemServerConfig config;
  SubsystemPorts ports;
  WorkService work;
  DischargeService discharge;
  SurroundingService surrounding;
  WsService ws;
  std::unique_ptr<grpc::Server> server;
  std::string bound;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> drops{0};
};

SubsystemServer::SubsystemServer(SubsystemServerConfig config, SubsystemPorts ports)
    : impl_(std::make_unique<Impl>(std::move(config), ports)) {}

SubsystemServer::~SubsystemServer() { Stop(); }

bool SubsystemServer::Start(std::string* why) {
  if (impl_->server) {
    if (why) *why = "the subsystem server is already running on " + impl_->bound;
    return false;
  }
  if (!impl_->config.IsValid(why)) return false;
  const SubsystemPorts& p = impl_->ports;
  if (!p.work_detection && !p.discharge_detection && !p.surrounding && !p.ws) {
    if (why) *why = "a subsystem server needs at least one port to serve";
    return false;
  }
  impl_->stopping = false;
  // Every service is registered; one whose port is null answers UNIMPLEMENTED naming the subsystem.
  impl_->server = detail::StartServer(impl_->config.listen,
                                      {&impl_->work, &impl_->discharge, &impl_->surrounding, &impl_->ws},
                                      &impl_->bound, why);
  return impl_->server != nullptr;
}

void SubsystemServer::Stop() {
  if (!impl_->server) return;
  impl_->stopping = true;
  impl_->server->Shutdown(std::chrono::system_clock::now());
  impl_->server->Wait();
  impl_->server.reset();
  impl_->bound.clear();
}

std::string SubsystemServer::bound_address() const { return impl_->bound; }
std::uint64_t SubsystemServer::stream_drops() const { return impl_->drops; }

}  // namespace hcm::transport
