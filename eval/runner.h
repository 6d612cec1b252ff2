// Runs scenes through the engine and records everything the metrics need.
//  * Single frame (F3Loc's "localize"): ComputeLikelihood over the full ray
//    table, then (a) the plain argmax as F3Loc reports it (cell centre, bin
//    heading, first maximum) and (b) floc's refined estimate (RefinePose from
//    that argmax). In process only: it needs the table.
//  * Sequences (Gibson(t) style): consecutive segments of 'segment_length'
//    frames, each from a uniform prior (Reset), stepped with ground-truth
//    odometry through a LocalizationBackendInterface (in process or remote).
// Progress goes to stderr. Wall-clock time is measured for reporting only.
// Frames: records hold WORLD-frame poses (metres, radians CCW from +x).
// Thread-safety: functions are reentrant; a run uses its arguments exclusively.
#ifndef FLOC_EVAL_RUNNER_H_
#define FLOC_EVAL_RUNNER_H_

#include <cstdint>
#include <map>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/likelihood.h"
#include "core/localizer.h"
#include "core/ray_encoder.h"
#include "core/raymap.h"
#include "eval/backend.h"
#include "eval/metrics.h"
#include "eval/scene.h"
#include "eval/sources.h"

namespace floc::eval {

// Progress line on stderr: "[label] done/total (pct) elapsed, ETA", redrawn
// in place at most every 'min_interval_s' on a terminal, one line per 10 %
// otherwise (logs). Quiet when 'enabled' is false.
// Thread-safety: not thread-safe; one owner.
class Progress {
 public:
  Progress(std::string label, int64_t total, bool enabled = true, double min_interval_s = 0.5);
  ~Progress();  // finishes the line
  void Tick(int64_t n = 1);

 private:
  void Draw(bool final_line);
  const std::string label_;
  const int64_t total_;
  const bool enabled_;
  const bool tty_;
  const double min_interval_s_;
  int64_t done_ = 0;
  int64_t last_decile_ = -1;
  double start_s_ = 0, last_draw_s_ = -1e9;
};

// ---- Single frame --------------------------------------------------------

struct SingleFrameOptions {
  core::LikelihoodOptions likelihood;
  core::RefineOptions refine;
  int stride = 1;      // use every stride-th frame (>= 1)
  int max_frames = 0;  // per scene, 0 = no limit
  absl::Status Validate() const;
};

struct SingleFrameRecord {
  std::string scene;
  int frame = 0;
  core::Pose2 truth, argmax, refined;  // WORLD frame
  PoseError argmax_error, refined_error;
  double likelihood_ms = 0, argmax_ms = 0, refine_ms = 0;
};

struct SingleFrameResult {
  std::vector<SingleFrameRecord> frames;
  int64_t skipped = 0;  // frames whose source failed (counted as misses in the metrics)
};

// 'caster' is the floorplan's exact ray caster (for refinement).
absl::Status RunSingleFrame(const core::RayTable& table, const core::RayCaster& caster,
                            const SceneInterface& scene, RaySourceInterface& source,
                            const SingleFrameOptions& options, core::ThreadPool* pool,
                            Progress* progress, SingleFrameResult* out);

// ---- Sequences -----------------------------------------------------------

struct SequenceOptions {
  int segment_length = kSegmentLength;  // >= 1
  int segment_stride = 0;               // frames between segment starts; 0 = segment_length
  int max_segments_per_scene = 0;       // 0 = all full segments
  // 1-based steps of the first segment (of the first scene) at which to keep
  // a posterior snapshot for the heatmap sequence (in-process backends only).
  std::vector<int> heatmap_steps = {1, 2, 3, 5, 10, 20, 50, 100};
  absl::Status Validate() const;
};

struct SegmentRecord {
  std::string scene;
  int start_frame = 0;
  std::vector<core::Pose2> truth, estimate, argmax;  // WORLD frame, per frame
  std::vector<double> errors;          // position error of 'estimate', metres (NaN = no estimate)
  std::vector<double> heading_errors;  // radians
  std::vector<double> argmax_errors;   // position error of the raw argmax
  std::vector<core::TrackStatus> statuses;
  // Diagnostics per frame (NaN without an estimate): the estimate's
  // fit_residual_m and the masses of its first two modes (0 when absent).
  std::vector<double> fit_residuals, top_mode_masses, second_mode_masses;
  std::vector<core::StageTimings> timings;
  std::vector<double> round_trip_ms;
};

struct HeatmapSnapshot {
  int step = 0;       // 1-based within the segment
  cv::Mat posterior;  // CV_32F, max over heading, row 0 = bottom cell row
  double cell_size_m = 0;
  core::Pose2 truth_map, estimate_map;  // MAP frame of the floorplan
};

struct SequenceResult {
  std::vector<SegmentRecord> segments;
  std::vector<HeatmapSnapshot> heatmaps;
  std::string heatmap_scene;
  int64_t failed_observations = 0;  // frames whose source failed (odometry only)
};

// Number of segments RunSequences will run on 'scene'.
int CountSegments(const SceneInterface& scene, const SequenceOptions& options);

absl::Status RunSequences(LocalizationBackendInterface& backend, const SceneInterface& scene,
                          RaySourceInterface& source, const SequenceOptions& options,
                          Progress* progress, SequenceResult* out);

// ---- Experiments ---------------------------------------------------------

// One row of the results: a source, a ray-table resolution and a matching
// configuration, evaluated single-frame and/or as sequences.
struct ExperimentConfig {
  std::string name;  // unique, [A-Za-z0-9_.-]+ (used in file names)
  std::string description;
  SourceKind source = SourceKind::kOracle;
  OracleOptions oracle;
  DepthImageSourceOptions depth;
  DepthScanOptions depth_scan;
  BearingOptions column_bearings;  // the depth40 and encoder sources' ray fan
  std::string encoder_dir;         // SourceKind::kEncoder: model directory
  // SourceKind::kEncoder: the observation model to run; unset = the model's default.
  std::optional<core::ObservationModel> observation_model;
  // SourceKind::kEncoder, mono models: per-ray weights from the predicted
  // depth spread (core::MonoEncoderOptions::weight_by_uncertainty).
  bool encoder_uncertainty_weights = false;
  // SourceKind::kEncoder: apply the manifest's calibrated matching (see
  // WithModelMatching) where the experiment did not set the key explicitly.
  bool model_matching = false;
  bool explicit_cost = false, explicit_scale = false, explicit_ray_spacing = false;
  bool explicit_range_scales = false;
  core::RayTableOptions table;
  core::LocalizerOptions localizer;  // its likelihood options drive single-frame too
  bool run_single_frame = true;
  bool run_sequences = true;
  SingleFrameOptions single;  // 'likelihood' and 'refine' are taken from 'localizer'
  SequenceOptions sequence;
  absl::Status Validate() const;
};

struct ExperimentResult {
  ExperimentConfig config;
  std::string backend;
  SingleFrameResult single;
  SequenceResult sequence;
  // scene name -> floorplan, for trajectory plots
  std::map<std::string, std::shared_ptr<const core::Floorplan>> floorplans;
  double table_build_ms = 0;
  double wall_s = 0;
  std::vector<std::string> notes;  // e.g. skipped sources
  // SourceKind::kEncoder: the manifest's version of the model that ran
  // ("<name>-<ONNX hash>"), so a results file names its weights; else empty.
  std::string model_version;
};

// 'config' with the encoder manifest's matching applied (when model_matching
// is set and the source is the encoder): cost, scale and ray spacing, each
// unless set explicitly. Errors: the manifest's (NotFound, InvalidArgument).
absl::StatusOr<ExperimentConfig> WithModelMatching(const ExperimentConfig& config);

// Makes the source an experiment names.
absl::StatusOr<std::unique_ptr<RaySourceInterface>> MakeSource(const ExperimentConfig& config);

// Runs 'config' on 'scenes'. Sequences go through 'backend' when given, else
// through an in-process backend built from the config; single-frame eval
// always runs in process. 'show_progress' draws progress lines on stderr.
absl::StatusOr<ExperimentResult> RunExperiment(const ExperimentConfig& config,
                                               const std::vector<const SceneInterface*>& scenes,
                                               LocalizationBackendInterface* backend,
                                               core::ThreadPool* pool, bool show_progress);

}  // namespace floc::eval

#endif  // FLOC_EVAL_RUNNER_H_
