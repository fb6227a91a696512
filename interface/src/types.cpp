#include "hcm/interface/types.hpp"

namespace hcm::interface {

std::string_view ToString(FrameKind kind) {
  switch (kind) {
    case FrameKind::kWorld:
      return "world";
    case FrameKind::kSensor:
      return "sensor";
    case FrameKind::kWorkpiece:
      return "workpiece";
  }
  return "?";
}

std::string_view ToString(AreaCategory category) {
  switch (category) {
    case AreaCategory::kSafe:
      return "safe";
    case AreaCategory::kCaution:
      return "caution";
    case AreaCategory::kWarning:
      return "warning";
    case AreaCategory::kDanger:
      return "danger";
  }
  return "?";
}

std::optional<AreaCategory> AreaCategoryFromString(std::string_view text) {
  for (auto c :
       {AreaCategory::kSafe, AreaCategory::kCaution, AreaCategory::kWarning, AreaCategory::kDanger}) {
    if (text == ToString(c)) return c;
  }
  return std::nullopt;
}

std::string_view ToString(WorkCommandResponse response) {
  switch (response) {
    case WorkCommandResponse::kReceived:
      return "received";
    case WorkCommandResponse::kBusy:
      return "busy";
    case WorkCommandResponse::kFatalError:
      return "fatalError";
  }
  return "?";
}

std::optional<WorkCommandResponse> WorkCommandResponseFromString(std::string_view text) {
  for (auto r :
       {WorkCommandResponse::kReceived, WorkCommandResponse::kBusy, WorkCommandResponse::kFatalError}) {
    if (text == ToString(r)) return r;
  }
  return std::nullopt;
}

std::string_view ToString(SetResult result) {
  return result == SetResult::kSucceeded ? "succeeded" : "failed";
}

std::optional<SetResult> SetResultFromString(std::string_view text) {
  if (text == "succeeded") return SetResult::kSucceeded;
  if (text == "failed") return SetResult::kFailed;
  return std::nullopt;
}

}  // namespace hcm::interface
