// `hcm validate FILE.json [--type T] [--frames FRAMES.yaml] [--strict-areas]`
// Exit 0: valid (warnings may be printed); 1: one line per problem on stderr ("<JSON pointer>: <reason>");
// 2: the input (or the frame registry) could not be read.
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "commands.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/json.hpp"

namespace hcm::apps {
namespace {

struct ValidateOptions {
  std::string file;
  std::string type;
  std::string frames;
  bool strict_areas = false;
  bool quiet = false;
};

int RunValidate(const ValidateOptions& options) {
  using namespace hcm::interface;
  std::string text;
  if (std::string why; !ReadAll(options.file, text, &why)) {
    std::cerr << "hcm validate: cannot read '" << options.file << "': " << why << "\n";
    return 2;
  }
  std::optional<FrameRegistry> frames;
  if (!options.frames.empty()) {
    try {
      frames = FrameRegistry::FromYamlFile(options.frames);
    } catch (const FrameError& e) {
      std::cerr << "hcm validate: " << e.what() << "\n";
      return 2;
    }
  }
  std::optional<MessageType> type;
  if (!options.type.empty()) {
    type = MessageTypeFromString(options.type);  // CLI11 already checked the name
  } else {
    std::string why;
    type = InferMessageType(text, &why);
    if (!type) {
      std::cerr << "/: " << why << "\n";
      return 1;
    }
  }
  ValidationContext context;
  context.frames = frames ? &*frames : nullptr;
  context.strict_area_order = options.strict_areas;
  const ValidationReport report = ValidateJson(text, *type, context);
  std::cerr << report.ToString();
  if (!report.ok()) return 1;
  if (!options.quiet) std::cout << options.file << ": valid " << ToString(*type) << "\n";
  return 0;
}

}  // namespace

void AddValidateCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<ValidateOptions>();
  CLI::App* cmd = app.add_subcommand("validate",
                                     "Check a JSON message of the interface: exit 0 valid, 1 "
                                     "invalid (one line per problem on stderr), 2 unreadable");
  cmd->add_option("file", options->file, "JSON file, or - for standard input")->required();
  std::vector<std::string> names;
  for (int t = 0; t <= static_cast<int>(hcm::interface::MessageType::kArea3D); ++t) {
    names.emplace_back(hcm::interface::ToString(static_cast<hcm::interface::MessageType>(t)));
  }
  cmd->add_option("--type", options->type, "message type (inferred from the fields when omitted)")
      ->check(CLI::IsMember(names));
  cmd->add_option("--frames", options->frames,
                  "FrameId registry YAML (default: FrameId 0 = world, m, [x,y,z,w])");
  cmd->add_flag("--strict-areas", options->strict_areas, "reject areas given end → start instead of warning");
  cmd->add_flag("-q,--quiet", options->quiet, "print nothing when valid");
  cmd->callback([options, &run] { run = [options] { return RunValidate(*options); }; });
}

}  // namespace hcm::apps
