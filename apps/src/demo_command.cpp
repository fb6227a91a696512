// `hcm demo [--cell FILE] [--datasets DIR] [--seed N] [--report DIR] [--realtime] [--max-commands N]`: the main job.
//
// The simulated cell (default: the embedded default cell) with the whole function in the loop, wired as an
// integrator would (SimCell): an upper application sends work commands through the function's port, one
// workpiece type after the other, until the work detection finds no more of that type; the function
// recognises the parts with the bin camera, asks the tray camera for a free place, plans the pick and
// place, sets the monitoring areas, and moves the arm at 1 kHz with the speed override by area category
// while a worker walks in and a parcel is put down on a planned path for a while.
//
// Printed: one line per work result and a summary. Written (--report DIR): results.json, timeline.png (area
// category, override, TCP speed), topview_*.png (the cell from above at key moments).
// Exit code: 0 when every part was placed with no collision and no speed-limit violation, 1 otherwise, 2
// for a bad cell file (every problem `hcm cell check` finds is printed before anything starts).
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "commands.hpp"
#include "hcm/apps/sim_cell.hpp"
#include "hcm/interface/json.hpp"
#include "hcm/report/canvas.hpp"
#include "hcm/report/chart.hpp"

namespace hcm::apps {
namespace {

using Json = nlohmann::json;

struct DemoOptions {
  std::string cell_file;
  std::string datasets;
  std::string report_dir;
  bool realtime = false;
  int max_commands = 0;               // 0: 3 × the parts in the cell
  std::optional<std::uint64_t> seed;  // replaces the cell's seed (scene, plant and sensors) when given
};

std::string Fixed(double v, int digits = 2) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// The cell from above: table, containers, parts, obstacles, people, the TCP's recent path.
void DrawTopView(const hw_sim::World& world, const std::vector<Eigen::Vector2d>& trail,
                 const std::string& title, const std::string& path) {
  constexpr int kW = 640, kH = 640;
  const double x0 = -1.0, y0 = -1.7, scale = 160.0;  // px per m; world x → right, y → up
  report::Canvas c(kW, kH);
  auto px = [&](double x) { return (x - x0) * scale; };
  auto py = [&](double y) { return kH - 40 - (y - y0) * scale; };
  auto box = [&](const geometry::Aabb& b, report::Rgb color, bool filled) {
    if (filled)
      c.FillRect(static_cast<int>(px(b.min.x())), static_cast<int>(py(b.min.y())),
                 static_cast<int>(px(b.max.x())), static_cast<int>(py(b.max.y())), color);
    else
      c.Rect(static_cast<int>(px(b.min.x())), static_cast<int>(py(b.min.y())),
             static_cast<int>(px(b.max.x())), static_cast<int>(py(b.max.y())), color);
  };
  for (const hw_sim::Solid& s : world.scene().solids())
    box(s.WorldAabb(), s.role == "table" ? report::Rgb{225, 225, 225} : report::Rgb{120, 120, 120},
        s.role == "table");
  for (const hw_sim::Solid& s : world.scene().solids())
    if (s.role != "table") box(s.WorldAabb(), {90, 90, 90}, true);
  for (const hw_sim::Part& p : world.scene().parts())
    box(world.scene().PartWorldAabb(p), p.held ? report::colors::kGreen : report::colors::kBlue, true);
  for (const hw_sim::Solid& s : world.intruders().obstacles)
    box(s.WorldAabb(), report::colors::kOrange, true);
  for (const hw_sim::Capsule& cap : world.intruders().capsules) {
    const Eigen::Vector3d m = 0.5 * (cap.a + cap.b);
    c.Circle(px(m.x()), py(m.y()), cap.radius * scale, report::colors::kRed, true);
  }
  for (size_t i = 1; i < trail.size(); ++i)
    c.Line(px(trail[i - 1].x()), py(trail[i - 1].y()), px(trail[i].x()), py(trail[i].y()),
           report::colors::kGreen);
  const Eigen::Vector3d base = world.X_world_base().translation();
  c.Circle(px(base.x()), py(base.y()), 8, {0, 0, 0}, true);
  c.Text(10, 10, title, {0, 0, 0}, 2);
  c.Text(10, kH - 24,
         "top view, " + std::to_string(static_cast<int>(scale)) +
             " px per m, blue parts, orange obstacles, red people",
         {0, 0, 0});
  c.WritePng(path);
}

int RunDemo(const DemoOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  UseDatasetsDir(options.datasets);
  if (!CheckCellBeforeStart(options.cell_file, "hcm demo", std::cerr)) return 2;
  hw_sim::CellConfig cell_config;
  try {
    cell_config =
        options.cell_file.empty() ? hw_sim::LoadDefaultCell() : hw_sim::LoadCellYamlFile(options.cell_file);
  } catch (const std::exception& e) {
    std::cerr << "hcm demo: " << e.what() << "\n";
    return 2;
  }
  if (options.seed) cell_config.seed = *options.seed;
  SimCellOptions sim_options;
  sim_options.realtime = options.realtime;
  std::unique_ptr<SimCell> cell_ptr;
  try {
    cell_ptr = std::make_unique<SimCell>(cell_config, sim_options);
  } catch (const std::exception& e) {
    std::cerr << "hcm demo: " << e.what() << "\n";
    return 2;
  }
  SimCell& cell = *cell_ptr;
  hw_sim::World& world = cell.world();
  const int parts_total = static_cast<int>(world.scene().parts().size());
  std::cout
      << "hcm demo: cell '" << cell_config.name << "' (seed " << cell_config.seed << "), " << parts_total
      << " parts in the bin; the function clears it command by command\n"
      << "  (work detection on the bin camera, discharge detection on the tray camera, pick-and-place "
         "planning,\n"
      << "   monitoring areas from the planned swept volume, 1 kHz computed torque with the speed override;\n"
      << "   a worker walks in, a parcel is put down on a planned path for a while)\n\n";

  // Observation on the worker thread, every 10 ticks: the timeline and the pictures (the referee of
  // ClearBin checks collisions and speed limits on the same samples).
  std::vector<double> tl_t, tl_category, tl_k, tl_speed;
  std::vector<Eigen::Vector2d> trail;
  std::map<std::string, bool> pictured;
  const std::string report_dir = options.report_dir;
  if (!report_dir.empty()) std::filesystem::create_directories(report_dir);
  auto picture = [&](const std::string& key, const std::string& title) {
    if (report_dir.empty() || pictured[key]) return;
    pictured[key] = true;
    DrawTopView(world, trail, title + " (t = " + Fixed(world.now(), 1) + " s)",
                report_dir + "/topview_" + key + ".png");
  };
  auto on_tick = [&](const manipulation::TickSample& s) {
    tl_t.push_back(s.t);
    tl_category.push_back(static_cast<int>(s.category));
    tl_k.push_back(s.k);
    tl_speed.push_back(s.tcp_speed);
    if (s.category == hi::AreaCategory::kDanger && !world.intruders().capsules.empty())
      picture("danger", "a person in the danger area: standstill");
    if (!world.intruders().obstacles.empty()) picture("obstacle", "a parcel on the path: stop, replan");
    const Eigen::Vector3d tcp = world.gripper().X_W_tcp().translation();
    trail.emplace_back(tcp.x(), tcp.y());
    if (trail.size() > 600) trail.erase(trail.begin(), trail.begin() + 100);
  };
  auto on_collision = [](const CollisionEvent& e) {
    std::cout << "  collision with the true cell, command " << e.command << ", t = " << Fixed(e.t_begin_s, 2)
              << ".." << Fixed(e.t_end_s, 2) << " s (" << e.samples << " samples): " << e.worst << "\n";
  };
  picture("start", "start");

  std::cout << std::left << std::setw(6) << "cmd" << std::setw(6) << "type" << std::setw(9) << "result"
            << std::setw(10) << "cycle s"
            << "safe/caution/warning/danger s   replans  errors\n";
  Json results = Json::array();
  auto on_result = [&](const hi::WorkResult& r, const manipulation::CommandRecord& rec,
                       hi::WorkpieceTypeId type) {
    std::string errors;
    for (const hi::ErrorInfo& e : r.errors)
      errors += "[" + std::to_string(e.subsystem_id) + "] " + e.message + " ";
    std::cout << std::setw(6) << r.command_id << std::setw(6) << type << std::setw(9)
              << (r.success ? "success" : "failed") << std::setw(10) << Fixed(r.cycle_time) << std::setw(33)
              << (Fixed(rec.time_per_category[0]) + "/" + Fixed(rec.time_per_category[1]) + "/" +
                  Fixed(rec.time_per_category[2]) + "/" + Fixed(rec.time_per_category[3]))
              << std::setw(9) << rec.replans << errors << "\n";
    Json jr = Json::parse(hi::ToJson(r));
    jr["workpiece_type_id"] = type;
    jr["time_per_category_s"] = rec.time_per_category;
    jr["replans"] = rec.replans;
    jr["recognise_wall_s"] = rec.recognise_s;
    jr["discharge_wall_s"] = rec.discharge_s;
    jr["planning_wall_s"] = rec.planning_s;
    jr["motion_s"] = rec.motion_s;
    jr["steps_s"] = Json::array();
    for (const auto& [name, seconds] : rec.steps_s) jr["steps_s"].push_back({name, seconds});
    jr["destination"] = rec.destination;
    results.push_back(jr);
  };
  ClearBinOptions clear_options;
  clear_options.max_commands = options.max_commands;
  const ClearBinOutcome outcome = ClearBin(cell, clear_options, on_result, on_tick, on_collision);
  if (outcome.fatal) std::cout << "the function is in the fatal state; stopped\n";

  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double sim_s = world.now();
  const double p50 = outcome.cycle_time_s_p50;
  Json collision_events = Json::array();
  for (const CollisionEvent& e : outcome.collision_events)
    collision_events.push_back({{"commandId", e.command},
                                {"t_begin_s", e.t_begin_s},
                                {"t_end_s", e.t_end_s},
                                {"samples", e.samples},
                                {"depth_mm", e.depth_mm},
                                {"worst", e.worst}});
  Json summary = {
      {"cell", cell_config.name},
      {"seed", cell_config.seed},
      {"commands", outcome.commands},
      {"succeeded", outcome.succeeded},
      {"parts_total", outcome.parts_total},
      {"parts_placed", outcome.parts_placed},
      {"cycle_time_s_p50", p50},
      {"picks_per_hour_p50", p50 > 0 ? 3600.0 / p50 : 0.0},
      {"collisions", outcome.collision_samples},
      {"collision_events", collision_events},
      {"speed_limit_violations", outcome.speed_limit_violations()},
      {"control_faults", outcome.control_faults},
      {"warning_overspeed_s", outcome.warning_overspeed_s},
      {"danger_motion_samples", outcome.danger_motion_samples},
      {"sim_time_s", sim_s},
      {"wall_time_s", wall_s},
      {"real_time_factor", wall_s > 0 ? sim_s / wall_s : 0.0},
      {"results", results},
  };
  picture("end", "end");
  std::cout << "\nsummary: " << outcome.parts_placed << "/" << outcome.parts_total << " parts placed, "
            << outcome.succeeded << "/" << outcome.commands << " commands succeeded, cycle time p50 "
            << Fixed(p50) << " s, " << outcome.collision_samples << " collision samples, "
            << outcome.speed_limit_violations() << " speed-limit violations, " << outcome.control_faults
            << " control faults, " << Fixed(sim_s, 1) << " s simulated in " << Fixed(wall_s, 1) << " s wall ("
            << Fixed(wall_s > 0 ? sim_s / wall_s : 0.0, 1) << "x real time)\n";

  if (!report_dir.empty()) {
    std::ofstream(report_dir + "/results.json") << summary.dump(2) << "\n";
    report::Panel category{"effective area category",
                           0,
                           3,
                           {},
                           {{0, "safe"}, {1, "caution"}, {2, "warning"}, {3, "danger"}},
                           {}};
    category.series.push_back({"category", tl_t, tl_category, report::colors::kOrange, true});
    report::Panel k{"speed override k", 0, 1, {}, {}, {}};
    k.series.push_back({"k", tl_t, tl_k, report::colors::kBlue, false});
    report::Panel speed{"TCP speed (m/s)", 0, 1.6, {}, {}, {{0.25, report::colors::kRed}}};
    speed.series.push_back({"tcp speed", tl_t, tl_speed, report::colors::kGreen, false});
    if (tl_t.size() > 1)
      report::DrawTimeline({category, k, speed}, tl_t.front(), tl_t.back(),
                           {1200, 170, "hcm demo: speed override by area category", "simulated time (s)"})
          .WritePng(report_dir + "/timeline.png");
    std::cout << "report: " << report_dir << "/results.json, timeline.png, topview_*.png\n";
  }
  std::cout << "hcm demo: done\n";
  return outcome.accepted() ? 0 : 1;
}

}  // namespace

void AddDemoCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Run the main job: the simulated cell cleared by the function");
  cmd->add_option("--cell", options->cell_file, "cell description YAML (default: the embedded default cell)");
  cmd->add_option("--report", options->report_dir, "write results.json, timeline.png and topview_*.png here");
  cmd->add_option("--seed", options->seed,
                  "the cell's seed (scene, plant, sensors; default: the one in the cell file)");
  cmd->add_flag("--realtime", options->realtime, "pace the simulation to the wall clock");
  AddDatasetsOption(cmd, &options->datasets);
  cmd->add_option("--max-commands", options->max_commands,
                  "stop after this many work commands (default: 3 x parts)")
      ->check(CLI::Range(1, 100000));
  cmd->callback([options, &run] { run = [options] { return RunDemo(*options); }; });
}

}  // namespace hcm::apps
