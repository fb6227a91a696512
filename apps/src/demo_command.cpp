// `hcm demo`: the main job. Until the end-to-end simulated cell lands (manipulation issue), it runs the most
// complete real path that exists and says plainly what it does and what is not there yet.
#include <Eigen/Geometry>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "commands.hpp"
#include "embedded_data.hpp"
#include "hcm/interface/frames.hpp"
#include "hcm/interface/json.hpp"
#include "hcm/interface/subsystem_ids.hpp"

namespace hcm::apps {
namespace {

using namespace hcm::interface;

void PrintVector(const char* label, const Eigen::Vector3d& v) {
  std::cout << "    " << label << " [" << v.x() << ", " << v.y() << ", " << v.z() << "] m\n";
}

int RunDemo() {
  std::cout << std::fixed << std::setprecision(4);
  std::cout << "hcm demo — what runs today: the interface layer (spec types, FrameId registry, validation,\n"
               "JSON codec). The simulated cell, planning, control and perception are not wired into the\n"
               "demo yet; this demo does not move a robot.\n\n";

  const FrameRegistry frames = FrameRegistry::FromYamlString(embedded::kDefaultFramesYaml);
  ValidationContext context;
  context.frames = &frames;

  std::cout << "1. Decode and validate the embedded work command (datasets/interface/work_command.json)\n";
  const auto decoded = DecodeAndValidate<WorkCommand>(embedded::kDefaultWorkCommandJson, context);
  if (!decoded.ok()) {
    std::cerr << decoded.report.ToString();
    return 1;
  }
  const WorkCommand& command = *decoded.value;
  std::cout << "   command " << command.command_id << ", workpiece type " << command.workpiece_type_id << "\n";
  PrintVector("work area from", frames.ToVector(command.work_area.start));
  PrintVector("work area to  ", frames.ToVector(command.work_area.end));
  const Eigen::Isometry3d X_W_discharge = frames.ToIsometry(*command.discharge_pose);
  PrintVector("discharge at  ", X_W_discharge.translation());

  std::cout << "\n2. The same discharge pose re-expressed in FrameId 1 (millimetres, Euler ZYX degrees)\n";
  const WorldPose in_mm = frames.FromIsometry<FrameKind::kWorld>(
      frames.WorldFromFrame(1).inverse() * X_W_discharge, 1);
  std::cout << "   " << ToJson(in_mm) << "\n";

  std::cout << "\n3. A detection in the bin camera's frame (FrameId 10) brought into the world\n";
  SensorPose detected;
  detected.frame_id = 10;
  detected.position = {0.02, -0.05, 1.05};
  detected.orientation = {1, 0, 0, 0};
  const Eigen::Isometry3d X_W_part = frames.WorldFromFrame(10) * frames.ToIsometry(detected);
  PrintVector("part in world ", X_W_part.translation());

  std::cout << "\n4. Malformed messages are rejected with the field and the reason\n";
  const char* bad_command =
      R"({"commandId": -3, "workpieceTypeId": 2, "workArea": {"start": {"position": [0.3, 0.2, 0.0]},)"
      R"( "end": {"position": [0.7, 0.2]}}, "dischargPose": {}})";
  std::cout << "   " << bad_command << "\n";
  std::istringstream lines(ValidateJson(bad_command, MessageType::kWorkCommand, context).ToString());
  for (std::string line; std::getline(lines, line);) std::cout << "     -> " << line << "\n";

  const char* silent = R"({"intrusions": []})";
  std::cout << "   " << silent << "\n";
  std::istringstream more(ValidateJson(silent, MessageType::kSurroundingRecognitionResult, context).ToString());
  for (std::string line; std::getline(more, line);) std::cout << "     -> " << line << "\n";

  std::cout << "\n5. The work result the function will send for a failed pick (subsystem "
            << subsystem::kWorkDetection << " = " << *SubsystemName(subsystem::kWorkDetection) << ")\n";
  WorkResult result{command.command_id, false, 0.412, {{subsystem::kWorkDetection, "no graspable workpiece"}}};
  std::cout << "   " << ToJson(result) << "\n";
  std::cout << "\nhcm demo: done (interface layer only).\n";
  return 0;
}

}  // namespace

void AddDemoCommand(CLI::App& app, CommandRunner& run) {
  CLI::App* cmd = app.add_subcommand("demo", "Run the main job on the embedded default cell");
  cmd->callback([&run] { run = [] { return RunDemo(); }; });
}

}  // namespace hcm::apps
