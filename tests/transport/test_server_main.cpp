// transport_test_server: `hcm serve --role function` (apps/src/serve_command.cpp's RunServe) with a test
// double behind it — the real CommandIntake in front of a WorkRunner that succeeds every command, at once or
// after --work-ms milliseconds (cancellable), except workpiece type 99: a fatal hardware fault — for the
// Python example, the `hcm client` tests and the fault injection suite. Options: --listen ADDR --journal FILE
// --run-for S [--work-ms MS]
// [--tls-cert FILE --tls-key FILE --token-file FILE].
#include <chrono>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "hcm/interface/clock.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/subsystem_ids.hpp"
#include "hcm/manipulation/command_intake.hpp"
#include "serve_command.hpp"

namespace {

namespace hi = hcm::interface;
namespace hm = hcm::manipulation;

// Workpiece type kFaultType stands for a hardware fault during the work: the outcome is fatal (the function
// answers fatalError until a recovery request).
constexpr hi::WorkpieceTypeId kFaultType = 99;

class TimedRunner final : public hm::WorkRunner {
 public:
  explicit TimedRunner(double work_s) : work_s_(work_s) {}
  hm::WorkOutcome Run(const hm::AcceptedCommand& command, const hi::CancellationToken& cancel) override {
    if (command.command.workpiece_type_id == kFaultType)
      return {false, {{6, "the arm reported emergency-stop (test double)"}}, true};
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(work_s_);
    while (std::chrono::steady_clock::now() < until) {
      if (cancel.cancelled()) return {false, {{hi::subsystem::kManipulationFunction, "cancelled"}}, false};
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return {true, {}, false};
  }

 private:
  double work_s_;
};

// The intake and everything it references, as one port.
class TestFunction final : public hi::ManipulationFunctionPort {
 public:
  TestFunction(hi::UpperApplication& upper, double work_s)
      : frames_(hi::FrameRegistry::Default()),
        runner_(work_s),
        intake_(hm::IntakeConfig{}, frames_, runner_, upper, clock_) {}
  hi::CommandReception SendWorkCommand(const hi::WorkCommand& command) override {
    return intake_.SendWorkCommand(command);
  }
  hi::RecoveryOutcome RequestRecovery() override { return intake_.RequestRecovery(); }

 private:
  hi::FrameRegistry frames_;
  hi::SteadyClock clock_;
  TimedRunner runner_;
  hm::CommandIntake intake_;
};

}  // namespace

int main(int argc, char** argv) {
  hcm::apps::ServeOptions options;
  options.role = "function";
  double work_s = 0.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const std::string value = argv[i + 1];
    if (flag == "--listen") {
      options.listen = value;
    } else if (flag == "--journal") {
      options.journal = value;
    } else if (flag == "--run-for") {
      options.run_for_s = std::stod(value);
    } else if (flag == "--work-ms") {
      work_s = std::stod(value) / 1000.0;
    } else if (flag == "--tls-cert") {
      options.tls_cert = value;
    } else if (flag == "--tls-key") {
      options.tls_key = value;
    } else if (flag == "--token-file") {
      options.token_file = value;
    } else {
      std::cerr << "transport_test_server: unknown option " << flag << "\n";
      return 2;
    }
  }
  hcm::apps::ServeBackends backends;
  backends.function = [work_s](hi::UpperApplication& upper) {
    return std::make_unique<TestFunction>(upper, work_s);
  };
  return hcm::apps::RunServe(options, backends, std::cout, std::cerr);
}
