// The JSON schemas of Foxglove's message types (from @foxglove/schemas, embedded at build time from
// report/schemas/), for recordings that Foxglove opens with its built-in panels.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace hcm::report {

// The schema of "foxglove.<Type>" (e.g. "foxglove.SceneUpdate") as JSON text. Throws std::invalid_argument
// naming the known types for any other name.
const std::string& FoxgloveJsonSchema(std::string_view name);
// The names embedded, sorted.
std::vector<std::string> FoxgloveSchemaNames();

}  // namespace hcm::report
