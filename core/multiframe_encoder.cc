#include "core/multiframe_encoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/encoder_input.h"
#include "core/plane_sweep.h"
#include "core/stopwatch.h"

namespace floc::core {
namespace {

using Clock = StopwatchClock;

// The window: the last 'sources' frames' column features and their poses in
// the newest frame's body frame, oldest first.
class WindowSession : public EncoderSession {
 public:
  struct Entry {
    std::vector<float> features;
    Pose2 pose;  // in the body frame of the frame encoded last
  };
  WindowSession(const MultiFrameRayEncoder* owner, std::atomic<int64_t>* live)
      : owner_(owner), live_(live) {
    if (live_ != nullptr) ++*live_;
  }
  ~WindowSession() override {
    if (live_ != nullptr) --*live_;
  }

  void Reset() override {
    window_.clear();
    has_camera_ = false;
  }
  int window_frames() const override { return static_cast<int>(window_.size()); }
  size_t MemoryBytes() const override {
    size_t n = sizeof(*this);
    for (const Entry& e : window_) n += sizeof(Entry) + e.features.capacity() * sizeof(float);
    return n;
  }

  const MultiFrameRayEncoder* owner() const { return owner_; }
  std::deque<Entry>& window() { return window_; }

  // Moves the window into the new frame's body frame; returns why it was
  // reset ("" if it was not).
  std::string Advance(const EncoderFrame& frame, const MultiFrameOptions& o) {
    const PinholeIntrinsics& k = frame.intrinsics;
    std::string why;
    if (has_camera_ &&
        (k.fx != camera_.fx || k.fy != camera_.fy || k.cx != camera_.cx || k.cy != camera_.cy ||
         k.width != camera_.width || k.height != camera_.height)) {
      why = "the camera intrinsics changed";
    }
    const Pose2& m = frame.relative_motion;
    if (why.empty() && !window_.empty()) {
      if (!m.IsFinite()) {
        why = "the relative motion is not finite";
      } else if (std::hypot(m.x, m.y) > o.max_step_m) {
        why = absl::StrCat("a motion gap (", std::hypot(m.x, m.y), " m > ", o.max_step_m, " m)");
      } else if (std::abs(m.yaw) > o.max_turn_rad) {
        why = absl::StrCat("a turn gap (", std::abs(m.yaw), " rad > ", o.max_turn_rad, " rad)");
      }
    }
    if (!why.empty()) {
      window_.clear();
    } else {
      const Pose2 inv = m.Inverse();
      for (Entry& e : window_) e.pose = inv * e.pose;
    }
    camera_ = k;
    has_camera_ = true;
    return why;
  }

 private:
  const MultiFrameRayEncoder* const owner_;
  std::atomic<int64_t>* const live_;  // the owner's count of live sessions (null: not counted)
  std::deque<Entry> window_;
  PinholeIntrinsics camera_;
  bool has_camera_ = false;
};

}  // namespace

absl::Status MultiFrameOptions::Validate() const {
  if (absl::Status s = mono.Validate(); !s.ok()) return s;
  if (!std::isfinite(max_step_m) || !(max_step_m > 0)) {
    return absl::InvalidArgumentError("MultiFrameOptions.max_step_m must be finite and > 0");
  }
  if (!std::isfinite(max_turn_rad) || !(max_turn_rad > 0)) {
    return absl::InvalidArgumentError("MultiFrameOptions.max_turn_rad must be finite and > 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<MultiFrameRayEncoder>> MultiFrameRayEncoder::Load(
    const std::string& model_dir, const MultiFrameOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  absl::StatusOr<std::unique_ptr<MonoRayEncoder>> mono =
      MonoRayEncoder::Load(model_dir, options.mono);
  if (!mono.ok()) return mono.status();
  const ModelManifest& m = (*mono)->manifest();
  if (!m.multiview.has_value()) {
    return absl::InvalidArgumentError(
        absl::StrCat(model_dir, "/manifest.json: kind \"", m.kind, "\" has no multiview section"));
  }
  const ModelManifest::MultiView& mv = *m.multiview;
  const int nets = DnnNetPool::ResolveMaxNetworks(options.mono.max_networks);
  std::unique_ptr<DnnNetPool> pools[2];
  const std::pair<std::string, std::string> files[2] = {{mv.frame_onnx, mv.frame_onnx_sha256},
                                                        {mv.cost_onnx, mv.cost_onnx_sha256}};
  const char* fields[2] = {"multiview.frame_onnx", "multiview.cost_onnx"};
  for (int i = 0; i < 2; ++i) {
    absl::StatusOr<std::string> bytes =
        ReadVerifiedModelFile(m, files[i].first, files[i].second, fields[i]);
    if (!bytes.ok()) return bytes.status();
    absl::StatusOr<std::unique_ptr<DnnNetPool>> p =
        DnnNetPool::Create(std::move(*bytes), nets, absl::StrCat(model_dir, "/", files[i].first));
    if (!p.ok()) return p.status();
    pools[i] = std::move(*p);
  }
  auto enc = std::unique_ptr<MultiFrameRayEncoder>(new MultiFrameRayEncoder(
      options, std::move(*mono), std::move(pools[0]), std::move(pools[1])));
  // Blank passes check both graphs' shapes against the manifest.
  const int H = m.input.height, W = m.input.width;
  EncoderInputs blank{cv::Mat(std::vector<int>{1, 5, H, W}, CV_32F, cv::Scalar(0)),
                      cv::Mat(std::vector<int>{1, 1, H, W}, CV_32F, cv::Scalar(1))};
  absl::StatusOr<FrameOutputs> f = enc->Features(blank);
  if (!f.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(model_dir, "/", mv.frame_onnx, ": ", f.status().message()));
  }
  WindowSession probe(enc.get(), nullptr);
  for (int i = 0; i < mv.sources; ++i) {
    probe.window().push_back({f->features, Pose2{-0.2 * (i + 1), 0, 0}});
  }
  EncoderFrame frame;
  frame.intrinsics = PinholeIntrinsics{100, 100, 80, 64, W, H};
  absl::StatusOr<std::vector<float>> p = enc->MultiViewProbabilities(f->features, frame, &probe);
  if (!p.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(model_dir, "/", mv.cost_onnx, ": ", p.status().message()));
  }
  return enc;
}

MultiFrameRayEncoder::MultiFrameRayEncoder(MultiFrameOptions options,
                                           std::unique_ptr<MonoRayEncoder> mono,
                                           std::unique_ptr<DnnNetPool> frame,
                                           std::unique_ptr<DnnNetPool> cost)
    : options_(options),
      mono_(std::move(mono)),
      frame_pool_(std::move(frame)),
      cost_pool_(std::move(cost)) {}

MultiFrameRayEncoder::~MultiFrameRayEncoder() = default;

std::vector<ObservationModel> MultiFrameRayEncoder::models() const {
  return {ObservationModel::kMono, ObservationModel::kMultiView, ObservationModel::kFused,
          ObservationModel::kHardRule};
}

std::unique_ptr<EncoderSession> MultiFrameRayEncoder::NewSession() const {
  return std::make_unique<WindowSession>(this, &live_sessions_);
}

absl::StatusOr<MultiFrameRayEncoder::FrameOutputs> MultiFrameRayEncoder::Features(
    const EncoderInputs& in) {
  const ModelManifest& m = manifest();
  const ModelManifest::MultiView& mv = *m.multiview;
  const bool shared = !mv.frame_mono_output.empty();
  std::vector<std::string> names = {mv.features_output};
  if (shared) names.push_back(mv.frame_mono_output);
  absl::StatusOr<std::vector<cv::Mat>> outs =
      frame_pool_->RunOutputs({{"image", in.image}, {"mask", in.mask}}, names);
  if (!outs.ok()) return outs.status();
  const cv::Mat& f = (*outs)[0];
  if (f.type() != CV_32F || f.dims != 4 || f.size[0] != 1 || f.size[1] != mv.feature_channels ||
      f.size[2] != 1 || f.size[3] != mv.columns) {
    return absl::InvalidArgumentError(absl::StrCat(
        "output '", mv.features_output, "' is ", MatShapeString(f), " but the manifest says 1x",
        mv.feature_channels, "x1x", mv.columns, " float32 (multiview.feature_channels, columns)"));
  }
  FrameOutputs out;
  out.features.assign(f.ptr<float>(), f.ptr<float>() + f.total());
  if (shared) {
    const cv::Mat& p = (*outs)[1];
    const int D = static_cast<int>(m.output.depths_m.size());
    if (p.type() != CV_32F || p.dims != 4 || p.size[0] != 1 || p.size[1] != D || p.size[2] != 1 ||
        p.size[3] != m.output.columns) {
      return absl::InvalidArgumentError(
          absl::StrCat("output '", mv.frame_mono_output, "' is ", MatShapeString(p),
                       " but the manifest says 1x", D, "x1x", m.output.columns,
                       " float32 (the mono output: output.depths_m, output.columns)"));
    }
    out.mono_probabilities.assign(p.ptr<float>(), p.ptr<float>() + p.total());
  }
  return out;
}

absl::StatusOr<std::vector<float>> MultiFrameRayEncoder::MultiViewProbabilities(
    const std::vector<float>& features, const EncoderFrame& frame, EncoderSession* session,
    MultiFramePrediction::Timings* timings) {
  const Clock::time_point t0 = Clock::now();
  const ModelManifest& m = manifest();
  const ModelManifest::MultiView& mv = *m.multiview;
  auto* ws = static_cast<WindowSession*>(session);
  std::vector<std::span<const float>> src;
  std::vector<Pose2> poses;
  for (const WindowSession::Entry& e : ws->window()) {
    src.emplace_back(e.features);
    poses.push_back(e.pose);
  }
  const std::vector<float> xn =
      ColumnXn(frame.intrinsics.fx, frame.intrinsics.cx, frame.intrinsics.width, mv.columns);
  ScratchPool::Lease lease = cost_volumes_.Borrow();
  std::vector<float>& cost = lease.buffer();
  if (absl::Status s =
          PlaneSweepCost(features, src, poses, mv.feature_channels, xn, m.output.depths_m, &cost);
      !s.ok()) {
    return s;
  }
  const Clock::time_point t1 = Clock::now();
  const int D = static_cast<int>(m.output.depths_m.size());
  cv::Mat vol(std::vector<int>{1, mv.feature_channels + 1, D, mv.columns}, CV_32F, cost.data());
  absl::StatusOr<cv::Mat> p = cost_pool_->Run({{mv.cost_input, vol}}, mv.cost_output);
  if (!p.ok()) return p.status();
  if (timings != nullptr) {
    timings->sweep_ms += MsBetween(t0, t1);
    timings->cost_ms += MsSince(t1);
  }
  if (p->type() != CV_32F || p->total() != static_cast<size_t>(D) * mv.columns) {
    return absl::InvalidArgumentError(
        absl::StrCat("output '", mv.cost_output, "' is ", MatShapeString(*p),
                     " but the manifest says 1x1x", D, "x", mv.columns, " float32"));
  }
  const float* q = p->ptr<float>();
  return std::vector<float>(q, q + p->total());
}

std::pair<double, double> MultiFrameRayEncoder::Selection(const std::vector<double>& in) const {
  std::vector<double> h = in;
  const auto& layers = manifest().multiview->selection;
  for (size_t i = 0; i < layers.size(); ++i) {
    const auto& l = layers[i];
    std::vector<double> out(l.rows);
    for (int r = 0; r < l.rows; ++r) {
      double acc = l.bias[r];
      for (int c = 0; c < l.cols; ++c) acc += l.weight[static_cast<size_t>(r) * l.cols + c] * h[c];
      out[r] = (i + 1 < layers.size()) ? std::max(acc, 0.0) : acc;
    }
    h = std::move(out);
  }
  const double mx = std::max(h[0], h[1]);
  const double e0 = std::exp(h[0] - mx), e1 = std::exp(h[1] - mx);
  return {e0 / (e0 + e1), e1 / (e0 + e1)};
}

absl::StatusOr<MultiFramePrediction> MultiFrameRayEncoder::Predict(const EncoderFrame& frame,
                                                                   ObservationModel requested,
                                                                   EncoderSession* session) {
  const Clock::time_point t0 = Clock::now();
  absl::StatusOr<MultiFramePrediction> out = RunStages(frame, requested, session);
  if (out.ok()) out->timings.total_ms = MsSince(t0);
  return out;
}

absl::StatusOr<MultiFramePrediction> MultiFrameRayEncoder::RunStages(const EncoderFrame& frame,
                                                                     ObservationModel requested,
                                                                     EncoderSession* session) {
  const ModelManifest& m = manifest();
  const ModelManifest::MultiView& mv = *m.multiview;
  const int D = static_cast<int>(m.output.depths_m.size());
  auto* ws = dynamic_cast<WindowSession*>(session);
  if (requested != ObservationModel::kMono && (ws == nullptr || ws->owner() != this)) {
    return absl::InvalidArgumentError(
        "multi-frame models need a session created by this encoder's NewSession");
  }
  MultiFramePrediction out;
  out.model = requested;
  Clock::time_point t = Clock::now();
  absl::StatusOr<EncoderInputs> in = mono_->Prepare(frame);
  if (!in.ok()) return in.status();
  out.timings.prepare_ms = MsSince(t);

  std::vector<float> mono_p, mv_p;
  auto run_mono = [&]() -> absl::Status {
    const Clock::time_point tm = Clock::now();
    absl::StatusOr<std::vector<float>> p = mono_->Probabilities(*in);
    out.timings.mono_ms += MsSince(tm);
    if (!p.ok()) return absl::InternalError(p.status().message());
    mono_p = *std::move(p);
    std::vector<double> spread;
    ColumnExpectation(mono_p.data(), m.output.depths_m, m.output.columns, &out.mono_depths,
                      &spread);
    return absl::OkStatus();
  };
  auto mono_result = [&](std::string why) -> absl::StatusOr<MultiFramePrediction> {
    if (mono_p.empty()) {
      if (absl::Status s = run_mono(); !s.ok()) return s;
    }
    out.model = ObservationModel::kMono;
    out.fallback_reason = std::move(why);
    ColumnExpectation(mono_p.data(), m.output.depths_m, m.output.columns, &out.column_depths,
                      &out.column_std);
    return out;
  };
  if (requested == ObservationModel::kMono) return mono_result("");

  t = Clock::now();
  absl::StatusOr<FrameOutputs> frame_out = Features(*in);
  out.timings.frame_ms = MsSince(t);
  if (!frame_out.ok()) return absl::InternalError(frame_out.status().message());
  if (!frame_out->mono_probabilities.empty()) {  // shared trunk: mono came with the features
    mono_p = std::move(frame_out->mono_probabilities);
    std::vector<double> spread;
    ColumnExpectation(mono_p.data(), m.output.depths_m, m.output.columns, &out.mono_depths,
                      &spread);
  }
  const std::vector<float>* feat = &frame_out->features;
  const std::string reset = ws->Advance(frame, options_);
  const int have = ws->window_frames();
  // Keeps the newest 'sources' frames (this one included) for the next call.
  auto push = [&]() {
    ws->window().push_back({*feat, Pose2{}});
    while (ws->window_frames() > mv.sources) ws->window().pop_front();
  };
  if (have < mv.sources) {
    push();
    return mono_result(
        absl::StrCat(reset.empty() ? "" : absl::StrCat("window reset: ", reset, "; "),
                     "window filling: ", have, " of ", mv.sources, " earlier frames"));
  }
  if (requested == ObservationModel::kHardRule) {
    // Variance of the window's (x, y) positions, this frame at the origin.
    double sx = 0, sy = 0, sxx = 0, syy = 0;
    const int n = have + 1;
    for (const auto& e : ws->window()) {
      sx += e.pose.x, sy += e.pose.y, sxx += e.pose.x * e.pose.x, syy += e.pose.y * e.pose.y;
    }
    const double var = (sxx / n - (sx / n) * (sx / n)) + (syy / n - (sy / n) * (sy / n));
    if (var < mv.hard_rule_position_variance_m2) {
      push();
      absl::StatusOr<MultiFramePrediction> r = mono_result("");
      if (r.ok()) r->model = ObservationModel::kHardRule;
      return r;
    }
  }
  absl::StatusOr<std::vector<float>> p = MultiViewProbabilities(*feat, frame, ws, &out.timings);
  if (!p.ok()) return absl::InternalError(p.status().message());
  mv_p = *std::move(p);
  std::vector<double> mv_spread;
  ColumnExpectation(mv_p.data(), m.output.depths_m, mv.columns, &out.multi_depths, &mv_spread);

  if (requested == ObservationModel::kFused) {
    if (mono_p.empty()) {
      if (absl::Status s = run_mono(); !s.ok()) return s;
    }
    const std::vector<float> mono160 = ResizeColumns(mono_p, D, m.output.columns, mv.columns);
    std::vector<double> mono160_depths, unused;
    ColumnExpectation(mono160.data(), m.output.depths_m, mv.columns, &mono160_depths, &unused);
    std::vector<double> sel_in;
    for (const auto& e : ws->window()) {
      sel_in.insert(sel_in.end(), {e.pose.x, e.pose.y, e.pose.yaw});
    }
    double mean_mono = 0, mean_mv = 0;
    for (double v : mono160_depths) mean_mono += v;
    for (double v : out.multi_depths) mean_mv += v;
    sel_in.push_back(mean_mono / mv.columns);
    sel_in.push_back(mean_mv / mv.columns);
    const auto w = Selection(sel_in);
    out.selection_weights = w;
    std::vector<float> fused(mv_p.size());
    for (size_t i = 0; i < fused.size(); ++i) {
      fused[i] = static_cast<float>(w.first) * mono160[i] + static_cast<float>(w.second) * mv_p[i];
    }
    ColumnExpectation(fused.data(), m.output.depths_m, mv.columns, &out.column_depths,
                      &out.column_std);
  } else {
    out.column_depths = out.multi_depths;
    out.column_std = mv_spread;
  }
  push();
  return out;
}

absl::StatusOr<EncodedFrame> MultiFrameRayEncoder::Encode(const EncoderFrame& frame,
                                                          ObservationModel requested,
                                                          EncoderSession* session) {
  absl::StatusOr<MultiFramePrediction> pred = Predict(frame, requested, session);
  if (!pred.ok()) return pred.status();
  const std::vector<double> bearings =
      frame.bearings.empty() ? DefaultMatchingBearings(frame.intrinsics) : frame.bearings;
  absl::StatusOr<Rays> rays = RaysFromColumnDepths(pred->column_depths, frame.intrinsics, bearings);
  if (!rays.ok()) return rays.status();
  EncodedFrame out;
  out.rays = *std::move(rays);
  out.model = pred->model;
  out.fallback_reason = std::move(pred->fallback_reason);
  out.selection_weights = pred->selection_weights;
  return out;
}

absl::StatusOr<Rays> MultiFrameRayEncoder::EncodeFrame(const EncoderFrame& frame) {
  return mono_->EncodeFrame(frame);
}

}  // namespace floc::core
