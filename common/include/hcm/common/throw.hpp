// HCM_THROW_UNLESS(condition, message): a check of a caller's input that holds in every build type (release
// included), unlike assert, which is kept for hcm's own invariants. On failure it throws
// std::invalid_argument whose what() is the message, then the condition's text, file and line:
//   HCM_THROW_UNLESS(q.size() == model.dof(), "q has " << q.size() << " entries, the model " << model.dof());
//   -> "q has 5 entries, the model 6 (failed: q.size() == model.dof(), at robot/src/dynamics.cpp:22)"
// `message` is anything that can be streamed into a std::ostream; it is evaluated only on failure, so a
// check on the 1 kHz path costs one branch and allocates nothing while it holds.
#pragma once

#include <sstream>
#include <string>

namespace hcm::internal {

// Throws std::invalid_argument as described above. Out of line: the failure path stays out of callers.
[[noreturn]] void ThrowUnlessFailed(const char* condition, const char* file, int line,
                                    const std::string& message);

}  // namespace hcm::internal

#define HCM_THROW_UNLESS(condition, message)                                                             \
  do {                                                                                                   \
    if (!(condition)) {                                                                                  \
      std::ostringstream hcm_throw_unless_stream;                                                        \
      hcm_throw_unless_stream << message;                                                                \
      ::hcm::internal::ThrowUnlessFailed(#condition, __FILE__, __LINE__, hcm_throw_unless_stream.str()); \
    }                                                                                                    \
  } while (false)
