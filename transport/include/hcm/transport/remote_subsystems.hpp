// The subsystem ports implemented by calling a SubsystemServer (or any server of subsystems.proto) over gRPC.
// The function uses them exactly like local implementations.
//
// Every call carries a deadline of CallOptions::timeout_s; a call whose token is already cancelled returns
// kCancelled without sending, and cancelling the token during a call ends it with kCancelled
// (within a few ms). Failures are CallStatus codes whose message names the subsystem and address:
//   the server does not answer in time              → kTimeout     ("work-detection at 127.0.0.1:5 timed out
//   after 0.5 s") the server is down / unreachable / shut down     → kUnavailable ("work-detection at
//   127.0.0.1:5 is unavailable: ...") the bearer token was refused                     → kUnavailable ("...
//   refused the call: unauthenticated ...") the request was rejected                         →
//   kInvalidArgument (the field, as the server named it) the subsystem found nothing / no place           →
//   kNotFound / kFailed (the server's reason) the answer is malformed                          → kInternal
//   naming the field
// A channel reconnects by itself with backoff (Endpoint::initial_backoff_s .. max_backoff_s), so the first
// call after the server is back succeeds.
//
// Streams (Subscribe): a background thread per subscription keeps the stream open, reconnecting with the same
// backoff after any failure, and calls the callback on that thread for every message. Messages sent while the
// stream was down are not replayed (the streams are "latest state" data). Destroying the Subscription cancels
// the stream and waits for a running callback. Threading: the unary calls are thread-safe.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "hcm/interface/frames.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport {

// Shared by the four clients.
struct RemoteConfig {
  Endpoint endpoint;
  // Validates answers with the interface's Validate() against this registry; nullptr = shape checks
  // (mandatory fields, enum values) and the checks that need no FrameIds (a surrounding message without any
  // IntrusionInfo is invalid and dropped, never a sign of life), since the client may not know the cell's
  // FrameIds. Must outlive the client.
  const interface::FrameRegistry* frames = nullptr;

  bool IsValid(std::string* why) const { return endpoint.IsValid(why); }
};

class RemoteChannel;  // the gRPC channel, shared between a client's calls (defined in the .cpp)

// Statistics of a stream client, for tests and monitoring.
struct StreamStats {
  std::uint64_t connects = 0;  // streams opened successfully (the first one included)
  std::uint64_t messages = 0;  // messages handed to callbacks
  std::uint64_t gaps = 0;      // messages the server reported dropped (sequence gaps)
  std::uint64_t invalid = 0;   // malformed messages dropped
};

class RemoteWorkDetection final : public interface::WorkDetection {
 public:
  explicit RemoteWorkDetection(RemoteConfig config);  // throws std::invalid_argument on an invalid config
  ~RemoteWorkDetection() override;
  interface::CallResult<interface::WorkpieceRecognitionResultList> RecognizeWorkpieces(
      interface::WorkpieceTypeId workpiece_type_id, const interface::Area3D& area,
      const interface::CallOptions& options) override;

 private:
  RemoteConfig config_;
  std::shared_ptr<RemoteChannel> channel_;
};

class RemoteDischargeDetection final : public interface::DischargeDetection {
 public:
  explicit RemoteDischargeDetection(RemoteConfig config);
  ~RemoteDischargeDetection() override;
  interface::CallResult<interface::DischargePositionResult> DetectDischargePosition(
      const interface::Area3D& candidate_area, std::optional<interface::WorkpieceTypeId> workpiece_type_id,
      const interface::CallOptions& options) override;

 private:
  RemoteConfig config_;
  std::shared_ptr<RemoteChannel> channel_;
};

class RemoteSurroundingMonitor final : public interface::SurroundingMonitor {
 public:
  explicit RemoteSurroundingMonitor(RemoteConfig config);
  ~RemoteSurroundingMonitor() override;
  interface::CallResult<interface::SetResult> SetMonitoringAreas(
      const interface::AreaSettingList& areas, const interface::CallOptions& options) override;
  interface::Subscription Subscribe(interface::SurroundingCallback callback) override;
  StreamStats stream_stats() const;

  struct StreamState;

 private:
  RemoteConfig config_;
  std::shared_ptr<RemoteChannel> channel_;
  std::shared_ptr<StreamState> stats_;
};

class RemoteWsRecognition final : public interface::WsRecognition {
 public:
  explicit RemoteWsRecognition(RemoteConfig config);
  ~RemoteWsRecognition() override;
  interface::Subscription Subscribe(interface::WsCallback callback) override;
  StreamStats stream_stats() const;

 private:
  RemoteConfig config_;
  std::shared_ptr<RemoteChannel> channel_;
  std::shared_ptr<RemoteSurroundingMonitor::StreamState> stats_;
};

// The function's neighbours by address (config): each given endpoint becomes a Remote* client; an absent one
// stays null, which the function reads as "subsystem absent" (only work detection is mandatory).
struct RemoteSubsystemsConfig {
  std::optional<Endpoint> work_detection;
  std::optional<Endpoint> discharge_detection;
  std::optional<Endpoint> surrounding;
  std::optional<Endpoint> ws;
  const interface::FrameRegistry* frames = nullptr;  // for validating answers; see RemoteConfig
  // The function needs a work detection; false when it has a local one and only others are remote.
  bool work_detection_required = true;

  bool IsValid(std::string* why) const;  // every given endpoint valid; work detection given if required
};

struct RemoteSubsystems {
  std::unique_ptr<RemoteWorkDetection> work_detection;
  std::unique_ptr<RemoteDischargeDetection> discharge_detection;
  std::unique_ptr<RemoteSurroundingMonitor> surrounding;
  std::unique_ptr<RemoteWsRecognition> ws;
};

// Creates the clients (no connection is made until the first call). Throws std::invalid_argument with the
// reason when the config is invalid.
RemoteSubsystems ConnectRemoteSubsystems(const RemoteSubsystemsConfig& config);

}  // namespace hcm::transport
