// `hcm client [--server ADDR] [--tls-ca FILE] [--tls-server-name NAME] [--token-file FILE] [--timeout S]
//             send-command FILE.json | watch-results [--count N] | recover`
//
// The upper application's side of the function's gRPC service (transport::FunctionClient).
// - send-command: reads a work command in the interface's JSON (docs/interface.md; "-" = stdin), sends it and
//   prints the WorkCommandResponse as the codec's JSON ("received", "busy" or "fatalError") on stdout, with
//   the reason on stderr when there is one. Exit 0: received; 1: busy, fatalError or the call failed (the
//   reason on stderr); 2: the file cannot be read or is not a work command (one line per problem).
// - watch-results: prints every work result as one JSON line (interface codec) and acknowledges it, so each
//   result is printed once; exits 0 after N results (--count; 0 = until SIGINT/SIGTERM). Reconnects by
//   itself when the server goes away; exits 1 (the reason on stderr) when the server refuses the stream for
//   good (a wrong or missing token).
// - recover: asks the function to leave the fatal state (function.proto Recover); prints "recovered" and
//   exits 0, or prints why not on stderr and exits 1 (also when the call fails).
// A send-command whose deadline passed after the function may have received it says so on stderr ("may have
// received command N"); one that was not sent says "was not sent" / "was not received".
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <csignal>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "hcm/interface/json.hpp"
#include "hcm/transport/function_client.hpp"
#include "serve_command.hpp"

namespace hcm::apps {
namespace {

namespace hi = hcm::interface;

struct ClientOptions {
  transport::Endpoint endpoint;
  std::string token_file;
  double timeout_s = 5.0;
  std::string command_file;
  int count = 0;
};

std::atomic<bool> g_client_stop{false};
extern "C" void OnClientSignal(int) { g_client_stop = true; }

// The endpoint with the token read from its file; nullopt (after printing why) on failure.
std::optional<transport::Endpoint> Resolve(const ClientOptions& options) {
  transport::Endpoint endpoint = options.endpoint;
  if (!ReadTokenFile(options.token_file, &endpoint.bearer_token, "hcm client", std::cerr))
    return std::nullopt;
  std::string why;
  if (!endpoint.IsValid(&why)) {
    std::cerr << "hcm client: " << why << "\n";
    return std::nullopt;
  }
  return endpoint;
}

int RunSendCommand(const ClientOptions& options) {
  std::string text;
  if (std::string why; !ReadAll(options.command_file, text, &why)) {
    std::cerr << "hcm client: cannot read '" << options.command_file << "': " << why << "\n";
    return 2;
  }
  // Shape only: the function itself judges FrameIds, areas and properties (and answers with a failed result).
  auto decoded = hi::FromJson<hi::WorkCommand>(text);
  if (!decoded.ok()) {
    std::cerr << decoded.report.ToString();
    return 2;
  }
  auto endpoint = Resolve(options);
  if (!endpoint) return 2;
  transport::FunctionClient client(*endpoint);
  hi::CallOptions call;
  call.timeout_s = options.timeout_s;
  auto result = client.Send(*decoded.value, call);
  if (!result.ok()) {
    std::cerr << "hcm client: " << hi::ToString(result.status.code) << ": " << result.status.message << "\n";
    return 1;
  }
  std::cout << hi::ToJson(result.value->response) << std::endl;
  if (!result.value->message.empty()) std::cerr << result.value->message << "\n";
  return result.value->response == hi::WorkCommandResponse::kReceived ? 0 : 1;
}

int RunWatchResults(const ClientOptions& options) {
  auto endpoint = Resolve(options);
  if (!endpoint) return 2;
  g_client_stop = false;
  std::signal(SIGINT, OnClientSignal);
  std::signal(SIGTERM, OnClientSignal);
  transport::FunctionClient client(*endpoint);
  std::mutex mutex;
  std::condition_variable cv;
  int printed = 0;
  std::optional<std::string> refused;  // the server refused the stream for good (a wrong token)
  hi::Subscription watch = client.WatchResults(
      [&](const hi::WorkResult& result) {
        std::lock_guard lock(mutex);
        if (options.count > 0 && printed >= options.count)
          return false;  // beyond N: left for the next watcher
        std::cout << hi::ToJson(result) << std::endl;
        ++printed;
        cv.notify_all();
        return true;
      },
      [&](const hi::CallStatus& status) {
        std::lock_guard lock(mutex);
        refused = std::string(hi::ToString(status.code)) + ": " + status.message;
        cv.notify_all();
      });
  std::unique_lock lock(mutex);
  while (!g_client_stop.load() && !refused && (options.count <= 0 || printed < options.count)) {
    cv.wait_for(lock, std::chrono::milliseconds(100));
  }
  lock.unlock();
  watch.Reset();
  if (refused) {
    std::cerr << "hcm client: " << *refused << "\n";
    return 1;
  }
  return 0;
}

int RunRecover(const ClientOptions& options) {
  auto endpoint = Resolve(options);
  if (!endpoint) return 2;
  transport::FunctionClient client(*endpoint);
  hi::CallOptions call;
  call.timeout_s = options.timeout_s;
  const auto result = client.Recover(call);
  if (!result.ok()) {
    std::cerr << "hcm client: " << hi::ToString(result.status.code) << ": " << result.status.message << "\n";
    return 1;
  }
  if (!result.value->recovered) {
    std::cerr << "hcm client: not recovered: " << result.value->message << "\n";
    return 1;
  }
  std::cout << "recovered" << std::endl;
  return 0;
}

}  // namespace

void AddClientCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<ClientOptions>();
  CLI::App* client = app.add_subcommand("client", "Talk to a served function as the upper application");
  client->require_subcommand(1);
  client->add_option("--server", options->endpoint.address,
                     "host:port of the function (default 127.0.0.1:50051)");
  client->add_option("--tls-ca", options->endpoint.tls_root_cert_file, "PEM root certificate: use TLS");
  client->add_option("--tls-server-name", options->endpoint.tls_server_name,
                     "Name the server certificate carries, when it differs from the host");
  client->add_option("--token-file", options->token_file, "File whose first line is the bearer token");
  client->add_option("--timeout", options->timeout_s, "Deadline of send-command, s (default 5)");

  CLI::App* send =
      client->add_subcommand("send-command", "Send a work command (JSON) and print the response");
  send->add_option("FILE", options->command_file, "Work command JSON file ('-' = stdin)")->required();
  send->callback([&run, options] { run = [options] { return RunSendCommand(*options); }; });

  CLI::App* watch = client->add_subcommand("watch-results", "Print each work result as one JSON line");
  watch->add_option("--count", options->count, "Exit after N results (0: until interrupted)")
      ->check(CLI::NonNegativeNumber);
  watch->callback([&run, options] { run = [options] { return RunWatchResults(*options); }; });

  CLI::App* recover =
      client->add_subcommand("recover", "Ask the function to leave the fatal state (e.g. after an e-stop)");
  recover->callback([&run, options] { run = [options] { return RunRecover(*options); }; });
}

}  // namespace hcm::apps
