// The command line of every benchmark: CLI11 options, `--help`, and one way to fail. A bad option or value
// is one line "<program>: <reason> (see --help)" and exit status 2; an error while the benchmark runs (a
// file that cannot be read, a robot that does not match its problems) is one line "<program>: <what>" and
// exit status 2 as well, never an uncaught exception.
#pragma once

#include <CLI/CLI.hpp>
#include <exception>
#include <functional>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>

namespace hcm::bench {

// A numeric option's check, with messages a user can act on: "'abc' is not a number", "must be > 0 (got
// -1)". Bounds are inclusive unless `open_low` (then the value must be greater than `low`).
inline CLI::Validator Number(double low, double high = std::numeric_limits<double>::infinity(),
                             bool open_low = false) {
  std::ostringstream bounds;
  bounds << (open_low ? "> " : ">= ") << low;
  if (high < std::numeric_limits<double>::infinity()) bounds << " and <= " << high;
  const std::string description = bounds.str();
  return CLI::Validator(
      [=](std::string& input) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(input, v)) return "'" + input + "' is not a number";
        if (v < low || (open_low && v == low) || v > high)
          return "must be " + description + " (got " + input + ")";
        return {};
      },
      description);
}
inline CLI::Validator Positive() { return Number(0.0, std::numeric_limits<double>::infinity(), true); }
inline CLI::Validator NonNegative() { return Number(0.0); }

// Parses argv into `app`'s options. Returns an exit status when the program should end now (0 after
// --help, 2 after a usage error, each printed), std::nullopt when the benchmark should run.
inline std::optional<int> ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << app.get_name() << ": " << e.what() << " (see --help)\n";
    return 2;
  }
  return std::nullopt;
}

// Runs the benchmark's body; an exception that escapes it is reported as one line and exit status 2.
inline int RunReportingErrors(const std::string& program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const std::exception& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 2;
  }
}

}  // namespace hcm::bench
