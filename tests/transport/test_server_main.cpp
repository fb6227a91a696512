// transport_test_server: `hcm serve --role function` (apps/src/serve_command.cpp's RunServe) with a test
// double behind it — the real CommandIntake in front of a WorkRunner that succeeds every command at once
// (except workpiece type 99: a fatal hardware fault) —
// for the Python example and the `hcm client` tests. Options: --listen ADDR --journal FILE --run-for S
// [--tls-cert FILE --tls-key FILE --token-file FILE].
#include <iostream>
#include <memory>
#include <string>

#include "hcm/interface/clock.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/manipulation/command_intake.hpp"
#include "serve_command.hpp"

namespace {

namespace hi = hcm::interface;
namespace hm = hcm::manipulation;

// Workpiece type kFaultType stands for a hardware fault during the work: the outcome is fatal (the function
// answers fatalError until a recovery request).
constexpr hi::WorkpieceTypeId kFaultType = 99;

class InstantRunner final : public hm::WorkRunner {
 public:
  hm::WorkOutcome Run(const hm::AcceptedCommand& command, const hi::CancellationToken&) override {
    if (command.command.workpiece_type_id == kFaultType)
      return {false, {{6, "the arm reported emergency-stop (test double)"}}, true};
    return {true, {}, false};
  }
};

// The intake and everything it references, as one port.
class TestFunction final : public hi::ManipulationFunctionPort {
 public:
  explicit TestFunction(hi::UpperApplication& upper)
      : frames_(hi::FrameRegistry::Default()), intake_(hm::IntakeConfig{}, frames_, runner_, upper, clock_) {}
  hi::CommandReception SendWorkCommand(const hi::WorkCommand& command) override {
    return intake_.SendWorkCommand(command);
  }
  hi::RecoveryOutcome RequestRecovery() override { return intake_.RequestRecovery(); }

 private:
  hi::FrameRegistry frames_;
  hi::SteadyClock clock_;
  InstantRunner runner_;
  hm::CommandIntake intake_;
};

}  // namespace

int main(int argc, char** argv) {
  hcm::apps::ServeOptions options;
  options.role = "function";
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const std::string value = argv[i + 1];
    if (flag == "--listen") {
      options.listen = value;
    } else if (flag == "--journal") {
      options.journal = value;
    } else if (flag == "--run-for") {
      options.run_for_s = std::stod(value);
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
  backends.function = [](hi::UpperApplication& upper) { return std::make_unique<TestFunction>(upper); };
  return hcm::apps::RunServe(options, backends, std::cout, std::cerr);
}
