// Cell YAML: the default cell (file and embedded copy), and each malformed cell rejected with its message.
#include "hcm/hw_sim/cell_config.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "hcm/hw_sim/world.hpp"

namespace hcm::hw_sim {
namespace {

TEST(CellConfig, DefaultCellMatchesTheIssue) {
  const CellConfig cell = LoadDefaultCell();
  EXPECT_EQ(cell.name, "default");
  EXPECT_EQ(cell.robot.urdf, "robots/ur5e_vacuum.urdf");
  EXPECT_EQ(cell.robot.end_effector, hcm::interface::GripperKind::kVacuum);
  ASSERT_EQ(cell.bins.size(), 1u);
  ASSERT_EQ(cell.trays.size(), 1u);
  EXPECT_EQ(cell.workpiece_types.size(), 2u);
  int parts = 0;
  for (const FillSpec& f : cell.fills) parts += f.count;
  EXPECT_EQ(parts, 12);
  ASSERT_EQ(cell.people.size(), 1u);
  EXPECT_GT(cell.people[0].waypoints.size(), 2u);
  ASSERT_EQ(cell.cameras.size(), 2u);
  EXPECT_EQ(cell.cameras[0].width, 640);
  EXPECT_EQ(cell.cameras[0].frame_id, 10u);
  EXPECT_EQ(cell.initial_areas.settings.size(), 3u);
  EXPECT_EQ(cell.surrounding.rate_hz, 30.0);
  EXPECT_EQ(cell.ws.rate_hz, 30.0);
  EXPECT_EQ(cell.noise_profile, "N1");
  EXPECT_FALSE(cell.settle_with_physics);  // the default cell drops its parts flat
  // The embedded copy is the file in datasets/cells.
  std::ifstream in(HCM_SOURCE_DIR "/datasets/cells/default.yaml");
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(), std::string(DefaultCellYaml()));
  EXPECT_NO_THROW(LoadCellYamlFile(HCM_SOURCE_DIR "/datasets/cells/default.yaml"));
}

struct Bad {
  const char* yaml;
  const char* message;
};

class MalformedCell : public ::testing::TestWithParam<Bad> {};

TEST_P(MalformedCell, IsRejectedWithItsMessage) {
  try {
    LoadCellYamlString(GetParam().yaml);
    FAIL() << "accepted: " << GetParam().yaml;
  } catch (const CellConfigError& e) {
    // "(yaml):LINE: <message>"
    const std::string what = e.what();
    const std::string expected = GetParam().message;
    EXPECT_EQ(what.rfind("(yaml):", 0), 0u) << what;
    ASSERT_GE(what.size(), expected.size()) << what;
    EXPECT_EQ(what.substr(what.size() - expected.size()), expected) << what;
  }
}

#define ROBOT "cell:\n  robot: {urdf: robots/ur5e_vacuum.urdf}\n"

INSTANTIATE_TEST_SUITE_P(
    Messages, MalformedCell,
    ::testing::Values(
        Bad{"cell:\n  robot: {urdf: r.urdf, package_path: robots}\n",
            "cell.robot.package_path: expected a list of directories"},
        Bad{"cell:\n  robot: {urdf: r.urdf, package_path: [\"\"]}\n",
            "cell.robot.package_path[0]: expected a non-empty string"},
        Bad{"cell:\n  robot: {urdf: r.urdf, mesh_cover_excess: 0}\n",
            "cell.robot.mesh_cover_excess: expected a number > 0"},
        Bad{"cell:\n  robot: {urdf: r.urdf, mesh_cover_excess_links: {tool: -1}}\n",
            "cell.robot.mesh_cover_excess_links.tool: expected a number > 0"},
        Bad{"cell:\n  robot: {urdf: r.urdf, mesh_cover_excess_links: [0.1]}\n",
            "cell.robot.mesh_cover_excess_links: expected a map of link name: metres"},
        Bad{"cell:\n  robot: {urdf: r.urdf, tool_offset: {xyz: [0, 0, 0.1]}}\n",
            "cell.robot.tool_offset.xyz: unknown key"},
        Bad{ROBOT "  bins:\n    - {name: bin, pose: {position: [0, 0, 0]}, size: [0.4, -0.3, 0.1]}\n",
            "cell.bins[0].size: expected 3 positive numbers"},
        Bad{ROBOT "  bins:\n    - {name: bin, pose: {position: [0, 0, 0]}, size: [0.4, 0.3]}\n",
            "cell.bins[0].size: expected 3 positive numbers"},
        Bad{ROBOT "  bins:\n    - {name: bin, pose: {position: [0, 0, 0]}, sise: [0.4, 0.3, 0.1]}\n",
            "cell.bins[0].sise: unknown key"},
        Bad{ROBOT
            "  bins:\n    - {name: bin, pose: {position: [0, 0, 0]}, size: [0.4, 0.3, 0.1], wall: 0.3}\n",
            "cell.bins[0].wall: expected less than half the outer width and depth"},
        Bad{ROBOT
            "  trays:\n    - {name: t, pose: {position: [0, 0, 0]}, size: [0.4, 0.3, 0.1], pockets: [4]}\n",
            "cell.trays[0].pockets: expected [columns, rows], two integers >= 1"},
        Bad{ROBOT "  trays:\n    - {name: t, pose: {position: [0, 0, 0]}, size: [0.4, 0.3, 0.1], pockets: "
                  "[0, 2]}\n",
            "cell.trays[0].pockets[0]: expected an integer >= 1"},
        Bad{ROBOT
            "  trays:\n    - {name: t, pose: {position: [0, 0, 0]}, size: [0.4, 0.3, 0.1], pockets: [3, 2],"
            " divider: 0.2}\n",
            "cell.trays[0].divider: the dividers leave no room for the pockets"},
        Bad{ROBOT "  bins:\n    - {name: a, pose: {position: [0, 0, 0]}, size: [1, 1, 1]}\n  trays:\n"
                  "    - {name: a, pose: {position: [0, 0, 0]}, size: [1, 1, 1]}\n",
            "cell.trays[0].name: duplicate container name 'a'"},
        Bad{"cell:\n  name: x\n", "cell.robot: missing"},
        Bad{"other: 1\n", "cell: missing (the file must have a top-level 'cell' mapping)"},
        Bad{"cell:\n  robot: {urdf: r.urdf, end_effector: magnet}\n",
            "cell.robot.end_effector: expected vacuum or parallel_jaw, got 'magnet'"},
        Bad{"cell:\n  robot: {urdf: r.urdf, plant: {mass_scale: 0}}\n",
            "cell.robot.plant.mass_scale: expected a number > 0"},
        Bad{"cell:\n  robot: {urdf: r.urdf, base: {position: [0, 0, zero]}}\n",
            "cell.robot.base.position: expected 3 numbers"},
        Bad{ROBOT "  noise_profile: N7\n", "cell.noise_profile: expected N0, N1 or N2, got 'N7'"},
        Bad{ROBOT "  seed: -3\n", "cell.seed: expected an integer >= 0"},
        Bad{ROBOT "  people:\n    - name: p\n      waypoints:\n        - {t: 1, position: [0, 0]}\n"
                  "        - {t: 0.5, position: [1, 0]}\n",
            "cell.people[0].waypoints[1].t: expected increasing times"},
        Bad{ROBOT
            "  people:\n    - name: p\n      waypoints:\n        - {t: 1, position: [0, 0], reach: 2}\n",
            "cell.people[0].waypoints[0].reach: expected a number in [0, 1]"},
        Bad{ROBOT "  people:\n    - {name: p}\n", "cell.people[0].waypoints: missing"},
        Bad{ROBOT
            "  surrounding_sensor:\n    areas:\n      - {category: red, start: [0, 0, 0], end: [1, 1, 1]}\n",
            "cell.surrounding_sensor.areas[0].category: expected safe, caution, warning or danger, got "
            "'red'"},
        Bad{ROBOT "  surrounding_sensor:\n    areas:\n      - {category: danger, start: [0, 0, 0], end: [1, "
                  "0, 1]}\n",
            "cell.surrounding_sensor.areas[0]: degenerate box (start and end share a coordinate)"},
        Bad{ROBOT "  surrounding_sensor:\n    max_areas: 1\n    areas:\n"
                  "      - {category: danger, start: [0, 0, 0], end: [1, 1, 1]}\n"
                  "      - {category: safe, start: [0, 0, 0], end: [2, 2, 2]}\n",
            "cell.surrounding_sensor.areas: more areas than max_areas (1)"},
        Bad{ROBOT "  surrounding_sensor:\n    faults: {dropout_probability: 1.5}\n",
            "cell.surrounding_sensor.faults.dropout_probability: expected a number in [0, 1]"},
        Bad{ROBOT "  surrounding_sensor:\n    faults: {dropout_windows: [[2, 1]]}\n",
            "cell.surrounding_sensor.faults.dropout_windows[0]: expected [start, end] with start < end"},
        Bad{ROBOT "  workpieces:\n    types:\n      - {id: 1, name: b, shape: box, dimensions: [1, 1, 1]}\n",
            "cell.workpieces.types[0]: parts are defined once, in the workpiece registry "
            "(workpieces.registry, "
            "default workpieces/parts.yaml): list the type's id here, e.g. '- 1' or '- {id: 1, name: box}'"},
        Bad{ROBOT "  workpieces:\n    types:\n      - {id: 1, colour: red}\n",
            "cell.workpieces.types[0].colour: unknown key"},
        Bad{ROBOT "  workpieces:\n    types:\n      - 1\n      - {id: 1, name: c}\n",
            "cell.workpieces.types[1]: duplicate workpiece type id"},
        Bad{ROBOT "  workpieces:\n    types: [1]\n"
                  "    fill:\n      - {container: box9, type: 1, count: 3}\n",
            "cell.workpieces.fill[0].container: no bin or tray named 'box9'"},
        Bad{ROBOT "  workpieces:\n    placement: magic\n",
            "cell.workpieces.placement: expected drop or physics, got 'magic'"},
        Bad{ROBOT "  cameras:\n    - {name: c, frame_id: 10, pose: {position: [0, 0, 1]}, width: 0}\n",
            "cell.cameras[0].width: expected an integer >= 1"},
        Bad{ROBOT "  obstacles:\n    - {name: o, shape: box, pose: {position: [0, 0, 0]}, size: [1, 1, 1], "
                  "appear: 3}\n",
            "cell.obstacles[0].known: a known obstacle cannot appear or vanish"},
        Bad{ROBOT "  obstacles:\n    - {name: o, shape: mesh, pose: {position: [0, 0, 0]}}\n",
            "cell.obstacles[0].mesh: missing"},
        Bad{ROBOT "  obstacles:\n    - {name: o, shape: cone, pose: {position: [0, 0, 0]}}\n",
            "cell.obstacles[0].shape: expected box, cylinder or mesh, got 'cone'"},
        Bad{ROBOT "  ws_sensor:\n    presence_areas:\n      - {start: [0, 0, 0]}\n",
            "cell.ws_sensor.presence_areas[0].end: missing"},
        // A sensor cannot measure more often than the world steps (issue: 1e9 Hz hung the server).
        Bad{ROBOT "  surrounding_sensor:\n    rate_hz: 1.0e9\n",
            "cell.surrounding_sensor.rate_hz: at most the world's step rate 1000 Hz, got 1e+09"},
        Bad{ROBOT "  rate_hz: 500\n  ws_sensor:\n    rate_hz: 600\n",
            "cell.ws_sensor.rate_hz: at most the world's step rate 500 Hz, got 600"}));

TEST(CellConfig, SyntaxErrorsNameTheLine) {
  try {
    LoadCellYamlString("cell:\n  robot: {urdf: [\n");
    FAIL();
  } catch (const CellConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("(yaml):3: YAML syntax error: ", 0), 0u) << e.what();
  }
  EXPECT_THROW(LoadCellYamlFile("/nonexistent/cell.yaml"), CellConfigError);
}

TEST(CellConfig, EveryBrokenEntryIsReportedWithItsLine) {
  try {
    LoadCellYamlString(ROBOT
                       "  bins:\n    - {name: a, pose: {position: [0, 0, 0]}, size: [1, -1, 1]}\n"
                       "    - {name: b, pose: {position: [0, 0, 0]}, sise: [1, 1, 1]}\n"
                       "  cameras:\n    - {name: c, frame_id: 10, pose: {position: [0, 0, 1]}, width: 0}\n",
                       "cell.yaml");
    FAIL();
  } catch (const CellConfigError& e) {
    ASSERT_EQ(e.problems().size(), 3u) << e.what();
    EXPECT_EQ(e.problems()[0], "cell.yaml:4: cell.bins[0].size: expected 3 positive numbers");
    EXPECT_EQ(e.problems()[1], "cell.yaml:5: cell.bins[1].sise: unknown key");
    EXPECT_EQ(e.problems()[2], "cell.yaml:7: cell.cameras[0].width: expected an integer >= 1");
  }
}

TEST(CellConfig, WorldRejectsATypeTheRegistryDoesNotHave) {
  CellConfig cell = LoadDefaultCell();
  cell.workpiece_types.push_back({42, ""});
  try {
    World world(cell);
    FAIL();
  } catch (const CellConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cell.workpieces: no workpiece type 42 in "), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("(it has 1 (box), 2 (pin), "), std::string::npos) << e.what();
  }
}

TEST(CellConfig, WorldRejectsAnInitialQOfTheWrongSize) {
  CellConfig cell = LoadDefaultCell();
  cell.robot.initial_q = {0.0, 0.0};
  try {
    World world(cell);
    FAIL();
  } catch (const CellConfigError& e) {
    EXPECT_STREQ(e.what(), "cell.robot.initial_q: expected 6 numbers (the robot has 6 joints)");
  }
}

TEST(CellConfig, RobotLoadingOptionsReachTheModel) {
  CellConfig cell = LoadCellYamlString(
      "cell:\n  robot:\n    urdf: robots/ur5e_vacuum.urdf\n    package_path: [robots, /tmp]\n"
      "    allow_zero_mass_links: true\n    tool_offset: {position: [0, 0, 0.2], rpy: [0, 0, "
      "1.5707963267948966]}\n"
      "    mesh_cover_excess: 0.02\n    mesh_cover_excess_links: {vacuum_gripper: 0.004}\n");
  EXPECT_EQ(cell.robot.mesh_cover_excess_links.at("vacuum_gripper"), 0.004);
  EXPECT_EQ(cell.robot.package_path, (std::vector<std::string>{"robots", "/tmp"}));
  EXPECT_TRUE(cell.robot.allow_zero_mass_links);
  ASSERT_TRUE(cell.robot.tool_offset.has_value());
  EXPECT_NEAR(cell.robot.tool_offset->translation().z(), 0.2, 1e-12);
  EXPECT_EQ(cell.robot.mesh_cover_excess, 0.02);

  // The tool offset replaces the limits YAML's tool section.
  CellConfig offset = LoadDefaultCell();
  offset.robot.tool_offset = Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.2));
  EXPECT_NEAR(World(offset).nominal_model().X_tip_tcp().translation().z(), 0.2, 1e-12);

  // A package directory that does not exist is refused before the URDF is read.
  CellConfig missing = LoadDefaultCell();
  missing.robot.package_path = {"no_such_dir"};
  try {
    World world(missing);
    FAIL();
  } catch (const CellConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "cell.robot.package_path[0]: '" + DefaultDatasetsDir() + "/no_such_dir' is not a directory");
  }

  // A URDF with a mass="0" frame loads only with allow_zero_mass_links.
  CellConfig zero = LoadDefaultCell();
  zero.robot.urdf = HCM_SOURCE_DIR "/tests/data/robot/zero_mass_frame.urdf";
  zero.robot.initial_q.clear();
  EXPECT_THROW(World world(zero), robot::RobotModelError);
  zero.robot.allow_zero_mass_links = true;
  EXPECT_EQ(World(zero).nominal_model().dof(), 1);
}

TEST(CellConfig, MeshArmLoadsItsMeshesThroughThePackagePath) {
  CellConfig cell = LoadDefaultCell();
  cell.robot.urdf = HCM_SOURCE_DIR "/tests/data/robot/hcm_mesh_arm/mesh_arm.urdf";
  cell.robot.package_path = {HCM_SOURCE_DIR "/tests/data/robot"};
  cell.robot.mesh_cover_excess_links = {{"vacuum_gripper", 0.004}};
  const World world(cell);
  const robot::LinkFrame& tool =
      world.nominal_model().links()[world.nominal_model().FindLink("vacuum_gripper")];
  EXPECT_LE(tool.collision[0].mesh_cover.max_excess_bound, 0.004 + 2e-6);
  int meshes = 0;
  for (const robot::LinkFrame& link : world.nominal_model().links())
    for (const robot::CollisionShape& shape : link.collision) meshes += shape.mesh != nullptr;
  EXPECT_EQ(meshes, 9);
  // Without the package path the package:// meshes are not found, and the error says which link and file.
  cell.robot.package_path.clear();
  ::unsetenv("HCM_PACKAGE_PATH");
  try {
    World bad(cell);
    FAIL();
  } catch (const robot::RobotModelError& e) {
    EXPECT_EQ(e.code(), robot::ModelErrorCode::kMeshError);
    EXPECT_NE(
        std::string(e.what()).find("link 'shoulder_link': collision mesh "
                                   "'package://hcm_mesh_arm/meshes/shoulder.obj': package 'hcm_mesh_arm' "
                                   "is in none of the package path directories"),
        std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace hcm::hw_sim
