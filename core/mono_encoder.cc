#include "core/mono_encoder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "core/gravity.h"

namespace floc::core {
namespace {

using Clock = std::chrono::steady_clock;
double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Ray-channel caches hold one entry per camera; a server sees a few cameras,
// so the cache is simply cleared when it reaches this size.
constexpr size_t kMaxCachedCameras = 16;

int ResolveMaxNetworks(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::string ShapeString(const cv::Mat& m) {
  std::string s;
  for (int i = 0; i < m.dims; ++i) absl::StrAppend(&s, i > 0 ? "x" : "", m.size[i]);
  return s;
}

}  // namespace

// A pool of networks built from one ONNX buffer. A network is used by one
// caller at a time (cv::dnn::Net is not thread-safe); see the header.
class MonoRayEncoder::NetPool {
 public:
  NetPool(std::string onnx, int max_nets) : onnx_(std::move(onnx)), max_nets_(max_nets) {}

  // A new network from the ONNX bytes, CPU backend. InvalidArgument when
  // OpenCV cannot import them.
  absl::StatusOr<cv::dnn::Net> Create() const {
    try {
      cv::dnn::Net net = cv::dnn::readNetFromONNX(onnx_.data(), onnx_.size());
      if (net.empty()) return absl::InvalidArgumentError("OpenCV imported an empty network");
      net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
      return net;
    } catch (const cv::Exception& e) {
      return absl::InvalidArgumentError(
          absl::StrCat("OpenCV cannot import the ONNX network: ", e.what()));
    }
  }

  // Hands the pool a network created (and checked) by the caller; counts
  // against the limit.
  void Adopt(cv::dnn::Net net) {
    absl::MutexLock lock(&mu_);
    ++num_nets_;
    free_.push_back(std::move(net));
  }

  // A network for the caller's exclusive use until Release or Discard.
  // '*wait_ms' receives the time spent waiting for one to be returned.
  absl::StatusOr<cv::dnn::Net> Acquire(double* wait_ms) {
    *wait_ms = 0;
    {
      absl::MutexLock lock(&mu_);
      if (!AvailableLocked()) {
        const auto t0 = Clock::now();
        mu_.Await(absl::Condition(this, &NetPool::AvailableLocked));
        *wait_ms = MsSince(t0);
      }
      if (!free_.empty()) {
        cv::dnn::Net net = std::move(free_.back());
        free_.pop_back();
        return net;
      }
      ++num_nets_;  // reserve a slot, then build outside the lock
    }
    absl::StatusOr<cv::dnn::Net> net = Create();
    if (!net.ok()) Discard();
    return net;
  }

  void Release(cv::dnn::Net net) {
    absl::MutexLock lock(&mu_);
    free_.push_back(std::move(net));
  }

  // For a network that failed mid-use (its state is unknown): frees its slot.
  void Discard() {
    absl::MutexLock lock(&mu_);
    --num_nets_;
  }

  int size() const {
    absl::MutexLock lock(&mu_);
    return num_nets_;
  }

 private:
  bool AvailableLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !free_.empty() || num_nets_ < max_nets_;
  }

  const std::string onnx_;
  const int max_nets_;
  mutable absl::Mutex mu_;
  std::vector<cv::dnn::Net> free_ ABSL_GUARDED_BY(mu_);
  int num_nets_ ABSL_GUARDED_BY(mu_) = 0;  // created and alive: free or in use
};

namespace {

// Runs 'net' on one input pair and returns its output as 1 x D x 1 x C
// probabilities converted to column depths and spreads (reads the output
// before the network can be reused: the returned blob may alias its buffers).
absl::Status RunNetwork(cv::dnn::Net& net, const ModelManifest& m, const cv::Mat& image,
                        const cv::Mat& mask, std::vector<double>* depths,
                        std::vector<double>* spreads) {
  const int num_depths = static_cast<int>(m.output.depths_m.size());
  const int columns = m.output.columns;
  cv::Mat prob;
  try {
    net.setInput(image, "image");
    net.setInput(mask, "mask");
    prob = net.forward(m.output.name);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("forward pass failed: ", e.what()));
  }
  if (prob.type() != CV_32F || prob.dims != 4 || prob.size[0] != 1 || prob.size[1] != num_depths ||
      prob.size[2] != 1 || prob.size[3] != columns || !prob.isContinuous()) {
    return absl::InvalidArgumentError(
        absl::StrCat("network output '", m.output.name, "' is ", ShapeString(prob), " (type ",
                     cv::typeToString(prob.type()), ") but the manifest says 1x", num_depths, "x1x",
                     columns, " float32 (output.depths_m count x output.columns)"));
  }
  const float* p = prob.ptr<float>();
  const std::vector<double>& d = m.output.depths_m;
  depths->assign(columns, 0.0);
  spreads->assign(columns, 0.0);
  for (int k = 0; k < columns; ++k) {
    double mean = 0;
    for (int i = 0; i < num_depths; ++i) mean += p[i * columns + k] * d[i];
    double var = 0;
    for (int i = 0; i < num_depths; ++i) {
      const double e = d[i] - mean;
      var += p[i * columns + k] * e * e;
    }
    (*depths)[k] = mean;
    (*spreads)[k] = std::sqrt(std::max(0.0, var));
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status MonoEncoderOptions::Validate() const {
  if (max_networks < 0 || max_networks > 1024) {
    return absl::InvalidArgumentError(absl::StrCat(
        "MonoEncoderOptions.max_networks must be in [0, 1024] (0 = one per hardware thread), got ",
        max_networks));
  }
  if (!std::isfinite(uncertainty_relative_sigma) || !(uncertainty_relative_sigma > 0)) {
    return absl::InvalidArgumentError(
        "MonoEncoderOptions.uncertainty_relative_sigma must be finite and > 0");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<MonoRayEncoder>> MonoRayEncoder::Load(
    const std::string& model_dir, const MonoEncoderOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  absl::StatusOr<ModelManifest> manifest = ReadModelManifest(model_dir);
  if (!manifest.ok()) return manifest.status();
  absl::StatusOr<std::string> onnx = ReadVerifiedModelFile(*manifest);
  if (!onnx.ok()) return onnx.status();
  auto pool = std::make_unique<NetPool>(std::move(*onnx), ResolveMaxNetworks(options.max_networks));
  const std::string where = manifest->onnx_path();
  absl::StatusOr<cv::dnn::Net> net = pool->Create();
  if (!net.ok())
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", net.status().message()));
  // One forward pass on a blank frame checks the graph against the manifest
  // (input names and sizes, output name and shape) and does OpenCV's
  // one-time layer setup, so the first real frame does not pay for it.
  const int H = manifest->input.height, W = manifest->input.width;
  const cv::Mat image(std::vector<int>{1, 5, H, W}, CV_32F, cv::Scalar(0));
  const cv::Mat mask(std::vector<int>{1, 1, H, W}, CV_32F, cv::Scalar(1));
  std::vector<double> depths, spreads;
  if (absl::Status s = RunNetwork(*net, *manifest, image, mask, &depths, &spreads); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(
        where, ": the network does not run as the manifest describes (inputs \"image\" 1x5x", H,
        "x", W, " and \"mask\" 1x1x", H, "x", W, "): ", s.message()));
  }
  pool->Adopt(std::move(*net));
  return std::unique_ptr<MonoRayEncoder>(
      new MonoRayEncoder(std::move(*manifest), options, std::move(pool)));
}

MonoRayEncoder::MonoRayEncoder(ModelManifest manifest, MonoEncoderOptions options,
                               std::unique_ptr<NetPool> pool)
    : manifest_(std::move(manifest)), options_(options), pool_(std::move(pool)) {}

MonoRayEncoder::~MonoRayEncoder() = default;

int MonoRayEncoder::num_networks() const { return pool_->size(); }

std::shared_ptr<const cv::Mat> MonoRayEncoder::RayChannels(const PinholeIntrinsics& k) {
  const IntrinsicsKey key{k.fx, k.fy, k.cx, k.cy, k.width, k.height};
  {
    absl::MutexLock lock(&rays_mu_);
    auto it = ray_channels_.find(key);
    if (it != ray_channels_.end()) return it->second;
  }
  // As training/floc_train/gravity.py ray_channels: double, then float.
  const int H = manifest_.input.height, W = manifest_.input.width;
  auto m = std::make_shared<cv::Mat>(2 * H, W, CV_32F);  // rows 0..H-1: x_n; H..2H-1: y_n
  const double su = static_cast<double>(k.width) / W, sv = static_cast<double>(k.height) / H;
  for (int i = 0; i < H; ++i) {
    float* xn = m->ptr<float>(i);
    float* yn = m->ptr<float>(H + i);
    const float y = static_cast<float>(((i + 0.5) * sv - k.cy) / k.fy);
    for (int j = 0; j < W; ++j) {
      xn[j] = static_cast<float>(((j + 0.5) * su - k.cx) / k.fx);
      yn[j] = y;
    }
  }
  absl::MutexLock lock(&rays_mu_);
  if (ray_channels_.size() >= kMaxCachedCameras) ray_channels_.clear();
  ray_channels_.emplace(key, m);
  return m;
}

absl::StatusOr<MonoPrediction> MonoRayEncoder::PredictColumns(const EncoderFrame& frame) {
  const auto start = Clock::now();
  const PinholeIntrinsics& k = frame.intrinsics;
  if (frame.rgb.empty()) return absl::InvalidArgumentError("rgb image is empty");
  if (frame.rgb.type() != CV_8UC3) {
    return absl::InvalidArgumentError(
        absl::StrCat("rgb image must be CV_8UC3 (8-bit, 3 channels, RGB order), got ",
                     cv::typeToString(frame.rgb.type())));
  }
  if (absl::Status s = k.Validate(); !s.ok()) return s;
  if (frame.rgb.cols != k.width || frame.rgb.rows != k.height) {
    return absl::InvalidArgumentError(absl::StrCat("rgb image is ", frame.rgb.cols, "x",
                                                   frame.rgb.rows, " but the intrinsics say ",
                                                   k.width, "x", k.height));
  }
  if (absl::Status s = ValidateGravity(frame.gravity); !s.ok()) return s;

  // 1-2: align (bilinear colour, nearest mask), resize both with INTER_AREA.
  cv::Mat mask255;
  absl::StatusOr<cv::Mat> aligned =
      GravityAlignImage(frame.rgb, k, frame.gravity, /*interpolate_linear=*/true, &mask255);
  if (!aligned.ok()) return aligned.status();
  const int H = manifest_.input.height, W = manifest_.input.width;
  cv::Mat small, small_mask;
  try {
    cv::resize(*aligned, small, cv::Size(W, H), 0, 0, cv::INTER_AREA);
    cv::resize(mask255, small_mask, cv::Size(W, H), 0, 0, cv::INTER_AREA);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("resize failed: ", e.what()));
  }

  // 3: the tensors, in float32 arithmetic in the reference's order (this
  // file is compiled without -fassociative-math, see CMakeLists.txt).
  const size_t plane = static_cast<size_t>(H) * W;
  cv::Mat image(std::vector<int>{1, 5, H, W}, CV_32F);
  cv::Mat mask(std::vector<int>{1, 1, H, W}, CV_32F);
  float* img = image.ptr<float>();
  float* msk = mask.ptr<float>();
  float mean[3], stdev[3];
  for (int c = 0; c < 3; ++c) {
    mean[c] = static_cast<float>(manifest_.input.rgb_mean[c]);
    stdev[c] = static_cast<float>(manifest_.input.rgb_std[c]);
  }
  for (int i = 0; i < H; ++i) {
    const uint8_t* px = small.ptr<uint8_t>(i);
    const uint8_t* pm = small_mask.ptr<uint8_t>(i);
    for (int j = 0; j < W; ++j) {
      const size_t at = static_cast<size_t>(i) * W + j;
      const float m = static_cast<float>(pm[j]) / 255.0f;
      msk[at] = m;
      for (int c = 0; c < 3; ++c) {
        const float v = static_cast<float>(px[3 * j + c]) / 255.0f;
        img[c * plane + at] = ((v - mean[c]) / stdev[c]) * m;
      }
    }
  }
  const std::shared_ptr<const cv::Mat> rays = RayChannels(k);
  std::memcpy(img + 3 * plane, rays->ptr<float>(), 2 * plane * sizeof(float));

  MonoPrediction out;
  out.preprocess_ms = MsSince(start);

  // 4: the network, borrowed from the pool.
  absl::StatusOr<cv::dnn::Net> net = pool_->Acquire(&out.wait_ms);
  if (!net.ok()) return absl::InternalError(net.status().message());
  const auto t_net = Clock::now();
  absl::Status s = RunNetwork(*net, manifest_, image, mask, &out.column_depths, &out.column_std);
  if (s.code() == absl::StatusCode::kInternal) {
    pool_->Discard();  // an exception mid-forward: do not reuse that network
  } else {
    pool_->Release(std::move(*net));
  }
  if (!s.ok()) return absl::InternalError(s.message());
  out.inference_ms = MsSince(t_net);
  out.total_ms = MsSince(start);
  return out;
}

absl::StatusOr<Rays> MonoRayEncoder::EncodeFrame(const EncoderFrame& frame) {
  absl::StatusOr<MonoPrediction> pred = PredictColumns(frame);
  if (!pred.ok()) return pred.status();
  const std::vector<double> bearings =
      frame.bearings.empty() ? DefaultMatchingBearings(frame.intrinsics) : frame.bearings;
  absl::StatusOr<Rays> rays = RaysFromColumnDepths(pred->column_depths, frame.intrinsics, bearings);
  if (!rays.ok()) return rays.status();
  if (options_.weight_by_uncertainty) {
    // The spreads go through the same interpolation and 1 / cos(bearing) as
    // the depths (floored so that a zero spread is not read as invalid).
    std::vector<double> spread = pred->column_std;
    for (double& v : spread) v = std::max(v, 1e-12);
    absl::StatusOr<Rays> sr = RaysFromColumnDepths(spread, frame.intrinsics, bearings);
    if (!sr.ok()) return sr.status();
    rays->weights.assign(rays->size(), 0.0f);
    for (size_t r = 0; r < rays->size(); ++r) {
      if (!rays->is_valid(r) || !sr->is_valid(r) || !(rays->ranges[r] > 0)) continue;
      const double rel = sr->ranges[r] / (options_.uncertainty_relative_sigma * rays->ranges[r]);
      rays->weights[r] = static_cast<float>(1.0 / (1.0 + rel * rel));
    }
  }
  return rays;
}

EncoderMatching MonoRayEncoder::matching() const { return MatchingFromManifest(manifest_); }

}  // namespace floc::core
