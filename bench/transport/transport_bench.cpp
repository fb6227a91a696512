// hcm-bench-transport [--json PATH] [--commands N] [--stream-seconds S] [--rate-hz R] [--hcm PATH |
// --no-cell]
//
// 1. Command round trip on loopback: FunctionServer + a function double that receives every command and
//    reports its result at once from its own thread (as CommandIntake's dispatcher does) + FunctionClient.
//    Measures SendWorkCommand → WorkCommandResponse, and send → WorkResult arrival on the result stream
//    (which includes journaling the result with fdatasync).
// 2. The surrounding recognition stream: a publisher at R Hz (default 1000) for S s behind a SubsystemServer,
//    received by RemoteSurroundingMonitor. Reports messages sent / received / lost and the publish → callback
//    latency.
// 3. The same against the real thing, `hcm serve` with the simulated cell (the hcm next to this binary, or
//    --hcm PATH; --no-cell skips it), each in its own process on loopback:
//    - command round trip through `hcm serve --role function` (the real CommandIntake behind the
//      FunctionServer, the idle stepper handing the world over): commands of a workpiece type the cell does
//      not know, so that each is received and answered at once by a failed result (no motion; a valid
//      command would start a pick of ~10 s);
//    - the surrounding stream of `hcm serve --role surrounding --surrounding-rate R`: the World's own
//      surrounding sensor at R Hz of simulated time on a World paced to the wall clock, for S s. Lost =
//      sequence gaps plus the measurements the stamps say were due but did not arrive.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bench_cli.hpp"
#include "hcm/transport/function_client.hpp"
#include "hcm/transport/function_server.hpp"
#include "hcm/transport/remote_subsystems.hpp"
#include "hcm/transport/subsystem_server.hpp"

namespace {

namespace hi = hcm::interface;
namespace ht = hcm::transport;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// Receives every command and reports success from a dispatcher thread, like the intake with no work to do.
class InstantFunction final : public hi::ManipulationFunctionPort {
 public:
  explicit InstantFunction(hi::UpperApplication& upper) : upper_(upper), thread_([this] { Loop(); }) {}
  ~InstantFunction() override {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  hi::CommandReception SendWorkCommand(const hi::WorkCommand& command) override {
    std::lock_guard lock(mutex_);
    queue_.push_back(command.command_id);
    cv_.notify_all();
    return {};
  }

 private:
  void Loop() {
    std::unique_lock lock(mutex_);
    while (true) {
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      const hi::CommandId id = queue_.front();
      queue_.erase(queue_.begin());
      lock.unlock();
      upper_.SendWorkResult({id, true, 0.0, {}});
      lock.lock();
    }
  }
  hi::UpperApplication& upper_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<hi::CommandId> queue_;
  bool stop_ = false;
  std::thread thread_;
};

hi::WorkCommand Command(hi::CommandId id, hi::WorkpieceTypeId type = 2) {
  hi::WorkCommand c;
  c.command_id = id;
  c.workpiece_type_id = type;
  c.work_area = {{0, {0.3, -0.2, 0.0}}, {0, {0.7, 0.2, 0.3}}};
  c.discharge_pose = hi::WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  return c;
}

struct CommandStats {
  int commands = 0;
  int received = 0;
  std::vector<double> response_s, result_s;
};

// n commands (after 20 for warm-up), one at a time, each until its result arrived; `type` is the workpiece
// type of the commands.
CommandStats RoundTrips(const std::string& address, int n, hi::WorkpieceTypeId type) {
  CommandStats stats;
  ht::Endpoint endpoint;
  endpoint.address = address;
  ht::FunctionClient client(endpoint);
  std::mutex mutex;
  std::condition_variable cv;
  hi::CommandId last_result = 0;
  Clock::time_point result_at;
  hi::Subscription watch = client.WatchResults([&](const hi::WorkResult& r) {
    std::lock_guard lock(mutex);
    last_result = r.command_id;
    result_at = Clock::now();
    cv.notify_all();
    return true;
  });
  hi::CallOptions options;
  options.timeout_s = 5;
  // Warm-up: the first call opens the connection.
  for (int i = 0; i < 20 + n; ++i) {
    const hi::CommandId id = static_cast<hi::CommandId>(i + 1);
    const auto start = Clock::now();
    auto reception = client.Send(Command(id, type), options);
    const auto answered = Clock::now();
    if (!reception.ok() || reception.value->response != hi::WorkCommandResponse::kReceived) continue;
    std::unique_lock lock(mutex);
    if (!cv.wait_for(lock, std::chrono::seconds(10), [&] { return last_result == id; })) continue;
    if (i < 20) continue;
    ++stats.received;
    stats.response_s.push_back(Seconds(answered - start));
    stats.result_s.push_back(Seconds(result_at - start));
  }
  stats.commands = n;
  watch.Reset();
  return stats;
}

CommandStats BenchCommands(int n, const std::string& journal) {
  ht::FunctionServerConfig config;
  config.listen.address = "127.0.0.1:0";
  config.journal_path = journal;
  ht::FunctionServer server(config);
  InstantFunction function(server);
  std::string why;
  if (!server.Start(function, &why)) {
    std::cerr << "hcm-bench-transport: " << why << "\n";
    std::exit(2);
  }
  CommandStats stats = RoundTrips(server.bound_address(), n, 2);
  server.Stop();
  return stats;
}

// `hcm serve ARGS...` as a child process; address() from its "hcm serve: ROLE listening on ADDR" line.
// Stopped with SIGTERM (and waited for) on destruction.
class ServeProcess {
 public:
  ServeProcess(const std::string& hcm, const std::vector<std::string>& args) {
    std::vector<std::string> all = {hcm, "serve"};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    int fds[2];
    if (::pipe(fds) != 0) Fail("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    const int rc = posix_spawn(&pid_, hcm.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    if (rc != 0) Fail("cannot start " + hcm);
    out_ = ::fdopen(fds[0], "r");
    char line[512] = {};
    const std::string text = std::fgets(line, sizeof line, out_) ? line : "";
    const auto at = text.find("listening on ");
    if (at == std::string::npos) Fail("hcm serve did not start: '" + text + "'");
    address_ = text.substr(at + 13);
    while (!address_.empty() && std::isspace(static_cast<unsigned char>(address_.back())))
      address_.pop_back();
  }
  ~ServeProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      ::waitpid(pid_, nullptr, 0);
    }
    if (out_) std::fclose(out_);
  }
  ServeProcess(const ServeProcess&) = delete;
  ServeProcess& operator=(const ServeProcess&) = delete;
  const std::string& address() const { return address_; }

 private:
  [[noreturn]] static void Fail(const std::string& why) {
    std::cerr << "hcm-bench-transport: " << why << "\n";
    std::exit(2);
  }
  pid_t pid_ = -1;
  std::FILE* out_ = nullptr;
  std::string address_;
};

struct CellStreamStats {
  std::uint64_t received = 0, gaps = 0;
  double wall_s = 0, first_stamp = 0, last_stamp = 0;
  long long due = 0;  // measurements the stamps say were made between the first and the last
};

// The real surrounding sensor's stream for `seconds` of wall time, after its first message.
CellStreamStats BenchCellStream(const std::string& address, double seconds, double rate_hz) {
  ht::RemoteConfig config;
  config.endpoint.address = address;
  ht::RemoteSurroundingMonitor remote(config);
  std::mutex mutex;
  std::condition_variable cv;
  CellStreamStats out;
  bool measuring = false;
  Clock::time_point started;
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult&, double stamp) {
        std::lock_guard lock(mutex);
        if (!measuring) {
          measuring = true;
          started = Clock::now();
          out.first_stamp = stamp;
          cv.notify_all();
        }
        out.last_stamp = stamp;
        ++out.received;
      });
  std::unique_lock lock(mutex);
  if (!cv.wait_for(lock, std::chrono::seconds(30), [&] { return measuring; })) {
    std::cerr << "hcm-bench-transport: no surrounding message from " << address << "\n";
    std::exit(2);
  }
  lock.unlock();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  subscription.Reset();
  lock.lock();
  out.wall_s = Seconds(Clock::now() - started);
  out.gaps = remote.stream_stats().gaps;
  out.due = std::llround((out.last_stamp - out.first_stamp) * rate_hz) + 1;
  return out;
}

// Publishes on its own thread at a fixed rate, stamping each message with the steady clock.
class PacedSurrounding final : public hi::SurroundingMonitor {
 public:
  hi::CallResult<hi::SetResult> SetMonitoringAreas(const hi::AreaSettingList&,
                                                   const hi::CallOptions&) override {
    return hi::CallResult<hi::SetResult>::Ok(hi::SetResult::kSucceeded);
  }
  hi::Subscription Subscribe(hi::SurroundingCallback callback) override {
    std::lock_guard lock(mutex_);
    callback_ = std::move(callback);
    cv_.notify_all();
    return hi::Subscription([this] {
      std::lock_guard l(mutex_);
      callback_ = nullptr;
    });
  }
  bool WaitSubscribed() {
    std::unique_lock lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(10), [&] { return static_cast<bool>(callback_); });
  }
  // Publishes count messages at rate_hz. Returns how many were published.
  int Run(int count, double rate_hz) {
    const auto period =
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
    auto next = Clock::now();
    const hi::SurroundingRecognitionResult result{{{hi::AreaCategory::kDanger, false},
                                                   {hi::AreaCategory::kWarning, false},
                                                   {hi::AreaCategory::kCaution, true}}};
    int published = 0;
    for (int i = 0; i < count; ++i) {
      next += period;
      std::this_thread::sleep_until(next);
      std::lock_guard lock(mutex_);
      if (!callback_) break;
      callback_(result, Seconds(Clock::now().time_since_epoch()));
      ++published;
    }
    return published;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  hi::SurroundingCallback callback_;
};

struct StreamStatsOut {
  int sent = 0;
  std::uint64_t received = 0, gaps = 0, server_drops = 0;
  double achieved_hz = 0;
  std::vector<double> latency_s;
};

StreamStatsOut BenchStream(double seconds, double rate_hz) {
  StreamStatsOut out;
  PacedSurrounding local;
  ht::SubsystemServerConfig config;
  config.listen.address = "127.0.0.1:0";
  ht::SubsystemServer server(config, {.surrounding = &local});
  std::string why;
  if (!server.Start(&why)) {
    std::cerr << "hcm-bench-transport: " << why << "\n";
    std::exit(2);
  }
  ht::RemoteConfig remote_config;
  remote_config.endpoint.address = server.bound_address();
  ht::RemoteSurroundingMonitor remote(remote_config);
  std::mutex mutex;
  std::vector<double> latency;
  latency.reserve(static_cast<size_t>(seconds * rate_hz) + 16);
  std::atomic<std::uint64_t> received{0};
  hi::Subscription subscription =
      remote.Subscribe([&](const hi::SurroundingRecognitionResult&, double stamp_s) {
        const double now = Seconds(Clock::now().time_since_epoch());
        std::lock_guard lock(mutex);
        latency.push_back(now - stamp_s);
        ++received;
      });
  if (!local.WaitSubscribed()) {
    std::cerr << "hcm-bench-transport: the stream did not connect\n";
    std::exit(2);
  }
  const int count = static_cast<int>(seconds * rate_hz);
  const auto start = Clock::now();
  out.sent = local.Run(count, rate_hz);
  const double elapsed = Seconds(Clock::now() - start);
  // Let the last messages arrive (bounded).
  for (int i = 0; i < 2000 && received.load() < static_cast<std::uint64_t>(out.sent); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  subscription.Reset();
  out.received = received.load();
  out.gaps = remote.stream_stats().gaps;
  out.server_drops = server.stream_drops();
  out.achieved_hz = out.sent / elapsed;
  std::lock_guard lock(mutex);
  out.latency_s = latency;
  server.Stop();
  return out;
}

// The hcm executable next to this one (build/bin), or empty.
std::string SiblingHcm() {
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const std::filesystem::path hcm = self.parent_path() / "hcm";
  return std::filesystem::exists(hcm) ? hcm.string() : std::string();
}

}  // namespace

int main(int argc, char** argv) {
  std::string json_path;
  int commands = 1000;
  double stream_seconds = 5.0;
  double rate_hz = 1000.0;
  std::string hcm = SiblingHcm();
  bool no_cell = false;
  CLI::App app{"The gRPC interface: command round trips, streams, and the served cell.",
               "hcm-bench-transport"};
  app.add_option("--commands", commands, "work commands to send")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--stream-seconds", stream_seconds, "seconds of streaming")
      ->check(hcm::bench::Positive())
      ->capture_default_str();
  app.add_option("--rate-hz", rate_hz, "stream rate")
      ->check(hcm::bench::Number(1, 1e5))
      ->capture_default_str();
  auto* hcm_option = app.add_option("--hcm", hcm, "the hcm executable for the served-cell rows");
  app.add_flag("--no-cell", no_cell, "skip the served-cell rows")->excludes(hcm_option);
  app.add_option("--json", json_path, "write the results as JSON");
  if (const auto rc = hcm::bench::ParseCommandLine(app, argc, argv)) return *rc;
  if (no_cell) hcm.clear();
  const std::string journal = (std::filesystem::temp_directory_path() /
                               ("hcm-bench-transport-" + std::to_string(::getpid()) + ".journal"))
                                  .string();
  const CommandStats c = BenchCommands(commands, journal);
  std::filesystem::remove(journal);
  const StreamStatsOut s = BenchStream(stream_seconds, rate_hz);
  std::optional<CommandStats> cell_commands;
  std::optional<CellStreamStats> cell_stream;
  if (!hcm.empty()) {
    {
      ServeProcess function(hcm, {"--role", "function", "--listen", "127.0.0.1:0", "--journal", journal});
      cell_commands = RoundTrips(function.address(), std::min(commands, 300), 999);
    }
    std::filesystem::remove(journal);
    ServeProcess surrounding(hcm, {"--role", "surrounding", "--listen", "127.0.0.1:0", "--surrounding-rate",
                                   std::to_string(rate_hz)});
    cell_stream = BenchCellStream(surrounding.address(), stream_seconds, rate_hz);
  }

  const double us = 1e6;
  std::printf("transport benchmark (loopback)\n");
  std::printf("  command -> response : n=%d  p50 %8.1f us  p99 %8.1f us\n", c.received,
              Percentile(c.response_s, 0.5) * us, Percentile(c.response_s, 0.99) * us);
  std::printf("  command -> result   : n=%d  p50 %8.1f us  p99 %8.1f us  (incl. journal fdatasync)\n",
              c.received, Percentile(c.result_s, 0.5) * us, Percentile(c.result_s, 0.99) * us);
  std::printf(
      "  surrounding stream  : %.0f Hz target, %.1f Hz achieved, sent %d, received %llu, lost %lld, "
      "server drops %llu\n",
      rate_hz, s.achieved_hz, s.sent, static_cast<unsigned long long>(s.received),
      static_cast<long long>(s.sent) - static_cast<long long>(s.received),
      static_cast<unsigned long long>(s.server_drops));
  std::printf("  stream latency      : p50 %8.1f us  p99 %8.1f us  max %8.1f us\n",
              Percentile(s.latency_s, 0.5) * us, Percentile(s.latency_s, 0.99) * us,
              Percentile(s.latency_s, 1.0) * us);
  long long cell_lost = 0;
  if (cell_commands) {
    const CommandStats& f = *cell_commands;
    const CellStreamStats& t = *cell_stream;
    cell_lost =
        std::max<long long>(0, t.due - static_cast<long long>(t.received)) + static_cast<long long>(t.gaps);
    std::printf("hcm serve with the simulated cell (%s)\n", hcm.c_str());
    std::printf("  command -> response : n=%d  p50 %8.1f us  p99 %8.1f us  (--role function, unknown type)\n",
                f.received, Percentile(f.response_s, 0.5) * us, Percentile(f.response_s, 0.99) * us);
    std::printf("  command -> result   : n=%d  p50 %8.1f us  p99 %8.1f us\n", f.received,
                Percentile(f.result_s, 0.5) * us, Percentile(f.result_s, 0.99) * us);
    std::printf(
        "  surrounding stream  : --role surrounding at %.0f Hz: %llu received in %.2f s wall (%.1f Hz), "
        "stamps %.3f..%.3f s (%lld due), gaps %llu, lost %lld\n",
        rate_hz, static_cast<unsigned long long>(t.received), t.wall_s, t.received / t.wall_s, t.first_stamp,
        t.last_stamp, t.due, static_cast<unsigned long long>(t.gaps), cell_lost);
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    out << "{\n";
    if (cell_commands) {
      const CommandStats& f = *cell_commands;
      const CellStreamStats& t = *cell_stream;
      out << "  \"cell_command_response_p50_us\": " << Percentile(f.response_s, 0.5) * us << ",\n"
          << "  \"cell_command_response_p99_us\": " << Percentile(f.response_s, 0.99) * us << ",\n"
          << "  \"cell_command_result_p50_us\": " << Percentile(f.result_s, 0.5) * us << ",\n"
          << "  \"cell_command_result_p99_us\": " << Percentile(f.result_s, 0.99) * us << ",\n"
          << "  \"cell_commands\": " << f.received << ",\n"
          << "  \"cell_stream_received\": " << t.received << ",\n"
          << "  \"cell_stream_wall_s\": " << t.wall_s << ",\n"
          << "  \"cell_stream_achieved_hz\": " << t.received / t.wall_s << ",\n"
          << "  \"cell_stream_due\": " << t.due << ",\n"
          << "  \"cell_stream_gaps\": " << t.gaps << ",\n"
          << "  \"cell_stream_lost\": " << cell_lost << ",\n";
    }
    out << "  \"command_response_p50_us\": " << Percentile(c.response_s, 0.5) * us << ",\n"
        << "  \"command_response_p99_us\": " << Percentile(c.response_s, 0.99) * us << ",\n"
        << "  \"command_result_p50_us\": " << Percentile(c.result_s, 0.5) * us << ",\n"
        << "  \"command_result_p99_us\": " << Percentile(c.result_s, 0.99) * us << ",\n"
        << "  \"commands\": " << c.received << ",\n"
        << "  \"stream_rate_hz\": " << rate_hz << ",\n"
        << "  \"stream_achieved_hz\": " << s.achieved_hz << ",\n"
        << "  \"stream_sent\": " << s.sent << ",\n"
        << "  \"stream_received\": " << s.received << ",\n"
        << "  \"stream_lost\": " << (static_cast<long long>(s.sent) - static_cast<long long>(s.received))
        << ",\n"
        << "  \"stream_server_drops\": " << s.server_drops << ",\n"
        << "  \"stream_latency_p50_us\": " << Percentile(s.latency_s, 0.5) * us << ",\n"
        << "  \"stream_latency_p99_us\": " << Percentile(s.latency_s, 0.99) * us << "\n"
        << "}\n";
  }
  return s.sent == static_cast<int>(s.received) && cell_lost == 0 ? 0 : 1;
}
