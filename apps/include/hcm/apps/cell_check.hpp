// `hcm cell check`: everything that can be known about a cell file before it runs, every problem at once.
//
// Checks, each problem naming the file, the line and the reason:
//   - the YAML itself (syntax, keys, values: hw_sim::LoadCellYamlString);
//   - the workpiece registry it names (perception::LoadWorkpieceRegistryFile: meshes readable, units,
//     part sizes between 1 mm and 1 m, grasps), and every type id the cell uses exists there;
//   - a part larger than the interior of a container it is filled into (a units mismatch, mostly);
//   - the robot's URDF loads, and obstacle meshes read;
//   - reach: IK (robot::NumericIk, tool pointing down) over a 3 × 3 grid of grasp poses across each bin's
//     and tray's interior, 2 cm above its floor, at two tool yaws; every grid point needs a solution;
//   - sight: the interior floor of each bin and tray projects inside some camera's image, in front of it;
//   - overlapping solids: the table, bins, trays and known obstacles, pairwise, by their world boxes (more
//     than 1 mm of overlap; a container standing on the table touches it and is fine).
// Lengths in the messages in mm.
#pragma once

#include <string>
#include <vector>

namespace hcm::apps {

struct CellProblem {
  std::string file;  // empty: `reason` is a loader's whole message ("file:line: key: reason")
  int line = 0;      // 1-based; 0 when not known
  std::string key;   // YAML key path ("cell.bins[0]"), may be empty
  std::string reason;
  std::string ToString() const;  // "file:line: key: reason"
};

struct CellCheckReport {
  std::vector<CellProblem> problems;
  bool ok() const { return problems.empty(); }
};

// `datasets_dir`: where the cell's relative paths (URDF, registry, meshes) are resolved.
CellCheckReport CheckCellText(const std::string& yaml, const std::string& name,
                              const std::string& datasets_dir);
CellCheckReport CheckCellFile(const std::string& path, const std::string& datasets_dir);

}  // namespace hcm::apps
