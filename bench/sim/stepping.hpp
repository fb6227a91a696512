// The default cell stepped at 1 kHz on one thread (hcm-bench-sim's second part).
#pragma once

#include <cstdint>

namespace hcm::bench {

struct SteppingResult {
  double sim_seconds = 0.0, wall_seconds = 0.0;
  double real_time_factor = 0.0;  // simulated s per wall s of the whole loop (steps, controller, captures)
  double step_us_p50 = 0.0, step_us_p95 = 0.0;  // one AwaitNextCycle: arm RK4, gripper, people, sensors
  double controller_us_p50 = 0.0;
  double capture_ms_p50 = 0.0;  // World::Capture, once per simulated second from each camera
  long steps = 0, captures = 0;
  std::uint64_t surrounding_messages = 0, torque_clips = 0;
};

// The default cell (UR5e + vacuum cup, 12 parts, the scripted worker, surrounding and WS sensors at their
// configured rates) driven through the ArmHardware port by a computed-torque PD controller on the nominal
// model tracking a slow joint-space sinusoid, with one capture per simulated second from each camera, for
// `seconds` of simulated time.
SteppingResult RunDefaultCellStepping(double seconds);

}  // namespace hcm::bench
