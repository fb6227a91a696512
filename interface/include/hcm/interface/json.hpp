// JSON codec for every type of types.hpp.
//
// Field names are the translation's attribute names in lowerCamelCase ("commandId", "workArea",
// "dischargeCandidateArea", "graspPose", ...). Enums are strings ("safe", "fatalError", "succeeded").
// HumanObstacleInfo carries a discriminator: {"type": "point", "position": …} or {"type": "presence",
// "area": …, "present": …}. Optional attributes are omitted when absent; no "frameId": the agreed default.
//
// Decoding is strict: unknown fields, missing mandatory fields, wrong JSON types, negative or non-integral
// IDs and integers beyond 2^64 − 1 are errors, each naming the JSON pointer of the field. Decoding checks
// shape only; Validate() (validation.hpp) checks meaning. DecodeAndValidate() does both.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "hcm/interface/types.hpp"
#include "hcm/interface/validation.hpp"

namespace hcm::interface {

// Every message type the codec knows, with the names `hcm validate --type` accepts.
enum class MessageType {
  kWorkCommand,                     // "work-command"
  kWorkCommandResponse,             // "work-command-response" (a bare JSON string, e.g. "busy")
  kWorkResult,                      // "work-result"
  kErrorInfo,                       // "error-info"
  kWorkpieceRecognitionResult,      // "workpiece-recognition-result"
  kWorkpieceRecognitionResultList,  // "workpiece-recognition-result-list"
  kDischargePositionResult,         // "discharge-position-result"
  kAreaSetting,                     // "area-setting"
  kAreaSettingList,                 // "area-setting-list"
  kSetResult,                       // "set-result" (a bare JSON string)
  kWsRecognitionResult,             // "ws-recognition-result"
  kSurroundingRecognitionResult,    // "surrounding-recognition-result"
  kArea3D,                          // "area3d"
};

std::string_view ToString(MessageType type);
std::optional<MessageType> MessageTypeFromString(std::string_view text);
// "work-command, work-command-response, ..." for help and error texts.
std::string MessageTypeNames();

// The result of decoding: a value when there was no problem, else the problems (never both empty).
template <class T>
struct Decoded {
  std::optional<T> value;
  ValidationReport report;
  bool ok() const { return value.has_value(); }
};

// Encoding. `indent` < 0 gives compact one-line JSON.
template <class T>
std::string ToJson(const T& value, int indent = -1);

// Strict decoding of a JSON text into T (shape only).
template <class T>
Decoded<T> FromJson(std::string_view text);

// Decoding then Validate(value, context); the report holds the problems of both steps.
template <class T>
Decoded<T> DecodeAndValidate(std::string_view text, const ValidationContext& context = {});

// Which message a JSON text most likely is, from its top-level fields (for `hcm validate` without --type).
// nullopt when the text is not JSON or matches no type; `why` then says so.
std::optional<MessageType> InferMessageType(std::string_view text, std::string* why = nullptr);

// Decodes and validates `text` as the given type.
ValidationReport ValidateJson(std::string_view text, MessageType type, const ValidationContext& context = {});

}  // namespace hcm::interface
