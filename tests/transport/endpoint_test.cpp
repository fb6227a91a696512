// The listening policy: loopback by default; any other address needs TLS and a bearer token, or the server
// refuses to start with a clear message.
#include "hcm/transport/endpoint.hpp"

#include <gtest/gtest.h>

#include "hcm/transport/subsystem_server.hpp"
#include "test_util.hpp"

namespace hcm::transport {
namespace {

TEST(TransportEndpoint, RecognisesLoopbackAddresses) {
  for (const char* a : {"127.0.0.1:50051", "127.1.2.3:1", "localhost:50051", "[::1]:50051", "127.0.0.1",
                        "::1", "ipv4:127.0.0.1:5"}) {
    EXPECT_TRUE(IsLoopbackAddress(a)) << a;
  }
  for (const char* a : {"0.0.0.0:50051", "[::]:50051", "192.168.1.10:50051", "line-controller:50051",
                        "127.example.com:1", "128.0.0.1:1", ""}) {
    EXPECT_FALSE(IsLoopbackAddress(a)) << a;
  }
}

TEST(TransportEndpoint, NonLoopbackListenWithoutTlsAndTokenIsInvalid) {
  ListenConfig listen;
  std::string why;
  EXPECT_TRUE(listen.IsValid(&why)) << why;  // the default is loopback
  listen.address = "0.0.0.0:50051";
  EXPECT_FALSE(listen.IsValid(&why));
  EXPECT_EQ(
      why,
      "refusing to listen on 0.0.0.0:50051 without TLS and a bearer token: only loopback addresses "
      "(127.0.0.1, localhost, [::1]) may be served in plaintext; give a certificate, a key and a token to "
      "listen beyond this host");
  listen.tls_cert_file = "cert.pem";
  listen.tls_key_file = "key.pem";
  EXPECT_FALSE(listen.IsValid(&why)) << "TLS alone is not enough";
  listen.bearer_token = "secret";
  EXPECT_TRUE(listen.IsValid(&why)) << why;
  listen.tls_key_file.clear();
  EXPECT_FALSE(listen.IsValid(&why));
  EXPECT_EQ(why, "TLS needs both a certificate file and a key file (got only the certificate)");
  ListenConfig plaintext_token;
  plaintext_token.bearer_token = "secret";
  EXPECT_FALSE(plaintext_token.IsValid(&why));
  EXPECT_NE(why.find("a bearer token needs TLS"), std::string::npos);
}

// Issue: `--listen 127.0.0.1:99999` listened on 34463 (the port wrapped around).
TEST(TransportEndpoint, PortsOutsideTheirRangeAreInvalid) {
  ListenConfig listen;
  Endpoint endpoint;
  std::string why;
  for (const char* a :
       {"127.0.0.1:99999", "127.0.0.1:65536", "127.0.0.1:-1", "127.0.0.1:5x", "[::1]:123456", "localhost:"}) {
    listen.address = a;
    EXPECT_FALSE(listen.IsValid(&why)) << a;
    endpoint.address = a;
    EXPECT_FALSE(endpoint.IsValid(&why)) << a;
  }
  listen.address = "127.0.0.1:99999";
  EXPECT_FALSE(listen.IsValid(&why));
  EXPECT_EQ(why, "'127.0.0.1:99999': the port must be a number from 0 to 65535, got '99999'");
  endpoint.address = "127.0.0.1:0";
  EXPECT_FALSE(endpoint.IsValid(&why));
  EXPECT_EQ(why, "'127.0.0.1:0': the port must be a number from 1 to 65535, got '0'");
  for (const char* a : {"127.0.0.1:0", "127.0.0.1:65535", "[::1]:1", "localhost:50051"}) {
    listen.address = a;
    EXPECT_TRUE(listen.IsValid(&why)) << a << ": " << why;
  }
  for (const char* a :
       {"127.0.0.1:1", "127.0.0.1:65535", "[::1]:50051", "dns:///localhost:50051", "unix:/tmp/s"}) {
    endpoint.address = a;
    EXPECT_TRUE(endpoint.IsValid(&why)) << a << ": " << why;
  }
}

TEST(TransportEndpoint, ServerRefusesToStartOnANonLoopbackAddressWithoutTls) {
  testing::FakeWorkDetection local;
  SubsystemServerConfig config;
  config.listen.address = "0.0.0.0:0";
  SubsystemServer server(config, {.work_detection = &local});
  std::string why;
  EXPECT_FALSE(server.Start(&why));
  EXPECT_NE(why.find("refusing to listen on 0.0.0.0:0 without TLS and a bearer token"), std::string::npos)
      << why;
  EXPECT_EQ(server.bound_address(), "");
}

TEST(TransportEndpoint, ClientRefusesToSendATokenInPlaintextBeyondLoopback) {
  Endpoint e;
  std::string why;
  EXPECT_TRUE(e.IsValid(&why)) << why;
  e.address = "10.0.0.5:50051";
  e.bearer_token = "secret";
  EXPECT_FALSE(e.IsValid(&why));
  EXPECT_EQ(why,
            "refusing to send a bearer token to 10.0.0.5:50051 in plaintext: give the TLS root certificate");
  e.initial_backoff_s = 0;
  e.bearer_token.clear();
  EXPECT_FALSE(e.IsValid(&why));
  EXPECT_EQ(why, "backoff must satisfy 0 < initial_backoff_s <= max_backoff_s");
}

}  // namespace
}  // namespace hcm::transport
