#include "hcm/interface/subsystem_ids.hpp"

namespace hcm::interface {

std::optional<std::string_view> SubsystemName(SubsystemId id) {
  switch (id) {
    case subsystem::kManipulationFunction:
      return "manipulation-function";
    case subsystem::kWorkDetection:
      return "work-detection";
    case subsystem::kDischargeDetection:
      return "discharge-detection";
    case subsystem::kWsRecognition:
      return "ws-recognition";
    case subsystem::kSurroundingRecognition:
      return "surrounding-recognition";
    case subsystem::kArm:
      return "arm";
    case subsystem::kEndEffector:
      return "end-effector";
    case subsystem::kUpperApplication:
      return "upper-application";
    default:
      return std::nullopt;
  }
}

}  // namespace hcm::interface
