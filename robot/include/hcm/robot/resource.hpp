// Where a URDF's resource references (<mesh filename="...">) point on disk, resolved as ROS tools do.
//
// Accepted forms:
//  * a relative path ("meshes/link1.stl"): relative to ResourceSearch::base_directory (the URDF's folder);
//  * an absolute path ("/opt/robot/meshes/link1.stl");
//  * "file://" followed by a path (absolute, or relative to base_directory as above);
//  * "package://NAME/REST": REST inside the package NAME, looked up in each directory D of the package path
//    in order, as D/NAME, D itself when its folder name is NAME, and D/share/NAME (a ROS 2 install prefix);
//    the first that exists wins.
// The package path is ResourceSearch::package_path (e.g. from the cell YAML), then the HCM_PACKAGE_PATH
// environment variable (colon-separated, like ROS_PACKAGE_PATH) when use_environment is set.
// Errors: ResolveResource throws ResourceError naming the reference and the reason: an unsupported scheme
// (http://, model://, ...), an empty package name, a package found in none of the directories (all
// listed), a relative path without a base directory, or a file that does not exist where it resolved.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

namespace hcm::robot {

class ResourceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ResourceSearch {
  std::string base_directory;             // relative references resolve here; empty: they are an error
  std::vector<std::string> package_path;  // searched first for package://
  bool use_environment = true;            // then the directories of $HCM_PACKAGE_PATH
};

// The directories of $HCM_PACKAGE_PATH (colon-separated; empty entries skipped); empty when unset.
std::vector<std::string> PackagePathFromEnvironment();

// The existing file `reference` names (see above). Throws ResourceError.
std::string ResolveResource(const std::string& reference, const ResourceSearch& search);

}  // namespace hcm::robot
