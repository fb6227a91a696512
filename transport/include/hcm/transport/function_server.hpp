// FunctionServer: the manipulation function behind gRPC (service hcm.v1.ManipulationFunction,
// function.proto).
//
// It serves any ManipulationFunctionPort (normally manipulation::CommandIntake) and is itself the
// UpperApplication the function reports to: every WorkResult is journaled to disk (ResultJournal:
// append-only, fsync'd) before SendWorkResult returns, then streamed to every WatchWorkResults client. A
// result is streamed until some client acknowledges its command ID, so a client that reconnects, or a server
// restarted on the same journal, delivers every result; with FunctionClient's deduplication, each exactly
// once.
//
// Wiring (the intake needs the UpperApplication at construction, the server needs the port to start):
//   FunctionServer server(config);
//   CommandIntake intake(intake_config, frames, runner, server, clock);
//   if (!server.Start(intake, &why)) ...;
//   ...; server.Stop();   // before the intake is destroyed
//
// Threading: SendWorkResult is safe from any thread and never calls back into the function. Start/Stop from
// one controlling thread. Every RPC runs on gRPC's thread pool; the port must be thread-safe (CommandIntake
// is).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "hcm/interface/ports.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport {

namespace hi = hcm::interface;

struct FunctionServerConfig {
  ListenConfig listen;
  // The result journal. Required: without it results would not survive a restart.
  std::string journal_path;

  bool IsValid(std::string* why) const;
};

class FunctionServer final : public hi::UpperApplication {
 public:
  explicit FunctionServer(FunctionServerConfig config);
  ~FunctionServer() override;  // Stop()s
  FunctionServer(const FunctionServer&) = delete;
  FunctionServer& operator=(const FunctionServer&) = delete;

  // Opens the journal and starts listening. False with the reason (invalid config, a non-loopback address
  // without TLS and token, unreadable TLS files, the port in use, an unreadable journal). `function` must
  // outlive Stop().
  bool Start(hi::ManipulationFunctionPort& function, std::string* why);
  // Ends every stream and call and stops listening. Idempotent. Results arriving afterwards are still
  // journaled (a restarted server delivers them).
  void Stop();

  // "host:port" actually bound (the chosen port when the config said 0); empty before Start.
  std::string bound_address() const;

  // UpperApplication: journals (fsync) and streams. If the journal cannot be written the result is still
  // streamed from memory and the failure counted in journal_failures().
  void SendWorkResult(const hi::WorkResult& result) override;

  std::uint64_t results_journaled() const;
  std::uint64_t journal_failures() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::transport
