#include "hcm/interface/ports.hpp"

namespace hcm::interface {

std::string_view ToString(CallStatus::Code code) {
  using Code = CallStatus::Code;
  switch (code) {
    case Code::kOk:
      return "ok";
    case Code::kInvalidArgument:
      return "invalid-argument";
    case Code::kNotFound:
      return "not-found";
    case Code::kFailed:
      return "failed";
    case Code::kTimeout:
      return "timeout";
    case Code::kUnavailable:
      return "unavailable";
    case Code::kCancelled:
      return "cancelled";
    case Code::kInternal:
      return "internal";
  }
  return "?";
}

std::string_view ToString(HardwareStatus status) {
  switch (status) {
    case HardwareStatus::kOk:
      return "ok";
    case HardwareStatus::kEmergencyStop:
      return "emergency-stop";
    case HardwareStatus::kFault:
      return "fault";
  }
  return "?";
}

}  // namespace hcm::interface
