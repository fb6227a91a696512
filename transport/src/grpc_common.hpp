// gRPC plumbing shared by the servers and clients of transport/: credentials, the bearer-token check,
// deadlines and the mapping between gRPC status codes and the ports' CallStatus. Private to transport/.
#pragma once

#include <grpcpp/grpcpp.h>

#include <cstdint>
#include <memory>
#include <string>

#include "hcm/interface/ports.hpp"
#include "hcm/interface/validation.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport::detail {

namespace hi = hcm::interface;

// A channel to the endpoint (TLS when configured) with the endpoint's reconnection backoff. nullptr with the
// reason when a TLS file cannot be read.
std::shared_ptr<grpc::Channel> MakeChannel(const Endpoint& endpoint, std::string* why);

// Builds and starts a server with the given services. Checks ListenConfig::IsValid first. On success returns
// the server and sets `bound` to "host:port" with the actual port.
std::unique_ptr<grpc::Server> StartServer(const ListenConfig& listen,
                                          const std::vector<grpc::Service*>& services, std::string* bound,
                                          std::string* why);

// Server side: OK, or UNAUTHENTICATED when a token is configured and the call does not carry it.
grpc::Status CheckAuth(const grpc::ServerContext& context, const std::string& token);

// Client side: the bearer token and the deadline (timeout_s from now).
void PrepareContext(grpc::ClientContext& context, const Endpoint& endpoint, double timeout_s);

// While alive, cancels `context` once `token` is cancelled (one shared thread checks every 2 ms while any
// call is watched), so that a caller's cancellation ends a remote call before its deadline.
class CancelWatch {
 public:
  CancelWatch(grpc::ClientContext& context, const hi::CancellationToken& token);
  ~CancelWatch();
  CancelWatch(const CancelWatch&) = delete;
  CancelWatch& operator=(const CancelWatch&) = delete;

 private:
  std::uint64_t id_;
};

// Seconds left until the call's deadline (a large number when the caller set none).
double RemainingSeconds(const grpc::ServerContext& context);

// INVALID_ARGUMENT carrying every error line of the report.
grpc::Status InvalidArgument(const hi::ValidationReport& report);
// A port's failure as a gRPC status (kFailed → FAILED_PRECONDITION, kTimeout → DEADLINE_EXCEEDED, ...).
grpc::Status ToGrpc(const hi::CallStatus& status);
// A gRPC failure as a port's status; the message names `who` ("work-detection at 127.0.0.1:5").
// `caller_cancelled` distinguishes a cancellation by the caller from one by a server shutting down.
hi::CallStatus FromGrpc(const grpc::Status& status, const std::string& who, double timeout_s,
                        bool caller_cancelled);

}  // namespace hcm::transport::detail
