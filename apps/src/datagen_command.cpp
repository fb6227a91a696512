// `hcm datagen --config FILE --out DIR [--subset NAME]...`: a BOP-format dataset of simulated bins and trays
// (eval/include/hcm/eval/datagen.hpp, docs/eval.md). Resumable: re-running the same command continues where
// an interrupted run stopped. Exit 0 on success, 1 for a generation error, 2 for a bad config or arguments.
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "hcm/eval/datagen.hpp"

namespace hcm::apps {
namespace {

struct DatagenOptions {
  std::string config;
  std::string out;
  std::vector<std::string> subsets;
};

// "[#########...........]  45/240 test  0:42 elapsed, ETA 1:37" on one terminal line.
void ProgressBar(const eval::DatagenProgress& p) {
  constexpr int kWidth = 30;
  const int filled = p.total > 0 ? p.done * kWidth / p.total : kWidth;
  const int fresh = p.done - p.skipped;
  const double eta = fresh > 0 ? p.elapsed_s / fresh * (p.total - p.done) : 0.0;
  auto mmss = [](double s) {
    std::ostringstream o;
    o << static_cast<int>(s) / 60 << ":" << std::setw(2) << std::setfill('0') << static_cast<int>(s) % 60;
    return o.str();
  };
  std::cerr << "\r[" << std::string(filled, '#') << std::string(kWidth - filled, '.') << "] " << std::setw(4)
            << p.done << "/" << p.total << " " << p.split << "  " << mmss(p.elapsed_s) << " elapsed, ETA "
            << mmss(eta) << (p.skipped ? "  (" + std::to_string(p.skipped) + " already there)" : "") << "   "
            << std::flush;
  if (p.done == p.total) std::cerr << "\n";
}

int RunDatagen(const DatagenOptions& o) {
  eval::DatagenConfig config;
  try {
    config = eval::LoadDatagenConfig(o.config);
  } catch (const std::exception& e) {
    std::cerr << "hcm datagen: " << e.what() << "\n";
    return 2;
  }
  try {
    const auto s = eval::GenerateDataset(config, o.out, o.subsets, ProgressBar);
    std::cout << "hcm datagen: " << config.name << " → " << o.out << ": " << s.scenes_written
              << " scenes written, " << s.scenes_skipped << " already present, " << std::fixed
              << std::setprecision(1) << s.seconds << " s\n";
    return 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "hcm datagen: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hcm datagen: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

void AddDatagenCommand(CLI::App& app, CommandRunner& run) {
  auto opts = std::make_shared<DatagenOptions>();
  CLI::App* cmd = app.add_subcommand("datagen", "Generate a BOP-format dataset of simulated bins and trays");
  cmd->add_option("--config", opts->config, "dataset config YAML (e.g. datasets/configs/bin-sim-v1.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out, "output folder (created; an interrupted run resumes)")->required();
  cmd->add_option("--subset", opts->subsets, "only these splits of the config (repeatable), e.g. ci");
  cmd->callback([opts, &run] { run = [opts] { return RunDatagen(*opts); }; });
}

}  // namespace hcm::apps
