#include "hcm/robot/resource.hpp"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace hcm::robot {
namespace {

namespace fs = std::filesystem;

bool StartsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

[[noreturn]] void Fail(const std::string& reference, const std::string& why) {
  throw ResourceError("'" + reference + "': " + why);
}

bool IsDirectory(const fs::path& path) {
  std::error_code ec;
  return fs::is_directory(path, ec);
}

std::string PackageFile(const std::string& reference, const ResourceSearch& search) {
  const std::string rest = reference.substr(std::string("package://").size());
  const std::size_t slash = rest.find('/');
  const std::string name = rest.substr(0, slash);
  const std::string inside = slash == std::string::npos ? "" : rest.substr(slash + 1);
  if (name.empty()) Fail(reference, "package:// needs a package name (package://NAME/path)");
  std::vector<std::string> directories = search.package_path;
  if (search.use_environment) {
    for (const std::string& d : PackagePathFromEnvironment()) directories.push_back(d);
  }
  for (const std::string& d : directories) {
    const fs::path dir(d);
    for (const fs::path& root :
         {dir / name, dir.filename() == name ? dir : fs::path(), dir / "share" / name}) {
      if (!root.empty() && IsDirectory(root)) return (root / inside).string();
    }
  }
  std::string searched;
  for (const std::string& d : directories) searched += (searched.empty() ? "" : ", ") + d;
  Fail(reference, "package '" + name + "' is in none of the package path directories (" +
                      (searched.empty() ? std::string("none are set") : searched) +
                      "; set the cell's robot.package_path or HCM_PACKAGE_PATH)");
}

}  // namespace

std::vector<std::string> PackagePathFromEnvironment() {
  std::vector<std::string> out;
  const char* value = std::getenv("HCM_PACKAGE_PATH");
  if (value == nullptr) return out;
  const std::string text(value);
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t colon = std::min(text.find(':', start), text.size());
    if (colon > start) out.push_back(text.substr(start, colon - start));
    start = colon + 1;
  }
  return out;
}

std::string ResolveResource(const std::string& reference, const ResourceSearch& search) {
  if (reference.empty()) Fail(reference, "empty file name");
  std::string path;
  if (StartsWith(reference, "package://")) {
    path = PackageFile(reference, search);
  } else {
    std::string local = reference;
    if (StartsWith(reference, "file://")) {
      local = reference.substr(std::string("file://").size());
    } else if (const std::size_t scheme = reference.find("://"); scheme != std::string::npos) {
      Fail(reference, "unsupported scheme '" + reference.substr(0, scheme + 3) +
                          "' (supported: a path, file://, package://)");
    }
    if (fs::path(local).is_absolute()) {
      path = local;
    } else if (search.base_directory.empty()) {
      Fail(reference,
           "a relative path needs a base directory (the URDF's folder; for a URDF given as a string "
           "set LoadOptions::base_directory)");
    } else {
      path = (fs::path(search.base_directory) / local).string();
    }
  }
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) Fail(reference, "no such file '" + path + "'");
  return path;
}

}  // namespace hcm::robot
