// Where a transport server listens and how a client reaches it, with the security rule of the network
// interface: loopback by default; any other address only with TLS and a bearer token.
//
// These are plain configuration structs (no gRPC types): the servers and clients of transport/ take them.
#pragma once

#include <string>
#include <string_view>

namespace hcm::transport {

// The default address of `hcm serve` and `hcm client`.
inline constexpr std::string_view kDefaultAddress = "127.0.0.1:50051";

// True for "127.x.y.z:port", "localhost:port", "[::1]:port" (and the same without a port). Anything else,
// including "0.0.0.0" and "[::]", reaches beyond this host.
bool IsLoopbackAddress(std::string_view address);

// A server's listening socket.
struct ListenConfig {
  // "host:port"; port 0 picks a free port (see the server's bound_address()).
  std::string address = std::string(kDefaultAddress);
  // TLS: PEM files of the server's certificate chain and private key. Both or neither.
  std::string tls_cert_file;
  std::string tls_key_file;
  // When non-empty, every call must carry the metadata "authorization: Bearer <token>"; others are answered
  // UNAUTHENTICATED. Requires TLS (a token over plaintext could be read by anyone on the path).
  std::string bearer_token;

  bool tls() const { return !tls_cert_file.empty(); }
  // False with the reason when the address is empty or its port is not 0-65535, when only one TLS file is
  // given, when a token is set without TLS, or when the address is not loopback and TLS or the token is
  // missing ("refusing to listen on 0.0.0.0:50051 without TLS and a bearer token: ...").
  bool IsValid(std::string* why) const;
};

// How a client reaches one server.
struct Endpoint {
  std::string address = std::string(kDefaultAddress);  // "host:port"
  // TLS: the PEM file of the root certificate(s) the server's certificate must chain to. Empty = plaintext.
  std::string tls_root_cert_file;
  // The name the server certificate must carry when it differs from the address's host (tests: "localhost").
  std::string tls_server_name;
  std::string bearer_token;  // sent as "authorization: Bearer <token>" when non-empty
  // Reconnection backoff of the channel and of the stream subscriptions: the first retry after
  // initial_backoff_s, then ×1.6 per failure up to max_backoff_s.
  double initial_backoff_s = 0.1;
  double max_backoff_s = 2.0;

  bool tls() const { return !tls_root_cert_file.empty(); }
  // False with the reason when the address is empty or its port is not 1-65535, the backoff is not
  // 0 < initial <= max, or a token would be sent in plaintext beyond loopback.
  bool IsValid(std::string* why) const;
};

}  // namespace hcm::transport
