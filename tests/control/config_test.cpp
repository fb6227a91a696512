// Controller configuration: defaults, YAML loading, validation messages.
#include "hcm/control/config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

namespace hcm::control {
namespace {

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseControllerConfig(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ControllerConfig, DefaultsAreValidAndDocumented) {
  const ControllerConfig c;
  std::string why;
  EXPECT_TRUE(c.IsValid(&why)) << why;
  EXPECT_EQ(c.dt, 1e-3);
  EXPECT_EQ(c.torque.omega_n, 30.0);
  EXPECT_EQ(c.torque.zeta, 1.0);
  EXPECT_EQ(c.arbiter.liveness_timeout, 0.1);
  EXPECT_EQ(c.follower.override_map[AreaCategory::kCaution].k, 0.5);
  EXPECT_TRUE(std::isinf(c.follower.override_map[AreaCategory::kSafe].tcp_speed_cap));
}

TEST(ControllerConfig, EmptyYamlGivesDefaults) {
  const ControllerConfig c = ParseControllerConfig("");
  EXPECT_EQ(c.torque.omega_n, 30.0);
  EXPECT_EQ(c.follower.shaper.kdot_max, 4.0);
}

TEST(ControllerConfig, ParsesEverySection) {
  const ControllerConfig c = ParseControllerConfig(R"(
dt: 0.002
override:
  caution: {k: 0.6}
  warning: {k: 0.3, tcp_speed_cap: 0.2}
shaper: {kdot_max: 3.0, kddot_max: 12.0}
stop_shaper: {kdot_max: 6.0, kddot_max: 30.0}
follower: {tcp_cap_margin: 0.9, start_position_tolerance: 0.002, start_velocity_tolerance: 0.05}
arbiter: {resume_hold_time: 2.0, liveness_timeout: 0.05}
supervision: {position_error_limit: 0.03, velocity_error_limit: 0.4, saturation_fault_time: 0.05}
torque: {omega_n: 40, zeta: 0.9, integral_ratio: 0.0, integral_accel_limit: 5, friction_compensation: false, torque_margin: 0.7}
)");
  EXPECT_EQ(c.dt, 0.002);
  EXPECT_EQ(c.follower.override_map[AreaCategory::kSafe].k, 1.0);  // untouched default
  EXPECT_EQ(c.follower.override_map[AreaCategory::kCaution].k, 0.6);
  EXPECT_EQ(c.follower.override_map[AreaCategory::kWarning].tcp_speed_cap, 0.2);
  EXPECT_EQ(c.follower.shaper.kddot_max, 12.0);
  EXPECT_EQ(c.follower.stop_shaper.kdot_max, 6.0);
  EXPECT_EQ(c.follower.tcp_cap_margin, 0.9);
  EXPECT_EQ(c.follower.start_velocity_tolerance, 0.05);
  EXPECT_EQ(c.arbiter.resume_hold_time, 2.0);
  EXPECT_EQ(c.arbiter.liveness_timeout, 0.05);
  EXPECT_EQ(c.supervision.position_error_limit, 0.03);
  EXPECT_EQ(c.supervision.saturation_fault_time, 0.05);
  EXPECT_EQ(c.torque.omega_n, 40.0);
  EXPECT_EQ(c.torque.integral_ratio, 0.0);
  EXPECT_FALSE(c.torque.friction_compensation);
  EXPECT_EQ(c.torque.torque_margin, 0.7);
}

TEST(ControllerConfig, InfinityCapFromYaml) {
  const ControllerConfig c = ParseControllerConfig("override: {caution: {k: 0.5, tcp_speed_cap: .inf}}");
  EXPECT_TRUE(std::isinf(c.follower.override_map[AreaCategory::kCaution].tcp_speed_cap));
}

TEST(ControllerConfig, ErrorsNameTheKey) {
  EXPECT_EQ(
      ErrorOf("torque: {omega: 30}"),
      "torque: unknown key 'omega' (known: friction_compensation integral_accel_limit integral_ratio omega_n "
      "torque_margin zeta)");
  EXPECT_EQ(ErrorOf("shaper: {kdot_max: fast}"), "shaper.kdot_max: expected a number, got 'fast'");
  EXPECT_EQ(ErrorOf("torque: {friction_compensation: maybe}"),
            "torque.friction_compensation: expected true/false, got 'maybe'");
  EXPECT_NE(ErrorOf("bogus: 1").find("control config: unknown key 'bogus'"), std::string::npos);
  EXPECT_NE(ErrorOf("override: {danger: {k: 0.1}}").find("override.danger.k must be 0"), std::string::npos);
  EXPECT_NE(ErrorOf("arbiter: {liveness_timeout: -1}").find("liveness_timeout must be > 0 s"),
            std::string::npos);
  EXPECT_NE(ErrorOf("torque: {omega_n: 500}").find("too large for a discrete loop"), std::string::npos);
  EXPECT_NE(ErrorOf("torque: {integral_ratio: 2.5}").find("integral_ratio must be in [0, 2*zeta)"),
            std::string::npos);
  EXPECT_NE(ErrorOf("dt: [1, 2]").find("dt: expected a number"), std::string::npos);
  EXPECT_NE(ErrorOf("{: : :").find("not valid YAML"), std::string::npos);
}

TEST(ControllerConfig, LoadsFromAFileAndNamesItInErrors) {
  const std::string path = ::testing::TempDir() + "/control_config_test.yaml";
  {
    std::ofstream out(path);
    out << "torque: {omega_n: 25}\n";
  }
  EXPECT_EQ(LoadControllerConfig(path).torque.omega_n, 25.0);
  {
    std::ofstream out(path);
    out << "torque: {zeta: 0}\n";
  }
  try {
    LoadControllerConfig(path);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("control config '" + path + "'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("torque.zeta must be > 0"), std::string::npos) << e.what();
  }
  std::remove(path.c_str());
  try {
    LoadControllerConfig(path);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open the file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace hcm::control
