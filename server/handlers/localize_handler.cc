#include "server/handlers/localize_handler.h"

#include <grpcpp/impl/codegen/proto_utils.h>
#include <spdlog/spdlog.h>

#include <optional>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "server/conversions.h"
#include "server/motion_carry.h"
#include "server/status_util.h"
#include "server/stream_registry.h"

namespace floc::server {
namespace {

constexpr char kMethod[] = "Localize";

void EstimateToProto(const FrameResult& r, v1::Estimate* out) {
  out->Clear();
  out->set_sequence(r.sequence);
  out->set_timestamp_s(r.timestamp_s);
  ToProto(r.result.estimate, out);
  v1::StageTimings* t = out->mutable_timings();
  ToProto(r.result.timings, t);
  t->set_queue_ms(r.queue_ms);
  t->set_decode_ms(r.decode_ms);
  t->set_rays_ms(r.rays_ms);
  t->set_total_ms(r.total_ms);
  out->set_floorplan_version(r.floorplan_version);
  out->set_model_version(r.model_version);
  if (r.observation_model.has_value()) out->set_observation_model(ToProto(*r.observation_model));
  out->set_observation_fallback(r.observation_fallback);
}

// The answer to a frame skipped because the worker queue was full.
void DroppedToProto(uint64_t sequence, double timestamp_s, int dropped, v1::Estimate* out) {
  out->Clear();
  out->set_sequence(sequence);
  out->set_timestamp_s(timestamp_s);
  out->set_disposition(v1::FRAME_DISPOSITION_DROPPED_BUSY);
  out->set_disposition_detail(absl::StrCat(
      "dropped: server busy (the worker queue is full, workers.queue_capacity); the session did "
      "not see this frame and its relative_pose is carried into the next processed frame (",
      dropped, " dropped in a row)"));
}

// State machine (all under mu_):
//   reading_     a StartRead is outstanding
//   processing_  a frame is on the worker pool
//   writing_     a StartWrite is outstanding
//   pending_     a validated frame waiting for the worker (read-ahead)
//   starting_    Start* calls decided under the lock but not yet returned
//                (and the constructor, while it registers the stream)
//   drain_status_ the server is draining: no more frames are read; the
//                frame in work is still answered, then the stream finishes
//                with this status
// Finish is called exactly once, only when nothing is processing or being
// written or started, so the worker never touches a finished reactor.
//
// The stream is raw bytes (the service's Localize is a raw callback method)
// so that a message that is not a valid Frame ends the stream with
// INVALID_ARGUMENT; with typed reads gRPC reports it as a plain end of
// stream, and the client would see OK and no estimate.
class LocalizeReactor : public grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>,
                        public StreamRegistry::Stream {
 public:
  LocalizeReactor(const HandlerContext& ctx, grpc::CallbackServerContext* context)
      : ctx_(ctx), context_(context) {
    const auto& md = context->client_metadata();
    auto it = md.find(kSessionMetadataKey);
    {
      absl::MutexLock lock(&mu_);
      // The services authorized this call against these tokens.
      principal_ = PrincipalOf(ctx_, context);
      if (ctx_.auth != nullptr) auth_generation_ = ctx_.auth->generation();
      if (it != md.end()) session_id_ = std::string(it->second.data(), it->second.size());
      ++starting_;  // a Drain() during registration must not finish us yet
    }
    // Outside mu_: the registry's lock comes first (stream_registry.h).
    registered_ = ctx_.streams != nullptr && ctx_.streams->Add(this);
    Actions a;
    {
      absl::MutexLock lock(&mu_);
      --starting_;
      if (ctx_.streams != nullptr && !registered_) {
        Fail(DrainingStatus());
      } else if (ctx_.sessions == nullptr) {
        Fail(grpc::Status(grpc::StatusCode::INTERNAL, "no session manager"));
      } else {
        a.read = StartReadLocked();
      }
      a.finish = DecideFinishLocked();
    }
    Act(a);
  }

  void OnReadDone(bool ok) override {
    Actions a;
    {
      absl::MutexLock lock(&mu_);
      reading_ = false;
      if (!ok) {
        read_closed_ = true;  // client half-close, or cancellation
      } else if (!done_ && !drain_status_.has_value()) {
        ++frames_read_;
        std::string id;
        absl::StatusOr<FrameInput> input = ParseFrame(&id);
        if (input.ok() && ctx_.auth != nullptr) input = RecheckTokenLocked(std::move(input));
        if (input.ok() && ctx_.auth != nullptr && id != owner_checked_) {
          // Once per stream (a stream serves one session): another
          // principal's session is NOT_FOUND, as an unknown one.
          if (absl::Status s = ctx_.sessions->CheckOwner(id, principal_); !s.ok()) {
            input = s;
          } else {
            owner_checked_ = id;
          }
        }
        if (!input.ok()) {
          Fail(ToGrpcStatus(input.status()));
        } else {
          session_id_ = id;
          if (!processing_ && !writing_ && !pending_.has_value()) {
            a.write = Dispatch(std::move(*input));
          } else {
            pending_ = std::move(*input);
          }
          // Read ahead only while nothing waits: at most one frame is held.
          if (!pending_.has_value()) a.read = StartReadLocked();
        }
      }
      a.finish = DecideFinishLocked();
    }
    Act(a);
  }

  void OnWriteDone(bool ok) override {
    Actions a;
    {
      absl::MutexLock lock(&mu_);
      writing_ = false;
      if (!ok) {
        Fail(grpc::Status(grpc::StatusCode::CANCELLED, "client went away"));
      } else if (pending_.has_value() && !done_) {
        FrameInput next = std::move(*pending_);
        pending_.reset();
        a.write = Dispatch(std::move(next));
        a.read = StartReadLocked();
      }
      a.finish = DecideFinishLocked();
    }
    Act(a);
  }

  void OnCancel() override {
    Actions a;
    {
      absl::MutexLock lock(&mu_);
      Fail(grpc::Status::CANCELLED);
      a.finish = DecideFinishLocked();
    }
    Act(a);
  }

  void OnDone() override {
    RecordRpc(ctx_, kMethod, final_status_);
    if (registered_) ctx_.streams->Remove(this);
    delete this;
  }

  bool BeginDrain(const grpc::Status& status) override {
    absl::MutexLock lock(&mu_);
    if (finished_ || done_) return false;
    drain_status_ = status;
    pending_.reset();  // read ahead, never shown to the session
    std::optional<grpc::Status> finish = DecideFinishLocked();
    if (!finish.has_value()) return false;  // the frame in work finishes it
    drain_finish_ = *finish;
    return true;
  }

  void FinishDrained() override {
    grpc::Status status;
    {
      absl::MutexLock lock(&mu_);
      status = drain_finish_;
    }
    Finish(status);
  }

 private:
  struct Actions {
    bool read = false;
    bool write = false;
    std::optional<grpc::Status> finish;
  };

  // Parses the raw message just read and converts it (FrameFromProto).
  absl::StatusOr<FrameInput> ParseFrame(std::string* id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    v1::Frame frame;
    if (!grpc::SerializationTraits<v1::Frame>::Deserialize(&read_buf_, &frame).ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("message ", frames_read_,
                       " of the stream is not a valid floc.v1.Frame protobuf (malformed or "
                       "truncated bytes)"));
    }
    return FrameFromProto(&frame, session_id_, ctx_.options, id);
  }

  bool StartReadLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (done_ || read_closed_ || reading_ || drain_status_.has_value()) return false;
    reading_ = true;
    ++starting_;
    return true;
  }

  void Fail(grpc::Status status) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (done_) return;
    done_ = true;
    final_status_ = std::move(status);
    pending_.reset();
  }

  std::optional<grpc::Status> DecideFinishLocked() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    if (finished_ || processing_ || writing_ || starting_ > 0) return std::nullopt;
    const bool drained = read_closed_ && !pending_.has_value();
    if (!done_ && !drained && drain_status_.has_value()) Fail(*drain_status_);
    if (!done_ && !drained) return std::nullopt;
    finished_ = true;
    return final_status_;
  }

  // Runs the Start*/Finish calls decided under the lock, outside it (gRPC
  // may run a reaction inline).
  void Act(const Actions& a) {
    if (a.read) StartRead(&read_buf_);
    if (a.write) StartWrite(&write_buf_);
    std::optional<grpc::Status> finish = a.finish;
    if (a.read || a.write) {
      absl::MutexLock lock(&mu_);
      starting_ -= (a.read ? 1 : 0) + (a.write ? 1 : 0);
      if (!finish.has_value()) finish = DecideFinishLocked();
    }
    if (finish.has_value()) Finish(*finish);
  }

  // Hands the frame to the worker pool. When the queue is full the frame is
  // answered DROPPED_BUSY instead (overload costs that frame, not the
  // stream): returns true when that answer must be written.
  bool Dispatch(FrameInput input) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const MotionCarry::Motion own = input.relative_pose;
    const uint64_t sequence = input.sequence;
    const double timestamp_s = input.timestamp_s;
    input.relative_pose = carry_.Apply(own);
    processing_ = true;
    const std::string id = session_id_;
    const bool accepted = ctx_.pool->TrySchedule(
        [this, id, input = std::move(input)]() mutable { Work(id, std::move(input)); });
    if (accepted) {
      carry_.Clear();
      return false;
    }
    processing_ = false;
    if (ctx_.metrics != nullptr) ctx_.metrics->WorkerRejected();
    carry_.Drop(own);
    v1::Estimate dropped;
    DroppedToProto(sequence, timestamp_s, carry_.dropped(), &dropped);
    SerializeEstimate(dropped);
    writing_ = true;
    ++starting_;
    return true;
  }

  void Work(const std::string& id, FrameInput input) {
    const ObservationKind kind = KindOf(input.observation);
    absl::StatusOr<FrameResult> result = ctx_.sessions->ProcessFrame(id, input);
    if (result.ok() && ctx_.metrics != nullptr)
      ctx_.metrics->RecordFrame(ObservationKindName(kind), *result);
    Actions a;
    {
      absl::MutexLock lock(&mu_);
      processing_ = false;
      if (!result.ok()) {
        Fail(ToGrpcStatus(result.status()));
      } else if (!done_) {
        v1::Estimate estimate;
        EstimateToProto(*result, &estimate);
        if (ctx_.resume != nullptr) {
          estimate.set_resume_token(
              ctx_.resume->Sign(ResumeStateAfter(id, principal_, *result, absl::Now())));
        }
        SerializeEstimate(estimate);
        writing_ = true;
        ++starting_;
        a.write = true;
      }
      a.finish = DecideFinishLocked();
    }
    Act(a);
  }

  void SerializeEstimate(const v1::Estimate& estimate) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    write_buf_.Clear();  // the previous write is done; the writer needs an empty buffer
    bool own_buffer = false;
    // Serializing a message we built cannot fail short of memory exhaustion.
    (void)grpc::SerializationTraits<v1::Estimate>::Serialize(estimate, &write_buf_, &own_buffer);
  }

  // After a token reload, authorizes the stream's token again before its
  // next frame: a revoked token (or one that lost the localize role) ends
  // the stream with that status; a token now of another principal must own
  // the session anew.
  absl::StatusOr<FrameInput> RecheckTokenLocked(absl::StatusOr<FrameInput> input)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    const uint64_t generation = ctx_.auth->generation();
    if (generation == auth_generation_) return input;
    Principal p;
    const grpc::Status s =
        ctx_.auth->Authorize(context_->client_metadata(), Role::kLocalize, "Localize", &p);
    if (!s.ok()) {
      return absl::Status(static_cast<absl::StatusCode>(s.error_code()), s.error_message());
    }
    auth_generation_ = generation;
    if (p.name != principal_) {
      principal_ = p.name;
      owner_checked_.clear();
    }
    return input;
  }

  const HandlerContext& ctx_;
  grpc::CallbackServerContext* const context_;  // valid until OnDone
  absl::Mutex mu_;
  std::string session_id_ ABSL_GUARDED_BY(mu_);
  grpc::ByteBuffer read_buf_;   // owned by the outstanding read
  grpc::ByteBuffer write_buf_;  // owned by the outstanding write
  uint64_t frames_read_ ABSL_GUARDED_BY(mu_) = 0;
  std::optional<FrameInput> pending_ ABSL_GUARDED_BY(mu_);
  MotionCarry carry_ ABSL_GUARDED_BY(mu_);  // odometry of frames dropped since the last dispatched
  bool reading_ ABSL_GUARDED_BY(mu_) = false;
  bool processing_ ABSL_GUARDED_BY(mu_) = false;
  bool writing_ ABSL_GUARDED_BY(mu_) = false;
  bool read_closed_ ABSL_GUARDED_BY(mu_) = false;
  bool done_ ABSL_GUARDED_BY(mu_) = false;      // failed or cancelled
  bool finished_ ABSL_GUARDED_BY(mu_) = false;  // Finish decided
  int starting_ ABSL_GUARDED_BY(mu_) = 0;
  std::optional<grpc::Status> drain_status_ ABSL_GUARDED_BY(mu_);
  grpc::Status drain_finish_ ABSL_GUARDED_BY(mu_);
  bool registered_ = false;                     // in ctx_.streams; written by the constructor only
  std::string principal_ ABSL_GUARDED_BY(mu_);  // the caller (auth on)
  uint64_t auth_generation_ ABSL_GUARDED_BY(mu_) = 0;  // tokens principal_ was checked against
  std::string owner_checked_ ABSL_GUARDED_BY(mu_);     // session whose owner was checked
  grpc::Status final_status_;                          // written before finished_, read in OnDone
};

}  // namespace

absl::StatusOr<FrameInput> FrameFromProto(v1::Frame* frame, const std::string& bound_session,
                                          const v1::ServerOptions& options,
                                          std::string* session_id) {
  if (!frame->session_id().empty() && !bound_session.empty() &&
      frame->session_id() != bound_session) {
    return absl::InvalidArgumentError(
        absl::StrCat("frame.session_id '", frame->session_id().substr(0, 80),
                     "' differs from the stream's session '", bound_session.substr(0, 80),
                     "' (x-floc-session metadata or an earlier frame)"));
  }
  *session_id = bound_session.empty() ? frame->session_id() : bound_session;
  if (session_id->empty()) {
    return absl::InvalidArgumentError(
        "no session id: set frame.session_id or the x-floc-session metadata");
  }
  FrameInput in;
  if (frame->sequence() == 0) return absl::InvalidArgumentError("frame.sequence must be > 0");
  in.sequence = frame->sequence();
  if (!std::isfinite(frame->timestamp_s())) {
    return absl::InvalidArgumentError("frame.timestamp_s must be finite");
  }
  in.timestamp_s = frame->timestamp_s();
  if (frame->has_gravity()) {
    absl::StatusOr<Eigen::Vector3d> g = GravityFromProto(frame->gravity());
    if (!g.ok()) return g.status();
    in.gravity = *g;
  }
  if (frame->has_relative_pose()) {
    absl::StatusOr<Eigen::Isometry3d> t = Pose3FromProto(frame->relative_pose());
    if (!t.ok()) return t.status();
    in.relative_pose = *t;
  }
  const int max_dim = options.limits().max_image_dimension();
  switch (frame->observation_case()) {
    case v1::Frame::kDepth: {
      v1::DepthImage* d = frame->mutable_depth();
      if (d->data().empty()) return absl::InvalidArgumentError("depth.data is empty");
      if (d->encoding() == v1::DepthImage::ENCODING_PNG16_MM) {
        in.observation = DepthPng16{std::move(*d->mutable_data())};
        break;
      }
      if (d->encoding() != v1::DepthImage::ENCODING_RAW_FLOAT32) {
        return absl::InvalidArgumentError("depth.encoding must be PNG16_MM or RAW_FLOAT32");
      }
      if (d->width() == 0 || d->height() == 0) {
        return absl::InvalidArgumentError(
            "depth.width and depth.height are required for RAW_FLOAT32");
      }
      if (d->width() > static_cast<uint32_t>(max_dim) ||
          d->height() > static_cast<uint32_t>(max_dim)) {
        return absl::ResourceExhaustedError(
            absl::StrCat("depth image ", d->width(), "x", d->height(),
                         " exceeds limits.max_image_dimension = ", max_dim));
      }
      in.observation = DepthRawFloat32{static_cast<int>(d->width()), static_cast<int>(d->height()),
                                       std::move(*d->mutable_data())};
      break;
    }
    case v1::Frame::kRgb:
      if (frame->rgb().data().empty()) return absl::InvalidArgumentError("rgb.data is empty");
      in.observation = RgbImage{std::move(*frame->mutable_rgb()->mutable_data())};
      break;
    case v1::Frame::kRays: {
      absl::StatusOr<core::Rays> rays = RaysFromProto(frame->rays(), options.limits().max_rays());
      if (!rays.ok()) return rays.status();
      in.observation = std::move(*rays);
      break;
    }
    default:
      return absl::InvalidArgumentError("frame has no observation (set rgb, depth or rays)");
  }
  in.received = absl::Now();
  return in;
}

grpc::ServerBidiReactor<grpc::ByteBuffer, grpc::ByteBuffer>* HandleLocalize(
    const HandlerContext& ctx, grpc::CallbackServerContext* context) {
  return new LocalizeReactor(ctx, context);
}

}  // namespace floc::server
