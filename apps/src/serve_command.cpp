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
// What each role serves comes from ServeBackends: DefaultServeBackends (serve_cell.cpp) wires the simulated
// cell in; RunServe(options, backends, out, err) is the whole command and can be called with other backends
// (tests/transport/test_server_main.cpp does).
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

namespace hi = hcm::interface;

namespace hcm::apps {

bool ReadTokenFile(const std::string& file, std::string* token, const std::string& who, std::ostream& err) {
  if (file.empty()) return true;
  std::ifstream in(file);
  if (!in || !std::getline(in, *token) || token->empty()) {
    err << who << ": cannot read a token from '" << file << "'\n";
    return false;
  }
  return true;
}

namespace {

std::atomic<bool> g_stop{false};
extern "C" void OnStopSignal(int) { g_stop = true; }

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
  if (!ReadTokenFile(options.token_file, &listen.bearer_token, "hcm serve", err)) return 2;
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
  // A file size limit (ulimit -f) is then a failed write the journal reports, not the end of the process.
  std::signal(SIGXFSZ, SIG_IGN);
  const std::string missing = "hcm serve: no " + options.role + " implementation in this build\n";

  if (options.role == "function") {
    transport::FunctionServerConfig config;
    config.listen = listen;
    config.journal_path = options.journal;
    transport::FunctionServer server(config);
    std::unique_ptr<hi::ManipulationFunctionPort> function;
    try {
      if (backends.function) function = backends.function(server);
    } catch (const std::exception& e) {
      err << "hcm serve: " << e.what() << "\n";
      return 2;
    }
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
  try {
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
  } catch (const std::exception& e) {
    err << "hcm serve: " << e.what() << "\n";
    return 2;
  }
  if (!work && !discharge && !surrounding && !ws) {
    err << missing;
    return 2;
  }
  if (!frames && backends.frames) frames = backends.frames();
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

}  // namespace hcm::apps
