#include "hcm/control/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace hcm::control {
namespace {

bool Fail(std::string* why, const std::string& message) {
  if (why != nullptr) *why = message;
  return false;
}

void CheckKeys(const YAML::Node& node, const std::string& where, const std::set<std::string>& allowed) {
  if (!node.IsMap()) throw ConfigError(where + ": expected a mapping");
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    if (!allowed.count(key)) {
      std::ostringstream os;
      os << where << ": unknown key '" << key << "' (known:";
      for (const auto& a : allowed) os << " " << a;
      os << ")";
      throw ConfigError(os.str());
    }
  }
}

template <typename T>
void Read(const YAML::Node& node, const std::string& key, const std::string& where, T& out) {
  const YAML::Node v = node[key];
  if (!v) return;
  try {
    out = v.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(where + "." + key + ": expected " +
                      (std::is_same_v<T, bool> ? "true/false" : "a number") + ", got '" +
                      (v.IsScalar() ? v.Scalar() : std::string("a non-scalar")) + "'");
  }
}

void ReadShaper(const YAML::Node& root, const std::string& key, ShaperLimits& s) {
  const YAML::Node n = root[key];
  if (!n) return;
  CheckKeys(n, key, {"kdot_max", "kddot_max"});
  Read(n, "kdot_max", key, s.kdot_max);
  Read(n, "kddot_max", key, s.kddot_max);
}

ControllerConfig FromNode(const YAML::Node& root) {
  ControllerConfig c;
  if (!root || root.IsNull()) return c;
  CheckKeys(root, "control config",
            {"dt", "override", "shaper", "stop_shaper", "follower", "arbiter", "supervision", "torque"});
  Read(root, "dt", "control config", c.dt);
  if (const YAML::Node o = root["override"]) {
    CheckKeys(o, "override", {"safe", "caution", "warning", "danger"});
    static constexpr const char* kNames[kCategoryCount] = {"safe", "caution", "warning", "danger"};
    for (int i = 0; i < kCategoryCount; ++i) {
      const YAML::Node n = o[kNames[i]];
      if (!n) continue;
      const std::string where = std::string("override.") + kNames[i];
      CheckKeys(n, where, {"k", "tcp_speed_cap"});
      Read(n, "k", where, c.follower.override_map.limits[i].k);
      Read(n, "tcp_speed_cap", where, c.follower.override_map.limits[i].tcp_speed_cap);
    }
  }
  ReadShaper(root, "shaper", c.follower.shaper);
  ReadShaper(root, "stop_shaper", c.follower.stop_shaper);
  if (const YAML::Node n = root["follower"]) {
    CheckKeys(n, "follower", {"tcp_cap_margin", "start_position_tolerance", "start_velocity_tolerance"});
    Read(n, "tcp_cap_margin", "follower", c.follower.tcp_cap_margin);
    Read(n, "start_position_tolerance", "follower", c.follower.start_position_tolerance);
    Read(n, "start_velocity_tolerance", "follower", c.follower.start_velocity_tolerance);
  }
  if (const YAML::Node n = root["arbiter"]) {
    CheckKeys(n, "arbiter", {"resume_hold_time", "liveness_timeout"});
    Read(n, "resume_hold_time", "arbiter", c.arbiter.resume_hold_time);
    Read(n, "liveness_timeout", "arbiter", c.arbiter.liveness_timeout);
  }
  if (const YAML::Node n = root["supervision"]) {
    CheckKeys(n, "supervision", {"position_error_limit", "velocity_error_limit", "saturation_fault_time"});
    Read(n, "saturation_fault_time", "supervision", c.supervision.saturation_fault_time);
    Read(n, "position_error_limit", "supervision", c.supervision.position_error_limit);
    Read(n, "velocity_error_limit", "supervision", c.supervision.velocity_error_limit);
  }
  if (const YAML::Node n = root["torque"]) {
    CheckKeys(n, "torque",
              {"omega_n", "zeta", "integral_ratio", "integral_accel_limit", "friction_compensation",
               "torque_margin"});
    Read(n, "omega_n", "torque", c.torque.omega_n);
    Read(n, "zeta", "torque", c.torque.zeta);
    Read(n, "integral_ratio", "torque", c.torque.integral_ratio);
    Read(n, "integral_accel_limit", "torque", c.torque.integral_accel_limit);
    Read(n, "friction_compensation", "torque", c.torque.friction_compensation);
    Read(n, "torque_margin", "torque", c.torque.torque_margin);
  }
  return c;
}

}  // namespace

bool ComputedTorqueConfig::IsValid(std::string* why) const {
  if (!(omega_n > 0.0 && std::isfinite(omega_n))) {
    return Fail(why, "torque.omega_n must be > 0 rad/s and finite, got " + std::to_string(omega_n));
  }
  if (!(zeta > 0.0 && std::isfinite(zeta))) {
    return Fail(why, "torque.zeta must be > 0 and finite, got " + std::to_string(zeta));
  }
  if (!(integral_ratio >= 0.0 && integral_ratio < 2.0 * zeta)) {
    return Fail(why, "torque.integral_ratio must be in [0, 2*zeta) for a stable loop, got " +
                         std::to_string(integral_ratio));
  }
  if (!(integral_accel_limit >= 0.0 && std::isfinite(integral_accel_limit))) {
    return Fail(why, "torque.integral_accel_limit must be >= 0 rad/s^2 and finite, got " +
                         std::to_string(integral_accel_limit));
  }
  if (!(torque_margin > 0.0 && torque_margin <= 1.0)) {
    return Fail(why, "torque.torque_margin must be in (0, 1], got " + std::to_string(torque_margin));
  }
  return true;
}

bool ControllerConfig::IsValid(std::string* why) const {
  if (!(dt > 0.0 && dt <= 0.1)) return Fail(why, "dt must be in (0, 0.1] s, got " + std::to_string(dt));
  if (!follower.IsValid(why)) return false;
  if (!arbiter.IsValid(why)) return false;
  if (!supervision.IsValid(why)) return false;
  if (!torque.IsValid(why)) return false;
  // Stability of the discrete loop: ωn·dt well below 1 (a one-sample delay limits ωn to ~100-200 at 1 kHz).
  if (torque.omega_n * dt > 0.2) {
    return Fail(why,
                "torque.omega_n * dt = " + std::to_string(torque.omega_n * dt) +
                    " is too large for a discrete loop (keep it <= 0.2, e.g. omega_n <= 200 rad/s at 1 kHz)");
  }
  return true;
}

ControllerConfig ParseControllerConfig(const std::string& yaml_text) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(std::string("control config: not valid YAML: ") + e.what());
  }
  ControllerConfig c = FromNode(root);
  std::string why;
  if (!c.IsValid(&why)) throw ConfigError("control config: " + why);
  return c;
}

ControllerConfig LoadControllerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("control config '" + path + "': cannot open the file");
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return ParseControllerConfig(ss.str());
  } catch (const ConfigError& e) {
    throw ConfigError("control config '" + path + "': " + e.what());
  }
}

}  // namespace hcm::control
