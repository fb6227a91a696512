// Detection runtime benchmark on bulk bins (see detect_bench.cpp); returns the JSON object of the
// "detection" key and prints a table.
#pragma once

#include <string>

namespace hcm::perception::bench {
// ppf_step_fraction > 0 overrides the detector's default (for tuning runs).
std::string RunDetectionBench(int scenes, int threads, double ppf_step_fraction = 0.0);
}  // namespace hcm::perception::bench
