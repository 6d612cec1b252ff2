// Histogram filter over (cell, heading) of a RayTable grid, as in F3Loc and
// the FLoc paper, with a correct motion model and rich estimates.
//
// State: a probability for each (heading bin o, cell), heading-major like the
// table, over free cells only; it always sums to 1 (renormalised every step,
// accumulated in double), and a small uniform floor keeps every free pose
// reachable so that global relocalization needs no special case.
// Predict: the SE(2) relative motion (dx, dy in the body frame, dyaw) is
// applied per heading bin as a sub-cell shift R(theta_o) (dx, dy) blurred by a
// Gaussian whose sigma grows with the motion (sigma = sigma0 + alpha * |d|),
// and a circular Gaussian shift of the heading bins; kernels are integrated
// over cells so they stay normalised for any motion size or sigma.
// Window: while the belief is concentrated (tracking), the filter stores,
// predicts and matches only a box of cells around its mass, all headings;
// every free pose outside holds one shared background probability (the
// uniform floor's level), so a frame costs what the box costs, not the map.
// The box grows before each motion by the motion and its uncertainty, and
// shrinks after each update to the bounding box of the cells that remain when
// the least likely cells holding at most dropped_mass in all are discarded
// (by default as much as the uniform floor adds per update), and so are the
// cells whose mass is within background_multiple of the background's level
// (indistinguishable from it: a soft likelihood keeps map-wide tails a few
// times the floor's level, which would hold far more than dropped_mass). The rest of
// the map is re-examined without a belief: each update matches every
// reexamine_every-th row (read-only, one heading sample, a different phase
// each time; a wider stride on maps over reexamine_max_cells cells), so the
// whole map is seen every stride updates at a bounded cost per frame, and the whole map at once
// when the window explains an observation poorly (suspicious_log_evidence). When the observation
// puts escape_mass or more outside the box, or the evidence is bad (lost-track rule), the filter
// goes dense for that update, and stays dense while updates are bad (and for reexamine_every
// updates after), so a kidnapped or lost camera relocalizes as it would without a window (at worst
// reexamine_every updates later: a window whose every cell explains the
// observation equally badly is only caught by the rows that hold a better
// place). Estimates account for the background exactly (its
// moments are known from the free cells), so they match the dense filter's.
// Blocks: on a map whose dense belief would exceed window.max_belief_bytes
// (a 200 m floor: 576 MB), the filter never stores it. Whenever the whole map
// is in play (no hint, a lost track, a window that gave way) the belief lives
// on blocks of f x f cells, f the smallest that fits, each holding the mass
// of its poses and scored by its best cell (MultiplyByPooledLikelihood: a
// block's score is never below that of the best pose in it, so the search
// keeps too many places rather than losing the true one); as soon as the
// block belief's mass fits a window, it is handed to a window at full
// resolution, spread over each block's cells by that frame's likelihood.
// Frames: map frame of the table (metres, radians CCW from +x).
// Thread-safety: not thread-safe; one owner (a session) at a time.
#ifndef FLOC_CORE_FILTER_H_
#define FLOC_CORE_FILTER_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/likelihood.h"
#include "core/raymap.h"
#include "core/track_status.h"

namespace floc::core {

struct MotionNoise {
  double sigma_xy_m = 0.05;        // per step, plus...
  double sigma_xy_per_m = 0.1;     // ... this much per metre travelled
  double sigma_yaw_rad = 0.05;     // per step, plus...
  double sigma_yaw_per_rad = 0.1;  // ... this much per radian turned
  double sigma_yaw_per_m = 0.02;   // ... and this much per metre travelled
  absl::Status Validate() const;
};

struct FilterWindowOptions {
  bool enabled = true;
  double max_area_fraction = 0.25;  // (0, 1]: window while the box is at most this part of the grid
  double dropped_mass = 1e-6;       // (0, 0.01]: mass of least likely cells a shrink discards
  // 0 (off) or [1, 1000]: a shrink also discards every cell whose mass (all
  // headings) is at most this many times the uniform floor's level per cell
  // (FilterOptions.uniform_floor / free cells). Such a cell becomes background
  // (the floor's level), so the belief changes by at most this multiple of the
  // floor's mass; a real second hypothesis sits orders of magnitude higher.
  double background_multiple = 16.0;
  int reexamine_every = 16;  // [1, 1000]: the map is re-examined 1 row in this many per update
  // 0 (no cap) or >= 1024: at most this many cells re-examined per update.
  // On a larger map the row stride grows past reexamine_every (the filter's
  // reexamine_stride()), so a tracking frame's cost stays bounded on any map
  // and the whole map is seen every stride updates (at 0.1 m, a 200 m floor:
  // every 62 updates; a 50 m one: every 16, as reexamine_every says).
  int64_t reexamine_max_cells = 65536;
  double escape_mass = 1e-3;  // (0, 1): outside mass after a re-examination that goes dense
  // < 0: a window update whose evidence (against the window's best) is below
  // this re-examines the whole map at once. Above lost_log_evidence, so that
  // a kidnap is seen before the window's own belief has spread out of
  // "tracking" (the lost-track rule only runs while tracking).
  double suspicious_log_evidence = -3.0;
  // 0 (no limit) or >= 65536: the most bytes the belief may take, a window's
  // too. A map whose dense belief (cells x headings x 4 B) is larger is
  // searched on blocks (see the file comment): 48 MiB keeps a 0.1 m grid
  // dense up to ~58 m x 58 m and puts a 200 m floor on 0.4 m blocks (36 MB).
  int64_t max_belief_bytes = int64_t{48} << 20;
  absl::Status Validate() const;
};

// Plans draw walls the building lacks (a door drawn closed, a partition
// since removed); a camera walks through them. By default a step's mass that
// lands in a plan wall is impossible and deleted, so the belief follows the
// camera through such a wall only by its blur's tail (a few per cent for a
// wall thicker than the step). With crossing_probability p > 0 that
// share p of it continues along the step's direction to the first free cell
// behind the wall, when the wall is at most max_wall_m thick (thicker walls,
// and mass that blurs into a wall without crossing it, are deleted as
// before); the rest is deleted. A prior that plan walls are absent with
// probability about p.
struct WallCrossingOptions {
  double crossing_probability = 0;  // [0, 1]; 0 = plan walls are impassable (F3Loc)
  double max_wall_m = 0.3;          // (0, 2], metres
  absl::Status Validate() const;
};

struct FilterOptions {
  MotionNoise motion;
  WallCrossingOptions wall_crossing;
  FilterWindowOptions window;
  double uniform_floor = 1e-6;  // mass spread uniformly after every update
  // Status rules (see EstimatePose):
  double tracking_radius_m = 0.5;    // r68 below this ...
  double tracking_mode_mass = 0.8;   // ... and the top mode holding this much -> tracking
  double ambiguous_mode_mass = 0.1;  // a second mode with this much -> ambiguous
  double mode_separation_m = 1.0;    // modes closer than this merge
  int max_modes = 5;
  // Lost: while tracking, an update is "bad" when the observation's evidence
  // under the predicted belief, log sum_x bel(x) L(x) / max_x L(x), is below
  // lost_log_evidence. The track is declared lost (a) after lost_frames
  // consecutive bad updates, when the filter resets to uniform (global
  // relocalization), or (b) at once when an update that is bad, or follows
  // bad ones, moved the MAP more than mode_separation_m: the uniform floor let the belief jump to
  // where the camera really is (a kidnapped or badly drifted camera), which the client must hear
  // about because the pose jumped.
  double lost_log_evidence = -6.0;
  int lost_frames = 5;
  bool relocalize_when_lost = true;
  absl::Status Validate() const;
};

struct PoseMode {
  Pose2 pose;       // map frame, refined
  double mass = 0;  // posterior mass within mode_separation_m / 2
};

struct PoseEstimate {
  Pose2 pose;         // map frame; MAP refined below the cell and bin size
  Pose2 argmax_pose;  // raw MAP cell centre and bin heading (F3Loc's output)
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();  // (x, y, yaw) over the whole posterior
  double horizontal_radius_68_m = 0;   // 68% of the mass lies within this radius of 'pose'
  double heading_accuracy_68_rad = 0;  // 68% of the heading mass within +- this of pose.yaw
  double entropy_nats = 0;
  std::vector<PoseMode> modes;  // up to max_modes, separated, by decreasing mass
  TrackStatus status = TrackStatus::kConverging;
  double log_evidence = 0;  // of the last update (see FilterOptions)
  // Localizer only: mean of min(|observed - predicted|, 1.5 m) over this
  // frame's valid rays at 'pose' with exact ray casts, metres; how well the
  // reported pose explains what the camera sees. 0 when not computed.
  double fit_residual_m = 0;
  bool relocalized = false;  // the filter reset itself during the last update
  int64_t steps = 0;         // updates since the last reset
};

class HistogramFilter {
 public:
  // 'table' must outlive the filter.
  static absl::StatusOr<std::unique_ptr<HistogramFilter>> Create(const RayTable& table,
                                                                 const FilterOptions& options,
                                                                 ThreadPool* pool = nullptr);
  HistogramFilter(const HistogramFilter&) = delete;
  HistogramFilter& operator=(const HistogramFilter&) = delete;

  // Uniform over free cells and all headings.
  void ResetUniform();
  // Gaussian around a map-frame pose (sigma in metres and radians); falls back
  // to uniform if no free cell lies within 3 sigma.
  void ResetToPose(const Pose2& map_pose, double sigma_m, double sigma_rad);

  // Motion update with a body-frame relative motion. InvalidArgument (and no
  // change of state) when ValidateMotion rejects it.
  absl::Status Predict(const Pose2& relative_motion);
  // The motions Predict accepts: finite, at most kMaxStepM of translation.
  // Callers that keep state of their own (Localizer's window) check first.
  static constexpr double kMaxStepM = 100.0;
  static absl::Status ValidateMotion(const Pose2& relative_motion);
  // Measurement update: belief *= L, renormalise, uniform floor, lost-track
  // rule (which may reset the belief and re-apply 'likelihood').
  // InvalidArgument if the volume does not match the grid.
  absl::Status Update(const LikelihoodVolume& likelihood);
  // The same update computed from the rays. Windowed: over the window only
  // (any cost; an unbounded one is taken relative to the window's best).
  // Dense: tile by tile without a volume when the cost is bounded (see
  // CostIsBounded; saves the volume's memory, as large as the belief, and one
  // pass), else through a temporary volume.
  absl::Status UpdateWithRays(const Rays& rays, const LikelihoodOptions& options);
  // The estimate of the current belief, and the frame's status decision
  // (TrackStatusMachine::Decide, with FilterOptions' rules): first match wins,
  // kLost on the update that declared the track lost ('relocalized' is then
  // set) or when the MAP jumped after bad updates; kTracking when r68 <=
  // tracking_radius_m and the top mode holds >= tracking_mode_mass;
  // kAmbiguous when two or more modes hold >= ambiguous_mode_mass each;
  // kConverging otherwise. Call once per update: it is a state transition.
  PoseEstimate Estimate();
  // The same summary without a status decision ('status' is the last one
  // reported): for pictures, tests and diagnostics between frames.
  PoseEstimate Summarize() const;
  // The localizer's fit check of this frame's refined pose (see
  // TrackStatusMachine::ReportFit); returns the status to report.
  TrackStatus ReportFit(double fit_residual_m, double max_residual_m) {
    return track_.ReportFit(fit_residual_m, max_residual_m);
  }

  // The belief over the whole grid, laid out like the table
  // (values[o * num_cells + cy * W + cx]), the background filled in outside
  // the window. O(grid); for pictures and tests, not per frame.
  std::vector<float> DenseBelief() const;
  // Per cell of the grid (row-major), the largest belief over headings: what
  // posterior pictures show. O(grid cells), not O(grid x headings) memory.
  std::vector<float> CellMaxima() const;
  // The table cells the filter stores and works on: the whole grid unless
  // windowed (blocks cover the whole grid).
  CellBox window() const { return blocks() ? fine_.all() : box_; }
  bool windowed() const { return !blocks() && !(box_ == fine_.all()); }
  // Table cells per block side of the whole-map search: 1 when the map's
  // dense belief fits max_belief_bytes (or windowing is off).
  int block_factor() const { return coarse_.factor; }
  // Whether the belief is on blocks now (a whole-map search on a large map).
  bool blocks() const { return grid_ != &fine_; }
  // Matching passes outside the window (row subsets or the whole map) so far.
  int64_t reexaminations() const { return reexaminations_; }
  // Rows between re-examined rows (FilterWindowOptions): the whole map is
  // re-examined every this many windowed updates.
  int reexamine_stride() const { return reexamine_stride_; }
  int width() const { return fine_.width; }  // table cells
  int height() const { return fine_.height; }
  int num_headings() const { return num_headings_; }
  const RayTable& table() const { return table_; }
  size_t memory_bytes() const;
  TrackStatus status() const { return track_.status(); }  // as last reported
  // log sum_x bel(x) L(x) of the last update, with the predicted belief
  // normalised: the log marginal likelihood of that observation given all
  // earlier ones (summed over a sequence it compares models, e.g. plan
  // scales; see scale_calibration.h). 0 before the first update.
  double last_log_marginal() const { return last_log_marginal_; }

 private:
  // Moments of the free cells' centres (metres) over a region.
  struct FreeMoments {
    double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
    FreeMoments operator-(const FreeMoments& o) const {
      return {n - o.n, sx - o.sx, sy - o.sy, sxx - o.sxx, syy - o.syy, sxy - o.sxy};
    }
  };

  // The cells a belief lives on: the table's (factor 1) or blocks of
  // factor x factor of them (free when any of their cells is).
  struct Grid {
    int factor = 1;
    int width = 0, height = 0;
    double cell_size = 0;              // metres
    const uint8_t* free = nullptr;     // row-major
    std::vector<uint8_t> own_free;     // blocks: the storage of 'free'
    std::vector<uint16_t> free_cells;  // blocks: free table cells in each
    int64_t num_free = 0;
    FreeMoments moments;
    CellBox all() const { return {0, 0, width, height}; }
    int64_t cells() const { return int64_t{width} * height; }
    Eigen::Vector2d CellCentre(int cx, int cy) const {
      return {(cx + 0.5) * cell_size, (cy + 0.5) * cell_size};
    }
  };
  // Multiplies a belief-shaped buffer over the table cells of a box by
  // exp(log L - c) of this frame's observation (c: any constant, 0 outside
  // free space): what a hand-over from blocks spreads each block's mass by.
  // nullptr: spread evenly.
  using BoxLikelihood = std::function<void(const CellBox&, float*)>;

  HistogramFilter(const RayTable& table, const FilterOptions& options, ThreadPool* pool);
  int64_t free_outside() const { return grid_->num_free - static_cast<int64_t>(box_moments_.n); }
  double outside_mass() const { return background_ * double(free_outside()) * num_headings_; }
  // Re-stores the belief over 'box' (clamped to the grid): cells entering
  // take the background, the mass of cells leaving is discarded and the
  // rest renormalised (the total is conserved).
  void SetBox(CellBox box);
  // The box around the cells above the background threshold, or the whole
  // map when that is too large (or windowing is off); from blocks, a hand-over
  // to a window when their mass fits one.
  void Rebox(const BoxLikelihood& spread);
  // The block holding table cell c (flat, row-major).
  size_t BlockOf(int64_t c) const {
    const int f = coarse_.factor;
    return static_cast<size_t>((c / fine_.width) / f) * coarse_.width + (c % fine_.width) / f;
  }
  // Sets coarse_ to blocks of f x f table cells.
  void MakeBlocks(int f);
  // Whether a window of table cells may be stored (max_area_fraction,
  // max_belief_bytes).
  bool BoxFits(const CellBox& box) const;
  // Puts the whole map in play: the table's grid, or blocks on a large map.
  void GoWide();
  // Fine window -> blocks (mass summed, background included) and back (each
  // block's mass spread over its free cells in 'box', a block-aligned box of
  // table cells, by 'spread').
  void ToBlocks();
  void ToFine(const CellBox& box, const BoxLikelihood& spread);
  // The matching pass over the whole map in play: the table's grid, or
  // blocks scored by their best cell; 'log_bound' as MultiplyByLikelihood's.
  absl::StatusOr<FusedUpdateStats> MultiplyWide(const Rays& rays, const LikelihoodOptions& options,
                                                std::optional<double> log_bound = std::nullopt);
  // The spread a hand-over from blocks uses for this frame's rays.
  BoxLikelihood RaysInBox(const Rays& rays, const LikelihoodOptions& options) const;
  // Moments of the free cells of grid 'g' in 'box'; their mask (row-major)
  // into 'mask'.
  static FreeMoments MomentsOf(const Grid& g, const CellBox& box, std::vector<uint8_t>* mask);
  // Scales the belief to sum 1; returns the sum before scaling.
  double Normalize();
  // belief *= exp(log L - max log L); returns the sums before and after.
  std::pair<double, double> ApplyLikelihood(const LikelihoodVolume& likelihood);
  // Dense update from rays: fused when the cost is bounded, else through a
  // likelihood volume (as large as the belief; only on dense frames).
  absl::Status UpdateDense(const Rays& rays, const LikelihoodOptions& options);
  void UpdateWithVolume(const LikelihoodVolume& likelihood);
  // Relocalization's second look: multiplies the fresh uniform belief by the
  // observation (fused for bounded costs, else through a volume), normalises.
  void ReapplyToUniform(const Rays& rays, const LikelihoodOptions& options);
  absl::Status UpdateWindowed(const Rays& rays, const LikelihoodOptions& options);
  // Evidence, lost-track rule, renormalisation and floor after the belief was
  // multiplied by L / exp(log_scale) * max L and the background by
  // 'outside_factor' (its mean likelihood in the same units); 'reapply'
  // multiplies a fresh uniform belief by L again (for relocalization).
  void FinishUpdate(double mass_before, double mass_after, double log_scale, double outside_factor,
                    const std::function<void()>& reapply);
  void ApplyFloor();
  // belief = belief * scale * (1 - floor) + floor / N over free cells; the
  // background is also multiplied by 'outside_factor'.
  void ScaleAndFloor(double scale, double outside_factor);
  void ShiftHeadings(double shift_bins, double sigma_bins);
  // Summarize()'s parts. SummarizeSlices: one pass over the volume that
  // fills marginal_ (the position marginal over the box) and returns each
  // heading's mass, first moments, entropy and argmax. LocalMean: the
  // posterior mean within +-2 cells and bins of box cell (lx, ly), bin bo.
  // Spread: covariance, 68% radius and heading accuracy about est->pose.
  // Modes: the position marginal's modes, the MAP's (box cell) first.
  struct SliceStats;
  std::vector<SliceStats> SummarizeSlices() const;
  Pose2 LocalMean(int lx, int ly, int bo) const;
  void Spread(const std::vector<SliceStats>& stats, PoseEstimate* est) const;
  std::vector<PoseMode> Modes(int64_t map_cell, const Pose2& pose) const;
  // Returns the mass left in free space within the box.
  double TranslateSlices(const Pose2& motion, double sigma_m);

  const RayTable& table_;
  const FilterOptions options_;
  ThreadPool* const pool_;
  const int num_headings_;
  Grid fine_;                      // the table's cells
  Grid coarse_;                    // blocks; factor 1 (unused) when the dense belief fits
  const Grid* grid_ = &fine_;      // the one the belief is on
  CellBox box_;                    // the stored cells of grid_; all of it when dense
  std::vector<float> belief_;      // box_.cells() per heading, heading-major
  std::vector<uint8_t> box_free_;  // free mask of box_, row-major
  FreeMoments box_moments_;
  double background_ = 0;  // probability of each free pose outside box_
  int next_strip_ = 0;
  int reexamine_stride_ = 1;
  int dense_hold_ = 0;  // updates to stay dense after the window gave way
  int64_t reexaminations_ = 0;
  double last_log_evidence_ = 0;
  double last_log_marginal_ = 0;
  TrackStatusMachine track_;
  bool relocalized_ = false;
  int64_t steps_ = 0;
  // Scratch of Summarize (so it allocates nothing per frame): a const
  // Summarize is not safe against a concurrent one on the same filter.
  mutable std::vector<float> marginal_;
};

}  // namespace floc::core

#endif  // FLOC_CORE_FILTER_H_
