// Detection runtime benchmark on bulk bins (see detect_bench.cpp); returns the JSON object of the
// "detection" key and prints a table.
#pragma once

#include <string>

namespace hcm::perception::bench {
// ppf_step_fraction > 0 overrides the detector's default (for tuning runs); only_scene >= 0 runs that
// scene of the sequence only (for profiling one bin).
std::string RunDetectionBench(int scenes, int threads, double ppf_step_fraction = 0.0, int only_scene = -1);
}  // namespace hcm::perception::bench
