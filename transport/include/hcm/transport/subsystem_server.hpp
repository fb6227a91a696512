// SubsystemServer: any local implementation of the subsystem ports behind gRPC (subsystems.proto), so a
// detector or a safety sensor can run on its own host and the function calls it through the Remote* clients.
//
// Each non-null port is served as its service; a service whose port is null answers UNIMPLEMENTED naming the
// subsystem. The remaining time of the caller's deadline becomes CallOptions::timeout_s of the local call.
// Requests are validated with the interface's Validate() against `frames` (FrameRegistry::Default() when
// null): a malformed request is INVALID_ARGUMENT naming the field and never reaches the port.
// Streams: each subscriber gets its own Subscribe() on the local port and a bounded queue
// (stream_queue_capacity messages); when a subscriber falls that far behind, the oldest messages are dropped
// and counted (stream_drops()) and the sequence numbers show the gap.
//
// Threading: the ports are called from gRPC's thread pool, one call per RPC; a port used by several remote
// callers at once must be thread-safe. Start/Stop from one controlling thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "hcm/interface/frames.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport {

struct SubsystemPorts {
  interface::WorkDetection* work_detection = nullptr;
  interface::DischargeDetection* discharge_detection = nullptr;
  interface::SurroundingMonitor* surrounding = nullptr;
  interface::WsRecognition* ws = nullptr;
};

struct SubsystemServerConfig {
  ListenConfig listen;
  const interface::FrameRegistry* frames = nullptr;  // for request validation; must outlive the server
  std::size_t stream_queue_capacity = 4096;          // messages per subscriber (≥ 1)

  bool IsValid(std::string* why) const;
};

class SubsystemServer {
 public:
  SubsystemServer(SubsystemServerConfig config, SubsystemPorts ports);
  ~SubsystemServer();  // Stop()s
  SubsystemServer(const SubsystemServer&) = delete;
  SubsystemServer& operator=(const SubsystemServer&) = delete;

  // False with the reason when the config is invalid, no port is given, or the address cannot be bound.
  bool Start(std::string* why);
  // Cancels every call and stream, then stops listening. Idempotent. A local call still running is not
  // interrupted (the port gets no cancellation); Stop waits for it to return (at most its timeout).
  void Stop();
  std::string bound_address() const;

  std::uint64_t stream_drops() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::transport
