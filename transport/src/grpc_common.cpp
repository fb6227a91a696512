#include "grpc_common.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/x509.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

namespace hi = hcm::interface;

namespace hcm::transport::detail {
namespace {

bool ReadFile(const std::string& path, std::string* out, std::string* why) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (why) *why = "cannot read '" + path + "'";
    return false;
  }
  std::ostringstream text;
  text << in.rdbuf();
  *out = text.str();
  return true;
}

// gRPC reads a bad key or certificate only when the server starts and then just fails to listen; OpenSSL
// says which file is wrong.
bool CheckServerKeyPair(const ListenConfig& listen, const std::string& key_pem, const std::string& cert_pem,
                        std::string* why) {
  const auto fail = [&](std::string text) {
    ERR_clear_error();
    if (why) *why = std::move(text);
    return false;
  };
  using Bio = std::unique_ptr<BIO, decltype(&BIO_free)>;
  // No passphrase prompt: an encrypted key cannot be used by an unattended server.
  pem_password_cb* no_passphrase = [](char*, int, int, void*) { return 0; };
  Bio key_bio(BIO_new_mem_buf(key_pem.data(), static_cast<int>(key_pem.size())), &BIO_free);
  std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)> key(
      PEM_read_bio_PrivateKey(key_bio.get(), nullptr, no_passphrase, nullptr), &EVP_PKEY_free);
  if (!key) {
    return fail("the TLS key file '" + listen.tls_key_file +
                "' holds no usable PEM private key (not PEM, damaged, or encrypted)");
  }
  Bio cert_bio(BIO_new_mem_buf(cert_pem.data(), static_cast<int>(cert_pem.size())), &BIO_free);
  std::unique_ptr<X509, decltype(&X509_free)> cert(
      PEM_read_bio_X509(cert_bio.get(), nullptr, nullptr, nullptr), &X509_free);
  if (!cert) return fail("the TLS certificate file '" + listen.tls_cert_file + "' holds no PEM certificate");
  if (X509_check_private_key(cert.get(), key.get()) != 1) {
    return fail("the TLS key '" + listen.tls_key_file + "' does not belong to the certificate '" +
                listen.tls_cert_file + "'");
  }
  return true;
}

int Millis(double seconds) { return static_cast<int>(std::lround(seconds * 1000.0)); }

// Constant-time comparison so that the token cannot be guessed byte by byte from response times.
bool SameSecret(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  const size_t n = std::min(a.size(), b.size());
  for (size_t i = 0; i < n; ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeChannel(const Endpoint& endpoint, std::string* why) {
  grpc::ChannelArguments args;
  // Only the backoff between attempts is ours. GRPC_ARG_MIN_RECONNECT_BACKOFF_MS is left at gRPC's default
  // (20 s) because gRPC core also uses it as the minimum time a connection attempt may take: at 100 ms, a
  // TCP + HTTP/2 handshake on a loaded machine (50 clients connecting at once) timed out before the server's
  // SETTINGS frame and the call failed UNAVAILABLE. An attempt that fails at once (connection refused) is
  // still retried after the initial backoff.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, Millis(endpoint.initial_backoff_s));
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, Millis(endpoint.max_backoff_s));
  std::shared_ptr<grpc::ChannelCredentials> credentials;
  if (endpoint.tls()) {
    grpc::SslCredentialsOptions options;
    if (!ReadFile(endpoint.tls_root_cert_file, &options.pem_root_certs, why)) return nullptr;
    credentials = grpc::SslCredentials(options);
    if (!endpoint.tls_server_name.empty()) args.SetSslTargetNameOverride(endpoint.tls_server_name);
  } else {
    credentials = grpc::InsecureChannelCredentials();
  }
  return grpc::CreateCustomChannel(endpoint.address, credentials, args);
}

std::unique_ptr<grpc::Server> StartServer(const ListenConfig& listen,
                                          const std::vector<grpc::Service*>& services, std::string* bound,
                                          std::string* why) {
  if (!listen.IsValid(why)) return nullptr;
  std::shared_ptr<grpc::ServerCredentials> credentials;
  if (listen.tls()) {
    grpc::SslServerCredentialsOptions::PemKeyCertPair pair;
    if (!ReadFile(listen.tls_key_file, &pair.private_key, why)) return nullptr;
    if (!ReadFile(listen.tls_cert_file, &pair.cert_chain, why)) return nullptr;
    if (!CheckServerKeyPair(listen, pair.private_key, pair.cert_chain, why)) return nullptr;
    grpc::SslServerCredentialsOptions options;
    options.pem_key_cert_pairs.push_back(std::move(pair));
    credentials = grpc::SslServerCredentials(options);
  } else {
    credentials = grpc::InsecureServerCredentials();
  }
  grpc::ServerBuilder builder;
  int port = 0;
  builder.AddListeningPort(listen.address, credentials, &port);
  // Streams are long-lived: let the sync server grow its thread pool rather than queue new calls.
  builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MAX_POLLERS, 4);
  for (grpc::Service* service : services) builder.RegisterService(service);
  std::unique_ptr<grpc::Server> server = builder.BuildAndStart();
  if (!server || port == 0) {
    if (why)
      *why = "cannot listen on " + listen.address + " (address in use, or not an address of this host)";
    return nullptr;
  }
  const std::string& a = listen.address;
  const size_t colon = a.rfind(':');
  const bool has_port = colon != std::string::npos && (a.front() != '[' || a.find(']') < colon);
  *bound = (has_port ? a.substr(0, colon) : a) + ":" + std::to_string(port);
  return server;
}

grpc::Status CheckAuth(const grpc::ServerContext& context, const std::string& token) {
  if (token.empty()) return grpc::Status::OK;
  const auto& metadata = context.client_metadata();
  auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return {grpc::StatusCode::UNAUTHENTICATED, "missing 'authorization: Bearer <token>' metadata"};
  }
  const std::string_view value(it->second.data(), it->second.size());
  constexpr std::string_view kPrefix = "Bearer ";
  if (!value.starts_with(kPrefix) || !SameSecret(value.substr(kPrefix.size()), token)) {
    return {grpc::StatusCode::UNAUTHENTICATED, "the bearer token was not accepted"};
  }
  return grpc::Status::OK;
}

void PrepareContext(grpc::ClientContext& context, const Endpoint& endpoint, double timeout_s) {
  if (!endpoint.bearer_token.empty()) context.AddMetadata("authorization", "Bearer " + endpoint.bearer_token);
  const double t = std::isfinite(timeout_s) ? std::max(0.0, timeout_s) : 3600.0;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::microseconds(static_cast<long long>(std::min(t, 3.0e6) * 1e6)));
}

namespace {

// The watcher of CancelWatch: never destroyed (its thread may outlive static destruction otherwise).
class Canceller {
 public:
  static Canceller& Get() {
    static Canceller* instance = new Canceller();
    return *instance;
  }
  std::uint64_t Add(grpc::ClientContext* context, const hi::CancellationToken& token) {
    std::lock_guard lock(mutex_);
    const std::uint64_t id = ++next_;
    watched_.emplace(id, Watched{context, token});
    if (!thread_.joinable()) thread_ = std::thread([this] { Loop(); });
    cv_.notify_all();
    return id;
  }
  void Remove(std::uint64_t id) {
    std::lock_guard lock(mutex_);
    watched_.erase(id);
  }

 private:
  struct Watched {
    grpc::ClientContext* context;
    hi::CancellationToken token;
  };
  void Loop() {
    std::unique_lock lock(mutex_);
    while (true) {
      cv_.wait(lock, [&] { return !watched_.empty(); });
      for (auto& [id, w] : watched_) {
        if (w.token.cancelled()) w.context->TryCancel();  // under the lock: the context is still alive
      }
      cv_.wait_for(lock, std::chrono::milliseconds(2));
    }
  }
  std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::uint64_t, Watched> watched_;
  std::uint64_t next_ = 0;
  std::thread thread_;
};

}  // namespace

CancelWatch::CancelWatch(grpc::ClientContext& context, const hi::CancellationToken& token)
    : id_(Canceller::Get().Add(&context, token)) {}
CancelWatch::~CancelWatch() { Canceller::Get().Remove(id_); }

double RemainingSeconds(const grpc::ServerContext& context) {
  const auto deadline = context.deadline();
  if (deadline == std::chrono::system_clock::time_point::max()) return 3600.0;
  const double left = std::chrono::duration<double>(deadline - std::chrono::system_clock::now()).count();
  return std::clamp(left, 0.0, 3600.0);
}

grpc::Status InvalidArgument(const hi::ValidationReport& report) {
  hi::ValidationReport errors;
  for (const hi::Problem& p : report.problems) {
    if (p.severity == hi::Problem::Severity::kError) errors.problems.push_back(p);
  }
  std::string text = errors.ToString();
  if (!text.empty() && text.back() == '\n') text.pop_back();
  return {grpc::StatusCode::INVALID_ARGUMENT, text};
}

grpc::Status ToGrpc(const hi::CallStatus& status) {
  using C = hi::CallStatus::Code;
  switch (status.code) {
    case C::kOk:
      return grpc::Status::OK;
    case C::kInvalidArgument:
      return {grpc::StatusCode::INVALID_ARGUMENT, status.message};
    case C::kNotFound:
      return {grpc::StatusCode::NOT_FOUND, status.message};
    case C::kFailed:
      return {grpc::StatusCode::FAILED_PRECONDITION, status.message};
    case C::kTimeout:
      return {grpc::StatusCode::DEADLINE_EXCEEDED, status.message};
    case C::kUnavailable:
      return {grpc::StatusCode::UNAVAILABLE, status.message};
    case C::kCancelled:
      return {grpc::StatusCode::CANCELLED, status.message};
    case C::kInternal:
      return {grpc::StatusCode::INTERNAL, status.message};
  }
  return {grpc::StatusCode::INTERNAL, status.message};
}

hi::CallStatus FromGrpc(const grpc::Status& status, const std::string& who, double timeout_s,
                        bool caller_cancelled) {
  using C = hi::CallStatus::Code;
  const std::string detail = status.error_message();
  switch (status.error_code()) {
    case grpc::StatusCode::OK:
      return hi::CallStatus::Ok();
    case grpc::StatusCode::DEADLINE_EXCEEDED: {
      std::ostringstream text;
      text << who << " timed out: no answer within " << timeout_s << " s";
      return hi::CallStatus::Error(C::kTimeout, text.str());
    }
    case grpc::StatusCode::UNAVAILABLE:
      return hi::CallStatus::Error(C::kUnavailable, who + " is unavailable: " + detail);
    case grpc::StatusCode::CANCELLED:
      if (caller_cancelled) return hi::CallStatus::Error(C::kCancelled, "cancelled by the caller");
      return hi::CallStatus::Error(C::kUnavailable, who +
                                                        " is unavailable: the call was cancelled by the "
                                                        "server (shutting down?): " +
                                                        detail);
    case grpc::StatusCode::UNAUTHENTICATED:
    case grpc::StatusCode::PERMISSION_DENIED:
      return hi::CallStatus::Error(C::kUnavailable, who + " refused the call: unauthenticated: " + detail);
    case grpc::StatusCode::UNIMPLEMENTED:
      return hi::CallStatus::Error(C::kUnavailable, who + " does not serve this subsystem: " + detail);
    case grpc::StatusCode::INVALID_ARGUMENT:
      return hi::CallStatus::Error(C::kInvalidArgument, who + " rejected the request: " + detail);
    case grpc::StatusCode::NOT_FOUND:
      return hi::CallStatus::Error(C::kNotFound, who + ": " + detail);
    case grpc::StatusCode::FAILED_PRECONDITION:
      return hi::CallStatus::Error(C::kFailed, who + ": " + detail);
    default:
      break;
  }
  return hi::CallStatus::Error(C::kInternal, who + " failed: " + detail);
}

}  // namespace hcm::transport::detail
