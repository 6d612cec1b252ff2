// Ray tables (F3Loc's "DESDF"): for every cell of a regular grid laid over a
// floorplan and every one of O equally spaced headings, the distance from the
// cell centre to the first occupied map pixel along that heading.
//
// Frames: map frame of the Floorplan (metres, x right, y up). Cell (cx, cy)
// has its centre at ((cx + 0.5) * cell_size, (cy + 0.5) * cell_size); heading
// o points at yaw o * 2 pi / O, CCW from +x. Distances are in metres, clipped
// at max_range_m, stored as 12-bit codes of max_range_m / 4095 (2.4 mm at
// 10 m; a cast is exact up to half of that).
//
// Layout: tiles of 16 x 8 cells (x by y); a tile is stored only when it or the ring
// of cells around it holds a free cell (so every cell a pose's bilinear
// lookup touches is stored), and tiles of walls, of the outside and of
// unknown space cost nothing. Within a tile, heading-major rows of 16 codes
// packed in 24 bytes (planar: 16 low bytes, 8 bytes of high nibbles), so that the matcher decodes a
// run of cells of one heading from consecutive bytes. About 1.5 bytes per stored cell-heading.
//
// Thread-safety: immutable after construction; safe for concurrent reads.
#ifndef FLOC_CORE_RAYMAP_H_
#define FLOC_CORE_RAYMAP_H_

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "core/floorplan.h"

namespace floc::core {

class MappedFile;
class ThreadPool;

// A rectangle of table cells [x0, x0 + width) x [y0, y0 + height); beliefs
// and matching restricted to it store its cells row-major, heading-major
// (values[o][y - y0][x - x0]), like the table.
struct CellBox {
  int x0 = 0, y0 = 0, width = 0, height = 0;
  int64_t cells() const { return static_cast<int64_t>(width) * height; }
  bool empty() const { return width <= 0 || height <= 0; }
  bool Contains(int x, int y) const {
    return x >= x0 && x < x0 + width && y >= y0 && y < y0 + height;
  }
  bool operator==(const CellBox&) const = default;
};

struct RayTableOptions {
  double cell_size_m = 0.1;   // > 0, and >= the floorplan resolution
  int num_headings = 36;      // >= 4
  double max_range_m = 10.0;  // (0, 65]
  // [0, 2] metres. 0: each distance is to the first occupied pixel. > 0: a
  // pass-through table (a plan-tolerant session's second layer, see
  // RayTable::pass_through()): where the first wall a ray meets is at most
  // this thick along the ray and free space lies behind it, the distance is
  // to the next wall behind it instead (one wall skipped, the wall the
  // building may lack: a door drawn closed, a partition since removed).
  // Unknown space behind a wall, and the map border, are never passed.
  double pass_wall_m = 0;
  // A cell is a candidate pose when the map pixel under its centre is free.
  absl::Status Validate() const;
};

// The most (cell, heading) entries a ray table over a floorplan of
// 'width_px' x 'height_px' pixels at 'resolution_m' can hold: grid cells x
// headings, an upper bound on the precompute's work and memory (free cells
// are a subset). Known from an image header, before any decoding.
int64_t RayTableCostBound(int width_px, int height_px, double resolution_m,
                          const RayTableOptions& options);
// ResourceExhausted naming 'limit_name' when RayTableCostBound exceeds
// 'max_cell_headings'.
absl::Status CheckRayTableCost(int width_px, int height_px, double resolution_m,
                               const RayTableOptions& options, int64_t max_cell_headings,
                               const char* limit_name);

class RayTable {
 public:
  // The unit of ReadRun's output (millimetres): what the matcher's costs are
  // evaluated in.
  static constexpr double kMetresPerUnit = 0.001;
  static constexpr int kTileWidth = 16;  // cells along x of a tile
  static constexpr int kTileHeight = 8;  // cells along y of a tile
  static constexpr int kMaxCode = 4095;  // code of max_range_m

  // Builds the table. Work is split over 'pool' when given (else the calling
  // thread). Exact against pixel-traversal ray casting: the distance is where
  // the ray from the cell centre enters its first occupied pixel.
  static absl::StatusOr<RayTable> Build(const Floorplan& floorplan, const RayTableOptions& options,
                                        ThreadPool* pool = nullptr);

  // The pass-through layer matched alongside this table when a likelihood's
  // pass_through_penalty_m > 0 (LikelihoodOptions): a table over the same
  // floorplan and grid built with options().pass_wall_m > 0; nullptr when
  // none is attached. Attach before the table is shared (not thread-safe
  // against concurrent readers); copies share the layer. InvalidArgument when
  // 'layer' is not such a table of the same floorplan, grid and headings.
  const RayTable* pass_through() const { return pass_through_.get(); }
  absl::Status AttachPassThrough(std::shared_ptr<const RayTable> layer);

  const RayTableOptions& options() const { return options_; }
  int width() const { return width_; }    // cells along x
  int height() const { return height_; }  // cells along y
  int num_headings() const { return options_.num_headings; }
  double cell_size() const { return options_.cell_size_m; }
  int64_t num_cells() const { return static_cast<int64_t>(width_) * height_; }
  CellBox grid() const { return {0, 0, width_, height_}; }
  double heading_step() const;  // radians per heading bin
  // The floorplan content hash this table was built from.
  const std::string& floorplan_hash() const { return floorplan_hash_; }

  // Distance in metres from cell (cx, cy) along heading bin o (0 for a cell
  // whose centre is occupied or whose tile is not stored).
  double distance(int cx, int cy, int o) const {
    return code(cx, cy, o) * options_.max_range_m / kMaxCode;
  }
  // The storage quantum in metres: distances are multiples of it.
  double unit_m() const { return options_.max_range_m / kMaxCode; }
  // The stored code of cell (cx, cy) along heading o.
  int code(int cx, int cy, int o) const;
  // dst[i] = distance of flat cell c0 + i (row-major, cy * width() + cx; the
  // run may span rows) along heading o in kMetresPerUnit, for i < len.
  void ReadRun(int o, int64_t c0, int len, float* dst) const;
  // 1 where the cell is a candidate pose (free space), row-major.
  absl::Span<const uint8_t> free_mask() const {
    return {mapped_free_ != nullptr ? mapped_free_ : free_.data(),
            static_cast<size_t>(num_cells())};
  }
  int64_t num_free_cells() const { return num_free_; }
  bool IsFreeCell(int cx, int cy) const {
    return free_mask()[static_cast<size_t>(cy) * width_ + cx] != 0;
  }
  // Map-frame centre of cell (cx, cy).
  Eigen::Vector2d CellCentre(int cx, int cy) const {
    return {(cx + 0.5) * options_.cell_size_m, (cy + 0.5) * options_.cell_size_m};
  }
  // Bytes of the tiles, their index and the free mask. A table loaded from a
  // cache file maps it (see Load): those bytes are then shared pages of the
  // page cache, not this process's heap, and private_bytes() is 0.
  // The attached pass-through layer is not counted (its own memory_bytes()).
  size_t memory_bytes() const {
    return num_tiles() * sizeof(int32_t) + num_stored_tiles_ * TileBytes(num_headings()) +
           num_cells();
  }
  // memory_bytes() of the table Build() would make for 'floorplan', without
  // building it (what storage quotas check first).
  static int64_t MemoryBytesFor(const Floorplan& floorplan, const RayTableOptions& options);
  size_t private_bytes() const { return codes_.size() + slots_.size() * 4 + free_.size(); }
  bool is_mapped() const { return mapping_ != nullptr; }
  int64_t num_stored_tiles() const { return num_stored_tiles_; }
  int64_t num_tiles() const { return int64_t{tiles_x()} * tiles_y(); }

  // Continuous lookup: distance at map-frame point 'p' along yaw 'heading',
  // trilinear in (x, y, heading). Points outside the grid clamp to the border.
  double Interpolate(const Eigen::Vector2d& p, double heading) const;

  // Serialisation to a versioned, checksummed file. The file records the
  // floorplan hash and options; Load rejects (DataLoss / FailedPrecondition)
  // a corrupt file or one built for another floorplan or other options.
  // Load maps the file read-only and shared (core::MappedFile) after checking
  // it, so tables of one floorplan loaded by several processes, or again
  // after a restart, share one copy in the page cache; copies of a loaded
  // table share the mapping.
  absl::Status Save(const std::string& path) const;  // atomic (temp + rename)
  static absl::StatusOr<RayTable> Load(const std::string& path,
                                       const std::string& expected_floorplan_hash,
                                       const RayTableOptions& expected_options);

  // Loads from 'cache_dir' when a valid cache file exists, otherwise builds
  // and saves it (and returns the saved file mapped). 'rebuilt' (optional)
  // reports whether a build happened.
  static absl::StatusOr<RayTable> LoadOrBuild(const Floorplan& floorplan,
                                              const RayTableOptions& options,
                                              const std::string& cache_dir,
                                              ThreadPool* pool = nullptr, bool* rebuilt = nullptr);
  // Builds (or, with a non-empty 'cache_dir', loads or builds as
  // LoadOrBuild) this table's pass-through layer over 'floorplan' (the one it
  // was built from) with walls up to 'pass_wall_m' passable, and attaches it.
  absl::Status BuildPassThrough(const Floorplan& floorplan, double pass_wall_m,
                                const std::string& cache_dir = "", ThreadPool* pool = nullptr);
  // The cache file name for a floorplan and options (content-addressed).
  static std::string CacheFileName(const std::string& floorplan_hash,
                                   const RayTableOptions& options);

 private:
  RayTable() = default;

  static constexpr int kSegmentBytes = kTileWidth * 12 / 8;  // one tile row of one heading
  static size_t TileBytes(int num_headings) {
    return static_cast<size_t>(num_headings) * kTileHeight * kSegmentBytes;
  }
  int tiles_x() const { return (width_ + kTileWidth - 1) / kTileWidth; }
  int tiles_y() const { return (height_ + kTileHeight - 1) / kTileHeight; }
  // Cells along x and y of a table over 'floorplan'.
  static std::pair<int, int> GridSize(const Floorplan& floorplan, const RayTableOptions& options);
  // The 24 bytes of heading o's codes in row (cy % 16) of the tile holding
  // row cy and tile column tx, or nullptr when that tile is not stored.
  const uint8_t* Segment(int o, int cy, int tx) const {
    const int32_t slot = slots_data()[static_cast<size_t>(cy / kTileHeight) * tiles_x() + tx];
    if (slot < 0) return nullptr;
    return codes_data() + static_cast<size_t>(slot) * TileBytes(num_headings()) +
           (static_cast<size_t>(o) * kTileHeight + cy % kTileHeight) * kSegmentBytes;
  }

  RayTableOptions options_;
  int width_ = 0;
  int height_ = 0;
  int64_t num_free_ = 0;
  int64_t num_stored_tiles_ = 0;
  std::string floorplan_hash_;
  const uint8_t* codes_data() const {
    return mapped_codes_ != nullptr ? mapped_codes_ : codes_.data();
  }
  const int32_t* slots_data() const {
    return mapped_slots_ != nullptr ? mapped_slots_ : slots_.data();
  }

  // Built tables own their data ...
  std::vector<uint8_t> codes_;  // stored tiles, TileBytes each
  std::vector<int32_t> slots_;  // tile (row-major) -> its index in codes_, -1 when absent
  std::vector<uint8_t> free_;
  std::shared_ptr<const MappedFile> mapping_;  // ... loaded ones map it
  std::shared_ptr<const RayTable> pass_through_;
  const uint8_t* mapped_codes_ = nullptr;
  const int32_t* mapped_slots_ = nullptr;
  const uint8_t* mapped_free_ = nullptr;
};

// Reference ray caster: walks map pixels (Amanatides-Woo) from map-frame point
// 'p' along yaw 'heading' and returns the distance in metres to where the ray
// enters the first occupied pixel, or 'max_range_m' if none is closer. Used by
// tests, the renderer's checks and refinement; O(range / resolution).
double CastRay(const Floorplan& floorplan, const Eigen::Vector2d& p, double heading,
               double max_range_m);

}  // namespace floc::core

#endif  // FLOC_CORE_RAYMAP_H_
