// ArmPlant: the simulated arm (implements hcm::interface::ArmHardware) — the "true" rigid-body dynamics the
// controller under test does not know exactly.
//
// Model. M(q) q̈ + h(q, q̇) = τ_applied − τ_friction(q̇) + τ_stop(q, q̇), with M, h from hcm::robot (ABA) on the
// plant's own RobotModel (build a perturbed copy with RobotModel::WithScaledInertials / WithBodyInertia and
// hand it here; the controller keeps the nominal one). The armature of the model is part of M. Payloads:
// an "unknown" payload of the plant (ArmPlantConfig::unknown_payload) plus a held part (SetHeldPayload, set
// by the gripper) are combined into one rigid body at the TCP.
//
// Integration. Classic RK4 over each control period dt (ArmPlantConfig::substeps RK4 sub-steps, default
// 1), the applied torque held constant over the period (zero-order hold, as a drive does).
//
// Friction (the torque the joint consumes): the model's JointFriction (the Panda's identified sigmoid model
// and its viscous term, from the limits YAML) when use_model_friction, plus the config's viscous·q̇ and
// smoothed Coulomb tau_c·tanh(q̇ / coulomb_velocity) per joint.
//
// Drive limits. Each commanded torque is first clipped to ±effort (counted in torque_clip_count), then its
// change from the previously applied torque is limited to ±effort_rate·dt (counted in rate_clip_count).
// Limits that the model lacks (kNoLimit) are not enforced. A non-finite command counts as a clip to 0.
//
// Hard joint stops. Beyond a finite position limit a stiff spring–damper acts:
// τ_stop = −k·(q − q_lim) − d·q̇ (the damping only while moving further into the stop, so the stop does not
// stick), k = stop_stiffness, d = stop_damping. Entries into a stop are counted (stop_hit_count).
//
// Sensors. Read() returns the state at the end of the last step: positions quantised to
// encoder_resolution (rad or m per count; 0 = exact) plus Gaussian noise encoder_noise (σ), velocities
// plus Gaussian velocity_noise (σ), the torque applied during the last period as effort; seeded (seed).
//
// Command delay. With command_delay, a step applies the command received before the previous step (one
// sample of transport delay); otherwise the latest command.
//
// Stops. TriggerEStop(kCategory0): torque off at once and brakes on. TriggerEStop(kCategory1): the drive
// ignores commands and performs a controlled stop (τ = g(q) − D·q̇, D = M_ii·category1_rate, clipped to
// the limits) until every |q̇| < stop_velocity_threshold or category1_timeout elapses, then torque off and
// brakes on. Brakes are modelled kinematically: q̇ decays as exp(−t / brake_time_constant) and joints are
// locked once |q̇| < stop_velocity_threshold (gravity does not move a braked joint). InjectFault() behaves as
// category 0 with status kFault. While stopped, commands are ignored and status() reports kEmergencyStop /
// kFault. Recover() succeeds (→ kOk) only once the e-stop input is released (ReleaseEStop) and the arm is
// braked; the brakes stay engaged until the first CommandTorque after Recover, when the drive takes over with
// its rate limiter primed at the gravity torque (so the arm does not sag while the torque ramps up).
//
// Cycle. The port is cycle-synchronous (ports.hpp): AwaitNextCycle() steps the simulated world one period
// (the plant alone, or the whole World through the cycle driver), then Read/CommandTorque.
//
// Allocation. Step(), AwaitNextCycle(), Read(), CommandTorque() allocate nothing (all buffers are made in the
// constructor). Thread safety: every public method locks one mutex, so a control thread may
// Read/CommandTorque while the world steps on another thread.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

#include "hcm/geometry/random.hpp"
#include "hcm/interface/ports.hpp"
#include "hcm/robot/data.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::hw_sim {

enum class StopCategory { kCategory0, kCategory1 };

struct ArmPlantConfig {
  double dt = 1e-3;                // control period, s (> 0)
  int substeps = 1;                // RK4 sub-steps per period (≥ 1)
  bool use_model_friction = true;  // apply the model's JointFriction (Panda: identified sigmoid model)
  Eigen::VectorXd viscous;  // extra viscous friction per joint, N·m·s/rad; empty = none, else size dof
  Eigen::VectorXd coulomb;  // extra smoothed Coulomb amplitude per joint, N·m; empty = none, else size dof
  double coulomb_velocity = 0.02;  // tanh smoothing velocity of the Coulomb term, rad/s (> 0)
  bool enforce_effort_limits = true;
  bool enforce_effort_rate_limits = true;
  double stop_stiffness = 2e4;            // N·m/rad at the hard stops (≥ 0; 0 disables the stops)
  double stop_damping = 200.0;            // N·m·s/rad (≥ 0)
  double encoder_resolution = 0.0;        // rad per count (≥ 0; 0 = no quantisation)
  double encoder_noise = 0.0;             // σ of position noise, rad (≥ 0)
  double velocity_noise = 0.0;            // σ of velocity noise, rad/s (≥ 0)
  bool command_delay = false;             // one-sample command delay
  robot::Payload unknown_payload;         // a payload the controller does not know about (mass 0 = none)
  double brake_time_constant = 0.01;      // s (> 0)
  double category1_rate = 20.0;           // 1/s: controlled-stop damping per unit inertia (> 0)
  double category1_timeout = 1.0;         // s (> 0)
  double stop_velocity_threshold = 1e-3;  // rad/s (> 0)
  std::uint64_t seed = 1;

  // Checks the fields against each other and against dof (sizes of viscous/coulomb). On failure *why names
  // the field, e.g. "substeps: expected >= 1, got 0".
  bool IsValid(int dof, std::string* why) const;
};

// Counters of everything the plant did to a command or the state.
struct ArmPlantCounters {
  std::uint64_t steps = 0;
  std::uint64_t torque_clip_count = 0;  // joint-samples clipped to the effort limit (or non-finite)
  std::uint64_t rate_clip_count = 0;    // joint-samples limited by the torque-rate limit
  std::uint64_t stop_hit_count = 0;     // entries of a joint into a hard stop
  std::uint64_t commands = 0;           // CommandTorque calls accepted
  std::uint64_t ignored_commands = 0;   // CommandTorque calls while stopped or with the wrong size
};

class ArmPlant final : public interface::ArmHardware {
 public:
  // Throws std::invalid_argument (with IsValid's message, or the payload's) on an invalid config.
  ArmPlant(robot::RobotModel model, ArmPlantConfig config);

  // ---- ArmHardware ----
  int dof() const override { return dof_; }
  double period_s() const override { return config_.dt; }
  // Advances the world one period: calls the cycle driver when one is set (World sets itself, so the
  // function's control loop drives the whole simulated cell), otherwise steps this plant alone by dt.
  interface::HardwareStatus AwaitNextCycle() override;
  // Wrong-sized vectors in `state` are left untouched (status is still returned).
  interface::HardwareStatus Read(interface::JointState& state) override;
  interface::HardwareStatus CommandTorque(const Eigen::Ref<const Eigen::VectorXd>& torque) override;
  interface::HardwareStatus status() const override;
  interface::HardwareStatus Recover() override;

  // ---- Simulator side ----
  // Advances the true state by one period dt; stamp_s is the time at the end of the step (for Read()).
  void Step(double stamp_s);
  // What AwaitNextCycle() runs instead of a bare Step (empty: none). Set before the control loop starts.
  void SetCycleDriver(std::function<void()> driver) { cycle_driver_ = std::move(driver); }
  // Sets the true state (sizes dof; throws std::invalid_argument otherwise) and zeroes the applied torque.
  void SetState(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);
  void TriggerEStop(StopCategory category);
  void ReleaseEStop();  // the e-stop input is released; Recover() may then clear the stop
  void InjectFault();
  // The rigid body held at the TCP (by the gripper), in the TCP frame; mass 0 clears it. Throws
  // std::invalid_argument for a non-physical payload.
  void SetHeldPayload(const robot::Payload& payload);

  Eigen::VectorXd q() const;
  Eigen::VectorXd qd() const;
  Eigen::VectorXd applied_torque() const;
  Eigen::Isometry3d X_base_tcp() const;  // true TCP pose in the robot base frame
  // Twist of the TCP [linear; angular] in base axes.
  Eigen::Matrix<double, 6, 1> TcpTwist() const;
  double KineticEnergy() const;    // ½ q̇ᵀ M q̇ (M with armature and payloads), J
  double PotentialEnergy() const;  // −Σ m_i g·c_i (payloads included), J
  bool braked() const;
  ArmPlantCounters counters() const;
  const robot::RobotModel& model() const { return model_; }
  const ArmPlantConfig& config() const { return config_; }

 private:
  enum class Mode { kDriven, kCategory1Stopping, kBraked };

  void Derivative(const Eigen::VectorXd& q, const Eigen::VectorXd& qd, const Eigen::VectorXd& tau,
                  Eigen::VectorXd& qdd);
  void ApplyDriveLimits(const Eigen::VectorXd& command);
  void UpdatePayloadLocked();
  void EngageBrakes();

  robot::RobotModel model_;
  ArmPlantConfig config_;
  int dof_;
  mutable std::mutex mutex_;
  mutable robot::RobotData data_;
  geometry::Rng rng_;

  Eigen::VectorXd q_, qd_;
  Eigen::VectorXd effort_min_, effort_max_, rate_;
  Eigen::VectorXd command_, delayed_command_, applied_, previous_applied_;
  // RK4 workspace
  Eigen::VectorXd k1q_, k2q_, k3q_, k4q_, k1v_, k2v_, k3v_, k4v_, tq_, tv_, tau_net_;
  Eigen::VectorXd measured_q_, measured_qd_;
  double stamp_s_ = 0.0;
  std::vector<bool> in_stop_;

  Mode mode_ = Mode::kDriven;
  interface::HardwareStatus status_ = interface::HardwareStatus::kOk;
  bool estop_input_ = false;
  bool awaiting_first_command_ = false;
  double category1_elapsed_ = 0.0;
  robot::Payload held_payload_;
  ArmPlantCounters counters_;
  std::function<void()> cycle_driver_;
};

// The sum of two rigid bodies given in the same (TCP) frame. Either may have mass 0.
robot::Payload CombinePayloads(const robot::Payload& a, const robot::Payload& b);

}  // namespace hcm::hw_sim
