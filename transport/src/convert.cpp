#include "convert.hpp"

#include <variant>

namespace hcm::transport::convert {
namespace {

std::string Join(const std::string& path, const char* field) { return path + "/" + field; }
std::string Index(const std::string& path, const char* field, int i) {
  return path + "/" + field + "/" + std::to_string(i);
}
void Missing(hi::ValidationReport& report, const std::string& path, const char* field) {
  report.Add(Join(path, field), std::string("missing mandatory field '") + field + "'");
}

}  // namespace

hi::ValidationReport Prefixed(const hi::ValidationReport& report, const std::string& prefix) {
  hi::ValidationReport out;
  for (const hi::Problem& p : report.problems) out.Add(prefix + p.path, p.reason, p.severity);
  return out;
}

// ---- enums

pb::AreaCategory ToProto(hi::AreaCategory in) {
  switch (in) {
    case hi::AreaCategory::kSafe:
      return pb::AREA_CATEGORY_SAFE;
    case hi::AreaCategory::kCaution:
      return pb::AREA_CATEGORY_CAUTION;
    case hi::AreaCategory::kWarning:
      return pb::AREA_CATEGORY_WARNING;
    case hi::AreaCategory::kDanger:
      return pb::AREA_CATEGORY_DANGER;
  }
  return pb::AREA_CATEGORY_UNSPECIFIED;
}
pb::WorkCommandResponse ToProto(hi::WorkCommandResponse in) {
  switch (in) {
    case hi::WorkCommandResponse::kReceived:
      return pb::WORK_COMMAND_RESPONSE_RECEIVED;
    case hi::WorkCommandResponse::kBusy:
      return pb::WORK_COMMAND_RESPONSE_BUSY;
    case hi::WorkCommandResponse::kFatalError:
      return pb::WORK_COMMAND_RESPONSE_FATAL_ERROR;
  }
  return pb::WORK_COMMAND_RESPONSE_UNSPECIFIED;
}
pb::SetResult ToProto(hi::SetResult in) {
  switch (in) {
    case hi::SetResult::kSucceeded:
      return pb::SET_RESULT_SUCCEEDED;
    case hi::SetResult::kFailed:
      return pb::SET_RESULT_FAILED;
  }
  return pb::SET_RESULT_UNSPECIFIED;
}

void FromProto(pb::AreaCategory in, hi::AreaCategory* out, hi::ValidationReport& report,
               const std::string& path) {
  switch (in) {
    case pb::AREA_CATEGORY_SAFE:
      *out = hi::AreaCategory::kSafe;
      return;
    case pb::AREA_CATEGORY_CAUTION:
      *out = hi::AreaCategory::kCaution;
      return;
    case pb::AREA_CATEGORY_WARNING:
      *out = hi::AreaCategory::kWarning;
      return;
    case pb::AREA_CATEGORY_DANGER:
      *out = hi::AreaCategory::kDanger;
      return;
    default:
      break;
  }
  report.Add(path, "unspecified or unknown AreaCategory " + std::to_string(static_cast<int>(in)) +
                       " (expected one of AREA_CATEGORY_SAFE, AREA_CATEGORY_CAUTION, AREA_CATEGORY_WARNING, "
                       "AREA_CATEGORY_DANGER)");
}
void FromProto(pb::SetResult in, hi::SetResult* out, hi::ValidationReport& report, const std::string& path) {
  switch (in) {
    case pb::SET_RESULT_SUCCEEDED:
      *out = hi::SetResult::kSucceeded;
      return;
    case pb::SET_RESULT_FAILED:
      *out = hi::SetResult::kFailed;
      return;
    default:
      break;
  }
  report.Add(path, "unspecified or unknown SetResult " + std::to_string(static_cast<int>(in)) +
                       " (expected SET_RESULT_SUCCEEDED or SET_RESULT_FAILED)");
}
void FromProto(pb::WorkCommandResponse in, hi::WorkCommandResponse* out, hi::ValidationReport& report,
               const std::string& path) {
  switch (in) {
    case pb::WORK_COMMAND_RESPONSE_RECEIVED:
      *out = hi::WorkCommandResponse::kReceived;
      return;
    case pb::WORK_COMMAND_RESPONSE_BUSY:
      *out = hi::WorkCommandResponse::kBusy;
      return;
    case pb::WORK_COMMAND_RESPONSE_FATAL_ERROR:
      *out = hi::WorkCommandResponse::kFatalError;
      return;
    default:
      break;
  }
  report.Add(path, "unspecified or unknown WorkCommandResponse " + std::to_string(static_cast<int>(in)) +
                       " (expected RECEIVED, BUSY or FATAL_ERROR)");
}

// ---- to proto

void ToProto(const hi::Area3D& in, pb::Area3D* out) {
  ToProto(in.start, out->mutable_start());
  ToProto(in.end, out->mutable_end());
}
void ToProto(const hi::Property& in, pb::Property* out) {
  out->set_name(in.name);
  out->set_value(in.value);
}
void ToProto(const hi::WorkCommand& in, pb::WorkCommand* out) {
  out->set_command_id(in.command_id);
  out->set_workpiece_type_id(in.workpiece_type_id);
  ToProto(in.work_area, out->mutable_work_area());
  if (in.discharge_candidate_area)
    ToProto(*in.discharge_candidate_area, out->mutable_discharge_candidate_area());
  if (in.discharge_pose) ToProto(*in.discharge_pose, out->mutable_discharge_pose());
  for (const hi::Property& p : in.properties) ToProto(p, out->add_properties());
}
void ToProto(const hi::CommandReception& in, pb::WorkCommandReception* out) {
  out->set_response(ToProto(in.response));
  out->set_message(in.message);
}
void ToProto(const hi::ErrorInfo& in, pb::ErrorInfo* out) {
  out->set_subsystem_id(in.subsystem_id);
  out->set_message(in.message);
}
void ToProto(const hi::WorkResult& in, pb::WorkResult* out) {
  out->set_command_id(in.command_id);
  out->set_success(in.success);
  out->set_cycle_time(in.cycle_time);
  for (const hi::ErrorInfo& e : in.errors) ToProto(e, out->add_errors());
}
void ToProto(const hi::WorkpieceRecognitionResult& in, pb::WorkpieceRecognitionResult* out) {
  out->set_workpiece_type_id(in.workpiece_type_id);
  ToProto(in.pose, out->mutable_pose());
  if (in.grasp_pose) ToProto(*in.grasp_pose, out->mutable_grasp_pose());
  if (in.graspability) out->set_graspability(*in.graspability);
}
void ToProto(const hi::WorkpieceRecognitionResultList& in, pb::WorkpieceRecognitionResultList* out) {
  for (const auto& w : in.workpieces) ToProto(w, out->add_workpieces());
}
void ToProto(const hi::DischargePositionResult& in, pb::DischargePositionResult* out) {
  ToProto(in.discharge_pose, out->mutable_discharge_pose());
  if (in.confidence) out->set_confidence(*in.confidence);
}
void ToProto(const hi::AreaSetting& in, pb::AreaSetting* out) {
  ToProto(in.area, out->mutable_area());
  out->set_category(ToProto(in.category));
}
void ToProto(const hi::AreaSettingList& in, pb::AreaSettingList* out) {
  for (const auto& s : in.settings) ToProto(s, out->add_settings());
}
void ToProto(const hi::HumanObstacleInfo& in, pb::HumanObstacleInfo* out) {
  if (const auto* point = std::get_if<hi::PointInfo>(&in)) {
    ToProto(point->position, out->mutable_point()->mutable_position());
  } else {
    const auto& presence = std::get<hi::PresenceInfo>(in);
    ToProto(presence.area, out->mutable_presence()->mutable_area());
    out->mutable_presence()->set_present(presence.present);
  }
}
void ToProto(const hi::WsRecognitionResult& in, pb::WsRecognitionResult* out) {
  for (const auto& item : in.items) ToProto(item, out->add_items());
}
void ToProto(const hi::IntrusionInfo& in, pb::IntrusionInfo* out) {
  out->set_category(ToProto(in.category));
  out->set_intruded(in.intruded);
}
void ToProto(const hi::SurroundingRecognitionResult& in, pb::SurroundingRecognitionResult* out) {
  for (const auto& i : in.intrusions) ToProto(i, out->add_intrusions());
}

// ---- from proto

void FromProto(const pb::Area3D& in, hi::Area3D* out, hi::ValidationReport& report, const std::string& path) {
  if (!in.has_start()) Missing(report, path, "start");
  if (!in.has_end()) Missing(report, path, "end");
  FromProto(in.start(), &out->start, report, Join(path, "start"));
  FromProto(in.end(), &out->end, report, Join(path, "end"));
}
void FromProto(const pb::Property& in, hi::Property* out, hi::ValidationReport&, const std::string&) {
  out->name = in.name();
  out->value = in.value();
}
void FromProto(const pb::WorkCommand& in, hi::WorkCommand* out, hi::ValidationReport& report,
               const std::string& path) {
  if (!in.has_command_id()) Missing(report, path, "commandId");
  if (!in.has_workpiece_type_id()) Missing(report, path, "workpieceTypeId");
  out->command_id = in.command_id();
  out->workpiece_type_id = in.workpiece_type_id();
  if (!in.has_work_area()) {
    Missing(report, path, "workArea");
  } else {
    FromProto(in.work_area(), &out->work_area, report, Join(path, "workArea"));
  }
  out->discharge_candidate_area.reset();
  if (in.has_discharge_candidate_area()) {
    out->discharge_candidate_area.emplace();
    FromProto(in.discharge_candidate_area(), &*out->discharge_candidate_area, report,
              Join(path, "dischargeCandidateArea"));
  }
  out->discharge_pose.reset();
  if (in.has_discharge_pose()) {
    out->discharge_pose.emplace();
    FromProto(in.discharge_pose(), &*out->discharge_pose, report, Join(path, "dischargePose"));
  }
  out->properties.resize(static_cast<size_t>(in.properties_size()));
  for (int i = 0; i < in.properties_size(); ++i) {
    FromProto(in.properties(i), &out->properties[static_cast<size_t>(i)], report,
              Index(path, "properties", i));
  }
}
void FromProto(const pb::WorkCommandReception& in, hi::CommandReception* out, hi::ValidationReport& report,
               const std::string& path) {
  FromProto(in.response(), &out->response, report, Join(path, "response"));
  out->message = in.message();
}
void FromProto(const pb::ErrorInfo& in, hi::ErrorInfo* out, hi::ValidationReport& report,
               const std::string& path) {
  if (!in.has_subsystem_id()) Missing(report, path, "subsystemId");
  out->subsystem_id = in.subsystem_id();
  out->message = in.message();
}
void FromProto(const pb::WorkResult& in, hi::WorkResult* out, hi::ValidationReport& report,
               const std::string& path) {
  if (!in.has_command_id()) Missing(report, path, "commandId");
  if (!in.has_success()) Missing(report, path, "success");
  if (!in.has_cycle_time()) Missing(report, path, "cycleTime");
  out->command_id = in.command_id();
  out->success = in.success();
  out->cycle_time = in.cycle_time();
  out->errors.resize(static_cast<size_t>(in.errors_size()));
  for (int i = 0; i < in.errors_size(); ++i) {
    FromProto(in.errors(i), &out->errors[static_cast<size_t>(i)], report, Index(path, "errors", i));
  }
}
void FromProto(const pb::WorkpieceRecognitionResult& in, hi::WorkpieceRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  if (!in.has_workpiece_type_id()) Missing(report, path, "workpieceTypeId");
  out->workpiece_type_id = in.workpiece_type_id();
  if (!in.has_pose()) {
    Missing(report, path, "pose");
  } else {
    FromProto(in.pose(), &out->pose, report, Join(path, "pose"));
  }
  out->grasp_pose.reset();
  if (in.has_grasp_pose()) {
    out->grasp_pose.emplace();
    FromProto(in.grasp_pose(), &*out->grasp_pose, report, Join(path, "graspPose"));
  }
  out->graspability = in.has_graspability() ? std::optional<double>(in.graspability()) : std::nullopt;
}
void FromProto(const pb::WorkpieceRecognitionResultList& in, hi::WorkpieceRecognitionResultList* out,
               hi::ValidationReport& report, const std::string& path) {
  out->workpieces.resize(static_cast<size_t>(in.workpieces_size()));
  for (int i = 0; i < in.workpieces_size(); ++i) {
    FromProto(in.workpieces(i), &out->workpieces[static_cast<size_t>(i)], report,
              Index(path, "workpieces", i));
  }
}
void FromProto(const pb::DischargePositionResult& in, hi::DischargePositionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  if (!in.has_discharge_pose()) {
    Missing(report, path, "dischargePose");
  } else {
    FromProto(in.discharge_pose(), &out->discharge_pose, report, Join(path, "dischargePose"));
  }
  out->confidence = in.has_confidence() ? std::optional<double>(in.confidence()) : std::nullopt;
}
void FromProto(const pb::AreaSetting& in, hi::AreaSetting* out, hi::ValidationReport& report,
               const std::string& path) {
  if (!in.has_area()) {
    Missing(report, path, "area");
  } else {
    FromProto(in.area(), &out->area, report, Join(path, "area"));
  }
  FromProto(in.category(), &out->category, report, Join(path, "category"));
}
void FromProto(const pb::AreaSettingList& in, hi::AreaSettingList* out, hi::ValidationReport& report,
               const std::string& path) {
  out->settings.resize(static_cast<size_t>(in.settings_size()));
  for (int i = 0; i < in.settings_size(); ++i) {
    FromProto(in.settings(i), &out->settings[static_cast<size_t>(i)], report, Index(path, "settings", i));
  }
}
void FromProto(const pb::HumanObstacleInfo& in, hi::HumanObstacleInfo* out, hi::ValidationReport& report,
               const std::string& path) {
  switch (in.kind_case()) {
    case pb::HumanObstacleInfo::kPoint: {
      hi::PointInfo point;
      if (!in.point().has_position())
        Missing(report, path, "position");
      else
        FromProto(in.point().position(), &point.position, report, Join(path, "position"));
      *out = std::move(point);
      return;
    }
    case pb::HumanObstacleInfo::kPresence: {
      hi::PresenceInfo presence;
      if (!in.presence().has_area())
        Missing(report, path, "area");
      else
        FromProto(in.presence().area(), &presence.area, report, Join(path, "area"));
      if (!in.presence().has_present()) Missing(report, path, "present");
      presence.present = in.presence().present();
      *out = std::move(presence);
      return;
    }
    case pb::HumanObstacleInfo::KIND_NOT_SET:
      break;
  }
  report.Add(path, "a HumanObstacleInfo must be a 'point' or a 'presence'; neither is set");
}
void FromProto(const pb::WsRecognitionResult& in, hi::WsRecognitionResult* out, hi::ValidationReport& report,
               const std::string& path) {
  out->items.resize(static_cast<size_t>(in.items_size()));
  for (int i = 0; i < in.items_size(); ++i) {
    FromProto(in.items(i), &out->items[static_cast<size_t>(i)], report, Index(path, "items", i));
  }
}
void FromProto(const pb::IntrusionInfo& in, hi::IntrusionInfo* out, hi::ValidationReport& report,
               const std::string& path) {
  FromProto(in.category(), &out->category, report, Join(path, "category"));
  if (!in.has_intruded()) Missing(report, path, "intruded");
  out->intruded = in.intruded();
}
void FromProto(const pb::SurroundingRecognitionResult& in, hi::SurroundingRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  out->intrusions.resize(static_cast<size_t>(in.intrusions_size()));
  for (int i = 0; i < in.intrusions_size(); ++i) {
    FromProto(in.intrusions(i), &out->intrusions[static_cast<size_t>(i)], report,
              Index(path, "intrusions", i));
  }
}

}  // namespace hcm::transport::convert
