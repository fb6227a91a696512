// Ports: one abstract class per operation or stream of the spec (§2.4.2, §2.4.3), plus the hardware ports.
//
// The function (manipulation/) talks to every neighbour only through these classes, so the same function
// runs in one process against the simulator (hw_sim/, perception/) or against remote subsystems (transport/).
//
// Common rules:
// - Calls take CallOptions: a timeout and a cancellation flag. An implementation that cannot answer in time
//   returns CallStatus::kTimeout instead of blocking longer; a cancelled call returns kCancelled.
// - Outcomes are CallResult<T>: a status with a message and, on kOk, the value. Implementations never throw
//   across a port; a caller that receives an exception anyway treats it as kInternal.
// - Optional subsystems (discharge detection, WS recognition, surrounding recognition) may be absent: the
//   function is then given a null pointer. Absent is not failing: the function uses the command's discharge
//   pose instead of discharge detection, plans on the static cell without WS recognition, and runs with the
//   configured no-monitoring speed without surrounding recognition. Only work detection is mandatory.
// - Streams (WS and surrounding recognition) deliver messages to subscribed callbacks on the subsystem's
//   own thread (or, in the simulator, inside its step). Callbacks must return quickly and must not call
//   back into the port. Before the first message a subscriber knows nothing: the function treats "no
//   surrounding message yet" as danger (no motion) and "no WS message yet" as an empty workspace.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "hcm/interface/types.hpp"

namespace hcm::interface {

// A cancellation flag shared between the caller and a running call. Copies share the flag.
class CancellationToken {
 public:
  CancellationToken() : flag_(std::make_shared<std::atomic<bool>>(false)) {}
  void Cancel() const { flag_->store(true); }
  bool cancelled() const { return flag_->load(); }

 private:
  std::shared_ptr<std::atomic<bool>> flag_;
};

struct CallOptions {
  double timeout_s = 5.0;  // wall-clock (or simulated-clock, for simulated subsystems) budget of the call
  CancellationToken cancel;
};

// The outcome of a port call.
struct CallStatus {
  enum class Code {
    kOk,               // the call succeeded; the value is present
    kInvalidArgument,  // the request was malformed (the message names the field)
    kNotFound,         // a referenced ID is unknown, e.g. a workpiece type the detector has no model for
    kFailed,           // the subsystem ran but could not produce an answer (e.g. no free discharge place)
    kTimeout,          // no answer within CallOptions::timeout_s
    kUnavailable,      // the subsystem is not reachable (disconnected, not started)
    kCancelled,        // the caller cancelled the call
    kInternal,         // the subsystem broke (a bug or an exception inside it)
  };
  Code code = Code::kOk;
  std::string message;

  bool ok() const { return code == Code::kOk; }
  static CallStatus Ok() { return {}; }
  static CallStatus Error(Code code, std::string message) { return {code, std::move(message)}; }
};

std::string_view ToString(CallStatus::Code code);  // "ok", "invalid-argument", ..., "internal"

template <class T>
struct CallResult {
  CallStatus status;
  std::optional<T> value;  // present exactly when status.ok()

  static CallResult Ok(T v) { return {CallStatus::Ok(), std::move(v)}; }
  static CallResult Error(CallStatus::Code code, std::string message) {
    return {CallStatus::Error(code, std::move(message)), std::nullopt};
  }
  bool ok() const { return status.ok() && value.has_value(); }
};

// What the function answers to "send work command", with a human-readable reason for busy / fatalError.
struct CommandReception {
  WorkCommandResponse response = WorkCommandResponse::kReceived;
  std::string message;  // empty for kReceived; why otherwise (e.g. "busy: command 7 is running")
  // Over a network only: the call ended (deadline) after the request may have reached the function, so the
  // command may have been received although the answer says kFatalError; its result, if any, comes later.
  bool maybe_received = false;
};

// What a recovery request achieved (an hcm extension of the spec's operations: the spec says a fatalError
// "needs some recovery" and leaves how to the implementation).
struct RecoveryOutcome {
  bool recovered = false;  // true: the function takes commands again (also when it was not fatal)
  std::string message;     // why not, when not
};

// ---------------------------------------------------------------------------------------------------------
// Upper application ↔ function

// Implemented by the upper application (or by transport/ on its behalf); called by the function.
class UpperApplication {
 public:
  virtual ~UpperApplication() = default;
  // "send work result": exactly one call per received work command, from the function's worker thread.
  // Must not block for long; must not call SendWorkCommand re-entrantly on the same thread.
  virtual void SendWorkResult(const WorkResult& result) = 0;
};

// Implemented by the function (manipulation/); called by the upper application or transport/.
class ManipulationFunctionPort {
 public:
  virtual ~ManipulationFunctionPort() = default;
  // "send work command": returns the reception state at once; the work result comes later through
  // UpperApplication. Thread-safe: any number of callers; at most one command runs at a time (others get
  // kBusy). A command that fails validation is received and answered at once by a failed WorkResult that
  // lists every problem (subsystem kUpperApplication), so nothing sent is lost.
  virtual CommandReception SendWorkCommand(const WorkCommand& command) = 0;
  // Leaves the fatal state once its cause is gone (e.g. the e-stop released). Thread-safe.
  virtual RecoveryOutcome RequestRecovery() { return {false, "this function cannot be recovered remotely"}; }
};

// ---------------------------------------------------------------------------------------------------------
// Detection subsystems (called by the function's worker thread; one call at a time per instance)

class WorkDetection {
 public:
  virtual ~WorkDetection() = default;
  // "recognise workpieces": every recognised workpiece of the type inside `area` (world frame), poses in the
  // detection sensor's frame, sorted by decreasing graspability when graspability is given. An empty list
  // is a valid answer (nothing there); an unknown type is kNotFound naming the ID.
  virtual CallResult<WorkpieceRecognitionResultList> RecognizeWorkpieces(WorkpieceTypeId workpiece_type_id,
                                                                         const Area3D& area,
                                                                         const CallOptions& options) = 0;
};

class DischargeDetection {
 public:
  virtual ~DischargeDetection() = default;
  // "detect discharge position": a free place inside `candidate_area` (world frame) for a workpiece, as a
  // pose in the discharge sensor's frame. `workpiece_type_id`, when given, lets the subsystem fit the part's
  // footprint (an hcm extension; the spec passes only the area). No free place → kFailed with the reason.
  virtual CallResult<DischargePositionResult> DetectDischargePosition(
      const Area3D& candidate_area, std::optional<WorkpieceTypeId> workpiece_type_id,
      const CallOptions& options) = 0;
};

// ---------------------------------------------------------------------------------------------------------
// Streams

// A subscription ends when the returned object is destroyed (or Reset). Destroying it waits for a callback
// that is running on another thread to return.
class Subscription {
 public:
  Subscription() = default;
  explicit Subscription(std::function<void()> cancel) : cancel_(std::move(cancel)) {}
  Subscription(Subscription&& other) noexcept : cancel_(std::exchange(other.cancel_, nullptr)) {}
  Subscription& operator=(Subscription&& other) noexcept {
    if (this != &other) {
      Reset();
      cancel_ = std::exchange(other.cancel_, nullptr);
    }
    return *this;
  }
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;
  ~Subscription() { Reset(); }
  void Reset() {
    if (cancel_) std::exchange(cancel_, nullptr)();
  }
  bool active() const { return static_cast<bool>(cancel_); }

 private:
  std::function<void()> cancel_;
};

// stamp_s: the time of the measurement on the publisher's clock (simulated or wall), seconds.
using SurroundingCallback = std::function<void(const SurroundingRecognitionResult& result, double stamp_s)>;
using WsCallback = std::function<void(const WsRecognitionResult& result, double stamp_s)>;

class SurroundingMonitor {
 public:
  virtual ~SurroundingMonitor() = default;
  // "set monitoring areas": replaces every area. kFailed in the SetResult when some area could not be set
  // (invalid, or more than the sensor supports); the status is non-ok only when the call itself failed.
  // Called at a slow rate (e.g. once per planned trajectory), never from the control loop.
  virtual CallResult<SetResult> SetMonitoringAreas(const AreaSettingList& areas,
                                                   const CallOptions& options) = 0;
  // The surrounding recognition stream. Every message carries at least one IntrusionInfo (liveness).
  virtual Subscription Subscribe(SurroundingCallback callback) = 0;
};

class WsRecognition {
 public:
  virtual ~WsRecognition() = default;
  virtual Subscription Subscribe(WsCallback callback) = 0;
};

// ---------------------------------------------------------------------------------------------------------
// Hardware (called from the control loop: no allocation, no blocking)

enum class HardwareStatus {
  kOk,             // operating
  kEmergencyStop,  // e-stop engaged: commands are ignored until recovery
  kFault,          // drive or sensor fault: commands are ignored until recovery
};
std::string_view ToString(HardwareStatus status);

struct JointState {
  double stamp_s = 0.0;
  Eigen::VectorXd position;  // rad (revolute) or m (prismatic), size dof()
  Eigen::VectorXd velocity;  // rad/s or m/s
  Eigen::VectorXd effort;    // N·m or N: the torque actually applied during the last period
};

// The control loop is cycle-synchronous, as real arm interfaces are (Franka FCI at 1 kHz, UR RTDE at 500 Hz):
//   loop { AwaitNextCycle(); Read(state); τ = controller(state); CommandTorque(τ); }
// On real hardware AwaitNextCycle() blocks until the next period starts; in the simulator it advances the
// simulated world (arm, people, sensors) by one period, so the function's loop drives simulated time
// deterministically and as fast as the CPU allows.
class ArmHardware {
 public:
  virtual ~ArmHardware() = default;
  virtual int dof() const = 0;
  // The control period, s (0.001 for a 1 kHz interface).
  virtual double period_s() const = 0;
  // Blocks until the next control period begins (simulator: steps the world one period). Returns the status.
  virtual HardwareStatus AwaitNextCycle() = 0;
  // Reads the latest joint state into `state`, whose vectors must already have size dof() (no allocation).
  virtual HardwareStatus Read(JointState& state) = 0;
  // Commands joint torques (N·m / N, size dof()) for the next control period. Torques beyond the drive's
  // limits are clipped by the hardware (and counted by the simulator).
  virtual HardwareStatus CommandTorque(const Eigen::Ref<const Eigen::VectorXd>& torque) = 0;
  virtual HardwareStatus status() const = 0;
  // Clears an e-stop or fault once its cause is gone. Returns the status afterwards.
  virtual HardwareStatus Recover() = 0;
};

enum class GripperKind { kVacuum, kParallelJaw };

struct GripperState {
  HardwareStatus status = HardwareStatus::kOk;
  bool holding = false;  // a part is held (vacuum sealed / jaws closed on a part)
  double width = 0.0;    // parallel jaw: opening in m; vacuum: 0
};

class Gripper {
 public:
  virtual ~Gripper() = default;
  virtual GripperKind kind() const = 0;
  // Starts a grip (vacuum on / jaws close); whether a part is held shows in state() once it has happened.
  virtual HardwareStatus Grip() = 0;
  virtual HardwareStatus Release() = 0;
  virtual GripperState state() const = 0;
};

}  // namespace hcm::interface
