#include "hcm/common/throw.hpp"

#include <stdexcept>
#include <string_view>

namespace hcm::internal {

namespace {

// The file as the build named it, from its module folder on (no build-machine prefix in messages).
std::string_view RepositoryRelative(std::string_view file) {
  while (file.substr(0, 3) == "../") file.remove_prefix(3);
  const std::size_t src = file.rfind("/src/");
  if (src == std::string_view::npos) return file;
  const std::size_t module = file.rfind('/', src == 0 ? 0 : src - 1);
  return module == std::string_view::npos ? file : file.substr(module + 1);
}

}  // namespace

void ThrowUnlessFailed(const char* condition, const char* file, int line, const std::string& message) {
  std::string what = message;
  what += " (failed: ";
  what += condition;
  what += ", at ";
  what += RepositoryRelative(file);
  what += ':';
  what += std::to_string(line);
  what += ')';
  throw std::invalid_argument(what);
}

}  // namespace hcm::internal
