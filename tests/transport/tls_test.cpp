// TLS + bearer token on a loopback listener, with a self-signed certificate made by openssl in the test:
// an unauthenticated call is refused, a call with the token succeeds, a plaintext client cannot connect.
#include <gtest/gtest.h>

#include <cstdlib>

#include "hcm/transport/function_client.hpp"
#include "hcm/transport/function_server.hpp"
#include "hcm/transport/remote_subsystems.hpp"
#include "hcm/transport/subsystem_server.hpp"
#include "test_util.hpp"

namespace hi = hcm::interface;

namespace hcm::transport {
namespace {

using namespace hcm::transport::testing;
using Code = hi::CallStatus::Code;

class TransportTls : public ::testing::Test {
 protected:
  void SetUp() override {
    cert_ = dir_.file("cert.pem");
    key_ = dir_.file("key.pem");
    const std::string command =
        "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
        "-addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " +
        key_ + " -out " + cert_ + " > " + dir_.file("openssl.log") + " 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << "openssl failed: " << command;
    SubsystemServerConfig config;
    config.listen.address = "127.0.0.1:0";
    config.listen.tls_cert_file = cert_;
    config.listen.tls_key_file = key_;
    config.listen.bearer_token = "s3cret-token";
    server_ = std::make_unique<SubsystemServer>(config, SubsystemPorts{.work_detection = &local_});
    std::string why;
    ASSERT_TRUE(server_->Start(&why)) << why;
  }

  RemoteConfig Client(const std::string& token, bool tls = true) const {
    RemoteConfig c;
    c.endpoint.address = server_->bound_address();
    if (tls) {
      c.endpoint.tls_root_cert_file = cert_;
      c.endpoint.tls_server_name = "localhost";
    }
    c.endpoint.bearer_token = token;
    return c;
  }

  static hi::CallOptions Timeout(double s) {
    hi::CallOptions o;
    o.timeout_s = s;
    return o;
  }

  TempDir dir_;
  std::string cert_, key_;
  FakeWorkDetection local_;
  std::unique_ptr<SubsystemServer> server_;
};

TEST_F(TransportTls, CallWithTheTokenSucceeds) {
  RemoteWorkDetection remote(Client("s3cret-token"));
  auto result = remote.RecognizeWorkpieces(2, Box(), Timeout(10));
  ASSERT_TRUE(result.ok()) << result.status.message;
  EXPECT_EQ(*result.value, Detections());
}

TEST_F(TransportTls, UnauthenticatedCallIsRefused) {
  RemoteWorkDetection no_token(Client(""));
  auto result = no_token.RecognizeWorkpieces(2, Box(), Timeout(10));
  EXPECT_EQ(result.status.code, Code::kUnavailable);
  EXPECT_NE(result.status.message.find("refused the call: unauthenticated: missing 'authorization: Bearer "
                                       "<token>' metadata"),
            std::string::npos)
      << result.status.message;

  RemoteWorkDetection wrong_token(Client("guess"));
  result = wrong_token.RecognizeWorkpieces(2, Box(), Timeout(10));
  EXPECT_EQ(result.status.code, Code::kUnavailable);
  EXPECT_NE(result.status.message.find("the bearer token was not accepted"), std::string::npos)
      << result.status.message;
  EXPECT_EQ(local_.calls, 0) << "refused calls never reach the port";
}

TEST_F(TransportTls, PlaintextClientCannotTalkToATlsListener) {
  RemoteWorkDetection plaintext(Client("", false));
  auto result = plaintext.RecognizeWorkpieces(2, Box(), Timeout(2));
  EXPECT_EQ(result.status.code, Code::kUnavailable) << result.status.message;
  EXPECT_EQ(local_.calls, 0);
}

TEST_F(TransportTls, FunctionServerChecksTheTokenToo) {
  FunctionServerConfig config;
  config.listen.address = "127.0.0.1:0";
  config.listen.tls_cert_file = cert_;
  config.listen.tls_key_file = key_;
  config.listen.bearer_token = "s3cret-token";
  config.journal_path = dir_.file("journal");
  FunctionServer server(config);
  // A port that must never be reached by an unauthenticated call.
  struct Port final : hi::ManipulationFunctionPort {
    hi::CommandReception SendWorkCommand(const hi::WorkCommand&) override {
      ++calls;
      return {};
    }
    std::atomic<int> calls{0};
  } port;
  std::string why;
  ASSERT_TRUE(server.Start(port, &why)) << why;
  Endpoint endpoint;
  endpoint.address = server.bound_address();
  endpoint.tls_root_cert_file = cert_;
  endpoint.tls_server_name = "localhost";
  FunctionClient anonymous(endpoint);
  auto refused = anonymous.Send(Command(1), Timeout(10));
  EXPECT_EQ(refused.status.code, Code::kUnavailable);
  EXPECT_NE(refused.status.message.find("unauthenticated"), std::string::npos) << refused.status.message;
  EXPECT_EQ(port.calls, 0);
  endpoint.bearer_token = "s3cret-token";
  FunctionClient authorised(endpoint);
  auto accepted = authorised.Send(Command(1), Timeout(10));
  ASSERT_TRUE(accepted.ok()) << accepted.status.message;
  EXPECT_EQ(port.calls, 1);
}

}  // namespace
}  // namespace hcm::transport
