// The manifest of a learned ray-encoder model directory (what
// training/export_mono.py writes and LoadRayEncoder reads):
//
//   <model_dir>/manifest.json   format "floc-ray-encoder-v1", name, kind,
//                               version, onnx, onnx_sha256, input, output,
//                               optional matching
//   <model_dir>/<onnx>          the network (ONNX), checked against onnx_sha256
//   kind "fused" also: multiview.frame_onnx, multiview.cost_onnx (each with
//                               its SHA-256) and the selection MLP's weights
//
// Units and frames: input.height / input.width are the network's input size
// in pixels (rows / columns of the gravity-aligned, resized image);
// rgb_mean / rgb_std normalise RGB values scaled to [0, 1], in R, G, B order;
// output.depths_m are the depth hypotheses in metres (camera z-depth of each
// image column, upright camera frame, see gravity.h), strictly increasing.
// Thread-safety: a plain value type; ReadModelManifest is reentrant.
#ifndef FLOC_CORE_MODEL_MANIFEST_H_
#define FLOC_CORE_MODEL_MANIFEST_H_

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace floc::core {

// The only manifest format this build reads (compared exactly).
inline constexpr char kRayEncoderFormat[] = "floc-ray-encoder-v1";

struct ModelManifest {
  // Bounds enforced by Validate().
  static constexpr int kMaxInputSide = 2048;  // input.height, input.width
  static constexpr int kMaxColumns = 2048;    // output.columns
  static constexpr int kMinDepths = 2;        // output.depths_m count
  static constexpr int kMaxDepths = 1024;

  std::string dir;          // the model directory it was read from (not in the file)
  std::string format;       // == kRayEncoderFormat
  std::string name;         // e.g. "floc-mono-v1"
  std::string kind;         // "mono" (one graph) or "fused" (mono + multi-view + selection)
  std::string version;      // identifies the weights, e.g. "floc-mono-v1-808cdf4f60b0"
  std::string onnx;         // file name inside 'dir' (no directories)
  std::string onnx_sha256;  // lower-case hex SHA-256 of that file (64 digits)
  std::string trunk;        // informational; "" when absent

  struct Input {
    int height = 0, width = 0;          // pixels
    std::array<double, 3> rgb_mean{};   // R, G, B of values in [0, 1]
    std::array<double, 3> rgb_std{};    // each > 0
    std::string resize;                 // "area" (cv::INTER_AREA), the only one supported
    std::vector<std::string> channels;  // exactly r, g, b, x_n, y_n
    bool mask = false;                  // the network takes a validity mask input; must be true
  } input;

  struct Output {
    std::string name;              // the probability output's name, e.g. "prob"
    int columns = 0;               // image columns predicted, left to right
    std::vector<double> depths_m;  // depth hypotheses, metres, strictly increasing, > 0
  } output;

  // How this model's rays should be matched, as calibrated for it (optional
  // "matching" object; every member optional; unset = the server's defaults).
  // A model's range errors decide its best cost and sharpness, so they travel
  // with the weights rather than living in server code.
  struct Matching {
    std::string cost;            // "" | "l1" | "truncated_l1" | "asymmetric" | "beam_mixture"
    double scale = 0;            // likelihood sharpness, 1/m (> 0); 0 = unset
    double ray_spacing_deg = 0;  // matching fan spacing, degrees, (0, 90]; 0 = unset
    // LikelihoodOptions' range-scale search: samples in [1, 9] and the
    // largest scale in [1, 2]; 0 = unset.
    int range_scale_samples = 0;
    double range_scale_max = 0;
  } matching;

  // Kind "fused" only (absent for "mono"): the multi-frame graphs and the
  // learned fusion, see multiframe_encoder.h. The mono graph above serves
  // single frames and the mono half of the fusion; both share 'input' and
  // output.depths_m.
  struct MultiView {
    static constexpr int kMaxChannels = 1024;
    static constexpr int kMaxSources = 8;
    std::string frame_onnx, frame_onnx_sha256;  // "image", "mask" -> features_output
    std::string features_output;                // 1 x feature_channels x 1 x columns
    // Optional ("" = absent): a shared-trunk model's frame_onnx also outputs
    // the mono network's distribution (1 x D x 1 x output.columns, equal to
    // the mono graph's) under this name, so a fused frame runs the trunk once.
    std::string frame_mono_output;
    int feature_channels = 0;
    std::string cost_onnx, cost_onnx_sha256;  // cost_input -> cost_output
    std::string cost_input;                   // 1 x (feature_channels + 1) x D x columns
    std::string cost_output;                  // 1 x 1 x D x columns probabilities
    int columns = 0;                          // multi-view columns, left to right
    int sources = 0;                          // earlier frames swept into
    // The selection MLP with BatchNorm folded: layer i maps cols -> rows
    // (row-major weight, rows x cols), ReLU between layers, softmax after the
    // last -> (w_mono, w_mv). Input: the sources' (x, y, yaw) in the newest
    // frame's body frame, oldest first, then mean mono and mean multi-view
    // depth (metres): 3 * sources + 2 numbers.
    struct Layer {
      int rows = 0, cols = 0;
      std::vector<double> weight, bias;
    };
    std::vector<Layer> selection;
    // F3Loc's hard rule: mono when the sum of the variances of the window's x
    // and y positions is below this (m^2).
    double hard_rule_position_variance_m2 = 0.005;
  };
  std::optional<MultiView> multiview;

  // Full path of the ONNX file (dir / onnx).
  std::string onnx_path() const;

  // Checks every field; errors are InvalidArgument naming the field (as a
  // JSON path, e.g. "input.rgb_std[1]").
  absl::Status Validate() const;
};

// Reads and validates <model_dir>/manifest.json. It does NOT read the ONNX
// file (see ReadVerifiedModelFile). Errors: NotFound when the directory or the
// manifest is missing; InvalidArgument (message naming the file and the
// field) when the manifest is not JSON, lacks a field, has one of the wrong
// type or value, or has an unsupported format or kind.
absl::StatusOr<ModelManifest> ReadModelManifest(const std::string& model_dir);

// Reads the manifest's ONNX file (at most 1 GiB) and checks its SHA-256
// against onnx_sha256. Returns its bytes. Errors: NotFound when missing,
// DataLoss naming both hashes on a mismatch.
absl::StatusOr<std::string> ReadVerifiedModelFile(const ModelManifest& manifest);
// The same for another file of the model directory ('file' named in the
// manifest field 'field', expected hash 'sha256').
absl::StatusOr<std::string> ReadVerifiedModelFile(const ModelManifest& manifest,
                                                  const std::string& file,
                                                  const std::string& sha256,
                                                  const std::string& field);

}  // namespace floc::core

#endif  // FLOC_CORE_MODEL_MANIFEST_H_
