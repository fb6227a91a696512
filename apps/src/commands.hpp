// Subcommands of the `hcm` executable. Each Add*Command registers its CLI11 subcommand; when that subcommand
// is parsed it stores into `run` the function that executes it, whose return value is the exit code.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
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

}  // namespace hcm::apps
