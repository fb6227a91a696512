// hcm-bench-planning --suite bin (built when the apps module is): see bin_suite.cpp.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "hcm/planning/motion_planner.hpp"

namespace hcm::bench {

// Plans `problems` generated pick-and-place problems in the default cell and the replanning-from-a-moving-
// state queries; prints the Markdown table, fills *out ({"summary": …, "problems": […], "replans": […]}).
// `configure` changes the runner's PlannerConfig (the --set knobs; false with *why: exit code 2).
// Returns the process exit code.
int RunBinSuite(int problems, double time_limit,
                const std::function<bool(planning::PlannerConfig*, std::string*)>& configure,
                nlohmann::json* out);

}  // namespace hcm::bench
