// `hcm eval --dataset DIR [--split NAME] [--results FILE] [--json OUT] [--report DIR] [--csv OUT]`: scores
// work detection, grasps and discharge detection on a BOP-format dataset
// (eval/include/hcm/eval/evaluator.hpp, docs/eval.md). Prints the headline numbers; exit 0 when the
// evaluation ran, 1 for a runtime error, 2 for bad arguments or an unreadable dataset.
#include <fstream>
#include <iomanip>
#include <iostream>

#include "commands.hpp"
#include "hcm/eval/evaluator.hpp"

namespace hcm::apps {
namespace {

struct EvalCommandOptions {
  std::string dataset, split, results, json, report, csv;
  int max_scenes = -1;
};

int RunEval(const EvalCommandOptions& o) {
  eval::EvalOptions opt;
  opt.split = o.split;
  if (!o.results.empty()) opt.results_in = o.results;
  if (!o.report.empty()) opt.report_dir = o.report;
  if (!o.csv.empty())
    opt.results_out = o.csv;
  else if (!o.report.empty() && o.results.empty())
    opt.results_out = std::filesystem::path(o.report) / "results.csv";
  opt.max_scenes = o.max_scenes;
  opt.progress = [](int done, int total) {
    std::cerr << "\rhcm eval: " << done << "/" << total << " scenes" << std::flush;
    if (done == total) std::cerr << "\n";
  };
  eval::EvalSummary s;
  try {
    const eval::BopDataset ds = eval::BopDataset::Open(o.dataset);
    s = eval::Evaluate(ds, opt);
  } catch (const eval::BopError& e) {
    std::cerr << "hcm eval: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "hcm eval: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "hcm eval: " << e.what() << "\n";
    return 1;
  }
  if (!o.json.empty()) {
    std::ofstream out(o.json);
    out << s.json << "\n";
    if (!out) {
      std::cerr << "hcm eval: cannot write " << o.json << "\n";
      return 1;
    }
  }
  std::cout << std::fixed << std::setprecision(3) << "scenes " << s.scenes << "\n"
            << "detection: precision " << s.precision << ", recall " << s.recall
            << " (visib >= 0.5: " << s.recall_visib_05 << "), F1 " << s.f1 << ", median MSSD "
            << s.median_mssd_mm << " mm\n"
            << "grasp: top-1 success "
            << (s.has_grasps ? std::to_string(s.top1_success)
                             : std::string("n/a (a results file has no grasps)"))
            << "\n"
            << "discharge: success " << s.discharge_success << ", ECE " << s.discharge_ece << "\n"
            << std::setprecision(1) << "runtime per bin image: p50 " << s.runtime_p50_ms << " ms, p95 "
            << s.runtime_p95_ms << " ms\n";
  if (!o.report.empty())
    std::cout << "report: " << (std::filesystem::path(o.report) / "report.md").string() << "\n";
  return 0;
}

}  // namespace

void AddEvalCommand(CLI::App& app, CommandRunner& run) {
  auto opts = std::make_shared<EvalCommandOptions>();
  CLI::App* cmd = app.add_subcommand("eval", "Score detection, grasps and discharge on a BOP-format dataset");
  cmd->add_option("--dataset", opts->dataset, "BOP dataset folder (models/, <split>/)")->required();
  cmd->add_option("--split", opts->split, "split folder (default: test, else the first)");
  cmd->add_option("--results", opts->results, "score these detections (BOP results CSV) instead of running")
      ->check(CLI::ExistingFile);
  cmd->add_option("--json", opts->json, "write the full result as JSON here");
  cmd->add_option("--report", opts->report, "write report.md and its PNGs into this folder");
  cmd->add_option("--csv", opts->csv,
                  "write the detections as a BOP results CSV (default: REPORT/results.csv)");
  cmd->add_option("--max-scenes", opts->max_scenes, "evaluate only the first N scenes");
  cmd->callback([opts, &run] { run = [opts] { return RunEval(*opts); }; });
}

}  // namespace hcm::apps
