#include "hcm/interface/json.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

namespace hcm::interface {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------------------------
// Encoding

template <FrameKind K>
json Encode(const BasicPosition<K>& p) {
  json j = json::object();
  if (p.frame_id) j["frameId"] = *p.frame_id;
  j["position"] = p.position;
  return j;
}

template <FrameKind K>
json Encode(const BasicPose<K>& p) {
  json j = json::object();
  if (p.frame_id) j["frameId"] = *p.frame_id;
  j["position"] = p.position;
  j["orientation"] = p.orientation;
  return j;
}

json Encode(const Area3D& a) { return {{"start", Encode(a.start)}, {"end", Encode(a.end)}}; }
json Encode(const Property& p) { return {{"name", p.name}, {"value", p.value}}; }
json Encode(const ErrorInfo& e) { return {{"subsystemId", e.subsystem_id}, {"message", e.message}}; }
json Encode(AreaCategory c) { return std::string(ToString(c)); }
json Encode(WorkCommandResponse r) { return std::string(ToString(r)); }
json Encode(SetResult r) { return std::string(ToString(r)); }

json Encode(const WorkCommand& c) {
  json j = {{"commandId", c.command_id},
            {"workpieceTypeId", c.workpiece_type_id},
            {"workArea", Encode(c.work_area)}};
  if (c.discharge_candidate_area) j["dischargeCandidateArea"] = Encode(*c.discharge_candidate_area);
  if (c.discharge_pose) j["dischargePose"] = Encode(*c.discharge_pose);
  if (!c.properties.empty()) {
    j["properties"] = json::array();
    for (const auto& p : c.properties) j["properties"].push_back(Encode(p));
  }
  return j;
}

json Encode(const WorkResult& r) {
  json j = {{"commandId", r.command_id}, {"success", r.success}, {"cycleTime", r.cycle_time}};
  if (!r.errors.empty()) {
    j["errors"] = json::array();
    for (const auto& e : r.errors) j["errors"].push_back(Encode(e));
  }
  return j;
}

json Encode(const WorkpieceRecognitionResult& r) {
  json j = {{"workpieceTypeId", r.workpiece_type_id}, {"pose", Encode(r.pose)}};
  if (r.grasp_pose) j["graspPose"] = Encode(*r.grasp_pose);
  if (r.graspability) j["graspability"] = *r.graspability;
  return j;
}

json Encode(const WorkpieceRecognitionResultList& l) {
  json items = json::array();
  for (const auto& w : l.workpieces) items.push_back(Encode(w));
  return {{"workpieces", items}};
}

json Encode(const DischargePositionResult& r) {
  json j = {{"dischargePose", Encode(r.discharge_pose)}};
  if (r.confidence) j["confidence"] = *r.confidence;
  return j;
}

json Encode(const AreaSetting& s) { return {{"area", Encode(s.area)}, {"category", Encode(s.category)}}; }

json Encode(const AreaSettingList& l) {
  json items = json::array();
  for (const auto& s : l.settings) items.push_back(Encode(s));
  return {{"settings", items}};
}

json Encode(const HumanObstacleInfo& item) {
  if (const auto* p = std::get_if<PointInfo>(&item))
    return {{"type", "point"}, {"position", Encode(p->position)}};
  const auto& presence = std::get<PresenceInfo>(item);
  return {{"type", "presence"}, {"area", Encode(presence.area)}, {"present", presence.present}};
}

json Encode(const PointInfo& p) { return Encode(HumanObstacleInfo(p)); }
json Encode(const PresenceInfo& p) { return Encode(HumanObstacleInfo(p)); }

json Encode(const WsRecognitionResult& r) {
  json items = json::array();
  for (const auto& i : r.items) items.push_back(Encode(i));
  return {{"items", items}};
}

json Encode(const IntrusionInfo& i) { return {{"category", Encode(i.category)}, {"intruded", i.intruded}}; }

json Encode(const SurroundingRecognitionResult& r) {
  json items = json::array();
  for (const auto& i : r.intrusions) items.push_back(Encode(i));
  return {{"intrusions", items}};
}

// ---------------------------------------------------------------------------------------------------------
// Decoding: every reader reports into `out` with the JSON pointer of the field and returns false on failure,
// but goes on with the siblings so that one run lists every problem.

std::string Join(const std::string& path, std::string_view field) { return path + "/" + std::string(field); }

std::string TypeName(const json& j) {
  switch (j.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    case json::value_t::number_float:
      return "a number with a fraction";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
      return "an integer";
    default:
      return "an unsupported value";
  }
}

class Reader {
 public:
  explicit Reader(ValidationReport& out) : out_(out) {}

  void Fail(const std::string& path, std::string reason) { out_.Add(path, std::move(reason)); }

  // Checks that j is an object with only `allowed` fields and every `required` one.
  bool Object(const json& j, const std::string& path, const std::vector<std::string_view>& allowed,
              const std::vector<std::string_view>& required) {
    if (!j.is_object()) {
      Fail(path, "expected an object, got " + TypeName(j));
      return false;
    }
    bool ok = true;
    for (auto it = j.begin(); it != j.end(); ++it) {
      const std::string key = it.key();
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        std::string names;
        for (auto a : allowed) names += (names.empty() ? "" : ", ") + std::string(a);
        Fail(Join(path, key), "unknown field '" + key + "' (allowed: " + names + ")");
        ok = false;
      }
    }
    for (auto key : required) {
      if (!j.contains(key)) {
        Fail(Join(path, key), "missing mandatory field '" + std::string(key) + "'");
        ok = false;
      }
    }
    return ok;
  }

  bool Natural(const json& j, const std::string& path, interface::Natural& value) {
    if (j.is_number_unsigned()) {
      value = j.get<interface::Natural>();
      return true;
    }
    if (j.is_number_integer()) {
      Fail(path, "must be a non-negative integer, got " + j.dump());
      return false;
    }
    if (j.is_number_float()) {
      const double d = j.get<double>();
      if (d >= 18446744073709551616.0) {
        Fail(path, "out of range: " + j.dump() + " exceeds the largest ID 18446744073709551615");
      } else if (d < 0) {
        Fail(path, "must be a non-negative integer, got " + j.dump());
      } else {
        Fail(path, "must be an integer, got " + j.dump());
      }
      return false;
    }
    Fail(path, "expected a non-negative integer, got " + TypeName(j));
    return false;
  }

  bool Number(const json& j, const std::string& path, double& value) {
    if (!j.is_number()) {
      Fail(path, "expected a number, got " + TypeName(j));
      return false;
    }
    value = j.get<double>();
    return true;
  }

  bool Bool(const json& j, const std::string& path, bool& value) {
    if (!j.is_boolean()) {
      Fail(path, "expected true or false, got " + TypeName(j));
      return false;
    }
    value = j.get<bool>();
    return true;
  }

  bool String(const json& j, const std::string& path, std::string& value) {
    if (!j.is_string()) {
      Fail(path, "expected a string, got " + TypeName(j));
      return false;
    }
    value = j.get<std::string>();
    return true;
  }

  bool Numbers(const json& j, const std::string& path, std::vector<double>& values) {
    if (!j.is_array()) {
      Fail(path, "expected an array of numbers, got " + TypeName(j));
      return false;
    }
    bool ok = true;
    values.assign(j.size(), 0.0);
    for (size_t i = 0; i < j.size(); ++i) ok &= Number(j[i], Join(path, std::to_string(i)), values[i]);
    return ok;
  }

  template <class Fn>
  bool Array(const json& j, const std::string& path, Fn&& each) {
    if (!j.is_array()) {
      Fail(path, "expected an array, got " + TypeName(j));
      return false;
    }
    bool ok = true;
    for (size_t i = 0; i < j.size(); ++i) ok &= each(j[i], Join(path, std::to_string(i)));
    return ok;
  }

  template <class Enum, class Parse>
  bool EnumString(const json& j, const std::string& path, Enum& value, Parse parse, const char* names) {
    std::string text;
    if (!String(j, path, text)) return false;
    auto parsed = parse(text);
    if (!parsed) {
      Fail(path, "unknown value '" + text + "' (expected one of " + names + ")");
      return false;
    }
    value = *parsed;
    return true;
  }

 private:
  ValidationReport& out_;
};

// The readers of single values, one overload per field type, so that a field table can name its targets.
bool Decode(const json& j, const std::string& path, Natural& value, Reader& r) {
  return r.Natural(j, path, value);
}
bool Decode(const json& j, const std::string& path, double& value, Reader& r) {
  return r.Number(j, path, value);
}
bool Decode(const json& j, const std::string& path, bool& value, Reader& r) { return r.Bool(j, path, value); }
bool Decode(const json& j, const std::string& path, std::string& value, Reader& r) {
  return r.String(j, path, value);
}
bool Decode(const json& j, const std::string& path, std::vector<double>& values, Reader& r) {
  return r.Numbers(j, path, values);
}

template <FrameKind K>
bool Decode(const json& j, const std::string& path, BasicPosition<K>& p, Reader& r);
template <FrameKind K>
bool Decode(const json& j, const std::string& path, BasicPose<K>& p, Reader& r);
bool Decode(const json& j, const std::string& path, Area3D& a, Reader& r);
bool Decode(const json& j, const std::string& path, Property& p, Reader& r);
bool Decode(const json& j, const std::string& path, ErrorInfo& e, Reader& r);
bool Decode(const json& j, const std::string& path, WorkpieceRecognitionResult& w, Reader& r);
bool Decode(const json& j, const std::string& path, AreaSetting& s, Reader& r);
bool Decode(const json& j, const std::string& path, AreaCategory& c, Reader& r);
bool Decode(const json& j, const std::string& path, HumanObstacleInfo& item, Reader& r);
bool Decode(const json& j, const std::string& path, IntrusionInfo& i, Reader& r);

template <class T>
bool Decode(const json& j, const std::string& path, std::optional<T>& value, Reader& r) {
  return Decode(j, path, value.emplace(), r);
}

template <class T>
bool Decode(const json& j, const std::string& path, std::vector<T>& values, Reader& r) {
  return r.Array(j, path, [&](const json& item, const std::string& p) {
    return Decode(item, p, values.emplace_back(), r);
  });
}

// One member of a JSON object: its name, whether the specification makes it mandatory, and where it goes.
class Field {
 public:
  template <class T>
  Field(std::string_view name, bool required, T& target)
      : name_(name), required_(required), target_(&target), read_(&ReadInto<T>) {}

  std::string_view name() const { return name_; }
  bool required() const { return required_; }
  bool Read(const json& j, const std::string& path, Reader& r) const { return read_(j, path, target_, r); }

 private:
  template <class T>
  static bool ReadInto(const json& j, const std::string& path, void* target, Reader& r) {
    return Decode(j, path, *static_cast<T*>(target), r);
  }

  std::string_view name_;
  bool required_;
  void* target_;
  bool (*read_)(const json&, const std::string&, void*, Reader&);
};

template <class T>
Field Required(std::string_view name, T& target) {
  return Field(name, true, target);
}
template <class T>
Field Optional(std::string_view name, T& target) {
  return Field(name, false, target);
}

// Reads an object member by member: unknown and missing fields first, then every present field, so that
// one run lists every problem. `also_allowed` names members read elsewhere (a variant's tag).
bool ReadObject(const json& j, const std::string& path, std::initializer_list<Field> fields, Reader& r,
                std::initializer_list<std::string_view> also_allowed = {}) {
  std::vector<std::string_view> allowed(also_allowed);
  std::vector<std::string_view> required;
  for (const Field& f : fields) {
    allowed.push_back(f.name());
    if (f.required()) required.push_back(f.name());
  }
  bool ok = r.Object(j, path, allowed, required);
  if (!j.is_object()) return false;
  for (const Field& f : fields) {
    if (j.contains(f.name())) ok &= f.Read(j[f.name()], Join(path, f.name()), r);
  }
  return ok;
}

template <FrameKind K>
bool Decode(const json& j, const std::string& path, BasicPosition<K>& p, Reader& r) {
  return ReadObject(j, path, {Optional("frameId", p.frame_id), Required("position", p.position)}, r);
}

template <FrameKind K>
bool Decode(const json& j, const std::string& path, BasicPose<K>& p, Reader& r) {
  return ReadObject(j, path,
                    {Optional("frameId", p.frame_id), Required("position", p.position),
                     Required("orientation", p.orientation)},
                    r);
}

bool Decode(const json& j, const std::string& path, Area3D& a, Reader& r) {
  return ReadObject(j, path, {Required("start", a.start), Required("end", a.end)}, r);
}

bool Decode(const json& j, const std::string& path, Property& p, Reader& r) {
  return ReadObject(j, path, {Required("name", p.name), Required("value", p.value)}, r);
}

bool Decode(const json& j, const std::string& path, ErrorInfo& e, Reader& r) {
  return ReadObject(j, path, {Required("subsystemId", e.subsystem_id), Required("message", e.message)}, r);
}

bool Decode(const json& j, const std::string& path, WorkCommand& c, Reader& r) {
  return ReadObject(
      j, path,
      {Required("commandId", c.command_id), Required("workpieceTypeId", c.workpiece_type_id),
       Required("workArea", c.work_area), Optional("dischargeCandidateArea", c.discharge_candidate_area),
       Optional("dischargePose", c.discharge_pose), Optional("properties", c.properties)},
      r);
}

bool Decode(const json& j, const std::string& path, WorkResult& w, Reader& r) {
  return ReadObject(j, path,
                    {Required("commandId", w.command_id), Required("success", w.success),
                     Required("cycleTime", w.cycle_time), Optional("errors", w.errors)},
                    r);
}

bool Decode(const json& j, const std::string& path, WorkpieceRecognitionResult& w, Reader& r) {
  return ReadObject(j, path,
                    {Required("workpieceTypeId", w.workpiece_type_id), Required("pose", w.pose),
                     Optional("graspPose", w.grasp_pose), Optional("graspability", w.graspability)},
                    r);
}

bool Decode(const json& j, const std::string& path, WorkpieceRecognitionResultList& l, Reader& r) {
  return ReadObject(j, path, {Required("workpieces", l.workpieces)}, r);
}

bool Decode(const json& j, const std::string& path, DischargePositionResult& d, Reader& r) {
  return ReadObject(j, path,
                    {Required("dischargePose", d.discharge_pose), Optional("confidence", d.confidence)}, r);
}

constexpr const char* kCategoryNames = "safe, caution, warning, danger";

bool Decode(const json& j, const std::string& path, AreaCategory& c, Reader& r) {
  return r.EnumString(j, path, c, AreaCategoryFromString, kCategoryNames);
}

bool Decode(const json& j, const std::string& path, WorkCommandResponse& c, Reader& r) {
  return r.EnumString(j, path, c, WorkCommandResponseFromString, "received, busy, fatalError");
}

bool Decode(const json& j, const std::string& path, SetResult& c, Reader& r) {
  return r.EnumString(j, path, c, SetResultFromString, "succeeded, failed");
}

bool Decode(const json& j, const std::string& path, AreaSetting& s, Reader& r) {
  return ReadObject(j, path, {Required("area", s.area), Required("category", s.category)}, r);
}

bool Decode(const json& j, const std::string& path, AreaSettingList& l, Reader& r) {
  return ReadObject(j, path, {Required("settings", l.settings)}, r);
}

bool Decode(const json& j, const std::string& path, HumanObstacleInfo& item, Reader& r) {
  if (!j.is_object()) {
    r.Fail(path, "expected an object, got " + TypeName(j));
    return false;
  }
  if (!j.contains("type")) {
    r.Fail(Join(path, "type"), "missing mandatory field 'type' (\"point\" or \"presence\")");
    return false;
  }
  std::string type;
  if (!r.String(j["type"], Join(path, "type"), type)) return false;
  if (type == "point") {
    PointInfo point;
    const bool ok = ReadObject(j, path, {Required("position", point.position)}, r, {"type"});
    item = point;
    return ok;
  }
  if (type == "presence") {
    PresenceInfo presence;
    const bool ok = ReadObject(
        j, path, {Required("area", presence.area), Required("present", presence.present)}, r, {"type"});
    item = presence;
    return ok;
  }
  r.Fail(Join(path, "type"), "unknown value '" + type + "' (expected \"point\" or \"presence\")");
  return false;
}

// A point or presence item read on its own: the item with its tag checked.
template <class Alternative>
bool DecodeTagged(const json& j, const std::string& path, Alternative& out, const char* tag, Reader& r) {
  HumanObstacleInfo item;
  if (!Decode(j, path, item, r)) return false;
  if (!std::holds_alternative<Alternative>(item)) {
    r.Fail(Join(path, "type"), std::string("expected \"") + tag + "\"");
    return false;
  }
  out = std::get<Alternative>(item);
  return true;
}

bool Decode(const json& j, const std::string& path, PointInfo& p, Reader& r) {
  return DecodeTagged(j, path, p, "point", r);
}

bool Decode(const json& j, const std::string& path, PresenceInfo& p, Reader& r) {
  return DecodeTagged(j, path, p, "presence", r);
}

bool Decode(const json& j, const std::string& path, WsRecognitionResult& w, Reader& r) {
  return ReadObject(j, path, {Required("items", w.items)}, r);
}

bool Decode(const json& j, const std::string& path, IntrusionInfo& i, Reader& r) {
  return ReadObject(j, path, {Required("category", i.category), Required("intruded", i.intruded)}, r);
}

bool Decode(const json& j, const std::string& path, SurroundingRecognitionResult& s, Reader& r) {
  return ReadObject(j, path, {Required("intrusions", s.intrusions)}, r);
}

// Finds the first key that repeats within one object, while nlohmann parses (its objects keep the last).
class DuplicateKeyFinder {
 public:
  bool operator()(int /*depth*/, json::parse_event_t event, const json& parsed) {
    using E = json::parse_event_t;
    switch (event) {
      case E::object_start:
        frames_.emplace_back();
        break;
      case E::array_start:
        frames_.emplace_back().array = true;
        break;
      case E::key: {
        Frame& top = frames_.back();
        top.key = parsed.get<std::string>();
        if (!top.keys) top.keys = std::make_unique<std::set<std::string>>();
        if (!top.keys->insert(top.key).second && !found_) {
          found_ = {
              Pointer(frames_.size() - 1),
              "duplicate key '" + top.key +
                  "' (a JSON object must not repeat a name: which value counts would be up to the reader)"};
        }
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        [[fallthrough]];
      case E::value:
        if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
        break;
    }
    return true;
  }
  // The first duplicate: the JSON pointer of its object and the reason.
  const std::optional<std::pair<std::string, std::string>>& found() const { return found_; }

 private:
  struct Frame {
    bool array = false;
    std::size_t index = 0;                        // of the element being parsed, in an array
    std::string key;                              // of the member being parsed, in an object
    std::unique_ptr<std::set<std::string>> keys;  // seen so far, in an object (made at its first key)
  };
  std::string Pointer(std::size_t object) const {
    std::string path;
    for (std::size_t i = 0; i < object; ++i) {
      path += '/';
      if (frames_[i].array) {
        path += std::to_string(frames_[i].index);
        continue;
      }
      for (char c : frames_[i].key) path += c == '~' ? "~0" : (c == '/' ? "~1" : std::string(1, c));
    }
    return path;
  }
  std::vector<Frame> frames_;
  std::optional<std::pair<std::string, std::string>> found_;
};

// What nlohmann accepts but a strict JSON reader (RFC 8259 as protobuf's json_format reads it) does not: a
// byte order mark, and a NUL byte, which nlohmann takes for the end of the text (so that "{…}\0garbage"
// would pass). Empty when there is none.
std::string StrictnessProblem(std::string_view text) {
  if (text.starts_with("\xEF\xBB\xBF"))
    return "not valid JSON: the text starts with a UTF-8 byte order mark (EF BB BF); send JSON without one";
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos)
    return "not valid JSON: a NUL byte at offset " + std::to_string(nul) +
           " (JSON text cannot contain one; nothing may follow the value)";
  return {};
}

// Parses JSON text, reporting a syntax error with its byte offset and a hint for the usual culprits.
// Stricter than nlohmann's defaults (see StrictnessProblem and DuplicateKeyFinder).
std::optional<json> Parse(std::string_view text, ValidationReport& out) {
  if (std::string problem = StrictnessProblem(text); !problem.empty()) {
    out.Add("", problem);
    return std::nullopt;
  }
  try {
    DuplicateKeyFinder duplicates;
    json parsed = json::parse(text.begin(), text.end(), std::ref(duplicates));
    if (duplicates.found()) {
      out.Add(duplicates.found()->first, duplicates.found()->second);
      return std::nullopt;
    }
    return parsed;
  } catch (const json::exception& e) {  // parse_error, or out_of_range for numbers beyond a double
    std::string reason = "not valid JSON: " + std::string(e.what());
    for (const char* token : {"NaN", "Infinity"}) {
      if (text.find(token) != std::string_view::npos) {
        reason += " (JSON has no " + std::string(token) + "; a non-finite number cannot be sent)";
        break;
      }
    }
    out.Add("", reason);
    return std::nullopt;
  }
}

struct TypeName_ {
  MessageType type;
  std::string_view name;
};

constexpr TypeName_ kTypeNames[] = {
    {MessageType::kWorkCommand, "work-command"},
    {MessageType::kWorkCommandResponse, "work-command-response"},
    {MessageType::kWorkResult, "work-result"},
    {MessageType::kErrorInfo, "error-info"},
    {MessageType::kWorkpieceRecognitionResult, "workpiece-recognition-result"},
    {MessageType::kWorkpieceRecognitionResultList, "workpiece-recognition-result-list"},
    {MessageType::kDischargePositionResult, "discharge-position-result"},
    {MessageType::kAreaSetting, "area-setting"},
    {MessageType::kAreaSettingList, "area-setting-list"},
    {MessageType::kSetResult, "set-result"},
    {MessageType::kWsRecognitionResult, "ws-recognition-result"},
    {MessageType::kSurroundingRecognitionResult, "surrounding-recognition-result"},
    {MessageType::kArea3D, "area3d"},
};

}  // namespace

std::string_view ToString(MessageType type) {
  for (const auto& t : kTypeNames) {
    if (t.type == type) return t.name;
  }
  return "?";
}

std::optional<MessageType> MessageTypeFromString(std::string_view text) {
  for (const auto& t : kTypeNames) {
    if (t.name == text) return t.type;
  }
  return std::nullopt;
}

std::string MessageTypeNames() {
  std::string names;
  for (const auto& t : kTypeNames) names += (names.empty() ? "" : ", ") + std::string(t.name);
  return names;
}

template <class T>
std::string ToJson(const T& value, int indent) {
  return Encode(value).dump(indent);
}

template <class T>
Decoded<T> FromJson(std::string_view text) {
  Decoded<T> result;
  auto j = Parse(text, result.report);
  if (!j) return result;
  T value{};
  Reader reader(result.report);
  if (Decode(*j, "", value, reader) && result.report.ok()) result.value = std::move(value);
  return result;
}

template <class T>
Decoded<T> DecodeAndValidate(std::string_view text, const ValidationContext& context) {
  Decoded<T> result = FromJson<T>(text);
  if (result.value) {
    result.report.Append(Validate(*result.value, context));
    if (!result.report.ok()) result.value.reset();
  }
  return result;
}

std::optional<MessageType> InferMessageType(std::string_view text, std::string* why) {
  ValidationReport ignored;
  auto j = Parse(text, ignored);
  auto fail = [&](std::string reason) -> std::optional<MessageType> {
    if (why) *why = std::move(reason);
    return std::nullopt;
  };
  if (!j) return fail(ignored.problems.front().reason);
  if (j->is_string()) {
    const std::string s = j->get<std::string>();
    if (WorkCommandResponseFromString(s)) return MessageType::kWorkCommandResponse;
    if (SetResultFromString(s)) return MessageType::kSetResult;
    return fail("a bare string '" + s + "' is neither a WorkCommandResponse nor a SetResult");
  }
  if (!j->is_object()) return fail("expected a JSON object at the top level, got " + TypeName(*j));
  auto has = [&](const char* key) { return j->contains(key); };
  if (has("workpieceTypeId") && (has("workArea") || has("commandId"))) return MessageType::kWorkCommand;
  if (has("commandId") && (has("success") || has("cycleTime"))) return MessageType::kWorkResult;
  if (has("commandId")) return MessageType::kWorkCommand;
  if (has("workpieces")) return MessageType::kWorkpieceRecognitionResultList;
  if (has("workpieceTypeId") && has("pose")) return MessageType::kWorkpieceRecognitionResult;
  if (has("dischargePose")) return MessageType::kDischargePositionResult;
  if (has("settings")) return MessageType::kAreaSettingList;
  if (has("area") && has("category")) return MessageType::kAreaSetting;
  if (has("items")) return MessageType::kWsRecognitionResult;
  if (has("intrusions")) return MessageType::kSurroundingRecognitionResult;
  if (has("subsystemId")) return MessageType::kErrorInfo;
  if (has("start") && has("end")) return MessageType::kArea3D;
  return fail("cannot tell the message type from its fields; give --type (one of " + MessageTypeNames() +
              ")");
}

namespace {
template <class T>
ValidationReport ValidateAs(std::string_view text, const ValidationContext& context) {
  return DecodeAndValidate<T>(text, context).report;
}
}  // namespace

ValidationReport ValidateJson(std::string_view text, MessageType type, const ValidationContext& context) {
  switch (type) {
    case MessageType::kWorkCommand:
      return ValidateAs<WorkCommand>(text, context);
    case MessageType::kWorkCommandResponse:
      return FromJson<WorkCommandResponse>(text).report;
    case MessageType::kWorkResult:
      return ValidateAs<WorkResult>(text, context);
    case MessageType::kErrorInfo:
      return ValidateAs<ErrorInfo>(text, context);
    case MessageType::kWorkpieceRecognitionResult:
      return ValidateAs<WorkpieceRecognitionResult>(text, context);
    case MessageType::kWorkpieceRecognitionResultList:
      return ValidateAs<WorkpieceRecognitionResultList>(text, context);
    case MessageType::kDischargePositionResult:
      return ValidateAs<DischargePositionResult>(text, context);
    case MessageType::kAreaSetting:
      return ValidateAs<AreaSetting>(text, context);
    case MessageType::kAreaSettingList:
      return ValidateAs<AreaSettingList>(text, context);
    case MessageType::kSetResult:
      return FromJson<SetResult>(text).report;
    case MessageType::kWsRecognitionResult:
      return ValidateAs<WsRecognitionResult>(text, context);
    case MessageType::kSurroundingRecognitionResult:
      return ValidateAs<SurroundingRecognitionResult>(text, context);
    case MessageType::kArea3D:
      return ValidateAs<Area3D>(text, context);
  }
  return {};
}

// Every type the codec handles.
#define HCM_JSON_INSTANTIATE(T)                  \
  template std::string ToJson<T>(const T&, int); \
  template Decoded<T> FromJson<T>(std::string_view);
#define HCM_JSON_INSTANTIATE_VALIDATED(T) \
  HCM_JSON_INSTANTIATE(T)                 \
  template Decoded<T> DecodeAndValidate<T>(std::string_view, const ValidationContext&);

HCM_JSON_INSTANTIATE_VALIDATED(WorldPosition)
HCM_JSON_INSTANTIATE_VALIDATED(SensorPosition)
HCM_JSON_INSTANTIATE_VALIDATED(WorldPose)
HCM_JSON_INSTANTIATE_VALIDATED(SensorPose)
HCM_JSON_INSTANTIATE_VALIDATED(WorkpiecePose)
HCM_JSON_INSTANTIATE_VALIDATED(Area3D)
HCM_JSON_INSTANTIATE_VALIDATED(Property)
HCM_JSON_INSTANTIATE_VALIDATED(WorkCommand)
HCM_JSON_INSTANTIATE_VALIDATED(ErrorInfo)
HCM_JSON_INSTANTIATE_VALIDATED(WorkResult)
HCM_JSON_INSTANTIATE_VALIDATED(WorkpieceRecognitionResult)
HCM_JSON_INSTANTIATE_VALIDATED(WorkpieceRecognitionResultList)
HCM_JSON_INSTANTIATE_VALIDATED(DischargePositionResult)
HCM_JSON_INSTANTIATE_VALIDATED(AreaSetting)
HCM_JSON_INSTANTIATE_VALIDATED(AreaSettingList)
HCM_JSON_INSTANTIATE_VALIDATED(PointInfo)
HCM_JSON_INSTANTIATE_VALIDATED(PresenceInfo)
HCM_JSON_INSTANTIATE_VALIDATED(WsRecognitionResult)
HCM_JSON_INSTANTIATE_VALIDATED(IntrusionInfo)
HCM_JSON_INSTANTIATE_VALIDATED(SurroundingRecognitionResult)
HCM_JSON_INSTANTIATE(AreaCategory)
HCM_JSON_INSTANTIATE(WorkCommandResponse)
HCM_JSON_INSTANTIATE(SetResult)
#undef HCM_JSON_INSTANTIATE_VALIDATED
#undef HCM_JSON_INSTANTIATE

}  // namespace hcm::interface
