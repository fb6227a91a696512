// Subcommands of the `hcm` executable. Each Add*Command registers its CLI11 subcommand; when that subcommand
// is parsed it stores into `run` the function that executes it, whose return value is the exit code.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <ostream>
#include <string>

namespace hcm::apps {

using CommandRunner = std::function<int()>;

// Reads a whole file ("-" = standard input) into `text`. False when it cannot be read (a missing file, a
// directory, a read error), with the system's reason in *why ("Is a directory").
bool ReadAll(const std::string& file, std::string& text, std::string* why = nullptr);

void AddValidateCommand(CLI::App& app, CommandRunner& run);
void AddDemoCommand(CLI::App& app, CommandRunner& run);
void AddServeCommand(CLI::App& app, CommandRunner& run);
void AddClientCommand(CLI::App& app, CommandRunner& run);
void AddDatagenCommand(CLI::App& app, CommandRunner& run);
void AddEvalCommand(CLI::App& app, CommandRunner& run);
void AddCellCommand(CLI::App& app, CommandRunner& run);
void AddDetectCommand(CLI::App& app, CommandRunner& run);
void AddViewCommand(CLI::App& app, CommandRunner& run);

// `--datasets DIR` on a command; UseDatasetsDir makes it the process's HCM_DATASETS_DIR (no-op when empty).
void AddDatasetsOption(CLI::App* cmd, std::string* dir);
void UseDatasetsDir(const std::string& dir);
// `hcm cell check` on the cell a command is about to run (empty: the embedded default cell); prints every
// problem to `err` prefixed by "<command>: " (by nothing when empty, for a caller that prefixes the whole
// text). True when there is none.
bool CheckCellBeforeStart(const std::string& cell_file, const std::string& command, std::ostream& err);

}  // namespace hcm::apps
