// `hcm demo [--cell FILE] [--report DIR] [--moves N]`: the main job.
//
// What runs today (the end-to-end pick-and-place of the manipulation issue is not wired yet): the simulated
// default cell (UR5e on its true, slightly heavier dynamics; a bin, a tray, a post; a worker who walks up,
// reaches in and leaves), and the function's motion stack on it — IK for the targets, the motion planner
// (a straight line with a jerk-limited profile when it is clear, else an RRTConnect seed refined by the
// Ipopt B-spline optimiser) against the static cell, monitoring areas sized from each planned swept
// volume and sent to the simulated surrounding sensor, and the 1 kHz computed-torque loop slowing and
// stopping on the path by area category. The arm moves between the bin and the tray without grasping;
// perception and the command intake are not in this loop yet. The demo says so when it starts.
#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "hcm/control/arm_controller.hpp"
#include "hcm/hw_sim/cell_config.hpp"
#include "hcm/hw_sim/world.hpp"
#include "hcm/manipulation/monitoring_areas.hpp"
#include "hcm/manipulation/motion_execution.hpp"
#include "hcm/planning/motion_planner.hpp"
#include "hcm/planning/sphere_checker.hpp"
#include "hcm/report/chart.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/ik.hpp"
#include "hcm/robot/kinematics.hpp"

namespace hcm::apps {
namespace {

namespace hi = hcm::interface;
using Json = nlohmann::json;

struct DemoOptions {
  std::string cell_file;
  std::string report_dir;
  int moves = 8;
};

// The robot's mounting footprint: the world-frame box of every sphere fixed to the base, grown by 1 cm.
geometry::Aabb MountFootprint(const hw_sim::World& world) {
  const robot::RobotModel& model = world.nominal_model();
  robot::RobotData data(model);
  robot::ForwardKinematics(model, data, Eigen::VectorXd::Zero(model.dof()));
  robot::UpdateLinkPoses(model, data);
  geometry::Aabb box;
  for (size_t i = 0; i < model.links().size(); ++i) {
    if (model.links()[i].body != -1) continue;
    for (const robot::Sphere& s : model.links()[i].spheres) {
      const Eigen::Vector3d c = world.X_world_base() * (data.X_base_link[i] * s.centre_in_link);
      box.Extend(c - Eigen::Vector3d::Constant(s.radius + 0.01));
      box.Extend(c + Eigen::Vector3d::Constant(s.radius + 0.01));
    }
  }
  return box;
}

// The static cell as the function knows it (known solids and the parts' boxes), in the robot base frame.
// The table the robot stands on gets a hole the size of the robot's mounting footprint (the base sits in
// it), so that the base's own spheres do not count as touching the table.
planning::CollisionWorld StaticWorld(const hw_sim::World& world) {
  const Eigen::Isometry3d X_base_W = world.X_world_base().inverse();
  const geometry::Aabb mount = MountFootprint(world);
  planning::CollisionWorld out;
  for (const hw_sim::Solid& s : world.scene().solids()) {
    const geometry::Aabb box = s.WorldAabb();
    const bool under_base = s.shape == hw_sim::SolidShape::kBox && s.X_WS.linear().isIdentity(1e-9) && !mount.IsEmpty() &&
                            (box.min.array() < mount.max.array()).all() && (box.max.array() > mount.min.array()).all();
    if (under_base) {
      // Up to four boxes around the footprint: -x, +x (full y), then -y, +y between them.
      const double x0 = std::max(box.min.x(), mount.min.x()), x1 = std::min(box.max.x(), mount.max.x());
      const std::array<std::pair<Eigen::Vector3d, Eigen::Vector3d>, 4> pieces = {{
          {box.min, {x0, box.max.y(), box.max.z()}},
          {{x1, box.min.y(), box.min.z()}, box.max},
          {{x0, box.min.y(), box.min.z()}, {x1, std::max(box.min.y(), mount.min.y()), box.max.z()}},
          {{x0, std::min(box.max.y(), mount.max.y()), box.min.z()}, {x1, box.max.y(), box.max.z()}},
      }};
      int k = 0;
      for (const auto& [lo, hi] : pieces) {
        if (((hi - lo).array() > 1e-6).all()) {
          Eigen::Isometry3d X(Eigen::Translation3d(0.5 * (lo + hi)));
          out.Add(planning::Primitive::Box(s.name + "/" + std::to_string(k++), X_base_W * X, hi - lo));
        }
      }
    } else if (s.shape == hw_sim::SolidShape::kBox) {
      out.Add(planning::Primitive::Box(s.name, X_base_W * s.X_WS, s.size));
    } else {
      out.Add(planning::Primitive::Cylinder(s.name, X_base_W * s.X_WS, s.radius, s.length));
    }
  }
  for (const hw_sim::Part& p : world.scene().parts()) {
    const geometry::Aabb box = world.scene().PartWorldAabb(p);
    Eigen::Isometry3d X(Eigen::Translation3d(0.5 * (box.min + box.max)));
    out.Add(planning::Primitive::Box("part" + std::to_string(p.id), X_base_W * X, box.max - box.min));
  }
  return out;
}

// The axis-aligned hull, in the world frame, of every robot sphere along a trajectory.
manipulation::SweptBox Swept(const robot::RobotModel& model, robot::RobotData& data, const planning::Trajectory& traj,
                             const Eigen::Isometry3d& X_W_base) {
  manipulation::SweptBox box;
  Eigen::VectorXd q(model.dof());
  for (double t = 0.0;; t += 0.02) {
    traj.Evaluate(std::min(t, traj.duration()), &q, nullptr, nullptr, nullptr);
    robot::ForwardKinematics(model, data, q);
    robot::UpdateLinkPoses(model, data);
    for (size_t i = 0; i < model.links().size(); ++i) {
      for (const robot::Sphere& s : model.links()[i].spheres) {
        box.Add(X_W_base * (data.X_base_link[i] * s.centre_in_link), s.radius);
      }
    }
    if (t >= traj.duration()) break;
  }
  return box;
}

std::string Fixed(double v, int digits = 2) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

int RunDemo(const DemoOptions& options) {
  const auto wall_start = std::chrono::steady_clock::now();
  std::cout << "hcm demo: the simulated default cell and the function's motion stack.\n"
               "  runs:    UR5e plant (true dynamics differ from the controller's model), a worker walking in,\n"
               "           IK, the motion planner (straight line when clear, else RRTConnect + Ipopt B-spline),\n"
               "           monitoring areas from each planned swept volume,\n"
               "           1 kHz computed torque with the speed override per area category (stop on the path).\n"
               "  not yet: grasping, perception and the command intake are not in this loop (the arm moves\n"
               "           between the bin and the tray without picking).\n\n";

  hw_sim::CellConfig cell;
  try {
    cell = options.cell_file.empty() ? hw_sim::LoadDefaultCell() : hw_sim::LoadCellYamlFile(options.cell_file);
  } catch (const std::exception& e) {
    std::cerr << "hcm demo: " << e.what() << "\n";
    return 2;
  }
  hw_sim::World world(cell);
  const robot::RobotModel& model = world.nominal_model();
  const int dof = model.dof();
  robot::RobotData data(model);
  const Eigen::Isometry3d X_W_base = world.X_world_base();

  // Motion planning on the function's model of the cell.
  const auto disabled = robot::DisabledCollisionPairs(model, {});
  const planning::KinematicLimits limits =
      planning::LimitsFromModel(model, Eigen::VectorXd::Constant(dof, 3.0), Eigen::VectorXd::Constant(dof, 30.0));
  planning::MotionPlanner planner(model, disabled, limits);
  planner.SetWorld(StaticWorld(world));

  // Targets: above the bin and above the tray, tool pointing as in the initial pose.
  Eigen::VectorXd q0 = world.arm().q();
  robot::ForwardKinematics(model, data, q0);
  const Eigen::Matrix3d R_tool = data.X_base_tcp.linear();
  auto above = [&](const std::string& container, double height) {
    const hw_sim::Container* c = world.scene().FindContainer(container);
    Eigen::Vector3d p = c ? Eigen::Vector3d(c->X_WC.translation()) : Eigen::Vector3d(0.4, 0.0, 0.0);
    p.z() += (c ? c->outer_size.z() : 0.0) + height;
    Eigen::Isometry3d X_base_tcp = Eigen::Isometry3d::Identity();
    X_base_tcp.linear() = R_tool;
    X_base_tcp.translation() = X_W_base.inverse() * p;
    return X_base_tcp;
  };
  robot::UrAnalyticIk ik(model);
  std::vector<Eigen::VectorXd> targets;
  for (const auto& [name, height] : {std::pair<std::string, double>{"bin", 0.20}, {"tray", 0.20}}) {
    const robot::IkResult r = ik.Solve(above(name, height));
    std::vector<Eigen::VectorXd> free;  // IK branches clear of the cell
    for (const Eigen::VectorXd& q : r.solutions) {
      if (planner.checker().IsValid(q)) free.push_back(q);
    }
    const auto q = free.empty() ? std::nullopt : robot::ChooseSolution(model, free, q0);
    if (!q) {
      std::cerr << "hcm demo: no collision-free IK solution above the " << name << " ("
                << r.solutions.size() << " branches within limits)" << (r.ok() ? "" : ": " + r.message) << "\n";
      return 1;
    }
    targets.push_back(*q);
  }

  control::ControllerConfig controller_config;
  control::ArmController controller(model, controller_config);
  manipulation::SurroundingLatch latch;
  hi::Subscription subscription =
      world.surrounding().Subscribe([&](const hi::SurroundingRecognitionResult& r, double t) { latch.OnResult(r, t); });
  const planning::SphereChecker truth_checker = [&] {
    planning::SphereChecker c(model, disabled);
    c.SetWorld(StaticWorld(world));
    return c;
  }();

  // Timeline, sampled every 10 ms.
  std::vector<double> tl_t, tl_category, tl_k, tl_speed;
  long collisions = 0;
  hi::JointState state;
  state.position.resize(dof);
  state.velocity.resize(dof);
  state.effort.resize(dof);
  Json moves = Json::array();
  std::array<double, 4> time_per_category{};
  double overspeed_s = 0.0, planning_s_total = 0.0;
  int succeeded = 0;
  Eigen::VectorXd q_start = q0;
  const manipulation::SeparationParameters separation;

  std::cout << std::left << std::setw(6) << "move" << std::setw(8) << "to" << std::setw(10) << "result"
            << std::setw(10) << "plan ms" << std::setw(12) << "planned s" << std::setw(12) << "executed s"
            << "safe / caution / warning / danger (s)   planner\n";
  for (int m = 0; m < options.moves; ++m) {
    const Eigen::VectorXd& goal = targets[m % 2];
    const std::string to = m % 2 == 0 ? "bin" : "tray";
    const planning::PlanOutcome plan = planner.Plan(q_start, goal, planning::PlanMethod::kHcm, 1.0);
    planning_s_total += plan.total_seconds;
    Json move = {{"move", m + 1}, {"to", to}, {"plan_status", planning::ToString(plan.status)},
                 {"plan_method", plan.method}, {"planning_ms", plan.total_seconds * 1e3}};
    if (!plan.ok()) {
      std::cout << std::setw(6) << m + 1 << std::setw(8) << to << "plan failed: " << plan.message << "\n";
      moves.push_back(move);
      continue;
    }
    // Areas from the swept volume, with stopping behaviour from the controller's own prediction limits.
    manipulation::StoppingBehaviour stopping;
    stopping.stop_time_full = control::TransitionTime(1.0, 0.0, controller_config.follower.shaper);
    stopping.stop_time_warning = control::TransitionTime(0.25, 0.0, controller_config.follower.shaper);
    stopping.transition_full_to_caution = control::TransitionTime(1.0, 0.5, controller_config.follower.shaper);
    stopping.transition_caution_to_warning = control::TransitionTime(0.5, 0.25, controller_config.follower.shaper);
    const auto areas = manipulation::MonitoringAreas(Swept(model, data, *plan.trajectory, X_W_base), separation,
                                                     stopping, world.frames(), 0);
    world.surrounding().SetMonitoringAreas(areas, {});

    const control::JointTrajectory motion = manipulation::SampleForControl(*plan.trajectory, world.dt());
    manipulation::ExecutionOptions exec;
    exec.timeout_s = 60.0;
    long tick = 0;
    const auto outcome = manipulation::ExecuteTrajectory(
        world.arm(), controller, &latch, world.clock(), motion, state, data, exec,
        [&](const manipulation::TickSample& s) {
          if (tick++ % 10 == 0) {
            tl_t.push_back(s.t);
            tl_category.push_back(static_cast<int>(s.category));
            tl_k.push_back(s.k);
            tl_speed.push_back(s.tcp_speed);
            if (!truth_checker.IsValid(*s.q)) ++collisions;
          }
        });
    for (int c = 0; c < 4; ++c) time_per_category[c] += outcome.time_per_category[c];
    overspeed_s += outcome.warning_overspeed_s;
    succeeded += outcome.ok();
    q_start = world.arm().q();
    // Re-plan from where the arm actually is (within the follower's start tolerance of the reference).
    q_start = controller.reference().q;
    std::cout << std::setw(6) << m + 1 << std::setw(8) << to << std::setw(10) << manipulation::ToString(outcome.status)
              << std::setw(10) << Fixed(plan.total_seconds * 1e3, 1) << std::setw(12) << Fixed(plan.trajectory->duration())
              << std::setw(12) << Fixed(outcome.duration_s) << Fixed(outcome.time_per_category[0]) << " / "
              << Fixed(outcome.time_per_category[1]) << " / " << Fixed(outcome.time_per_category[2]) << " / "
              << Fixed(outcome.time_per_category[3]) << "   " << plan.method
              << (outcome.ok() ? "" : "  " + outcome.message) << "\n";
    move["status"] = manipulation::ToString(outcome.status);
    move["planned_duration_s"] = plan.trajectory->duration();
    move["executed_s"] = outcome.duration_s;
    move["max_tcp_speed"] = outcome.max_tcp_speed;
    move["time_per_category_s"] = outcome.time_per_category;
    moves.push_back(move);
    if (outcome.status == manipulation::ExecutionStatus::kHardwareStop) break;
  }

  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  const double sim_s = world.now();
  Json results = {
      {"mode", "motion stack in the simulated cell; no grasping, perception or command intake yet"},
      {"moves", options.moves},
      {"succeeded", succeeded},
      {"collisions", collisions},
      {"speed_limit_violations_s", overspeed_s},
      {"time_per_category_s",
       {{"safe", time_per_category[0]}, {"caution", time_per_category[1]}, {"warning", time_per_category[2]},
        {"danger", time_per_category[3]}}},
      {"planning_ms_mean", options.moves ? planning_s_total * 1e3 / options.moves : 0.0},
      {"sim_time_s", sim_s},
      {"wall_time_s", wall_s},
      {"real_time_factor", wall_s > 0 ? sim_s / wall_s : 0.0},
      {"plant_torque_clips", world.arm().counters().torque_clip_count},
      {"per_move", moves},
  };
  std::cout << "\nsummary: " << succeeded << "/" << options.moves << " moves completed, " << collisions
            << " samples in collision, " << Fixed(overspeed_s, 3) << " s above the warning speed cap, "
            << Fixed(sim_s) << " s simulated in " << Fixed(wall_s) << " s wall (" << Fixed(sim_s / wall_s, 1)
            << "x real time)\n";
  std::cout << "time per area category (s): safe " << Fixed(time_per_category[0]) << ", caution "
            << Fixed(time_per_category[1]) << ", warning " << Fixed(time_per_category[2]) << ", danger "
            << Fixed(time_per_category[3]) << "\n";

  if (!options.report_dir.empty()) {
    std::filesystem::create_directories(options.report_dir);
    std::ofstream(options.report_dir + "/results.json") << results.dump(2) << "\n";
    report::Panel category{"effective area category", 0, 3, {}, {{0, "safe"}, {1, "caution"}, {2, "warning"}, {3, "danger"}}, {}};
    category.series.push_back({"category", tl_t, tl_category, report::colors::kOrange, true});
    report::Panel k{"speed override k", 0, 1, {}, {}, {}};
    k.series.push_back({"k", tl_t, tl_k, report::colors::kBlue, false});
    report::Panel speed{"TCP speed (m/s)", 0, 1.6, {}, {}, {{0.25, report::colors::kRed}}};
    speed.series.push_back({"tcp speed", tl_t, tl_speed, report::colors::kGreen, false});
    if (tl_t.size() > 1) {
      report::DrawTimeline({category, k, speed}, tl_t.front(), tl_t.back(),
                           {1200, 170, "hcm demo: speed override by area category", "simulated time (s)"})
          .WritePng(options.report_dir + "/timeline.png");
    }
    std::cout << "report: " << options.report_dir << "/results.json, " << options.report_dir << "/timeline.png\n";
  }
  std::cout << "hcm demo: done\n";
  return succeeded == options.moves && collisions == 0 ? 0 : 1;
}

}  // namespace

void AddDemoCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<DemoOptions>();
  CLI::App* cmd = app.add_subcommand("demo", "Run the main job on the embedded default cell (or --cell FILE)");
  cmd->add_option("--cell", options->cell_file, "cell description YAML (default: the embedded default cell)");
  cmd->add_option("--report", options->report_dir, "write results.json and timeline.png into this folder");
  cmd->add_option("--moves", options->moves, "number of moves between the bin and the tray")->check(CLI::Range(1, 1000));
  cmd->callback([options, &run] { run = [options] { return RunDemo(*options); }; });
}

}  // namespace hcm::apps
