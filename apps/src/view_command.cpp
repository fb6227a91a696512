// `hcm view FILE.mcap [--port N] [--assets DIR]`: serves the replay page (viewer/, bundled by the build) and
// the recording on the loopback interface until interrupted, and prints the address to open.
//
// The server is a minimal HTTP/1.1 one (GET and HEAD, one request per connection, loopback only): the page
// needs nothing else, and it keeps the command free of a web framework. Paths served: / and /index.html,
// /app.js (from --assets), /recording.mcap (FILE). Anything else is 404.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "commands.hpp"

#ifndef HCM_VIEWER_DIR
#define HCM_VIEWER_DIR ""
#endif

namespace hcm::apps {
namespace {

struct ViewOptions {
  std::string recording;
  std::string assets = HCM_VIEWER_DIR;
  int port = 8765;  // 0: any free port
};

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

bool SendAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
    if (n <= 0) return false;
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

void Respond(int fd, int code, const std::string& type, const std::string& path, bool head) {
  static const std::map<int, std::string> kReasons = {{200, "OK"}, {400, "Bad Request"}, {404, "Not Found"}};
  std::ifstream file;
  std::uintmax_t size = 0;
  std::string body;
  if (code == 200) {
    file.open(path, std::ios::binary);
    std::error_code ec;
    size = std::filesystem::file_size(path, ec);
    if (!file || ec) code = 404;
  }
  if (code != 200) {
    body = std::to_string(code) + " " + kReasons.at(code) + "\n";
    size = body.size();
  }
  std::ostringstream header;
  header << "HTTP/1.1 " << code << " " << kReasons.at(code)
         << "\r\nContent-Type: " << (code == 200 ? type : "text/plain") << "\r\nContent-Length: " << size
         << "\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n";
  const std::string h = header.str();
  if (!SendAll(fd, h.data(), h.size()) || head) return;
  if (code != 200) {
    SendAll(fd, body.data(), body.size());
    return;
  }
  char buffer[1 << 16];
  while (file) {
    file.read(buffer, sizeof buffer);
    if (file.gcount() > 0 && !SendAll(fd, buffer, static_cast<std::size_t>(file.gcount()))) return;
  }
}

void Serve(int fd, const ViewOptions& options) {
  std::string request;
  char buffer[4096];
  while (request.find("\r\n\r\n") == std::string::npos && request.size() < 16384) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n <= 0) return;
    request.append(buffer, static_cast<std::size_t>(n));
  }
  std::istringstream line(request.substr(0, request.find("\r\n")));
  std::string method, target;
  line >> method >> target;
  const bool head = method == "HEAD";
  if (method != "GET" && !head) return Respond(fd, 400, "", "", false);
  const std::string path = target.substr(0, target.find('?'));
  const std::filesystem::path assets(options.assets);
  if (path == "/" || path == "/index.html")
    Respond(fd, 200, "text/html; charset=utf-8", (assets / "index.html").string(), head);
  else if (path == "/app.js")
    Respond(fd, 200, "text/javascript; charset=utf-8", (assets / "app.js").string(), head);
  else if (path == "/recording.mcap")
    Respond(fd, 200, "application/octet-stream", options.recording, head);
  else
    Respond(fd, 404, "", "", head);
}

// Checks the recording and the page's files; prints what is wrong.
bool CheckInputs(const ViewOptions& options) {
  std::ifstream in(options.recording, std::ios::binary);
  char magic[8] = {};
  if (!in) {
    std::cerr << "hcm view: cannot read '" << options.recording << "'\n";
    return false;
  }
  in.read(magic, sizeof magic);
  if (std::memcmp(magic, "\x89MCAP0\r\n", 8) != 0) {
    std::cerr << "hcm view: '" << options.recording
              << "' is not an MCAP file (record one with `hcm demo --record FILE.mcap`)\n";
    return false;
  }
  for (const char* name : {"index.html", "app.js"})
    if (!std::filesystem::exists(std::filesystem::path(options.assets) / name)) {
      std::cerr << "hcm view: the page's '" << name << "' is not in '" << options.assets
                << "' (build it: `make build` installs the viewer's npm packages and bundles the page)\n";
      return false;
    }
  return true;
}

int RunView(const ViewOptions& options) {
  if (!CheckInputs(options)) return 2;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  const int yes = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = htons(static_cast<std::uint16_t>(options.port));
  if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 ||
      ::listen(fd, 16) != 0) {
    std::cerr << "hcm view: cannot listen on 127.0.0.1:" << options.port << ": " << std::strerror(errno)
              << " (another --port?)\n";
    if (fd >= 0) ::close(fd);
    return 2;
  }
  socklen_t length = sizeof address;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  std::cout << "hcm view: serving " << options.recording << " at http://127.0.0.1:" << ntohs(address.sin_port)
            << "/ (Ctrl-C stops)" << std::endl;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  while (!g_stop) {
    timeval timeout{0, 200000};  // wake up to see a signal
    fd_set ready;
    FD_ZERO(&ready);
    FD_SET(fd, &ready);
    if (::select(fd + 1, &ready, nullptr, nullptr, &timeout) <= 0) continue;
    const int client = ::accept(fd, nullptr, nullptr);
    if (client < 0) continue;
    Serve(client, options);
    ::close(client);
  }
  ::close(fd);
  std::cout << "hcm view: stopped" << std::endl;
  return 0;
}

}  // namespace

void AddViewCommand(CLI::App& app, CommandRunner& run) {
  auto options = std::make_shared<ViewOptions>();
  CLI::App* cmd = app.add_subcommand("view", "Replay a recording (hcm demo --record) in the browser");
  cmd->add_option("recording", options->recording, "the MCAP file")->required();
  cmd->add_option("--port", options->port, "port on 127.0.0.1 (0: any free port; default 8765)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--assets", options->assets,
                  "folder with the page's index.html and app.js (default: the build's)");
  cmd->callback([options, &run] { run = [options] { return RunView(*options); }; });
}

}  // namespace hcm::apps
