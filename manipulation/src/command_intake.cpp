#include "hcm/manipulation/command_intake.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "hcm/interface/subsystem_ids.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {

namespace {
namespace subsystem = hi::subsystem;

std::string Joined(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}
}  // namespace

bool IntakeConfig::IsValid(std::string* why) const {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  if (arms.empty()) return fail("arms: at least one arm name is needed (the default arm)");
  if (!(supervision_period_s >= 0)) return fail("supervision_period_s must be >= 0 s (0: off)");
  for (const auto& a : arms) {
    if (a.empty()) return fail("arms: an arm name is empty");
  }
  return true;
}

CommandProperties ParseProperties(const std::vector<hi::Property>& properties, const IntakeConfig& config,
                                  hi::ValidationReport& report) {
  CommandProperties parsed;
  parsed.arm = config.arms.empty() ? "" : config.arms.front();
  for (size_t i = 0; i < properties.size(); ++i) {
    const hi::Property& p = properties[i];
    const std::string path = "/properties/" + std::to_string(i);
    if (p.name == "arm") {
      bool known = false;
      for (const auto& a : config.arms) known |= a == p.value;
      if (!known) {
        report.Add(path + "/value",
                   "unknown arm '" + p.value + "' (this cell has: " + Joined(config.arms) + ")");
      } else {
        parsed.arm = p.value;
      }
    } else if (p.name == "speed") {
      char* end = nullptr;
      const double v = std::strtod(p.value.c_str(), &end);
      if (p.value.empty() || end != p.value.c_str() + p.value.size() || !std::isfinite(v) || v <= 0 ||
          v > 1) {
        report.Add(path + "/value",
                   "speed must be a number in (0, 1] (a fraction of full speed), got '" + p.value + "'");
      } else {
        parsed.speed = v;
      }
    } else if (p.name == "grasp") {
      if (p.value == "vacuum") {
        parsed.grasp = hi::GripperKind::kVacuum;
      } else if (p.value == "jaw") {
        parsed.grasp = hi::GripperKind::kParallelJaw;
      } else {
        report.Add(path + "/value", "grasp must be 'vacuum' or 'jaw', got '" + p.value + "'");
        continue;
      }
      parsed.grasp_given = true;
    } else if (!p.name.empty()) {
      report.Add(path + "/name",
                 "unknown property '" + p.name + "' (this function understands: arm, speed, grasp)");
    }
  }
  return parsed;
}

CommandIntake::CommandIntake(IntakeConfig config, const hi::FrameRegistry& frames, WorkRunner& runner,
                             hi::UpperApplication& upper, const hi::Clock& clock)
    : config_(std::move(config)), frames_(frames), runner_(runner), upper_(upper), clock_(clock) {
  std::string why;
  if (!config_.IsValid(&why)) throw std::invalid_argument("invalid IntakeConfig: " + why);
  worker_ = std::thread([this] { WorkerLoop(); });
  dispatcher_ = std::thread([this] { DispatcherLoop(); });
  if (config_.supervision_period_s > 0) supervisor_ = std::thread([this] { SupervisionLoop(); });
}

CommandIntake::~CommandIntake() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    cancel_.Cancel();
  }
  work_cv_.notify_all();
  supervision_cv_.notify_all();
  if (supervisor_.joinable()) supervisor_.join();
  worker_.join();  // the running command's result is published before the worker exits
  outbox_cv_.notify_all();
  dispatcher_.join();  // drains the outbox first
}

hi::CommandReception CommandIntake::SendWorkCommand(const hi::WorkCommand& command) {
  const double now = clock_.Now();
  hi::ValidationContext context;
  context.frames = &frames_;
  context.known_workpiece_types =
      config_.known_workpiece_types.empty() ? nullptr : &config_.known_workpiece_types;
  context.strict_area_order = config_.strict_area_order;
  hi::ValidationReport report = hi::Validate(command, context);
  CommandProperties properties = ParseProperties(command.properties, config_, report);
  CheckHardware();

  std::lock_guard lock(mutex_);
  if (stopping_) return {hi::WorkCommandResponse::kFatalError, "the function is shutting down"};
  if (fatal_reason_) {
    return {hi::WorkCommandResponse::kFatalError,
            "fatal: " + *fatal_reason_ + " (recover before new commands)"};
  }
  if (running_) {
    const hi::CommandId current = pending_ ? pending_->command.command_id : running_id_;
    return {hi::WorkCommandResponse::kBusy, "busy: command " + std::to_string(current) + " is running"};
  }
  if (!report.ok()) {
    hi::WorkResult result{command.command_id, false, std::max(0.0, clock_.Now() - now), {}};
    for (const auto& problem : report.problems) {
      if (problem.severity == hi::Problem::Severity::kError) {
        result.errors.push_back(
            {subsystem::kUpperApplication, "invalid work command: " + problem.ToString()});
      }
    }
    outbox_.push_back(std::move(result));
    outbox_cv_.notify_all();
    return {hi::WorkCommandResponse::kReceived, ""};
  }
  pending_ = AcceptedCommand{command, properties, now};
  running_ = true;
  cancel_ = hi::CancellationToken();
  work_cv_.notify_all();
  return {hi::WorkCommandResponse::kReceived, ""};
}

void CommandIntake::WorkerLoop() {
  std::unique_lock lock(mutex_);
  while (true) {
    work_cv_.wait(lock, [&] { return pending_.has_value() || stopping_; });
    if (!pending_) return;  // stopping with nothing to do
    const AcceptedCommand job = std::move(*pending_);
    pending_.reset();
    running_id_ = job.command.command_id;
    const hi::CancellationToken cancel = cancel_;
    lock.unlock();

    WorkOutcome outcome;
    try {
      outcome = runner_.Run(job, cancel);
    } catch (const std::exception& e) {
      outcome = {
          false, {{subsystem::kManipulationFunction, std::string("internal error: ") + e.what()}}, false};
    } catch (...) {
      outcome = {false, {{subsystem::kManipulationFunction, "internal error: unknown exception"}}, false};
    }
    if (!outcome.success && outcome.errors.empty()) {
      outcome.errors.push_back(
          {subsystem::kManipulationFunction, "the work failed without a reason (a bug)"});
    }
    hi::WorkResult result{job.command.command_id, outcome.success,
                          std::max(0.0, clock_.Now() - job.received_at_s), std::move(outcome.errors)};

    lock.lock();
    if (outcome.fatal && !fatal_reason_) {
      fatal_reason_ = result.errors.empty() ? "hardware fault" : result.errors.front().message;
    }
    outbox_.push_back(std::move(result));
    outbox_cv_.notify_all();
    running_ = false;
    idle_cv_.notify_all();
  }
}

void CommandIntake::DispatcherLoop() {
  std::unique_lock lock(mutex_);
  while (true) {
    outbox_cv_.wait(lock, [&] { return !outbox_.empty() || (stopping_ && !running_); });
    if (outbox_.empty()) return;
    hi::WorkResult result = std::move(outbox_.front());
    outbox_.pop_front();
    delivering_ = true;
    lock.unlock();
    try {
      upper_.SendWorkResult(result);
    } catch (...) {
      // The upper application's own failure; the result was handed over once, as promised.
    }
    lock.lock();
    delivering_ = false;
    ++delivered_;
    idle_cv_.notify_all();
  }
}

void CommandIntake::CheckHardware() {
  {
    std::lock_guard lock(mutex_);
    if (running_ || fatal_reason_ || stopping_) return;  // a running command reports its own faults
  }
  const std::optional<std::string> fault = runner_.HardwareFault();
  if (!fault) return;
  std::lock_guard lock(mutex_);
  if (!running_ && !fatal_reason_) fatal_reason_ = *fault;
}

void CommandIntake::SupervisionLoop() {
  const auto period = std::chrono::duration<double>(config_.supervision_period_s);
  std::unique_lock lock(mutex_);
  while (!stopping_) {
    supervision_cv_.wait_for(lock, period, [&] { return stopping_; });
    if (stopping_) return;
    lock.unlock();
    CheckHardware();
    lock.lock();
  }
}

hi::RecoveryOutcome CommandIntake::RequestRecovery() {
  std::string why;
  if (Recover(&why)) return {true, ""};
  return {false, why};
}

void CommandIntake::EnterFatal(const std::string& reason) {
  std::lock_guard lock(mutex_);
  if (!fatal_reason_) fatal_reason_ = reason;
  cancel_.Cancel();  // a running command stops and reports
}

bool CommandIntake::Recover(std::string* why) {
  {
    std::lock_guard lock(mutex_);
    if (!fatal_reason_) return true;
    if (running_) {
      if (why) *why = "a command is still finishing";
      return false;
    }
  }
  std::string reason;
  if (!runner_.Recover(&reason)) {
    if (why) *why = reason;
    return false;
  }
  std::lock_guard lock(mutex_);
  fatal_reason_.reset();
  return true;
}

void CommandIntake::WaitIdle() {
  std::unique_lock lock(mutex_);
  idle_cv_.wait(lock, [&] { return !running_ && outbox_.empty() && !delivering_; });
}

bool CommandIntake::busy() const {
  std::lock_guard lock(mutex_);
  return running_;
}

bool CommandIntake::fatal() const {
  std::lock_guard lock(mutex_);
  return fatal_reason_.has_value();
}

size_t CommandIntake::results_delivered() const {
  std::lock_guard lock(mutex_);
  return delivered_;
}

}  // namespace hcm::manipulation
