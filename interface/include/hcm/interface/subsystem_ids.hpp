// Subsystem IDs for ErrorInfo::subsystem_id: who caused a failure.
//
// The spec leaves the numbering to the integrator; these are hcm's defaults, used in every WorkResult the
// function sends and documented in docs/interface.md. They are stable: new IDs are only ever appended.
#pragma once

#include <optional>
#include <string_view>

#include "hcm/interface/types.hpp"

namespace hcm::interface {

namespace subsystem {
inline constexpr SubsystemId kManipulationFunction = 1;  // the function itself (planning, control, internal)
inline constexpr SubsystemId kWorkDetection = 2;         // work detection subsystem (mandatory neighbour)
inline constexpr SubsystemId kDischargeDetection = 3;    // discharge position detection subsystem
inline constexpr SubsystemId kWsRecognition = 4;         // WS environment recognition subsystem
inline constexpr SubsystemId kSurroundingRecognition = 5;  // surrounding environment recognition subsystem
inline constexpr SubsystemId kArm = 6;               // manipulator hardware (drives, e-stop, joint faults)
inline constexpr SubsystemId kEndEffector = 7;       // gripper / vacuum hardware
inline constexpr SubsystemId kUpperApplication = 8;  // the command itself was unusable
}  // namespace subsystem

// "manipulation-function", "work-detection", ...; nullopt for an ID hcm does not define.
std::optional<std::string_view> SubsystemName(SubsystemId id);

}  // namespace hcm::interface
