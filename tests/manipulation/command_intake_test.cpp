#include "hcm/manipulation/command_intake.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <future>
#include <map>
#include <thread>

#include "hcm/interface/subsystem_ids.hpp"

namespace hi = hcm::interface;

namespace hcm::manipulation {
namespace {

using namespace std::chrono_literals;
namespace subsystem = hi::subsystem;

// Records every result; checks that none arrives twice.
class RecordingUpperApp final : public hi::UpperApplication {
 public:
  void SendWorkResult(const hi::WorkResult& result) override {
    std::lock_guard lock(mutex_);
    results_.push_back(result);
  }
  std::vector<hi::WorkResult> results() const {
    std::lock_guard lock(mutex_);
    return results_;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<hi::WorkResult> results_;
};

// A runner whose behaviour each test scripts: it can block until released, fail, throw or report a fault.
class ScriptedRunner final : public WorkRunner {
 public:
  enum class Mode { kSucceed, kFail, kThrow, kFatal, kBlockUntilCancelled };
  std::atomic<Mode> mode{Mode::kSucceed};
  std::atomic<int> runs{0};
  std::atomic<bool> started{false};
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  bool block = false;
  bool recoverable = true;
  AcceptedCommand last;

  WorkOutcome Run(const AcceptedCommand& command, const hi::CancellationToken& cancel) override {
    last = command;
    ++runs;
    started = true;
    if (block) released.wait();
    switch (mode.load()) {
      case Mode::kSucceed:
        return {true, {}, false};
      case Mode::kFail:
        return {false, {{subsystem::kWorkDetection, "no graspable workpiece"}}, false};
      case Mode::kThrow:
        throw std::runtime_error("planner exploded");
      case Mode::kFatal:
        return {false, {{subsystem::kArm, "emergency stop pressed"}}, true};
      case Mode::kBlockUntilCancelled:
        while (!cancel.cancelled()) std::this_thread::sleep_for(1ms);
        return {
            false, {{subsystem::kManipulationFunction, "cancelled: the function is shutting down"}}, false};
    }
    return {};
  }
  bool Recover(std::string* why) override {
    if (!recoverable && why) *why = "e-stop still pressed";
    if (recoverable) fault = false;
    return recoverable;
  }
  std::atomic<bool> fault{false};  // a hardware fault while idle, reported by HardwareFault()
  std::optional<std::string> HardwareFault() override {
    if (fault) return std::string("the arm reports emergency-stop");
    return std::nullopt;
  }
};

hi::WorkCommand Command(hi::CommandId id) {
  hi::WorkCommand c;
  c.command_id = id;
  c.workpiece_type_id = 2;
  c.work_area = {{0, {0.3, -0.2, 0.0}}, {0, {0.7, 0.2, 0.3}}};
  c.discharge_pose = hi::WorldPose{0, {0.1, 0.5, 0.1}, {0, 0, 0, 1}};
  return c;
}

struct Fixture {
  hi::FrameRegistry frames = hi::FrameRegistry::Default();
  hi::SteadyClock clock;
  ScriptedRunner runner;
  RecordingUpperApp upper;
};

TEST(CommandIntake, ReceivesRunsAndReportsOneResult) {
  Fixture f;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  const auto reception = intake.SendWorkCommand(Command(7));
  EXPECT_EQ(reception.response, hi::WorkCommandResponse::kReceived);
  EXPECT_EQ(reception.message, "");
  intake.WaitIdle();
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].command_id, 7u);
  EXPECT_TRUE(results[0].success);
  EXPECT_GE(results[0].cycle_time, 0.0);
  EXPECT_EQ(f.runner.last.properties.arm, "main");
}

TEST(CommandIntake, BusyWhileACommandRuns) {
  Fixture f;
  f.runner.block = true;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  ASSERT_EQ(intake.SendWorkCommand(Command(1)).response, hi::WorkCommandResponse::kReceived);
  const auto busy = intake.SendWorkCommand(Command(2));
  EXPECT_EQ(busy.response, hi::WorkCommandResponse::kBusy);
  EXPECT_EQ(busy.message, "busy: command 1 is running");
  f.runner.release.set_value();
  intake.WaitIdle();
  EXPECT_EQ(intake.SendWorkCommand(Command(3)).response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 2u);  // commands 1 and 3; the busy one was never received
  EXPECT_EQ(results[0].command_id, 1u);
  EXPECT_EQ(results[1].command_id, 3u);
}

TEST(CommandIntake, ConcurrentSendersGetExactlyOneReceived) {
  Fixture f;
  f.runner.block = true;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  std::atomic<int> received{0}, busy{0};
  std::vector<std::thread> senders;
  for (int i = 0; i < 50; ++i) {
    senders.emplace_back([&, i] {
      const auto r = intake.SendWorkCommand(Command(100 + i)).response;
      (r == hi::WorkCommandResponse::kReceived ? received : busy)++;
    });
  }
  for (auto& t : senders) t.join();
  EXPECT_EQ(received.load(), 1);
  EXPECT_EQ(busy.load(), 49);
  f.runner.release.set_value();
  intake.WaitIdle();
  EXPECT_EQ(f.upper.results().size(), 1u);
}

TEST(CommandIntake, InvalidCommandIsReceivedAndFailsAtOnceListingEveryProblem) {
  Fixture f;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  hi::WorkCommand bad = Command(9);
  bad.work_area.end.position = {0.7, 0.2};
  bad.properties = {{"colour", "red"}, {"speed", "2"}};
  EXPECT_EQ(intake.SendWorkCommand(bad).response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  EXPECT_EQ(f.runner.runs.load(), 0);  // no motion for an invalid command
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_FALSE(results[0].success);
  ASSERT_EQ(results[0].errors.size(), 3u);
  for (const auto& e : results[0].errors) EXPECT_EQ(e.subsystem_id, subsystem::kUpperApplication);
  EXPECT_EQ(results[0].errors[0].message,
            "invalid work command: /workArea/end/position: expected 3 values for cartesian_m, got 2");
  EXPECT_EQ(
      results[0].errors[1].message,
      "invalid work command: /properties/0/name: unknown property 'colour' (this function understands: arm, "
      "speed, grasp)");
  EXPECT_EQ(results[0].errors[2].message,
            "invalid work command: /properties/1/value: speed must be a number in (0, 1] (a fraction of full "
            "speed), got '2'");
  EXPECT_FALSE(intake.busy());
}

TEST(CommandIntake, ThousandMalformedCommandsGiveThousandClearRejections) {
  Fixture f;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  for (int i = 0; i < 1000; ++i) {
    hi::WorkCommand bad = Command(i);
    switch (i % 4) {
      case 0:
        bad.work_area.start.position[0] = std::nan("");
        break;
      case 1:
        bad.discharge_pose->orientation = {0, 0, 0, 3};
        break;
      case 2:
        bad.work_area.start.frame_id = 77;
        break;
      case 3:
        bad.properties = {{"arm", "left"}};
        break;
    }
    ASSERT_EQ(intake.SendWorkCommand(bad).response, hi::WorkCommandResponse::kReceived);
  }
  intake.WaitIdle();
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 1000u);
  for (int i = 0; i < 1000; ++i) {
    EXPECT_EQ(results[i].command_id, static_cast<hi::CommandId>(i));
    EXPECT_FALSE(results[i].success);
    ASSERT_EQ(results[i].errors.size(), 1u);
  }
  EXPECT_EQ(results[3].errors[0].message,
            "invalid work command: /properties/0/value: unknown arm 'left' (this cell has: main)");
  EXPECT_EQ(f.runner.runs.load(), 0);
}

TEST(CommandIntake, PropertiesAreParsed) {
  IntakeConfig config;
  config.arms = {"left", "right"};
  hi::ValidationReport report;
  const auto p = ParseProperties({{"arm", "right"}, {"speed", "0.5"}, {"grasp", "jaw"}}, config, report);
  EXPECT_TRUE(report.ok()) << report.ToString();
  EXPECT_EQ(p.arm, "right");
  EXPECT_DOUBLE_EQ(p.speed, 0.5);
  EXPECT_EQ(p.grasp, hi::GripperKind::kParallelJaw);
  EXPECT_TRUE(p.grasp_given);
  hi::ValidationReport bad;
  ParseProperties({{"grasp", "magnet"}, {"speed", "fast"}, {"speed", "0"}}, config, bad);
  EXPECT_EQ(bad.ToString(),
            "/properties/0/value: grasp must be 'vacuum' or 'jaw', got 'magnet'\n"
            "/properties/1/value: speed must be a number in (0, 1] (a fraction of full speed), got 'fast'\n"
            "/properties/2/value: speed must be a number in (0, 1] (a fraction of full speed), got '0'\n");
}

TEST(CommandIntake, UnknownWorkpieceTypeIsRejected) {
  Fixture f;
  IntakeConfig config;
  config.known_workpiece_types = {1, 3};
  CommandIntake intake(config, f.frames, f.runner, f.upper, f.clock);
  intake.SendWorkCommand(Command(4));
  intake.WaitIdle();
  ASSERT_EQ(f.upper.results().size(), 1u);
  EXPECT_EQ(f.upper.results()[0].errors[0].message,
            "invalid work command: /workpieceTypeId: unknown workpiece type 2 (known: 1, 3)");
}

TEST(CommandIntake, RunnerExceptionBecomesAFailedResult) {
  Fixture f;
  f.runner.mode = ScriptedRunner::Mode::kThrow;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  intake.SendWorkCommand(Command(5));
  intake.WaitIdle();
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_FALSE(results[0].success);
  EXPECT_EQ(results[0].errors[0].subsystem_id, subsystem::kManipulationFunction);
  EXPECT_EQ(results[0].errors[0].message, "internal error: planner exploded");
  EXPECT_FALSE(intake.fatal());
}

TEST(CommandIntake, HardwareFaultMakesEveryLaterCommandFatalUntilRecovery) {
  Fixture f;
  f.runner.mode = ScriptedRunner::Mode::kFatal;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  intake.SendWorkCommand(Command(1));
  intake.WaitIdle();
  EXPECT_TRUE(intake.fatal());
  const auto refused = intake.SendWorkCommand(Command(2));
  EXPECT_EQ(refused.response, hi::WorkCommandResponse::kFatalError);
  EXPECT_EQ(refused.message, "fatal: emergency stop pressed (recover before new commands)");
  f.runner.recoverable = false;
  std::string why;
  EXPECT_FALSE(intake.Recover(&why));
  EXPECT_EQ(why, "e-stop still pressed");
  f.runner.recoverable = true;
  EXPECT_TRUE(intake.Recover(&why));
  f.runner.mode = ScriptedRunner::Mode::kSucceed;
  EXPECT_EQ(intake.SendWorkCommand(Command(3)).response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  EXPECT_EQ(f.upper.results().size(), 2u);
}

// Spec §2.4.3 fatalError ("cannot operate for a hardware reason; needs some recovery"): a fault while idle
// is noticed by the supervision at once, without a command, and by a command that arrives before it.
TEST(CommandIntake, WorkCommandResponse_FatalErrorOnAHardwareFaultWhileIdle) {
  Fixture f;
  IntakeConfig config;
  config.supervision_period_s = 0.01;
  CommandIntake intake(config, f.frames, f.runner, f.upper, f.clock);
  f.runner.fault = true;
  const auto until = std::chrono::steady_clock::now() + 2s;
  while (!intake.fatal() && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(1ms);
  EXPECT_TRUE(intake.fatal());
  const auto refused = intake.SendWorkCommand(Command(1));
  EXPECT_EQ(refused.response, hi::WorkCommandResponse::kFatalError);
  EXPECT_EQ(refused.message, "fatal: the arm reports emergency-stop (recover before new commands)");
  EXPECT_EQ(f.runner.runs, 0);
  const hi::RecoveryOutcome recovered = intake.RequestRecovery();
  EXPECT_TRUE(recovered.recovered) << recovered.message;
  EXPECT_EQ(intake.SendWorkCommand(Command(2)).response, hi::WorkCommandResponse::kReceived);
  intake.WaitIdle();
  ASSERT_EQ(f.upper.results().size(), 1u);  // only the received command has a result

  // Without supervision the fault is still caught when a command arrives.
  Fixture g;
  IntakeConfig off;
  off.supervision_period_s = 0;
  CommandIntake unsupervised(off, g.frames, g.runner, g.upper, g.clock);
  g.runner.fault = true;
  EXPECT_EQ(unsupervised.SendWorkCommand(Command(3)).response, hi::WorkCommandResponse::kFatalError);
}

TEST(CommandIntake, EnterFatalOutsideACommand) {
  Fixture f;
  CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
  intake.EnterFatal("drive fault on joint 3");
  EXPECT_EQ(intake.SendWorkCommand(Command(1)).message,
            "fatal: drive fault on joint 3 (recover before new commands)");
  EXPECT_TRUE(intake.Recover());
  EXPECT_EQ(intake.SendWorkCommand(Command(1)).response, hi::WorkCommandResponse::kReceived);
}

TEST(CommandIntake, DestructionCancelsTheRunningCommandAndStillReportsIt) {
  Fixture f;
  f.runner.mode = ScriptedRunner::Mode::kBlockUntilCancelled;
  {
    CommandIntake intake({}, f.frames, f.runner, f.upper, f.clock);
    intake.SendWorkCommand(Command(11));
    while (!f.runner.started) std::this_thread::sleep_for(1ms);
  }
  const auto results = f.upper.results();
  ASSERT_EQ(results.size(), 1u);
  EXPECT_EQ(results[0].command_id, 11u);
  EXPECT_FALSE(results[0].success);
  EXPECT_EQ(results[0].errors[0].message, "cancelled: the function is shutting down");
}

TEST(CommandIntake, RejectsAnInvalidConfig) {
  Fixture f;
  IntakeConfig config;
  config.arms.clear();
  try {
    CommandIntake intake(config, f.frames, f.runner, f.upper, f.clock);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "invalid IntakeConfig: arms: at least one arm name is needed (the default arm)");
  }
}

}  // namespace
}  // namespace hcm::manipulation
