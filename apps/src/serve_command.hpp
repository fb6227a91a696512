// `hcm serve`: the options of the command and the implementations behind each role. RunServe
// (serve_command.cpp, transport only) serves whatever ServeBackends gives; DefaultServeBackends
// (serve_cell.cpp) gives the simulated cell; tests run RunServe with test doubles
// (tests/transport/test_server_main.cpp).
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>

#include "hcm/interface/frames.hpp"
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

  // The simulated cell (DefaultServeBackends): its YAML file; empty = the embedded default cell.
  std::string cell_file;
  std::string datasets;  // --datasets DIR (empty: $HCM_DATASETS_DIR, else the source tree's datasets/)
  double surrounding_rate_hz = 0;  // > 0: the surrounding sensor's rate instead of the cell's
  double clock_offset_s = 0;       // ≥ 0: the cell's simulated clock starts at this time (s) instead of 0
  // --role function: the subsystems to use by address instead of the cell's own ("host:port"; empty =
  // the cell's own on its cameras / safety sensors). The TLS root, server name and token apply to all.
  std::string work_detection_address;
  std::string discharge_detection_address;
  std::string surrounding_address;
  std::string ws_address;
  std::string subsystem_tls_ca;
  std::string subsystem_tls_server_name;
  std::string subsystem_token_file;
  std::string record_file;  // --role function: an MCAP recording of the simulated cell (RunRecording)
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
  // The FrameIds a subsystem's requests may use when --frames is not given (e.g. those of the cell the port
  // was made on); called after the port was made. Empty, or nullopt: FrameRegistry::Default().
  std::function<std::optional<hi::FrameRegistry>()> frames;
};

// What `hcm serve` serves (serve_cell.cpp): the simulated cell of options.cell_file, paced to the wall
// clock; for --role function with the subsystems of the *_address options by address.
ServeBackends DefaultServeBackends(const ServeOptions& options);

// Reads the first line of `file` into *token (nothing to do for an empty file name). False, with the
// reason on `err` prefixed by `who`, when the file cannot be read or the line is empty.
bool ReadTokenFile(const std::string& file, std::string* token, const std::string& who, std::ostream& err);

// The whole `hcm serve` command: validates the listen policy, builds the role's server with the backend,
// prints "hcm serve: <role> listening on <host:port>" to `out`, serves until SIGINT/SIGTERM or run_for_s,
// stops. Returns the exit code (0 clean stop; 2 bad options, role not available, cannot listen), errors on
// `err`.
int RunServe(const ServeOptions& options, const ServeBackends& backends, std::ostream& out,
             std::ostream& err);

}  // namespace hcm::apps
