// A pool of OpenCV dnn networks imported from one ONNX buffer, shared by the
// learned encoders (mono_encoder.h, multiframe_encoder.h).
//
// cv::dnn::Net is not thread-safe, so each Run borrows a network for its
// forward pass: a free one, else a new one while fewer than max_networks
// exist, else it waits for one to be returned. Each network holds its own
// copy of the weights (~ONNX size) and activations. OpenCV's intra-op thread
// pool (cv::setNumThreads) is process-wide and left as the application set it.
//
// Thread-safety: every method is safe to call concurrently.
#ifndef FLOC_CORE_DNN_POOL_H_
#define FLOC_CORE_DNN_POOL_H_

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"

namespace floc::core {

class DnnNetPool {
 public:
  // 0 = one network per hardware thread (at least 1).
  static int ResolveMaxNetworks(int requested);

  // Imports 'onnx' once (CPU backend) to check it, and keeps that network.
  // InvalidArgument, prefixed with 'where' (e.g. the file path), when OpenCV
  // cannot import it; max_networks must be >= 1.
  static absl::StatusOr<std::unique_ptr<DnnNetPool>> Create(std::string onnx, int max_networks,
                                                            const std::string& where);
  ~DnnNetPool();
  DnnNetPool(const DnnNetPool&) = delete;
  DnnNetPool& operator=(const DnnNetPool&) = delete;

  // One forward pass: sets each named input, returns a deep copy of 'output'
  // (a network's output blob aliases its buffers). '*wait_ms', when not null,
  // receives the time spent waiting for a free network. Internal when the
  // forward pass throws (that network is discarded, its slot freed).
  absl::StatusOr<cv::Mat> Run(const std::vector<std::pair<std::string, cv::Mat>>& inputs,
                              const std::string& output, double* wait_ms = nullptr);

  // As Run, for several outputs of one forward pass, in the order named.
  absl::StatusOr<std::vector<cv::Mat>> RunOutputs(
      const std::vector<std::pair<std::string, cv::Mat>>& inputs,
      const std::vector<std::string>& outputs, double* wait_ms = nullptr);

  // Networks alive now (free or in use), <= max_networks.
  int size() const;
  int max_networks() const;

 private:
  class Impl;
  explicit DnnNetPool(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// "AxBxC" for an n-dimensional Mat (error messages).
std::string MatShapeString(const cv::Mat& m);

}  // namespace floc::core

#endif  // FLOC_CORE_DNN_POOL_H_
