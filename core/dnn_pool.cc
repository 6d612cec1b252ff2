#include "core/dnn_pool.h"

#include <algorithm>
#include <chrono>
#include <opencv2/dnn.hpp>
#include <thread>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"

namespace floc::core {
namespace {

using Clock = std::chrono::steady_clock;

absl::StatusOr<cv::dnn::Net> Import(const std::string& onnx) {
  try {
    cv::dnn::Net net = cv::dnn::readNetFromONNX(onnx.data(), onnx.size());
    if (net.empty()) return absl::InvalidArgumentError("OpenCV imported an empty network");
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    return net;
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("OpenCV cannot import the ONNX network: ", e.what()));
  }
}

}  // namespace

std::string MatShapeString(const cv::Mat& m) {
  std::string s;
  for (int i = 0; i < m.dims; ++i) absl::StrAppend(&s, i > 0 ? "x" : "", m.size[i]);
  return s;
}

int DnnNetPool::ResolveMaxNetworks(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

class DnnNetPool::Impl {
 public:
  Impl(std::string onnx, int max_nets) : onnx_(std::move(onnx)), max_nets_(max_nets) {}

  void Adopt(cv::dnn::Net net) {
    absl::MutexLock lock(&mu_);
    ++num_nets_;
    free_.push_back(std::move(net));
  }

  absl::StatusOr<cv::dnn::Net> Acquire(double* wait_ms) {
    {
      absl::MutexLock lock(&mu_);
      if (!AvailableLocked()) {
        const auto t0 = Clock::now();
        mu_.Await(absl::Condition(this, &Impl::AvailableLocked));
        if (wait_ms != nullptr) {
          *wait_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        }
      }
      if (!free_.empty()) {
        cv::dnn::Net net = free_.back();  // a shared handle: copying is cheap
        free_.pop_back();
        return net;
      }
      ++num_nets_;  // reserve a slot, then import outside the lock
    }
    absl::StatusOr<cv::dnn::Net> net = Import(onnx_);
    if (!net.ok()) Discard();
    return net;
  }

  void Release(cv::dnn::Net net) {
    absl::MutexLock lock(&mu_);
    free_.push_back(std::move(net));
  }

  void Discard() {
    absl::MutexLock lock(&mu_);
    --num_nets_;
  }

  int size() const {
    absl::MutexLock lock(&mu_);
    return num_nets_;
  }
  int max_nets() const { return max_nets_; }

 private:
  bool AvailableLocked() const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_) {
    return !free_.empty() || num_nets_ < max_nets_;
  }

  const std::string onnx_;
  const int max_nets_;
  mutable absl::Mutex mu_;
  std::vector<cv::dnn::Net> free_ ABSL_GUARDED_BY(mu_);
  int num_nets_ ABSL_GUARDED_BY(mu_) = 0;  // alive: free or in use
};

absl::StatusOr<std::unique_ptr<DnnNetPool>> DnnNetPool::Create(std::string onnx, int max_networks,
                                                               const std::string& where) {
  if (max_networks < 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("DnnNetPool max_networks must be >= 1, got ", max_networks));
  }
  absl::StatusOr<cv::dnn::Net> net = Import(onnx);
  if (!net.ok())
    return absl::InvalidArgumentError(absl::StrCat(where, ": ", net.status().message()));
  auto impl = std::make_unique<Impl>(std::move(onnx), max_networks);
  impl->Adopt(*net);
  return std::unique_ptr<DnnNetPool>(new DnnNetPool(std::move(impl)));
}

DnnNetPool::DnnNetPool(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DnnNetPool::~DnnNetPool() = default;

int DnnNetPool::size() const { return impl_->size(); }
int DnnNetPool::max_networks() const { return impl_->max_nets(); }

absl::StatusOr<cv::Mat> DnnNetPool::Run(const std::vector<std::pair<std::string, cv::Mat>>& inputs,
                                        const std::string& output, double* wait_ms) {
  absl::StatusOr<std::vector<cv::Mat>> outs = RunOutputs(inputs, {output}, wait_ms);
  if (!outs.ok()) return outs.status();
  return std::move(outs->front());
}

absl::StatusOr<std::vector<cv::Mat>> DnnNetPool::RunOutputs(
    const std::vector<std::pair<std::string, cv::Mat>>& inputs,
    const std::vector<std::string>& outputs, double* wait_ms) {
  if (wait_ms != nullptr) *wait_ms = 0;
  if (outputs.empty()) return absl::InvalidArgumentError("no output requested");
  absl::StatusOr<cv::dnn::Net> net = impl_->Acquire(wait_ms);
  if (!net.ok()) return absl::InternalError(net.status().message());
  std::vector<cv::Mat> out;
  try {
    for (const auto& [name, blob] : inputs) net->setInput(blob, name);
    std::vector<cv::Mat> blobs;
    net->forward(blobs, outputs);
    out.reserve(blobs.size());
    for (const cv::Mat& b : blobs) out.push_back(b.clone());
  } catch (const cv::Exception& e) {
    impl_->Discard();  // an exception mid-forward: do not reuse that network
    return absl::InternalError(absl::StrCat("forward pass failed: ", e.what()));
  }
  impl_->Release(*net);
  if (out.size() != outputs.size()) {
    return absl::InternalError(absl::StrCat("forward pass returned ", out.size(), " outputs for ",
                                            outputs.size(), " requested"));
  }
  return out;
}

}  // namespace floc::core
