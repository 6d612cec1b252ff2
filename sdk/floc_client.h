// A synchronous client for the floc.v1 services with a deadline on every
// call, used by the `floc` CLI, the integration tests and the benchmark.
// Errors come back as absl::Status with the server's code and message;
// connection failures are UNAVAILABLE / DEADLINE_EXCEEDED with a message
// that names the address.
// Thread-safety: FlocClient is thread-safe (gRPC stubs are); a
// LocalizeStream is used by one thread at a time.
#ifndef FLOC_SDK_FLOC_CLIENT_H_
#define FLOC_SDK_FLOC_CLIENT_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "floc/v1/floorplan_admin.grpc.pb.h"
#include "floc/v1/localization.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace floc::sdk {

// PEM files for a TLS connection. All empty = plaintext. ca_file: the CA
// that signed the server's certificate (empty with TLS = the system roots);
// cert_file + key_file: this client's certificate, for servers that require
// mutual TLS.
struct TlsFiles {
  std::string ca_file, cert_file, key_file;
  bool enabled() const { return !ca_file.empty() || !cert_file.empty() || !key_file.empty(); }
};

// Channel credentials for 'tls': InvalidArgument naming a file that cannot be
// read, or a certificate without its key (or the reverse).
absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> ChannelCredentialsFor(
    const TlsFiles& tls);

class FlocClient {
 public:
  // 'address' host:port; 'timeout' applies to every unary call (and, times
  // the number of chunks, to uploads).
  FlocClient(const std::string& address, std::chrono::milliseconds timeout);
  // The same over 'credentials' (ChannelCredentialsFor).
  FlocClient(const std::string& address, std::chrono::milliseconds timeout,
             std::shared_ptr<grpc::ChannelCredentials> credentials);
  explicit FlocClient(std::shared_ptr<grpc::Channel> channel,
                      std::chrono::milliseconds timeout = std::chrono::seconds(30));

  // Uploads 'image_bytes' (+ 'yaml_bytes' for ROS maps) in 'chunk_bytes'
  // chunks after 'meta' (whose sizes are filled in here).
  absl::StatusOr<v1::UploadFloorplanResponse> UploadFloorplan(v1::UploadMetadata meta,
                                                              const std::string& image_bytes,
                                                              const std::string& yaml_bytes = "",
                                                              size_t chunk_bytes = 1 << 20);
  absl::StatusOr<v1::FloorplanInfo> GetFloorplan(const std::string& id);
  absl::StatusOr<v1::ListFloorplansResponse> ListFloorplans();
  absl::StatusOr<v1::DeleteFloorplanResponse> DeleteFloorplan(const std::string& id, bool force);

  absl::StatusOr<v1::SessionInfo> CreateSession(const v1::CreateSessionRequest& request);
  absl::StatusOr<v1::SessionInfo> GetSession(const std::string& session_id);
  absl::StatusOr<v1::CloseSessionResponse> CloseSession(const std::string& session_id);
  absl::StatusOr<v1::GetPosteriorResponse> GetPosterior(const std::string& session_id,
                                                        uint32_t max_side_px = 0);

  // A Localize stream bound to one session (sent as x-floc-session).
  class LocalizeStream {
   public:
    ~LocalizeStream();  // cancels if not finished
    // Sends one frame and waits for its estimate (lock-step).
    absl::StatusOr<v1::Estimate> Step(const v1::Frame& frame);
    // Sends without waiting / waits for the next estimate (pipelined use).
    absl::Status Send(const v1::Frame& frame);
    absl::StatusOr<v1::Estimate> Receive();
    // Half-closes and returns the stream's final status.
    absl::Status Finish();

   private:
    friend class FlocClient;
    LocalizeStream() = default;
    absl::Status FinalStatus();
    grpc::ClientContext context_;
    std::unique_ptr<grpc::ClientReaderWriter<v1::Frame, v1::Estimate>> stream_;
    std::string address_;
    bool finished_ = false;
  };
  // 'stream_timeout' bounds the whole stream.
  absl::StatusOr<std::unique_ptr<LocalizeStream>> OpenLocalize(
      const std::string& session_id, std::chrono::milliseconds stream_timeout);

  // grpc.health.v1.Health/Check for 'service' ("" = the whole server).
  // Returns true when SERVING.
  absl::StatusOr<bool> CheckHealth(const std::string& service = "");

  const std::string& address() const { return address_; }
  std::shared_ptr<grpc::Channel> channel() const { return channel_; }
  // Sends "authorization: Bearer <token>" on every call from now on ("" =
  // none). Not thread-safe against calls in flight: set it before use.
  void set_token(std::string token) { token_ = std::move(token); }

 private:
  // The per-call deadline and the bearer token.
  void SetDeadline(grpc::ClientContext* context) const;
  void AddToken(grpc::ClientContext* context) const;
  // x-floc-session metadata on every call about one session, so a proxy
  // that hashes it routes them all to the session's replica.
  static void AddSessionRouting(grpc::ClientContext* context, const std::string& session_id);
  absl::Status Convert(const grpc::Status& status) const;

  std::string address_;
  std::string token_;
  std::chrono::milliseconds timeout_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::FloorplanAdmin::Stub> admin_;
  std::unique_ptr<v1::Localization::Stub> localization_;
  std::unique_ptr<grpc::health::v1::Health::Stub> health_;
};

// Maps a gRPC status to absl, adding a hint for connection errors.
absl::Status ClientStatus(const grpc::Status& status, const std::string& address);

}  // namespace floc::sdk

#endif  // FLOC_SDK_FLOC_CLIENT_H_
