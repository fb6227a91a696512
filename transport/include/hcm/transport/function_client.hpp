// FunctionClient: the upper application's side of hcm.v1.ManipulationFunction (function.proto).
//
// - Send(): "send work command" with a deadline; transport failures are a CallStatus: kUnavailable when
//   the command did not reach the function (no connection, refused: "... was not sent"), kTimeout when the
//   deadline passed with the connection up, i.e. after the function may have received it ("... may have
//   received command 7: its result, if any, comes on the result stream"), kInvalidArgument naming the field.
//   As a ManipulationFunctionPort, SendWorkCommand() maps a transport failure to kFatalError with the reason
//   (a function that cannot be reached cannot take work until the link is recovered), and sets
//   CommandReception::maybe_received after a deadline.
// - Recover(): hcm's recovery operation (function.proto Recover): leaves the fatal state, or says why not.
// - WatchResults(): subscribes to the result stream. Each WorkResult is handed to the callback exactly once
//   per FunctionClient, then acknowledged by its command ID, so the server does not send it again; on a
//   broken stream it reconnects with backoff (Endpoint::initial_backoff_s .. max_backoff_s) and the server
//   resends what is unacknowledged. A result resent because its acknowledgement was lost is recognised by its
//   journal sequence and dropped (and acknowledged again). The callback runs on the subscription's own
//   thread, one result at a time. Limitation: a process that crashes after the callback and before the
//   acknowledgement sees that result again after restarting (the acknowledgement is the commit point).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>

#include "hcm/interface/ports.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport {

// Returns true when the result was taken: it is then acknowledged and never handed over again. False leaves
// it unacknowledged for a later stream or another client (e.g. a watcher that has printed all it wanted).
using WorkResultCallback = std::function<bool(const interface::WorkResult& result)>;
// Called once, on the subscription's thread, when the server refuses the stream in a way retrying cannot
// change: UNAUTHENTICATED / PERMISSION_DENIED (a wrong or missing token) or UNIMPLEMENTED (not a function
// server). The subscription then ends instead of reconnecting.
using WatchRefusedCallback = std::function<void(const interface::CallStatus& status)>;

class FunctionClient final : public interface::ManipulationFunctionPort {
 public:
  // Does not connect yet; throws std::invalid_argument when the endpoint is invalid.
  explicit FunctionClient(Endpoint endpoint);
  ~FunctionClient() override;
  FunctionClient(const FunctionClient&) = delete;
  FunctionClient& operator=(const FunctionClient&) = delete;

  interface::CallResult<interface::CommandReception> Send(const interface::WorkCommand& command,
                                                          const interface::CallOptions& options);
  // Port form with a 5 s deadline (see above).
  interface::CommandReception SendWorkCommand(const interface::WorkCommand& command) override;
  interface::CallResult<interface::RecoveryOutcome> Recover(const interface::CallOptions& options);
  // Port form with a 5 s deadline: a transport failure is "not recovered" with the reason.
  interface::RecoveryOutcome RequestRecovery() override;

  // One subscription at a time per FunctionClient is typical; several are allowed and share the
  // deduplication. Destroying the Subscription stops the stream and waits for a running callback.
  interface::Subscription WatchResults(WorkResultCallback callback, WatchRefusedCallback on_refused = {});

  // Statistics of the result stream(s): how often a stream (re)connected, and results dropped as duplicates.
  std::uint64_t stream_connects() const;
  std::uint64_t duplicates_dropped() const;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace hcm::transport
