// `hcm cell check FILE [--datasets DIR]`: every problem of a cell file
// (apps/include/hcm/apps/cell_check.hpp), one per line as "file:line: key: reason". Exit 0 when there is
// none, 1 when there are, 2 for usage errors. `hcm demo` and `hcm serve` run the same check before they start
// (CheckCellBeforeStart).
#include <cstdlib>
#include <iostream>

#include "commands.hpp"
#include "hcm/apps/cell_check.hpp"
#include "hcm/hw_sim/cell_config.hpp"

namespace hcm::apps {

void UseDatasetsDir(const std::string& dir) {
  if (!dir.empty()) ::setenv("HCM_DATASETS_DIR", dir.c_str(), 1);
}

void AddDatasetsOption(CLI::App* cmd, std::string* dir) {
  cmd->add_option("--datasets", *dir,
                  "folder the cell's relative paths (robots/, workpieces/parts.yaml, meshes) are resolved in "
                  "(default: $HCM_DATASETS_DIR, else the source tree's datasets/)");
}

bool CheckCellBeforeStart(const std::string& cell_file, const std::string& command, std::ostream& err) {
  const CellCheckReport report = cell_file.empty()
                                     ? CheckCellText(std::string(hw_sim::DefaultCellYaml()),
                                                     "cells/default.yaml", hw_sim::DefaultDatasetsDir())
                                     : CheckCellFile(cell_file, hw_sim::DefaultDatasetsDir());
  const std::string prefix = command.empty() ? "" : command + ": ";
  for (const CellProblem& p : report.problems) err << prefix << p.ToString() << "\n";
  if (!report.ok())
    err << prefix << "the cell has " << report.problems.size()
        << " problem(s) (listed above; `hcm cell check` shows the same)" << (command.empty() ? "" : "\n");
  return report.ok();
}

namespace {

struct CellCheckOptions {
  std::string file;
  std::string datasets;
};

int RunCellCheck(const CellCheckOptions& options) {
  UseDatasetsDir(options.datasets);
  const CellCheckReport report = CheckCellFile(options.file, hw_sim::DefaultDatasetsDir());
  for (const CellProblem& p : report.problems) std::cout << p.ToString() << "\n";
  if (!report.ok()) {
    std::cout << options.file << ": " << report.problems.size() << " problem(s)\n";
    return 1;
  }
  std::cout << options.file << ": ok\n";
  return 0;
}

}  // namespace

void AddCellCommand(CLI::App& app, CommandRunner& run) {
  CLI::App* cell = app.add_subcommand("cell", "Cell files: check one before it runs");
  cell->require_subcommand(1);
  auto options = std::make_shared<CellCheckOptions>();
  CLI::App* check = cell->add_subcommand(
      "check",
      "List every problem of a cell file (types, registry, reach, cameras, sizes, meshes, overlaps)");
  check->add_option("FILE", options->file, "cell YAML")->required();
  AddDatasetsOption(check, &options->datasets);
  check->callback([options, &run] { run = [options] { return RunCellCheck(*options); }; });
}

}  // namespace hcm::apps
