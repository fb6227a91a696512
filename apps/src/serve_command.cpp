// `hcm serve --role work-detection|discharge-detection|surrounding|ws|function [--listen ADDR]
//            [--tls-cert FILE --tls-key FILE --token-file FILE] [--journal FILE] [--frames FRAMES.yaml]
//            [--run-for SECONDS]`
//
// Serves one role over gRPC (transport/proto/hcm/v1): a subsystem through transport::SubsystemServer, or the
// manipulation function through transport::FunctionServer (results journaled to --journal, default
// ./hcm-results.journal). Listens on 127.0.0.1:50051 by default; any non-loopback address needs
// --tls-cert, --tls-key and --token-file, otherwise it refuses to start (exit 2) saying so. Prints
// "hcm serve: <role> listening on <host:port>" once ready, then serves until SIGINT/SIGTERM (or --run-for).
// Exit 0 after a clean stop, 2 on bad options or when the role cannot be served.
//
// THE HOOK (for the lead engineer): what each role serves comes from ServeBackends. DefaultServeBackends()
// below is where the simulated cell (hw_sim/ + perception/ + manipulation/) gets wired in; today no local
// subsystem implementation and no full function exist in this build, so every factory is empty and
// `hcm serve` says which role is missing instead of serving a fake. RunServe(options, backends, out, err) is
// the whole command and can be called with other backends (tests/transport/test_server_main.cpp does).
#include "serve_command.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <sstream>
#include <thread>

#include "commands.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/transport/function_server.hpp"
#include "hcm/transport/subsystem_server.hpp"

namespace hcm::apps {

// What `hcm serve` serves. Wire the simulated cell in here.
ServeBackends DefaultServeBackends() { return {}; }

namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop = true; }

bool ReadToken(const std::string& file, std::string* token, std::ostream& err) {
  if (file.empty()) return true;
  std::ifstream in(file);
  if (!in || !std::getline(in, *token) || token->empty()) {
    err << "hcm serve: cannot read a token from '" << file << "'\n";
    return false;
  }
  return true;
}

// Blocks until a signal or the --run-for time.
void ServeUntilStopped(double run_for_s) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(run_for_s);
  while (!g_stop.load() && (run_for_s <= 0 || std::chrono::steady_clock::now() < until)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

template <class Port>
std::unique_ptr<Port> Make(const std::function<std::unique_ptr<Port>()>& factory) {
  return factory ? factory() : nullptr;
}

}  // namespace

int RunServe(const ServeOptions& options, const ServeBackends& backends, std::ostream& out,
             std::ostream& err) {
  transport::ListenConfig listen;
  listen.address = options.listen;
  listen.tls_cert_file = options.tls_cert;
  listen.tls_key_file = options.tls_key;
  if (!ReadToken(options.token_file, &listen.bearer_token, err)) return 2;
  std::string why;
  if (!listen.IsValid(&why)) {
    err << "hcm serve: " << why << "\n";
    return 2;
  }
  std::optional<hi::FrameRegistry> frames;
  if (!options.frames.empty()) {
    try {
      frames = hi::FrameRegistry::FromYamlFile(options.frames);
    } catch (const hi::FrameError& e) {
      err << "hcm serve: " << e.what() << "\n";
      return 2;
    }
  }
  g_stop = false;
  std::signal(SIGINT, OnStopSignal);
  std::signal(SIGTERM, OnStopSignal);
  const std::string missing = "hcm serve: no " + options.role +
                              " implementation is wired into this build yet (see DefaultServeBackends in "
                              "apps/src/serve_command.cpp)\n";

  if (options.role == "function") {
    transport::FunctionServerConfig config;
    config.listen = listen;
    config.journal_path = options.journal;
    transport::FunctionServer server(config);
    std::unique_ptr<hi::ManipulationFunctionPort> function =
        backends.function ? backends.function(server) : nullptr;
    if (!function) {
      err << missing;
      return 2;
    }
    if (!server.Start(*function, &why)) {
      err << "hcm serve: " << why << "\n";
      return 2;
    }
    out << "hcm serve: function listening on " << server.bound_address() << std::endl;
    ServeUntilStopped(options.run_for_s);
    server.Stop();
    function.reset();  // delivers the last results into the journal
    out << "hcm serve: stopped" << std::endl;
    return 0;
  }

  std::unique_ptr<hi::WorkDetection> work;
  std::unique_ptr<hi::DischargeDetection> discharge;
  std::unique_ptr<hi::SurroundingMonitor> surrounding;
  std::unique_ptr<hi::WsRecognition> ws;
  transport::SubsystemPorts ports;
  if (options.role == "work-detection") {
    work = Make(backends.work_detection);
    ports.work_detection = work.get();
  } else if (options.role == "discharge-detection") {
    discharge = Make(backends.discharge_detection);
    ports.discharge_detection = discharge.get();
  } else if (options.role == "surrounding") {
    surrounding = Make(backends.surrounding);
    ports.surrounding = surrounding.get();
  } else if (options.role == "ws") {
    ws = Make(backends.ws);
    ports.ws = ws.get();
  } else {
    err << "hcm serve: unknown role '" << options.role
        << "' (expected work-detection, discharge-detection, surrounding, ws or function)\n";
    return 2;
  }
  if (!work && !discharge && !surrounding && !ws) {
    err << missing;
    return 2;
  }
  transport::SubsystemServerConfig config;
  config.listen = listen;
  config.frames = frames ? &*frames : nullptr;
  transport::SubsystemServer server(config, ports);
  if (!server.Start(&why)) {
    err << "hcm serve: " << why << "\n";
    return 2;
  }
  out << "hcm serve: " << options.role << " listening on " << server.bound_address() << std::endl;
  ServeUntilStopped(options.run_for_s);
  server.Stop();
  out << "hcm serve: stopped" << std::endl;
  return 0;
}

void AddServeCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<ServeOptions>();
  CLI::App* serve = app.add_subcommand("serve", "Serve the function or one subsystem over gRPC");
  serve->add_option("--role", options->role, "What to serve")
      ->required()
      ->check(CLI::IsMember({"work-detection", "discharge-detection", "surrounding", "ws", "function"}));
  serve->add_option("--listen", options->listen,
                    "host:port (default 127.0.0.1:50051; non-loopback needs TLS and a token)");
  serve->add_option("--tls-cert", options->tls_cert, "PEM certificate chain of this server");
  serve->add_option("--tls-key", options->tls_key, "PEM private key of this server");
  serve->add_option("--token-file", options->token_file, "File whose first line is the bearer token");
  serve->add_option("--journal", options->journal, "Result journal of --role function");
  serve->add_option("--frames", options->frames, "FrameRegistry YAML for request validation");
  serve->add_option("--run-for", options->run_for_s,
                    "Stop after this many seconds (0: until SIGINT/SIGTERM)");
  serve->callback([&run, options] {
    run = [options] { return RunServe(*options, DefaultServeBackends(), std::cout, std::cerr); };
  });
}

}  // namespace hcm::apps
