// hcm-bench-planning --suite bin (built when the apps module is): see bin_suite.cpp.
#pragma once

#include <nlohmann/json.hpp>

namespace hcm::bench {

// Plans `problems` generated pick-and-place problems in the default cell and the replanning-from-a-moving-
// state queries; prints the Markdown table, fills *out ({"summary": …, "problems": […], "replans": […]}).
// Returns the process exit code.
int RunBinSuite(int problems, double time_limit, nlohmann::json* out);

}  // namespace hcm::bench
