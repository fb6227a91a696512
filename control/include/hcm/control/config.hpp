// Configuration of the control module: plain structs with documented defaults (in their own headers),
// validated with IsValid(why), loadable from YAML.
//
// YAML layout (every key optional; absent keys keep the defaults; unknown keys are an error):
//   dt: 0.001                       # control period (s)
//   override:                       # category -> override (k in [0,1]) and TCP speed cap (m/s, .inf = none)
//     safe:    {k: 1.0}
//     caution: {k: 0.5}
//     warning: {k: 0.25, tcp_speed_cap: 0.25}
//     danger:  {k: 0.0}
//   shaper:      {kdot_max: 4.0, kddot_max: 20.0}   # category transitions (1/s, 1/s²)
//   stop_shaper: {kdot_max: 8.0, kddot_max: 40.0}   # controlled stop after a fault
//   follower:    {tcp_cap_margin: 0.95, start_position_tolerance: 1.0e-3, start_velocity_tolerance: 1.0e-2}
//   arbiter:     {resume_hold_time: 1.0, liveness_timeout: 0.1}            # s
//   supervision: {position_error_limit: 0.05, velocity_error_limit: 0.5, saturation_fault_time: 0.02}
//   torque:      {omega_n: 30.0, zeta: 1.0, integral_ratio: 0.3, integral_accel_limit: 20.0,
//                 friction_compensation: true, torque_margin: 0.8}
#pragma once

#include <stdexcept>
#include <string>

#include "hcm/control/speed_override.hpp"
#include "hcm/control/supervision.hpp"
#include "hcm/control/trajectory_follower.hpp"

namespace hcm::control {

struct ComputedTorqueConfig {
  double omega_n = 30.0;  // closed-loop natural frequency (rad/s): K_p = ωn², K_d = 2 ζ ωn
  double zeta = 1.0;      // damping ratio
  // Integral action K_i ∫(q_d − q) dt with K_i = integral_ratio·ωn³ (1/s³); removes the steady part of the
  // model error (gravity of a wrong mass or an unknown payload). Stable for integral_ratio < 2ζ (Routh);
  // 0 disables it (pure PD computed torque).
  double integral_ratio = 0.3;
  // Anti-windup: |K_i ∫e| per joint is kept within this acceleration (rad/s²).
  double integral_accel_limit = 20.0;
  // Add the nominal model's joint friction (JointFriction of the robot model) at the desired velocity.
  bool friction_compensation = true;
  // The reference may use at most this fraction of each joint's effort limit (the rest is left to feedback
  // and model error); the follower lowers k where the predicted reference torque would exceed it.
  double torque_margin = 0.8;

  bool IsValid(std::string* why) const;
};

struct ControllerConfig {
  double dt = 1e-3;  // control period (s); one Tick() advances the follower by dt
  FollowerConfig follower;
  ArbiterConfig arbiter;
  SupervisionConfig supervision;
  ComputedTorqueConfig torque;

  bool IsValid(std::string* why) const;
};

// A configuration that could not be read or is invalid. The message names the file (if any) and the key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Parses YAML text (layout above) over the defaults and validates the result. Throws ConfigError.
ControllerConfig ParseControllerConfig(const std::string& yaml_text);
// Same from a file. Throws ConfigError (missing file, bad YAML, unknown key, wrong type, invalid value).
ControllerConfig LoadControllerConfig(const std::string& path);

}  // namespace hcm::control
