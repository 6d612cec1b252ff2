#include "sdk/floc_client.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"

namespace floc::sdk {

absl::Status ClientStatus(const grpc::Status& status, const std::string& address) {
  if (status.ok()) return absl::OkStatus();
  std::string message = status.error_message();
  if (status.error_code() == grpc::StatusCode::UNAVAILABLE) {
    message = absl::StrCat("cannot reach flocd at ", address, " (is it running?): ", message);
  } else if (status.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
    message = absl::StrCat("flocd at ", address, " did not answer in time: ", message);
  }
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()), message);
}

namespace {
grpc::ChannelArguments ClientArgs() {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  return args;
}
}  // namespace

FlocClient::FlocClient(const std::string& address, std::chrono::milliseconds timeout)
    : FlocClient(address, timeout, grpc::InsecureChannelCredentials()) {}

FlocClient::FlocClient(const std::string& address, std::chrono::milliseconds timeout,
                       std::shared_ptr<grpc::ChannelCredentials> credentials)
    : FlocClient(grpc::CreateCustomChannel(address, credentials, ClientArgs()), timeout) {
  address_ = address;
}

absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> ChannelCredentialsFor(
    const TlsFiles& tls) {
  if (!tls.enabled()) return grpc::InsecureChannelCredentials();
  if (tls.cert_file.empty() != tls.key_file.empty()) {
    return absl::InvalidArgumentError("--tls-cert and --tls-key go together (mutual TLS)");
  }
  grpc::SslCredentialsOptions ssl;
  auto read = [](const std::string& path, const char* flag, std::string* out) -> absl::Status {
    if (path.empty()) return absl::OkStatus();
    absl::StatusOr<std::string> pem = core::ReadPemFile(path, flag);
    if (!pem.ok()) return pem.status();
    *out = std::move(*pem);
    return absl::OkStatus();
  };
  if (absl::Status s = read(tls.ca_file, "--tls-ca", &ssl.pem_root_certs); !s.ok()) return s;
  if (absl::Status s = read(tls.cert_file, "--tls-cert", &ssl.pem_cert_chain); !s.ok()) return s;
  if (absl::Status s = read(tls.key_file, "--tls-key", &ssl.pem_private_key); !s.ok()) return s;
  return grpc::SslCredentials(ssl);
}

FlocClient::FlocClient(std::shared_ptr<grpc::Channel> channel, std::chrono::milliseconds timeout)
    : address_("(channel)"),
      timeout_(timeout),
      channel_(std::move(channel)),
      admin_(v1::FloorplanAdmin::NewStub(channel_)),
      localization_(v1::Localization::NewStub(channel_)),
      health_(grpc::health::v1::Health::NewStub(channel_)) {}

absl::StatusOr<bool> FlocClient::CheckHealth(const std::string& service) {
  grpc::ClientContext context;
  SetDeadline(&context);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status status = health_->Check(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
}

void FlocClient::AddToken(grpc::ClientContext* context) const {
  if (!token_.empty()) context->AddMetadata("authorization", absl::StrCat("Bearer ", token_));
}

void FlocClient::SetDeadline(grpc::ClientContext* context) const {
  AddToken(context);
  context->set_deadline(std::chrono::system_clock::now() + timeout_);
}

void FlocClient::AddSessionRouting(grpc::ClientContext* context, const std::string& session_id) {
  if (!session_id.empty()) context->AddMetadata("x-floc-session", session_id);
}

absl::Status FlocClient::Convert(const grpc::Status& status) const {
  return ClientStatus(status, address_);
}

absl::StatusOr<v1::UploadFloorplanResponse> FlocClient::UploadFloorplan(
    v1::UploadMetadata meta, const std::string& image_bytes, const std::string& yaml_bytes,
    size_t chunk_bytes) {
  chunk_bytes = std::max<size_t>(chunk_bytes, 1);
  meta.set_image_bytes(static_cast<int64_t>(image_bytes.size()));
  meta.set_yaml_bytes(static_cast<int64_t>(yaml_bytes.size()));
  grpc::ClientContext context;
  const size_t chunks = 2 + (image_bytes.size() + yaml_bytes.size()) / chunk_bytes;
  context.set_deadline(std::chrono::system_clock::now() +
                       timeout_ * static_cast<int>(std::min<size_t>(chunks, 100)));
  AddToken(&context);
  v1::UploadFloorplanResponse response;
  std::unique_ptr<grpc::ClientWriter<v1::UploadFloorplanRequest>> writer =
      admin_->UploadFloorplan(&context, &response);
  v1::UploadFloorplanRequest request;
  *request.mutable_metadata() = meta;
  bool ok = writer->Write(request);
  for (auto [part, bytes] :
       {std::pair<v1::UploadPart, const std::string*>{v1::UPLOAD_PART_ROS_YAML, &yaml_bytes},
        {v1::UPLOAD_PART_IMAGE, &image_bytes}}) {
    for (size_t off = 0; ok && off < bytes->size(); off += chunk_bytes) {
      request.Clear();
      v1::Chunk* c = request.mutable_chunk();
      c->set_part(part);
      c->set_offset(static_cast<int64_t>(off));
      c->set_data(bytes->substr(off, chunk_bytes));
      ok = writer->Write(request);
    }
  }
  writer->WritesDone();
  grpc::Status status = writer->Finish();
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::FloorplanInfo> FlocClient::GetFloorplan(const std::string& id) {
  grpc::ClientContext context;
  SetDeadline(&context);
  v1::GetFloorplanRequest request;
  request.set_id(id);
  v1::FloorplanInfo response;
  grpc::Status status = admin_->GetFloorplan(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::ListFloorplansResponse> FlocClient::ListFloorplans() {
  grpc::ClientContext context;
  SetDeadline(&context);
  v1::ListFloorplansResponse response;
  grpc::Status status = admin_->ListFloorplans(&context, v1::ListFloorplansRequest(), &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::DeleteFloorplanResponse> FlocClient::DeleteFloorplan(const std::string& id,
                                                                        bool force) {
  grpc::ClientContext context;
  SetDeadline(&context);
  v1::DeleteFloorplanRequest request;
  request.set_id(id);
  request.set_force(force);
  v1::DeleteFloorplanResponse response;
  grpc::Status status = admin_->DeleteFloorplan(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::SessionInfo> FlocClient::CreateSession(const v1::CreateSessionRequest& request) {
  grpc::ClientContext context;
  SetDeadline(&context);
  // A chosen (or resumed) id routes the create like the session's later calls.
  AddSessionRouting(&context, request.session_id());
  v1::SessionInfo response;
  grpc::Status status = localization_->CreateSession(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::SessionInfo> FlocClient::GetSession(const std::string& session_id) {
  grpc::ClientContext context;
  SetDeadline(&context);
  AddSessionRouting(&context, session_id);
  v1::GetSessionRequest request;
  request.set_session_id(session_id);
  v1::SessionInfo response;
  grpc::Status status = localization_->GetSession(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::CloseSessionResponse> FlocClient::CloseSession(const std::string& session_id) {
  grpc::ClientContext context;
  SetDeadline(&context);
  AddSessionRouting(&context, session_id);
  v1::CloseSessionRequest request;
  request.set_session_id(session_id);
  v1::CloseSessionResponse response;
  grpc::Status status = localization_->CloseSession(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<v1::GetPosteriorResponse> FlocClient::GetPosterior(const std::string& session_id,
                                                                  uint32_t max_side_px) {
  grpc::ClientContext context;
  SetDeadline(&context);
  AddSessionRouting(&context, session_id);
  v1::GetPosteriorRequest request;
  request.set_session_id(session_id);
  request.set_max_side_px(max_side_px);
  v1::GetPosteriorResponse response;
  grpc::Status status = localization_->GetPosterior(&context, request, &response);
  if (!status.ok()) return Convert(status);
  return response;
}

absl::StatusOr<std::unique_ptr<FlocClient::LocalizeStream>> FlocClient::OpenLocalize(
    const std::string& session_id, std::chrono::milliseconds stream_timeout) {
  auto stream = std::unique_ptr<LocalizeStream>(new LocalizeStream());
  stream->address_ = address_;
  AddSessionRouting(&stream->context_, session_id);
  AddToken(&stream->context_);
  stream->context_.set_deadline(std::chrono::system_clock::now() + stream_timeout);
  stream->stream_ = localization_->Localize(&stream->context_);
  if (stream->stream_ == nullptr) return absl::InternalError("cannot open the Localize stream");
  return stream;
}

FlocClient::LocalizeStream::~LocalizeStream() {
  if (!finished_ && stream_ != nullptr) {
    context_.TryCancel();
    (void)stream_->Finish();
  }
}

absl::Status FlocClient::LocalizeStream::FinalStatus() {
  finished_ = true;
  grpc::Status status = stream_->Finish();
  if (status.ok()) return absl::UnknownError("stream ended without an estimate");
  return ClientStatus(status, address_);
}

absl::Status FlocClient::LocalizeStream::Send(const v1::Frame& frame) {
  if (finished_) return absl::FailedPreconditionError("stream already finished");
  if (!stream_->Write(frame)) return FinalStatus();
  return absl::OkStatus();
}

absl::StatusOr<v1::Estimate> FlocClient::LocalizeStream::Receive() {
  if (finished_) return absl::FailedPreconditionError("stream already finished");
  v1::Estimate estimate;
  if (!stream_->Read(&estimate)) return FinalStatus();
  return estimate;
}

absl::StatusOr<v1::Estimate> FlocClient::LocalizeStream::Step(const v1::Frame& frame) {
  if (absl::Status s = Send(frame); !s.ok()) return s;
  return Receive();
}

absl::Status FlocClient::LocalizeStream::Finish() {
  if (finished_) return absl::OkStatus();
  stream_->WritesDone();
  v1::Estimate extra;
  while (stream_->Read(&extra)) {
  }
  finished_ = true;
  return ClientStatus(stream_->Finish(), address_);
}

}  // namespace floc::sdk
