// Ray-table construction: every (cell, heading) ray is cast with RayCaster
// (sphere tracing over a distance transform, exact at the end), all headings
// of a cell together (RayCaster::CastManyDirections overlaps their dependent loads), in
// parallel over the stored tiles; and the tiles' 12-bit storage.
#include "core/raymap.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <tuple>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/file_util.h"
#include "core/parallel.h"
#include "core/pixel_traversal.h"
#include "core/ray_caster.h"
#include "core/simd.h"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define FLOC_RAYMAP_AVX2 1
#else
#define FLOC_RAYMAP_AVX2 0
#endif

namespace floc::core {

int64_t RayTableCostBound(int width_px, int height_px, double resolution_m,
                          const RayTableOptions& options) {
  const auto cells = [&](int px) {
    return static_cast<int64_t>(std::ceil(px * resolution_m / options.cell_size_m));
  };
  return cells(width_px) * cells(height_px) * options.num_headings;
}

absl::Status CheckRayTableCost(int width_px, int height_px, double resolution_m,
                               const RayTableOptions& options, int64_t max_cell_headings,
                               const char* limit_name) {
  const int64_t cost = RayTableCostBound(width_px, height_px, resolution_m, options);
  if (cost <= max_cell_headings) return absl::OkStatus();
  return absl::ResourceExhaustedError(
      absl::StrCat("floorplan of ", width_px, "x", height_px, " px at ", resolution_m, " m/px (",
                   width_px * resolution_m, " m x ", height_px * resolution_m,
                   " m) needs a ray table of up to ", cost, " cell-headings (", options.cell_size_m,
                   " m cells x ", options.num_headings, " headings), over ", limit_name, " = ",
                   max_cell_headings, "; crop the map to the building or raise the limit"));
}

namespace {

constexpr char kMagic[8] = {'F', 'L', 'O', 'C', 'R', 'A', 'Y', 'T'};
// 2: 12-bit codes in 16 x 8-cell tiles (1: dense uint16 millimetres).
constexpr uint32_t kFormatVersion = 2;

// RayTableOptions::pass_wall_m as the file header stores it (micrometres).
int32_t PassWallMicrons(const RayTableOptions& options) {
  return static_cast<int32_t>(std::lround(options.pass_wall_m * 1e6));
}

// Which cells are castable (centre pixel not occupied) and which are
// candidate poses (centre pixel free), row-major over a w x h grid.
struct CellClasses {
  std::vector<uint8_t> castable, free;
  int64_t num_free = 0;
};

CellClasses ClassifyCells(const Floorplan& floorplan, double cell_size, int w, int h) {
  CellClasses out;
  out.castable.assign(static_cast<size_t>(w) * h, 0);
  out.free.assign(static_cast<size_t>(w) * h, 0);
  const double res = floorplan.resolution();
  for (int cy = 0; cy < h; ++cy) {
    const int iy = static_cast<int>(std::floor((cy + 0.5) * cell_size / res));
    for (int cx = 0; cx < w; ++cx) {
      const int ix = static_cast<int>(std::floor((cx + 0.5) * cell_size / res));
      const size_t i = static_cast<size_t>(cy) * w + cx;
      out.castable[i] = !floorplan.IsOccupied(ix, iy);
      out.free[i] = floorplan.IsFree(ix, iy);
      out.num_free += out.free[i];
    }
  }
  return out;
}

// Tile (row-major) -> slot in the tile store, in raster order, for the tiles
// whose cells or surrounding ring of cells hold a free cell; -1 for the
// others. *stored is the number of slots.
std::vector<int32_t> AssignSlots(const std::vector<uint8_t>& free, int w, int h, int tile_w,
                                 int tile_h, int64_t* stored) {
  const int tx = (w + tile_w - 1) / tile_w, ty = (h + tile_h - 1) / tile_h;
  std::vector<int32_t> slots(static_cast<size_t>(tx) * ty, -1);
  for (int cy = 0; cy < h; ++cy) {
    const int ty0 = std::max(cy - 1, 0) / tile_h, ty1 = std::min(cy + 1, h - 1) / tile_h;
    for (int cx = 0; cx < w; ++cx) {
      if (!free[static_cast<size_t>(cy) * w + cx]) continue;
      const int tx0 = std::max(cx - 1, 0) / tile_w, tx1 = std::min(cx + 1, w - 1) / tile_w;
      for (int y = ty0; y <= ty1; ++y) {
        for (int x = tx0; x <= tx1; ++x) slots[static_cast<size_t>(y) * tx + x] = 0;
      }
    }
  }
  int32_t next = 0;
  for (int32_t& s : slots) s = s == 0 ? next++ : -1;
  *stored = next;
  return slots;
}

// A segment's kTileWidth 12-bit codes in 1.5 * kTileWidth bytes, planar so
// that decoding vectorises: the low bytes of codes 0..T-1, then T / 2 bytes
// of high nibbles, code i's in byte T + i % (T / 2), bits 4 * (i / (T / 2)).
constexpr int kHalf = RayTable::kTileWidth / 2;

void PackSegment(const uint16_t* codes, uint8_t* out) {
  for (int i = 0; i < RayTable::kTileWidth; ++i) {
    out[i] = static_cast<uint8_t>(codes[i] & 0xff);
    out[RayTable::kTileWidth + i % kHalf] |=
        static_cast<uint8_t>((codes[i] >> 8) << (4 * (i / kHalf)));
  }
}

int UnpackCode(const uint8_t* segment, int i) {
  return segment[i] |
         (((segment[RayTable::kTileWidth + i % kHalf] >> (4 * (i / kHalf))) & 0xf) << 8);
}

// out[i] = unit * code i of the segment, i < kTileWidth.
inline void DecodeSegment(const uint8_t* __restrict p, float unit, float* __restrict out) {
  for (int i = 0; i < RayTable::kTileWidth; ++i) {
    out[i] = static_cast<float>(UnpackCode(p, i)) * unit;
  }
}

#if FLOC_RAYMAP_AVX2
// The same in AVX2: widen the 16 low bytes and the 16 nibbles to 32-bit
// lanes, combine, convert. Compilers do not find this themselves.
__attribute__((target("avx2"))) inline void DecodeSegmentAvx2(const uint8_t* __restrict p,
                                                              __m256 unit, float* __restrict out) {
  static_assert(RayTable::kTileWidth == 16);
  const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i hi = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 16));
  const __m128i mask = _mm_set1_epi8(0x0f);
  const __m128i nibbles =
      _mm_unpacklo_epi64(_mm_and_si128(hi, mask), _mm_and_si128(_mm_srli_epi16(hi, 4), mask));
  for (int half = 0; half < 2; ++half) {
    const __m128i l = half == 0 ? lo : _mm_srli_si128(lo, 8);
    const __m128i n = half == 0 ? nibbles : _mm_srli_si128(nibbles, 8);
    const __m256i code =
        _mm256_or_si256(_mm256_cvtepu8_epi32(l), _mm256_slli_epi32(_mm256_cvtepu8_epi32(n), 8));
    _mm256_storeu_ps(out + 8 * half, _mm256_mul_ps(_mm256_cvtepi32_ps(code), unit));
  }
}
#endif

// Cells [x_begin, x_end) of one row of one heading: 'slots' is the row's
// tile slots, 'codes' the tile store, 'offset' the bytes of the row's segment
// into each tile. The matcher's inner read: per tile, one slot lookup.
// (Always inlined, so that the AVX2 caller's decode inlines into its loop.)
template <typename Decode>
__attribute__((always_inline)) inline void DecodeRowWith(const int32_t* __restrict slots,
                                                         const uint8_t* __restrict codes,
                                                         size_t tile_bytes, size_t offset,
                                                         int x_begin, int x_end,
                                                         float* __restrict out, Decode decode) {
  constexpr int kT = RayTable::kTileWidth;
  for (int x = x_begin; x < x_end;) {
    const int tx = x / kT, tile_x0 = tx * kT;
    const int hi = std::min(x_end, tile_x0 + kT);
    float* dst = out + (x - x_begin);
    const int32_t slot = slots[tx];
    if (slot < 0) {
      std::fill(dst, dst + (hi - x), 0.0f);
    } else {
      const uint8_t* segment = codes + static_cast<size_t>(slot) * tile_bytes + offset;
      if (x == tile_x0 && hi == tile_x0 + kT) {
        decode(segment, dst);
      } else {
        float whole[kT];
        decode(segment, whole);
        std::copy(whole + (x - tile_x0), whole + (hi - tile_x0), dst);
      }
    }
    x = hi;
  }
}

void DecodeRow(const int32_t* slots, const uint8_t* codes, size_t tile_bytes, size_t offset,
               int x_begin, int x_end, float unit, float* out) {
  DecodeRowWith(slots, codes, tile_bytes, offset, x_begin, x_end, out,
                [unit](const uint8_t* p, float* o) { DecodeSegment(p, unit, o); });
}

#if FLOC_RAYMAP_AVX2
__attribute__((target("avx2"))) void DecodeRowAvx2(const int32_t* slots, const uint8_t* codes,
                                                   size_t tile_bytes, size_t offset, int x_begin,
                                                   int x_end, float unit, float* out) {
  const __m256 units = _mm256_set1_ps(unit);
  DecodeRowWith(
      slots, codes, tile_bytes, offset, x_begin, x_end,
      out, [units](const uint8_t* p, float* o) __attribute__((target("avx2"))) {
        DecodeSegmentAvx2(p, units, o);
      });
}
#endif

// The row decoder this CPU runs, chosen once.
using DecodeRowFn = void (*)(const int32_t*, const uint8_t*, size_t, size_t, int, int, float,
                             float*);
#if FLOC_RAYMAP_AVX2
const DecodeRowFn kDecodeRow = __builtin_cpu_supports("avx2") ? DecodeRowAvx2 : DecodeRow;
#else
const DecodeRowFn kDecodeRow = DecodeRow;
#endif

}  // namespace

double CastRay(const Floorplan& floorplan, const Eigen::Vector2d& p, double heading,
               double max_range_m) {
  // Plain traversal from the start, without RayCaster's distance transform:
  // the reference that RayCaster's tests compare against.
  const double res = floorplan.resolution();
  // Snap cos/sin of axis headings (cos(3 pi / 2) = -1.8e-16) to exact zeros.
  const double dx = std::abs(std::cos(heading)) < 1e-12 ? 0.0 : std::cos(heading);
  const double dy = std::abs(std::sin(heading)) < 1e-12 ? 0.0 : std::sin(heading);
  const double t_limit = max_range_m / res;
  const double t =
      TraversePixels(p.x() / res, p.y() / res, dx, dy, t_limit, std::numeric_limits<int>::max(),
                     [&floorplan](int ix, int iy) { return floorplan.IsOccupied(ix, iy); });
  return t >= t_limit ? max_range_m : t * res;
}

absl::Status RayTableOptions::Validate() const {
  if (!(cell_size_m > 0) || !std::isfinite(cell_size_m)) {
    return absl::InvalidArgumentError("RayTableOptions.cell_size_m must be > 0");
  }
  if (num_headings < 4 || num_headings > 720) {
    return absl::InvalidArgumentError("RayTableOptions.num_headings must be in [4, 720]");
  }
  if (!(max_range_m > 0 && max_range_m <= 65.0)) {
    return absl::InvalidArgumentError("RayTableOptions.max_range_m must be in (0, 65]");
  }
  if (!(pass_wall_m >= 0 && pass_wall_m <= 2.0)) {
    return absl::InvalidArgumentError("RayTableOptions.pass_wall_m must be in [0, 2]");
  }
  return absl::OkStatus();
}

absl::Status RayTable::BuildPassThrough(const Floorplan& floorplan, double pass_wall_m,
                                        const std::string& cache_dir, ThreadPool* pool) {
  if (floorplan.content_hash() != floorplan_hash_) {
    return absl::InvalidArgumentError("pass-through layer: floorplan is not this table's");
  }
  if (!(pass_wall_m > 0)) {
    return absl::InvalidArgumentError("pass-through layer: pass_wall_m must be > 0");
  }
  RayTableOptions layer_options = options_;
  layer_options.pass_wall_m = pass_wall_m;
  absl::StatusOr<RayTable> layer = cache_dir.empty()
                                       ? Build(floorplan, layer_options, pool)
                                       : LoadOrBuild(floorplan, layer_options, cache_dir, pool);
  if (!layer.ok()) return layer.status();
  return AttachPassThrough(std::make_shared<const RayTable>(std::move(*layer)));
}

absl::Status RayTable::AttachPassThrough(std::shared_ptr<const RayTable> layer) {
  if (layer == nullptr || !(layer->options_.pass_wall_m > 0)) {
    return absl::InvalidArgumentError("a pass-through layer needs a table with pass_wall_m > 0");
  }
  if (layer->floorplan_hash_ != floorplan_hash_ || layer->width_ != width_ ||
      layer->height_ != height_ || layer->num_headings() != num_headings() ||
      layer->options_.cell_size_m != options_.cell_size_m ||
      layer->options_.max_range_m != options_.max_range_m) {
    return absl::InvalidArgumentError(
        "a pass-through layer must be built over the same floorplan, grid and headings");
  }
  pass_through_ = std::move(layer);
  return absl::OkStatus();
}

double RayTable::heading_step() const { return kTwoPi / options_.num_headings; }

std::pair<int, int> RayTable::GridSize(const Floorplan& floorplan, const RayTableOptions& options) {
  return {static_cast<int>(std::ceil(floorplan.width_m() / options.cell_size_m - 1e-9)),
          static_cast<int>(std::ceil(floorplan.height_m() / options.cell_size_m - 1e-9))};
}

int64_t RayTable::MemoryBytesFor(const Floorplan& floorplan, const RayTableOptions& options) {
  const auto [w, h] = GridSize(floorplan, options);
  const CellClasses cells = ClassifyCells(floorplan, options.cell_size_m, w, h);
  int64_t stored = 0;
  const std::vector<int32_t> slots =
      AssignSlots(cells.free, w, h, kTileWidth, kTileHeight, &stored);
  return static_cast<int64_t>(slots.size() * sizeof(int32_t)) +
         stored * static_cast<int64_t>(TileBytes(options.num_headings)) + int64_t{w} * h;
}

int RayTable::code(int cx, int cy, int o) const {
  const uint8_t* segment = Segment(o, cy, cx / kTileWidth);
  return segment == nullptr ? 0 : UnpackCode(segment, cx % kTileWidth);
}

void RayTable::ReadRun(int o, int64_t c0, int len, float* dst) const {
  const float unit = static_cast<float>(unit_m() / kMetresPerUnit);
  const size_t tile_bytes = TileBytes(num_headings());
  while (len > 0) {
    const int cy = static_cast<int>(c0 / width_), x_begin = static_cast<int>(c0 % width_);
    const int n = static_cast<int>(std::min<int64_t>(len, width_ - x_begin));
    const int32_t* slots = slots_data() + static_cast<size_t>(cy / kTileHeight) * tiles_x();
    const size_t offset = (static_cast<size_t>(o) * kTileHeight + cy % kTileHeight) * kSegmentBytes;
    kDecodeRow(slots, codes_data(), tile_bytes, offset, x_begin, x_begin + n, unit, dst);
    dst += n;
    c0 += n;
    len -= n;
  }
}

namespace {

// The pass-through distance (RayTableOptions::pass_wall_m) of a ray from 'p'
// (map frame, metres) along the unit direction (dx, dy) whose first hit is at
// 'first_m': the distance to the next wall behind the first when that wall is
// at most 'max_wall_m' thick along the ray and free space lies behind it, else
// 'first_m'. Clipped at 'max_range_m'.
double PassThroughDistance(const Floorplan& floorplan, const RayCaster& caster,
                           const Eigen::Vector2d& p, double dx, double dy, double first_m,
                           double max_wall_m, double max_range_m) {
  if (first_m >= max_range_m) return max_range_m;
  const double res = floorplan.resolution();
  // Walk the wall's pixels from just inside it to the first pixel that is
  // not occupied (the map border stops the walk).
  constexpr double kInside = 1e-6;  // pixels: past the boundary the hit lies on
  const double start = first_m / res + kInside;
  const double px = p.x() / res + start * dx, py = p.y() / res + start * dy;
  const double t_limit = max_wall_m / res;
  const double t = TraversePixels(
      px, py, dx, dy, t_limit, std::numeric_limits<int>::max(), [&floorplan](int ix, int iy) {
        return !floorplan.InBounds(ix, iy) || !floorplan.IsOccupied(ix, iy);
      });
  if (!(t > 0) || t >= t_limit) return first_m;  // not inside a wall, or too thick
  const double exit_px = start + t + kInside;
  const int ix = static_cast<int>(std::floor(p.x() / res + exit_px * dx));
  const int iy = static_cast<int>(std::floor(p.y() / res + exit_px * dy));
  if (!floorplan.IsFree(ix, iy)) return first_m;  // unknown behind, or the border
  const double exit_m = exit_px * res;
  if (exit_m >= max_range_m) return max_range_m;
  const Eigen::Vector2d q = p + exit_m * Eigen::Vector2d(dx, dy);
  return std::min(max_range_m, exit_m + caster.CastDirection(q, dx, dy, max_range_m - exit_m));
}

}  // namespace

absl::StatusOr<RayTable> RayTable::Build(const Floorplan& floorplan, const RayTableOptions& options,
                                         ThreadPool* pool) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (options.cell_size_m < floorplan.resolution() - 1e-12) {
    return absl::InvalidArgumentError(
        absl::StrCat("RayTableOptions.cell_size_m (", options.cell_size_m,
                     ") must be >= the floorplan resolution (", floorplan.resolution(), ")"));
  }
  RayTable table;
  table.options_ = options;
  table.floorplan_hash_ = floorplan.content_hash();
  std::tie(table.width_, table.height_) = GridSize(floorplan, options);
  const int64_t n = table.num_cells();
  if (n * options.num_headings > (int64_t{1} << 31)) {
    return absl::InvalidArgumentError("ray table would exceed 2^31 entries; use larger cells");
  }
  auto caster = RayCaster::Create(floorplan);
  if (!caster.ok()) return caster.status();
  CellClasses cells = ClassifyCells(floorplan, options.cell_size_m, table.width_, table.height_);
  if (cells.num_free == 0) {
    return absl::InvalidArgumentError("floorplan has no free cell at this cell size");
  }
  table.num_free_ = cells.num_free;
  table.free_ = std::move(cells.free);
  table.slots_ = AssignSlots(table.free_, table.width_, table.height_, kTileWidth, kTileHeight,
                             &table.num_stored_tiles_);
  const size_t tile_bytes = TileBytes(options.num_headings);
  table.codes_.assign(static_cast<size_t>(table.num_stored_tiles_) * tile_bytes, 0);
  std::vector<int64_t> stored_tiles;  // slot -> tile
  stored_tiles.reserve(static_cast<size_t>(table.num_stored_tiles_));
  for (int64_t t = 0; t < table.num_tiles(); ++t) {
    if (table.slots_[t] >= 0) stored_tiles.push_back(t);
  }

  const int num_o = options.num_headings;
  std::vector<double> dx(num_o), dy(num_o);
  for (int o = 0; o < num_o; ++o) {
    const Eigen::Vector2d d = RayCaster::UnitDirection(o * kTwoPi / num_o);
    dx[o] = d.x();
    dy[o] = d.y();
  }
  const double unit = table.unit_m();
  ParallelFor(pool, table.num_stored_tiles_, 1, [&](int64_t begin, int64_t end) {
    std::vector<uint16_t> codes(static_cast<size_t>(num_o) * kTileHeight * kTileWidth);
    std::vector<double> ranges(num_o);
    for (int64_t slot = begin; slot < end; ++slot) {
      const int tx = static_cast<int>(stored_tiles[slot] % table.tiles_x());
      const int ty = static_cast<int>(stored_tiles[slot] / table.tiles_x());
      std::fill(codes.begin(), codes.end(), 0);
      for (int j = 0; j < kTileHeight && ty * kTileHeight + j < table.height_; ++j) {
        const int cy = ty * kTileHeight + j;
        for (int i = 0; i < kTileWidth && tx * kTileWidth + i < table.width_; ++i) {
          const int cx = tx * kTileWidth + i;
          if (!cells.castable[static_cast<size_t>(cy) * table.width_ + cx]) continue;
          const Eigen::Vector2d centre = table.CellCentre(cx, cy);
          caster->CastManyDirections(centre, dx.data(), dy.data(), num_o, options.max_range_m,
                                     ranges.data());
          if (options.pass_wall_m > 0) {
            for (int o = 0; o < num_o; ++o) {
              ranges[o] = PassThroughDistance(floorplan, *caster, centre, dx[o], dy[o], ranges[o],
                                              options.pass_wall_m, options.max_range_m);
            }
          }
          for (int o = 0; o < num_o; ++o) {
            codes[(static_cast<size_t>(o) * kTileHeight + j) * kTileWidth + i] =
                static_cast<uint16_t>(std::min<double>(kMaxCode, ranges[o] / unit + 0.5));
          }
        }
      }
      uint8_t* out = table.codes_.data() + static_cast<size_t>(slot) * tile_bytes;
      for (int r = 0; r < num_o * kTileHeight; ++r) {
        PackSegment(codes.data() + static_cast<size_t>(r) * kTileWidth, out + r * kSegmentBytes);
      }
    }
  });
  return table;
}

double RayTable::Interpolate(const Eigen::Vector2d& p, double heading) const {
  const double fx = std::clamp(p.x() / options_.cell_size_m - 0.5, 0.0, width_ - 1.0);
  const double fy = std::clamp(p.y() / options_.cell_size_m - 0.5, 0.0, height_ - 1.0);
  const int x0 = std::min(static_cast<int>(fx), width_ - 1);
  const int y0 = std::min(static_cast<int>(fy), height_ - 1);
  const int x1 = std::min(x0 + 1, width_ - 1), y1 = std::min(y0 + 1, height_ - 1);
  const double wx = fx - x0, wy = fy - y0;
  const double h = WrapAnglePositive(heading) / heading_step();
  const int o0 = static_cast<int>(h) % options_.num_headings;
  const int o1 = (o0 + 1) % options_.num_headings;
  const double wo = h - std::floor(h);
  auto bilinear = [&](int o) {
    const double a = code(x0, y0, o) * (1 - wx) + code(x1, y0, o) * wx;
    const double b = code(x0, y1, o) * (1 - wx) + code(x1, y1, o) * wx;
    return (a * (1 - wy) + b * wy) * unit_m();
  };
  return bilinear(o0) * (1 - wo) + bilinear(o1) * wo;
}

namespace {

template <typename T>
void Append(std::string* out, const T& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(T));
}

template <typename T>
bool Take(std::string_view* in, T* v) {
  if (in->size() < sizeof(T)) return false;
  std::memcpy(v, in->data(), sizeof(T));
  in->remove_prefix(sizeof(T));
  return true;
}

}  // namespace

absl::Status RayTable::Save(const std::string& path) const {
  std::string out(kMagic, sizeof(kMagic));
  Append(&out, kFormatVersion);
  Append(&out, int32_t{width_});
  Append(&out, int32_t{height_});
  Append(&out, int32_t{options_.num_headings});
  Append(&out, options_.cell_size_m);
  Append(&out, options_.max_range_m);
  Append(&out, int64_t{num_free_});
  if (floorplan_hash_.size() != 64) return absl::InternalError("floorplan hash must be 64 chars");
  out.append(floorplan_hash_);
  Append(&out, int32_t{kTileWidth});
  Append(&out, int32_t{kTileHeight});
  Append(&out, static_cast<int32_t>(num_stored_tiles_));
  // Also keeps the tile index 4-byte aligned; 0 in tables without pass-through.
  Append(&out, PassWallMicrons(options_));
  out.append(reinterpret_cast<const char*>(slots_data()), num_tiles() * sizeof(int32_t));
  out.append(reinterpret_cast<const char*>(codes_data()),
             num_stored_tiles_ * TileBytes(num_headings()));
  out.append(reinterpret_cast<const char*>(free_mask().data()), num_cells());
  out.append(Sha256Hex(out));
  return WriteFileAtomic(path, out);
}

absl::StatusOr<RayTable> RayTable::Load(const std::string& path,
                                        const std::string& expected_floorplan_hash,
                                        const RayTableOptions& expected_options) {
  auto mapped = MappedFile::Open(path);
  if (!mapped.ok()) return mapped.status();
  const std::string_view data = (*mapped)->bytes();
  if (data.size() < sizeof(kMagic) + 64) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' is truncated"));
  }
  const std::string_view body(data.data(), data.size() - 64);
  if (Sha256Hex(body) != data.substr(body.size(), 64)) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' fails its checksum"));
  }
  std::string_view in = body;
  if (in.substr(0, sizeof(kMagic)) != std::string_view(kMagic, sizeof(kMagic))) {
    return absl::DataLossError(absl::StrCat("'", path, "' is not a floc ray table"));
  }
  in.remove_prefix(sizeof(kMagic));
  uint32_t version = 0;
  int32_t w = 0, h = 0, o = 0;
  double cell = 0, range = 0;
  int64_t num_free = 0;
  if (!Take(&in, &version) || !Take(&in, &w) || !Take(&in, &h) || !Take(&in, &o) ||
      !Take(&in, &cell) || !Take(&in, &range) || !Take(&in, &num_free) || in.size() < 64) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' has a truncated header"));
  }
  if (version != kFormatVersion) {
    return absl::FailedPreconditionError(absl::StrCat("ray table '", path, "' has format version ",
                                                      version, ", expected ", kFormatVersion));
  }
  const std::string hash(in.substr(0, 64));
  in.remove_prefix(64);
  if (hash != expected_floorplan_hash) {
    return absl::FailedPreconditionError(
        absl::StrCat("ray table '", path, "' was built for another floorplan"));
  }
  if (o != expected_options.num_headings || cell != expected_options.cell_size_m ||
      range != expected_options.max_range_m) {
    return absl::FailedPreconditionError(
        absl::StrCat("ray table '", path, "' was built with other options"));
  }
  int32_t tile_w = 0, tile_h = 0, stored = 0, pass_wall_um = 0;
  if (!Take(&in, &tile_w) || !Take(&in, &tile_h) || !Take(&in, &stored) ||
      !Take(&in, &pass_wall_um)) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' has a truncated header"));
  }
  if (pass_wall_um != PassWallMicrons(expected_options)) {
    return absl::FailedPreconditionError(
        absl::StrCat("ray table '", path, "' was built with other options"));
  }
  auto bad = [&path](const char* what) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' ", what));
  };
  if (tile_w != kTileWidth || tile_h != kTileHeight) return bad("has another tile size");
  if (w <= 0 || h <= 0 || int64_t{w} * h > (int64_t{1} << 34)) return bad("has a bad grid size");
  RayTable table;
  table.options_ = expected_options;
  table.width_ = w;
  table.height_ = h;
  const int64_t n = table.num_cells(), tiles = table.num_tiles();
  if (stored < 0 || stored > tiles) return bad("has a bad tile count");
  const size_t tile_bytes = TileBytes(o);
  if (in.size() != static_cast<size_t>(tiles * 4 + stored * static_cast<int64_t>(tile_bytes) + n)) {
    return bad("has a bad payload size");
  }
  // The slots follow a 128-byte header, so they are aligned in the
  // (page-aligned) mapping.
  static_assert((sizeof(kMagic) + 4 + 3 * 4 + 2 * 8 + 8 + 64 + 4 * 4) % alignof(int32_t) == 0);
  const auto* slots = reinterpret_cast<const int32_t*>(in.data());
  const auto* codes = reinterpret_cast<const uint8_t*>(in.data()) + tiles * sizeof(int32_t);
  const uint8_t* free = codes + stored * tile_bytes;
  for (int64_t t = 0; t < tiles; ++t) {
    if (slots[t] < -1 || slots[t] >= stored) return bad("has a bad tile slot");
  }
  // Every free cell's tile must be stored: it is read for every pose.
  int64_t counted_free = 0;
  for (int64_t c = 0; c < n; ++c) {
    if (free[c] == 0) continue;
    ++counted_free;
    if (slots[(c / w / kTileHeight) * table.tiles_x() + (c % w) / kTileWidth] < 0) {
      return bad("lacks the tile of a free cell");
    }
  }
  if (counted_free != num_free || num_free == 0) return bad("has a bad free-cell count");
  table.num_free_ = num_free;
  table.num_stored_tiles_ = stored;
  table.floorplan_hash_ = hash;
  table.mapping_ = *std::move(mapped);
  table.mapped_slots_ = slots;
  table.mapped_codes_ = codes;
  table.mapped_free_ = free;
  return table;
}

std::string RayTable::CacheFileName(const std::string& floorplan_hash,
                                    const RayTableOptions& options) {
  std::string key = absl::StrFormat("%s|%.9g|%d|%.9g|v%d", floorplan_hash, options.cell_size_m,
                                    options.num_headings, options.max_range_m, kFormatVersion);
  // (Tables without pass-through keep the names they always had.)
  if (options.pass_wall_m > 0) absl::StrAppendFormat(&key, "|pass%.9g", options.pass_wall_m);
  return absl::StrCat("raytable-", Sha256Hex(key).substr(0, 32), ".bin");
}

absl::StatusOr<RayTable> RayTable::LoadOrBuild(const Floorplan& floorplan,
                                               const RayTableOptions& options,
                                               const std::string& cache_dir, ThreadPool* pool,
                                               bool* rebuilt) {
  if (auto s = options.Validate(); !s.ok()) return s;
  const std::string path =
      (std::filesystem::path(cache_dir) / CacheFileName(floorplan.content_hash(), options))
          .string();
  if (rebuilt != nullptr) *rebuilt = false;
  auto loaded = Load(path, floorplan.content_hash(), options);
  if (loaded.ok()) return loaded;
  // Missing, corrupt or mismatched: rebuild and replace.
  auto built = Build(floorplan, options, pool);
  if (!built.ok()) return built.status();
  if (rebuilt != nullptr) *rebuilt = true;
  std::error_code ec;
  std::filesystem::create_directories(cache_dir, ec);
  if (ec) {
    return absl::InternalError(absl::StrCat("cannot create cache dir '", cache_dir, "'"));
  }
  if (auto s = built->Save(path); !s.ok()) return s;
  // Serve the saved file mapped, like a later load would, so that the
  // private copy is freed and other processes share these pages.
  auto mapped = Load(path, floorplan.content_hash(), options);
  if (mapped.ok()) return mapped;
  return built;
}

}  // namespace floc::core
