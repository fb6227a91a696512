// `hcm serve`'s hook: the options of the command and the local implementations behind each role, so that
// the lead engineer can wire the simulated cell in (DefaultServeBackends in serve_command.cpp) and tests can
// run the real command with test doubles (tests/transport/test_server_main.cpp).
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>

#include "hcm/interface/ports.hpp"

namespace hcm::apps {

namespace hi = hcm::interface;

struct ServeOptions {
  std::string role;  // work-detection, discharge-detection, surrounding, ws, function
  std::string listen = "127.0.0.1:50051";
  std::string tls_cert;
  std::string tls_key;
  std::string token_file;  // the bearer token, first line of the file (keeps it out of `ps`)
  std::string journal = "hcm-results.journal";
  std::string frames;    // FrameRegistry YAML for request validation; empty = FrameRegistry::Default()
  double run_for_s = 0;  // > 0: stop by itself after this long (tests, demos); 0 = until a signal
};

// Local implementations behind each role. A factory that is empty, or returns nullptr, means "not available
// in this build". The function factory gets the UpperApplication (the FunctionServer) its results go to and
// returns the function's port; it owns whatever runs the work and must deliver every result before it is
// destroyed (CommandIntake does).
struct ServeBackends {
  std::function<std::unique_ptr<hi::WorkDetection>()> work_detection;
  std::function<std::unique_ptr<hi::DischargeDetection>()> discharge_detection;
  std::function<std::unique_ptr<hi::SurroundingMonitor>()> surrounding;
  std::function<std::unique_ptr<hi::WsRecognition>()> ws;
  std::function<std::unique_ptr<hi::ManipulationFunctionPort>(hi::UpperApplication& upper)> function;
};

// What `hcm serve` serves (defined in serve_command.cpp): the place where the simulated cell is wired in.
ServeBackends DefaultServeBackends();

// The whole `hcm serve` command: validates the listen policy, builds the role's server with the backend,
// prints "hcm serve: <role> listening on <host:port>" to `out`, serves until SIGINT/SIGTERM or run_for_s,
// stops. Returns the exit code (0 clean stop; 2 bad options, role not available, cannot listen), errors on
// `err`.
int RunServe(const ServeOptions& options, const ServeBackends& backends, std::ostream& out,
             std::ostream& err);

}  // namespace hcm::apps
