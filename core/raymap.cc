// Ray-table construction: every (cell, heading) ray is cast with RayCaster
// (sphere tracing over a distance transform, exact at the end), in parallel
// over (heading, row) pairs.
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
constexpr uint32_t kFormatVersion = 1;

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
  return absl::OkStatus();
}

double RayTable::heading_step() const { return kTwoPi / options_.num_headings; }

std::pair<int, int> RayTable::GridSize(const Floorplan& floorplan, const RayTableOptions& options) {
  return {static_cast<int>(std::ceil(floorplan.width_m() / options.cell_size_m - 1e-9)),
          static_cast<int>(std::ceil(floorplan.height_m() / options.cell_size_m - 1e-9))};
}

int64_t RayTable::MemoryBytesFor(const Floorplan& floorplan, const RayTableOptions& options) {
  const auto [w, h] = GridSize(floorplan, options);
  return static_cast<int64_t>(BytesPerCell(options.num_headings)) * w * h;
}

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
  table.distances_.assign(static_cast<size_t>(n) * options.num_headings, 0);
  table.free_.assign(static_cast<size_t>(n), 0);

  auto caster = RayCaster::Create(floorplan);
  if (!caster.ok()) return caster.status();
  const double res = floorplan.resolution();

  // Cell centres in pixel units; a cell is castable if its centre pixel is
  // not occupied, and a candidate pose if it is free.
  std::vector<uint8_t> castable(static_cast<size_t>(n), 0);
  int64_t num_free = 0;
  for (int cy = 0; cy < table.height_; ++cy) {
    for (int cx = 0; cx < table.width_; ++cx) {
      const Eigen::Vector2d c = table.CellCentre(cx, cy) / res;
      const int ix = static_cast<int>(std::floor(c.x())), iy = static_cast<int>(std::floor(c.y()));
      const size_t i = static_cast<size_t>(cy) * table.width_ + cx;
      castable[i] = !floorplan.IsOccupied(ix, iy);
      table.free_[i] = floorplan.IsFree(ix, iy);
      num_free += table.free_[i];
    }
  }
  table.num_free_ = num_free;
  if (num_free == 0) {
    return absl::InvalidArgumentError("floorplan has no free cell at this cell size");
  }

  const int num_o = options.num_headings;
  const int64_t rows = int64_t{num_o} * table.height_;
  ParallelFor(pool, rows, 4, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      const int o = static_cast<int>(r / table.height_);
      const int cy = static_cast<int>(r % table.height_);
      const double yaw = o * kTwoPi / num_o;
      const double c = std::cos(yaw), s = std::sin(yaw);
      const double dx = std::abs(c) < 1e-12 ? 0.0 : c, dy = std::abs(s) < 1e-12 ? 0.0 : s;
      uint16_t* out = table.distances_.data() + static_cast<size_t>(o) * n +
                      static_cast<size_t>(cy) * table.width_;
      const uint8_t* cast_row = castable.data() + static_cast<size_t>(cy) * table.width_;
      for (int cx = 0; cx < table.width_; ++cx) {
        if (!cast_row[cx]) continue;
        const double d =
            caster->CastDirection(table.CellCentre(cx, cy), dx, dy, options.max_range_m);
        out[cx] = static_cast<uint16_t>(d / kMetresPerUnit + 0.5);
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
    const uint16_t* d = raw(o);
    const double a = d[y0 * width_ + x0] * (1 - wx) + d[y0 * width_ + x1] * wx;
    const double b = d[y1 * width_ + x0] * (1 - wx) + d[y1 * width_ + x1] * wx;
    return (a * (1 - wy) + b * wy) * kMetresPerUnit;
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
  const size_t n = static_cast<size_t>(num_cells());
  out.append(reinterpret_cast<const char*>(distances_data()), n * num_headings() * 2);
  out.append(reinterpret_cast<const char*>(free_mask().data()), n);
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
  const int64_t n = int64_t{w} * h;
  if (w <= 0 || h <= 0 || static_cast<int64_t>(in.size()) != n * o * 2 + n) {
    return absl::DataLossError(absl::StrCat("ray table '", path, "' has a bad payload size"));
  }
  RayTable table;
  table.options_ = expected_options;
  table.width_ = w;
  table.height_ = h;
  table.num_free_ = num_free;
  table.floorplan_hash_ = hash;
  // The payload follows a 112-byte header, so the uint16 distances are
  // aligned in the (page-aligned) mapping.
  static_assert((sizeof(kMagic) + 4 + 3 * 4 + 2 * 8 + 8 + 64) % alignof(uint16_t) == 0);
  table.mapping_ = *std::move(mapped);
  table.mapped_distances_ = reinterpret_cast<const uint16_t*>(in.data());
  table.mapped_free_ = reinterpret_cast<const uint8_t*>(in.data()) + n * o * 2;
  return table;
}

std::string RayTable::CacheFileName(const std::string& floorplan_hash,
                                    const RayTableOptions& options) {
  const std::string key =
      absl::StrFormat("%s|%.9g|%d|%.9g|v%d", floorplan_hash, options.cell_size_m,
                      options.num_headings, options.max_range_m, kFormatVersion);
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
