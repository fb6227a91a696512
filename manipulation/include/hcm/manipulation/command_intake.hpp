// Command intake of the manipulation function: "send work command" → received / busy / fatalError at once,
// the work itself on a worker thread, and exactly one work result per received command, whatever happens.
//
// The intake knows nothing about motion: it validates commands, keeps the function's state (idle, running,
// fatal), runs each accepted command through a WorkRunner, measures the cycle time and delivers results to
// the upper application in order on a dispatcher thread (a slow upper application never stalls the worker).
//
// Guarantees (tested):
// - SendWorkCommand never blocks on running work and is safe from any number of threads.
// - While a command runs, every other command is answered kBusy; after a hardware fault (WorkOutcome with
//   fatal = true, EnterFatal(), or WorkRunner::HardwareFault() while idle: polled at every command and every
//   IntakeConfig::supervision_period_s), every command is answered kFatalError until Recover() succeeds.
// - A command that fails validation (decoding problems, unknown FrameId, unknown workpiece type, an unknown
//   or malformed property, ...) is answered kReceived and then a failed WorkResult that lists every problem
//   with subsystem ID upper-application: nothing sent is lost, and the function does not become busy.
// - A WorkRunner that throws yields a failed result naming the function (subsystem manipulation-function).
// - Destroying the intake cancels the running command through its CancellationToken, waits for it and
//   still delivers its result, then delivers every queued result.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "hcm/interface/clock.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/interface/types.hpp"
#include "hcm/interface/validation.hpp"

namespace hcm::manipulation {

// The work command's properties the function understands (spec: "usable names must be defined beforehand").
struct CommandProperties {
  std::string arm;     // "arm": which arm to use; one of IntakeConfig::arms (default: the first)
  double speed = 1.0;  // "speed": maximum speed override in (0, 1]
  interface::GripperKind grasp = interface::GripperKind::kVacuum;  // "grasp": "vacuum" or "jaw"
  bool grasp_given = false;  // whether the command named the grasp (else the cell's end-effector decides)
};

struct IntakeConfig {
  std::vector<std::string> arms = {"main"};  // valid values of the "arm" property; the first is the default
  // The workpiece types the work detection subsystem knows; empty = not checked at intake.
  std::set<interface::WorkpieceTypeId> known_workpiece_types;
  bool strict_area_order = false;  // reject areas given end → start (default: warn and accept)
  // While no command runs, WorkRunner::HardwareFault() is polled this often (wall s; 0 = only when a
  // command arrives): a fault while idle makes the function fatal at once, not at the next command.
  double supervision_period_s = 0.05;

  bool IsValid(std::string* why) const;
};

// A command that passed validation, with its properties parsed.
struct AcceptedCommand {
  interface::WorkCommand command;
  CommandProperties properties;
  double received_at_s = 0.0;  // on the intake's clock
};

// What running one command produced. `errors` must say why when success is false.
struct WorkOutcome {
  bool success = false;
  std::vector<interface::ErrorInfo> errors;
  bool fatal = false;  // a hardware fault: the function refuses commands until Recover()
};

// Runs one accepted command to completion. Called on the intake's worker thread, one command at a time.
// Must return promptly once `cancel` is cancelled (with a failed outcome saying so).
class WorkRunner {
 public:
  virtual ~WorkRunner() = default;
  virtual WorkOutcome Run(const AcceptedCommand& command, const interface::CancellationToken& cancel) = 0;
  // Called by Recover(): clear a hardware fault. Returns false with a reason if the cause is still there.
  virtual bool Recover(std::string* why) {
    (void)why;
    return true;
  }
  // A hardware fault present now (e-stop, drive fault, end-effector fault), in words; nullopt when none.
  // Called by the intake while no command runs (at each command and every supervision period), from any
  // thread: must be thread-safe and quick.
  virtual std::optional<std::string> HardwareFault() { return std::nullopt; }
};

// Parses and checks the "arm", "speed" and "grasp" properties; every problem goes into `report` with the
// JSON pointer of the property ("/properties/1/value: ..."). Unknown names are errors.
CommandProperties ParseProperties(const std::vector<interface::Property>& properties,
                                  const IntakeConfig& config, interface::ValidationReport& report);

class CommandIntake final : public interface::ManipulationFunctionPort {
 public:
  // `frames` defines the FrameIds commands may use. All references must outlive the intake.
  // Throws std::invalid_argument when the config is invalid (the message says why).
  CommandIntake(IntakeConfig config, const interface::FrameRegistry& frames, WorkRunner& runner,
                interface::UpperApplication& upper, const interface::Clock& clock);
  ~CommandIntake() override;
  CommandIntake(const CommandIntake&) = delete;
  CommandIntake& operator=(const CommandIntake&) = delete;

  interface::CommandReception SendWorkCommand(const interface::WorkCommand& command) override;

  // Hardware supervision calls this on an e-stop or drive fault outside a command (during one, the
  // runner reports it through WorkOutcome::fatal).
  void EnterFatal(const std::string& reason);
  // Leaves the fatal state if the runner can recover. Returns false (with `why`) otherwise.
  bool Recover(std::string* why = nullptr);
  // The port's form of Recover (e.g. for a recover call over the network).
  interface::RecoveryOutcome RequestRecovery() override;

  // Blocks until no command runs and every result has been delivered (for demos and tests).
  void WaitIdle();

  bool busy() const;
  bool fatal() const;
  // Results handed to the upper application so far.
  size_t results_delivered() const;

 private:
  void WorkerLoop();
  void DispatcherLoop();
  void SupervisionLoop();
  // Enters the fatal state when the runner reports a hardware fault and no command runs.
  void CheckHardware();
  void Publish(interface::WorkResult result);

  const IntakeConfig config_;
  const interface::FrameRegistry& frames_;
  WorkRunner& runner_;
  interface::UpperApplication& upper_;
  const interface::Clock& clock_;

  mutable std::mutex mutex_;
  std::condition_variable work_cv_;
  std::condition_variable idle_cv_;
  std::optional<AcceptedCommand> pending_;  // accepted, not yet picked up by the worker
  bool running_ = false;                    // pending_ or a command on the worker
  interface::CommandId running_id_ = 0;     // the command on the worker, while running_
  std::optional<std::string> fatal_reason_;
  interface::CancellationToken cancel_;
  bool stopping_ = false;

  std::deque<interface::WorkResult> outbox_;
  std::condition_variable outbox_cv_;
  bool delivering_ = false;
  size_t delivered_ = 0;

  std::thread worker_;
  std::thread dispatcher_;
  std::thread supervisor_;
  std::condition_variable supervision_cv_;
};

}  // namespace hcm::manipulation
