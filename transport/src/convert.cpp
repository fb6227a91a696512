#include "convert.hpp"

#include <variant>

namespace hi = hcm::interface;

namespace hcm::transport::convert {
namespace {

std::string Join(const std::string& path, const char* field) { return path + "/" + field; }
std::string Index(const std::string& path, const char* field, int i) {
  return path + "/" + field + "/" + std::to_string(i);
}
void Missing(hi::ValidationReport& report, const std::string& path, const char* field) {
  report.Add(Join(path, field), std::string("missing mandatory field '") + field + "'");
}

// A mandatory sub-message: reported missing, else converted below its field's path.
template <class Proto, class Value>
void FromRequired(bool has, const Proto& in, Value* out, hi::ValidationReport& report,
                  const std::string& path, const char* field) {
  if (!has) {
    Missing(report, path, field);
    return;
  }
  FromProto(in, out, report, Join(path, field));
}

// An optional sub-message: absent stays absent.
template <class Proto, class Value>
void FromOptional(bool has, const Proto& in, std::optional<Value>* out, hi::ValidationReport& report,
                  const std::string& path, const char* field) {
  out->reset();
  if (has) FromProto(in, &out->emplace(), report, Join(path, field));
}

template <class Proto, class Value>
void FromRepeated(const google::protobuf::RepeatedPtrField<Proto>& in, std::vector<Value>* out,
                  hi::ValidationReport& report, const std::string& path, const char* field) {
  out->resize(static_cast<size_t>(in.size()));
  for (int i = 0; i < in.size(); ++i) {
    FromProto(in.Get(i), &(*out)[static_cast<size_t>(i)], report, Index(path, field, i));
  }
}

// One value of an interface enum and its proto counterpart.
template <class Value, class Proto>
struct EnumPair {
  Value value;
  Proto proto;
  const char* proto_name;
};

constexpr EnumPair<hi::AreaCategory, pb::AreaCategory> kAreaCategories[] = {
    {hi::AreaCategory::kSafe, pb::AREA_CATEGORY_SAFE, "AREA_CATEGORY_SAFE"},
    {hi::AreaCategory::kCaution, pb::AREA_CATEGORY_CAUTION, "AREA_CATEGORY_CAUTION"},
    {hi::AreaCategory::kWarning, pb::AREA_CATEGORY_WARNING, "AREA_CATEGORY_WARNING"},
    {hi::AreaCategory::kDanger, pb::AREA_CATEGORY_DANGER, "AREA_CATEGORY_DANGER"},
};
constexpr EnumPair<hi::WorkCommandResponse, pb::WorkCommandResponse> kWorkCommandResponses[] = {
    {hi::WorkCommandResponse::kReceived, pb::WORK_COMMAND_RESPONSE_RECEIVED,
     "WORK_COMMAND_RESPONSE_RECEIVED"},
    {hi::WorkCommandResponse::kBusy, pb::WORK_COMMAND_RESPONSE_BUSY, "WORK_COMMAND_RESPONSE_BUSY"},
    {hi::WorkCommandResponse::kFatalError, pb::WORK_COMMAND_RESPONSE_FATAL_ERROR,
     "WORK_COMMAND_RESPONSE_FATAL_ERROR"},
};
constexpr EnumPair<hi::SetResult, pb::SetResult> kSetResults[] = {
    {hi::SetResult::kSucceeded, pb::SET_RESULT_SUCCEEDED, "SET_RESULT_SUCCEEDED"},
    {hi::SetResult::kFailed, pb::SET_RESULT_FAILED, "SET_RESULT_FAILED"},
};

template <class Value, class Proto, std::size_t N>
Proto EnumToProto(const EnumPair<Value, Proto> (&table)[N], Value in) {
  for (const auto& pair : table) {
    if (pair.value == in) return pair.proto;
  }
  return Proto{};  // every proto enum's 0 is its UNSPECIFIED
}

template <class Value, class Proto, std::size_t N>
void EnumFromProto(const EnumPair<Value, Proto> (&table)[N], Proto in, Value* out,
                   hi::ValidationReport& report, const std::string& path, const char* type_name) {
  std::string names;
  for (const auto& pair : table) {
    if (pair.proto == in) {
      *out = pair.value;
      return;
    }
    names += (names.empty() ? "" : ", ") + std::string(pair.proto_name);
  }
  report.Add(path, std::string("unspecified or unknown ") + type_name + " " +
                       std::to_string(static_cast<int>(in)) + " (expected one of " + names + ")");
}

}  // namespace

hi::ValidationReport Prefixed(const hi::ValidationReport& report, const std::string& prefix) {
  hi::ValidationReport out;
  for (const hi::Problem& p : report.problems) out.Add(prefix + p.path, p.reason, p.severity);
  return out;
}

// ---- enums

pb::AreaCategory ToProto(hi::AreaCategory in) { return EnumToProto(kAreaCategories, in); }
pb::WorkCommandResponse ToProto(hi::WorkCommandResponse in) { return EnumToProto(kWorkCommandResponses, in); }
pb::SetResult ToProto(hi::SetResult in) { return EnumToProto(kSetResults, in); }

void FromProto(pb::AreaCategory in, hi::AreaCategory* out, hi::ValidationReport& report,
               const std::string& path) {
  EnumFromProto(kAreaCategories, in, out, report, path, "AreaCategory");
}
void FromProto(pb::SetResult in, hi::SetResult* out, hi::ValidationReport& report, const std::string& path) {
  EnumFromProto(kSetResults, in, out, report, path, "SetResult");
}
void FromProto(pb::WorkCommandResponse in, hi::WorkCommandResponse* out, hi::ValidationReport& report,
               const std::string& path) {
  EnumFromProto(kWorkCommandResponses, in, out, report, path, "WorkCommandResponse");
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
  FromRequired(in.has_start(), in.start(), &out->start, report, path, "start");
  FromRequired(in.has_end(), in.end(), &out->end, report, path, "end");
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
  FromRequired(in.has_work_area(), in.work_area(), &out->work_area, report, path, "workArea");
  FromOptional(in.has_discharge_candidate_area(), in.discharge_candidate_area(),
               &out->discharge_candidate_area, report, path, "dischargeCandidateArea");
  FromOptional(in.has_discharge_pose(), in.discharge_pose(), &out->discharge_pose, report, path,
               "dischargePose");
  FromRepeated(in.properties(), &out->properties, report, path, "properties");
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
  FromRepeated(in.errors(), &out->errors, report, path, "errors");
}
void FromProto(const pb::WorkpieceRecognitionResult& in, hi::WorkpieceRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  if (!in.has_workpiece_type_id()) Missing(report, path, "workpieceTypeId");
  out->workpiece_type_id = in.workpiece_type_id();
  FromRequired(in.has_pose(), in.pose(), &out->pose, report, path, "pose");
  FromOptional(in.has_grasp_pose(), in.grasp_pose(), &out->grasp_pose, report, path, "graspPose");
  out->graspability = in.has_graspability() ? std::optional<double>(in.graspability()) : std::nullopt;
}
void FromProto(const pb::WorkpieceRecognitionResultList& in, hi::WorkpieceRecognitionResultList* out,
               hi::ValidationReport& report, const std::string& path) {
  FromRepeated(in.workpieces(), &out->workpieces, report, path, "workpieces");
}
void FromProto(const pb::DischargePositionResult& in, hi::DischargePositionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  FromRequired(in.has_discharge_pose(), in.discharge_pose(), &out->discharge_pose, report, path,
               "dischargePose");
  out->confidence = in.has_confidence() ? std::optional<double>(in.confidence()) : std::nullopt;
}
void FromProto(const pb::AreaSetting& in, hi::AreaSetting* out, hi::ValidationReport& report,
               const std::string& path) {
  FromRequired(in.has_area(), in.area(), &out->area, report, path, "area");
  FromProto(in.category(), &out->category, report, Join(path, "category"));
}
void FromProto(const pb::AreaSettingList& in, hi::AreaSettingList* out, hi::ValidationReport& report,
               const std::string& path) {
  FromRepeated(in.settings(), &out->settings, report, path, "settings");
}
void FromProto(const pb::HumanObstacleInfo& in, hi::HumanObstacleInfo* out, hi::ValidationReport& report,
               const std::string& path) {
  switch (in.kind_case()) {
    case pb::HumanObstacleInfo::kPoint: {
      hi::PointInfo point;
      FromRequired(in.point().has_position(), in.point().position(), &point.position, report, path,
                   "position");
      *out = std::move(point);
      return;
    }
    case pb::HumanObstacleInfo::kPresence: {
      hi::PresenceInfo presence;
      FromRequired(in.presence().has_area(), in.presence().area(), &presence.area, report, path, "area");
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
  FromRepeated(in.items(), &out->items, report, path, "items");
}
void FromProto(const pb::IntrusionInfo& in, hi::IntrusionInfo* out, hi::ValidationReport& report,
               const std::string& path) {
  FromProto(in.category(), &out->category, report, Join(path, "category"));
  if (!in.has_intruded()) Missing(report, path, "intruded");
  out->intruded = in.intruded();
}
void FromProto(const pb::SurroundingRecognitionResult& in, hi::SurroundingRecognitionResult* out,
               hi::ValidationReport& report, const std::string& path) {
  FromRepeated(in.intrusions(), &out->intrusions, report, path, "intrusions");
}

}  // namespace hcm::transport::convert
