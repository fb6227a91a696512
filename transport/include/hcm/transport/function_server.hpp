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
// Receptions are journaled too, before the function sees the command: a command answered `received` owes one
// result even if the process dies (kill -9, power loss) before its work ends — Start() on the same journal
// then sends that command a failed result naming the restart (the work is not resumed). Results are bounded
// (BoundResult in result_journal.hpp) so that every one can be delivered. While the journal cannot be written
// (a full disk) SendWorkCommand answers fatalError ("not accepted: the result journal cannot be written
// (…)"), results and acknowledgements are kept in memory in order, and the first command after the disk
// has room again writes them out and is accepted: nothing is accepted that could lose its result.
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
#include <functional>
#include <memory>
#include <string>

#include "hcm/interface/ports.hpp"
#include "hcm/transport/endpoint.hpp"

namespace hcm::transport {

struct FunctionServerConfig {
  ListenConfig listen;
  // The result journal. Required: without it results would not survive a restart.
  std::string journal_path;
  // Where the server reports that its journal stopped (or started again) taking records; one line each,
  // without newline. Default: standard error, prefixed "hcm function server: ". Empty: silent.
  std::function<void(const std::string& line)> log = DefaultLog;

  static void DefaultLog(const std::string& line);

  bool IsValid(std::string* why) const;
};

class FunctionServer final : public interface::UpperApplication {
 public:
  explicit FunctionServer(FunctionServerConfig config);
  ~FunctionServer() override;  // Stop()s
  FunctionServer(const FunctionServer&) = delete;
  FunctionServer& operator=(const FunctionServer&) = delete;

  // Opens the journal and starts listening. False with the reason (invalid config, a non-loopback address
  // without TLS and token, unreadable TLS files, the port in use, an unreadable journal). `function` must
  // outlive Stop().
  bool Start(interface::ManipulationFunctionPort& function, std::string* why);
  // Ends every stream and call and stops listening. Idempotent. Results arriving afterwards are still
  // journaled (a restarted server delivers them).
  void Stop();

  // "host:port" actually bound (the chosen port when the config said 0); empty before Start.
  std::string bound_address() const;

  // UpperApplication: journals (fsync) and streams. If the journal cannot be written the result is still
  // streamed, kept in memory until the journal takes it, and counted in journal_failures().
  void SendWorkResult(const interface::WorkResult& result) override;

  std::uint64_t results_journaled() const;
  std::uint64_t journal_failures() const;  // results that could not be written at once

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace hcm::transport
