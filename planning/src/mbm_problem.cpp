#include "hcm/planning/mbm_problem.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace hcm::planning {
namespace {

namespace fs = std::filesystem;

YAML::Node LoadYaml(const std::string& path) {
  if (!fs::exists(path)) throw MbmError("MBM: file not found: " + path);
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw MbmError("MBM: cannot parse " + path + ": " + e.what());
  }
}

std::vector<double> Numbers(const YAML::Node& node, const std::string& path, const std::string& key,
                            size_t expected) {
  if (!node || !node.IsSequence())
    throw MbmError("MBM: " + path + ": '" + key + "' must be a list of numbers");
  std::vector<double> v;
  try {
    for (const auto& x : node) v.push_back(x.as<double>());
  } catch (const YAML::Exception&) {
    throw MbmError("MBM: " + path + ": '" + key + "' must be a list of numbers");
  }
  if (expected != 0 && v.size() != expected) {
    std::ostringstream msg;
    msg << "MBM: " << path << ": '" << key << "' must have " << expected << " entries, got " << v.size();
    throw MbmError(msg.str());
  }
  return v;
}

Eigen::Isometry3d PoseFrom(const YAML::Node& pose, const std::string& path, const std::string& key) {
  const auto p = Numbers(pose["position"], path, key + ".position", 3);
  const auto q = Numbers(pose["orientation"], path, key + ".orientation", 4);  // x y z w
  Eigen::Quaterniond quat(q[3], q[0], q[1], q[2]);
  const double n = quat.norm();
  if (!(n > 1e-9)) throw MbmError("MBM: " + path + ": '" + key + ".orientation' is not a quaternion");
  quat.coeffs() /= n;
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = quat.toRotationMatrix();
  X.translation() = Eigen::Vector3d(p[0], p[1], p[2]);
  return X;
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw MbmError("MBM: cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The spherized URDFs give some welded links (panda_link8) an <inertial> of mass 0, which hcm::robot rejects
// as non-physical; such blocks carry no information, so they are dropped before the model is built.
std::string WithoutMasslessInertials(std::string xml) {
  size_t pos = 0;
  while ((pos = xml.find("<inertial>", pos)) != std::string::npos) {
    const size_t end = xml.find("</inertial>", pos);
    if (end == std::string::npos) break;
    const size_t stop = end + std::string("</inertial>").size();
    const std::string block = xml.substr(pos, stop - pos);
    const size_t m = block.find("<mass value=\"");
    if (m != std::string::npos && std::stod(block.substr(m + 13)) == 0.0) {
      xml.erase(pos, stop - pos);
    } else {
      pos = stop;
    }
  }
  return xml;
}

}  // namespace

CollisionWorld LoadMbmScene(const std::string& scene_path) {
  const YAML::Node root = LoadYaml(scene_path);
  CollisionWorld world;
  const YAML::Node objects = root["world"]["collision_objects"];
  if (!objects) return world;
  if (!objects.IsSequence())
    throw MbmError("MBM: " + scene_path + ": 'world.collision_objects' must be a list");
  int object_index = 0;
  for (const auto& object : objects) {
    const std::string id =
        object["id"] ? object["id"].as<std::string>() : "object" + std::to_string(object_index);
    const std::string key = "world.collision_objects[" + std::to_string(object_index) + "] (" + id + ")";
    if (object["meshes"] && object["meshes"].IsSequence() && object["meshes"].size() > 0)
      throw MbmError("MBM: " + scene_path + ": " + key + " has meshes, which this loader does not support");
    Eigen::Isometry3d X_W_object = Eigen::Isometry3d::Identity();
    if (object["pose"]) X_W_object = PoseFrom(object["pose"], scene_path, key + ".pose");
    const YAML::Node prims = object["primitives"];
    const YAML::Node poses = object["primitive_poses"];
    if (!prims || !poses || !prims.IsSequence() || !poses.IsSequence() || prims.size() != poses.size())
      throw MbmError("MBM: " + scene_path + ": " + key +
                     " needs 'primitives' and 'primitive_poses' lists of equal length");
    for (size_t i = 0; i < prims.size(); ++i) {
      const std::string pkey = key + ".primitives[" + std::to_string(i) + "]";
      const std::string type = prims[i]["type"] ? prims[i]["type"].as<std::string>() : "";
      const Eigen::Isometry3d X_WO = X_W_object * PoseFrom(poses[i], scene_path, pkey + " pose");
      const std::string name = prims.size() == 1 ? id : id + "/" + std::to_string(i);
      try {
        if (type == "box") {
          const auto d = Numbers(prims[i]["dimensions"], scene_path, pkey + ".dimensions", 3);
          world.Add(Primitive::Box(name, X_WO, Eigen::Vector3d(d[0], d[1], d[2])));
        } else if (type == "cylinder") {
          const auto d = Numbers(prims[i]["dimensions"], scene_path, pkey + ".dimensions", 2);
          world.Add(Primitive::Cylinder(name, X_WO, /*radius=*/d[1], /*length=*/d[0]));
        } else if (type == "sphere") {
          const auto d = Numbers(prims[i]["dimensions"], scene_path, pkey + ".dimensions", 1);
          world.Add(Primitive::Sphere(name, X_WO.translation(), d[0]));
        } else {
          throw MbmError("MBM: " + scene_path + ": " + pkey + ".type '" + type +
                         "' is not one of box, cylinder, sphere");
        }
      } catch (const std::invalid_argument& e) {
        throw MbmError("MBM: " + scene_path + ": " + pkey + ": " + e.what());
      }
    }
    ++object_index;
  }
  return world;
}

MbmProblem LoadMbmProblem(const std::string& request_path, const std::string& scene_path,
                          const robot::RobotModel& model) {
  const YAML::Node req = LoadYaml(request_path);
  MbmProblem problem;
  problem.request_path = request_path;
  problem.scene_path = scene_path;
  const int n = model.dof();
  problem.start = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
  problem.goal = problem.start;

  const YAML::Node js = req["start_state"]["joint_state"];
  if (!js || !js["name"] || !js["position"])
    throw MbmError("MBM: " + request_path + ": 'start_state.joint_state' needs 'name' and 'position'");
  const auto positions = Numbers(js["position"], request_path, "start_state.joint_state.position", 0);
  if (!js["name"].IsSequence() || js["name"].size() != positions.size())
    throw MbmError("MBM: " + request_path +
                   ": 'start_state.joint_state.name' and '.position' must have equal length");
  for (size_t i = 0; i < positions.size(); ++i) {
    const std::string name = js["name"][i].as<std::string>();
    const int j = model.FindJoint(name);
    if (j >= 0) {
      problem.start[j] = positions[i];
    } else {
      problem.extra_joints[name] = positions[i];
    }
  }
  const YAML::Node goals = req["goal_constraints"];
  if (!goals || !goals.IsSequence() || goals.size() == 0 || !goals[0]["joint_constraints"])
    throw MbmError("MBM: " + request_path + ": 'goal_constraints[0].joint_constraints' is missing");
  for (const auto& c : goals[0]["joint_constraints"]) {
    if (!c["joint_name"] || !c["position"])
      throw MbmError("MBM: " + request_path + ": a joint constraint needs 'joint_name' and 'position'");
    const int j = model.FindJoint(c["joint_name"].as<std::string>());
    if (j >= 0) problem.goal[j] = c["position"].as<double>();
  }
  for (int j = 0; j < n; ++j) {
    if (std::isnan(problem.start[j]))
      throw MbmError("MBM: " + request_path + ": start_state has no position for joint '" +
                     model.joints()[j].name + "'");
    if (std::isnan(problem.goal[j]))
      throw MbmError("MBM: " + request_path + ": goal_constraints has no constraint for joint '" +
                     model.joints()[j].name + "'");
  }
  problem.world = LoadMbmScene(scene_path);
  const fs::path rp(request_path);
  problem.family = rp.parent_path().filename().string();
  std::string stem = rp.stem().string();  // requestNNNN
  if (stem.rfind("request", 0) == 0) stem = stem.substr(7);
  problem.id = problem.family + "/" + stem;
  return problem;
}

std::vector<MbmProblemFiles> ListMbmFamily(const std::string& family_dir) {
  if (!fs::is_directory(family_dir)) throw MbmError("MBM: not a directory: " + family_dir);
  std::vector<MbmProblemFiles> out;
  const std::string family = fs::path(family_dir).filename().string();
  for (const auto& entry : fs::directory_iterator(family_dir)) {
    const std::string file = entry.path().filename().string();
    if (file.rfind("request", 0) != 0 || entry.path().extension() != ".yaml") continue;
    const std::string number = entry.path().stem().string().substr(7);
    MbmProblemFiles f;
    f.id = family + "/" + number;
    f.family = family;
    f.request_path = entry.path().string();
    f.scene_path = (entry.path().parent_path() / ("scene" + number + ".yaml")).string();
    if (!fs::exists(f.scene_path))
      throw MbmError("MBM: " + f.request_path + " has no scene file " + f.scene_path);
    out.push_back(f);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  return out;
}

std::vector<std::string> ListMbmFamilies(const std::string& mbm_root, const std::string& robot_name) {
  const fs::path dir = fs::path(mbm_root) / robot_name;
  if (!fs::is_directory(dir)) throw MbmError("MBM: no robot directory " + dir.string());
  std::vector<std::string> out;
  const std::string suffix = "_" + robot_name;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.size() > suffix.size() &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

MbmRobot LoadMbmRobot(const std::string& mbm_root, const std::string& robot_name) {
  const fs::path dir = fs::path(mbm_root) / robot_name;
  const std::string urdf = (dir / (robot_name + "_spherized.urdf")).string();
  const std::string srdf = (dir / (robot_name + ".srdf")).string();
  robot::LoadOptions options;
  if (robot_name == "panda") {
    options.tip_link = "panda_hand";
  } else if (robot_name == "ur5") {
    options.tip_link = "ee_link";
  } else {
    throw MbmError("MBM: unknown robot '" + robot_name + "' (expected panda or ur5)");
  }
  if (!fs::exists(urdf)) throw MbmError("MBM: file not found: " + urdf);
  MbmRobot out{robot::RobotModel::FromUrdfString(WithoutMasslessInertials(ReadText(urdf)), options), {}};
  robot::SelfCollisionOptions self;
  self.skip_same_body = true;
  self.skip_adjacent = true;
  self.skip_two_joints_apart = false;
  out.disabled_pairs =
      robot::DisabledCollisionPairs(out.model, self, robot::ReadSrdfDisabledPairs(srdf, out.model));
  return out;
}

}  // namespace hcm::planning
