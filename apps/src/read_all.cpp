#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <iterator>
#include <memory>

#include "commands.hpp"

namespace hcm::apps {

bool ReadAll(const std::string& file, std::string& text, std::string* why) {
  const auto fail = [&](const char* reason) {
    if (why) *why = reason;
    return false;
  };
  if (file == "-") {
    text.assign(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
    return !std::cin.bad() || fail("read error on standard input");
  }
  // stdio rather than ifstream: ifstream opens a directory and then reads nothing without an error.
  std::unique_ptr<FILE, decltype(&std::fclose)> in(std::fopen(file.c_str(), "rb"), &std::fclose);
  if (!in) return fail(std::strerror(errno));
  text.clear();
  char buffer[1 << 16];
  while (true) {
    const std::size_t n = std::fread(buffer, 1, sizeof(buffer), in.get());
    text.append(buffer, n);
    if (n < sizeof(buffer)) break;
  }
  if (std::ferror(in.get())) return fail(std::strerror(errno));
  return true;
}

}  // namespace hcm::apps
