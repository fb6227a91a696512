#include "hcm/transport/endpoint.hpp"

#include <cmath>

namespace hcm::transport {
namespace {

// The host part of "host:port", "[v6]:port", "host" or "[v6]".
std::string_view Host(std::string_view address) {
  if (!address.empty() && address.front() == '[') {
    const size_t close = address.find(']');
    return close == std::string_view::npos ? address : address.substr(1, close - 1);
  }
  // A bare IPv6 address has several colons and no port.
  if (address.find(':') != address.rfind(':')) return address;
  const size_t colon = address.rfind(':');
  return colon == std::string_view::npos ? address : address.substr(0, colon);
}

bool Fail(std::string* why, std::string text) {
  if (why) *why = std::move(text);
  return false;
}

// Checks the port of "host:port" / "[v6]:port" against [lowest, 65535]. An address in gRPC's URI form
// ("dns:///…", "unix:…") or without a port is left to gRPC.
bool CheckPort(std::string_view address, int lowest, std::string* why) {
  if (address.find("://") != std::string_view::npos || address.starts_with("unix:")) return true;
  if (address.starts_with("ipv4:") || address.starts_with("ipv6:")) address.remove_prefix(5);
  const size_t colon = address.rfind(':');
  const bool bracketed = !address.empty() && address.front() == '[';
  if (colon == std::string_view::npos || (bracketed && address.find(']') > colon) ||
      (!bracketed && address.find(':') != colon)) {
    return true;  // no port
  }
  const std::string_view port = address.substr(colon + 1);
  long value = port.empty() || port.size() > 5 ? -1 : 0;
  for (char c : port) value = (c >= '0' && c <= '9' && value >= 0) ? value * 10 + (c - '0') : -1;
  if (value < lowest || value > 65535) {
    return Fail(why, "'" + std::string(address) + "': the port must be a number from " +
                         std::to_string(lowest) + " to 65535, got '" + std::string(port) + "'");
  }
  return true;
}

}  // namespace

bool IsLoopbackAddress(std::string_view address) {
  if (address.starts_with("ipv4:")) address.remove_prefix(5);
  if (address.starts_with("ipv6:")) address.remove_prefix(5);
  const std::string_view host = Host(address);
  if (host == "localhost" || host == "::1") return true;
  // 127.0.0.0/8: "127." followed by digits and dots only.
  if (!host.starts_with("127.")) return false;
  int dots = 0;
  for (char c : host) {
    if (c == '.') {
      ++dots;
    } else if (c < '0' || c > '9') {
      return false;
    }
  }
  return dots == 3;
}

bool ListenConfig::IsValid(std::string* why) const {
  if (address.empty())
    return Fail(why, "the listen address is empty (expected host:port, e.g. 127.0.0.1:50051)");
  if (!CheckPort(address, 0, why)) return false;  // 0: any free port
  if (tls_cert_file.empty() != tls_key_file.empty()) {
    return Fail(why, "TLS needs both a certificate file and a key file (got only the " +
                         std::string(tls_cert_file.empty() ? "key" : "certificate") + ")");
  }
  if (!bearer_token.empty() && !tls()) {
    return Fail(why,
                "a bearer token needs TLS (it would travel in plaintext): set the certificate and key files");
  }
  if (!IsLoopbackAddress(address) && (!tls() || bearer_token.empty())) {
    return Fail(why,
                "refusing to listen on " + address +
                    " without TLS and a bearer token: only loopback addresses (127.0.0.1, localhost, [::1]) "
                    "may be served in plaintext; give a certificate, a key and a token to listen beyond "
                    "this host");
  }
  return true;
}

bool Endpoint::IsValid(std::string* why) const {
  if (address.empty())
    return Fail(why, "the server address is empty (expected host:port, e.g. 127.0.0.1:50051)");
  if (!CheckPort(address, 1, why)) return false;
  if (!std::isfinite(initial_backoff_s) || !std::isfinite(max_backoff_s) || initial_backoff_s <= 0 ||
      max_backoff_s < initial_backoff_s) {
    return Fail(why, "backoff must satisfy 0 < initial_backoff_s <= max_backoff_s");
  }
  if (!bearer_token.empty() && !tls() && !IsLoopbackAddress(address)) {
    return Fail(why, "refusing to send a bearer token to " + address +
                         " in plaintext: give the TLS root certificate");
  }
  return true;
}

}  // namespace hcm::transport
