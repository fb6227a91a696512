// MotionBenchMaker (MBM) problems: MoveIt YAML `requestNNNN.yaml` (start joint state + joint-space goal
// constraints) and `sceneNNNN.yaml` (collision objects as box / cylinder / sphere primitives), as shipped in
// datasets/benchmarks/mbm/<robot>/<family>_<robot>/.
//
// Conventions of the files (docs/planning.md): quaternions [x, y, z, w]; box dimensions are full sides;
// cylinder dimensions are [height, radius]; sphere [radius]; poses in the planning frame "world", which is
// the spherized URDF's root link (= the robot model's base frame). Joints named in the request but not
// movable in the model (the Panda's finger joints, the UR5's Robotiq joints) are recorded in `extra_joints`
// and ignored: in the spherized URDFs those joints are fixed, so the geometry is the URDF's.
//
// Errors: every loader throws MbmError whose message names the file and the offending key.
#pragma once

#include <Eigen/Core>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "hcm/planning/collision_world.hpp"
#include "hcm/robot/collision.hpp"
#include "hcm/robot/model.hpp"

namespace hcm::planning {

class MbmError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct MbmProblem {
  std::string id;            // "<family>/<NNNN>", e.g. "box_panda/0001"
  std::string family;        // "box_panda"
  std::string request_path;  // the files it was read from
  std::string scene_path;
  Eigen::VectorXd start;                       // model.dof() entries, in the model's joint order, rad
  Eigen::VectorXd goal;                        // model.dof() entries, rad
  std::map<std::string, double> extra_joints;  // request joints the model has no DOF for: start value
  CollisionWorld world;                        // obstacles in the model's base frame
};

// Reads one request/scene pair. Every DOF of the model must appear in the request's start state and in the
// goal's joint constraints (MbmError naming the missing joint otherwise).
MbmProblem LoadMbmProblem(const std::string& request_path, const std::string& scene_path,
                          const robot::RobotModel& model);

// Reads only the collision objects of a scene file.
CollisionWorld LoadMbmScene(const std::string& scene_path);

struct MbmProblemFiles {
  std::string id;
  std::string family;
  std::string request_path;
  std::string scene_path;
};

// All request/scene pairs of one family directory (e.g. .../panda/box_panda), sorted by number. A request
// without its scene throws MbmError.
std::vector<MbmProblemFiles> ListMbmFamily(const std::string& family_dir);

// The family directories "<family>_<robot>" under <mbm_root>/<robot>/, sorted by name.
std::vector<std::string> ListMbmFamilies(const std::string& mbm_root, const std::string& robot_name);

// The robot of an MBM set: <mbm_root>/<robot>/<robot>_spherized.urdf with the tip link chosen so that the
// arm's joints are the DOFs ("panda_hand" for the Panda, "ee_link" for the UR5), and the self-collision pairs
// to skip: the SRDF's disabled pairs plus links on the same body or one joint apart.
struct MbmRobot {
  robot::RobotModel model;
  std::vector<robot::LinkPair> disabled_pairs;
};
MbmRobot LoadMbmRobot(const std::string& mbm_root, const std::string& robot_name);

}  // namespace hcm::planning
