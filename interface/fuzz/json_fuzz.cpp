// libFuzzer target: every decoder + validator must turn any byte string into a value or a report, never a
// crash, hang or sanitizer finding. Run with `make fuzz`.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hcm/interface/json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace hcm::interface;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  for (int t = 0; t <= static_cast<int>(MessageType::kArea3D); ++t) {
    const ValidationReport report = ValidateJson(text, static_cast<MessageType>(t));
    (void)report.ToString();
  }
  (void)InferMessageType(text);
  return 0;
}
