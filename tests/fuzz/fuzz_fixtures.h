// What the fuzz targets and their seed generator share: a tiny floorplan
// with its ray-table options, and the camera frames are decoded for.
// Frames and units: metres, radians; map x right, y up.
#ifndef FLOC_TESTS_FUZZ_FUZZ_FIXTURES_H_
#define FLOC_TESTS_FUZZ_FUZZ_FIXTURES_H_

#include <string>
#include <vector>

#include "core/drawing_import.h"
#include "core/floorplan.h"
#include "core/observation.h"
#include "core/raymap.h"

namespace floc::fuzz {

// A 2 m x 1.5 m room at 0.05 m/px with a wall all round and a pillar.
inline core::Floorplan TinyFloorplan() {
  constexpr int kW = 40, kH = 30;
  std::vector<core::Occupancy> cells(kW * kH, core::Occupancy::kFree);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const bool wall = x == 0 || y == 0 || x == kW - 1 || y == kH - 1;
      const bool pillar = x >= 18 && x < 22 && y >= 12 && y < 16;
      if (wall || pillar) cells[y * kW + x] = core::Occupancy::kOccupied;
    }
  }
  return *core::Floorplan::FromOccupancy(kW, kH, 0.05, core::Pose2{}, std::move(cells));
}

// Drawing sheets (raster or PDF) are read at 0.05 m per pixel, at most 2^14
// pixels; a PDF as a 1:20 drawing, i.e. at 10.16 dpi, so a 10 x 10 cm page
// renders to 40 x 40 pixels and an A4 page still fits.
constexpr double kFuzzDrawingResolutionM = 0.05;
constexpr int64_t kFuzzDrawingMaxPixels = 1 << 14;
inline core::DrawingImportOptions FuzzDrawingOptions() {
  core::DrawingImportOptions o;
  o.pdf_scale = 20;
  return o;
}

inline core::RayTableOptions TinyTableOptions() {
  core::RayTableOptions o;
  o.cell_size_m = 0.1;
  o.num_headings = 8;
  o.max_range_m = 5.0;
  return o;
}

// The camera every fuzzed depth / RGB frame claims to come from.
inline core::PinholeIntrinsics FuzzCamera() {
  core::PinholeIntrinsics k;
  k.width = 32, k.height = 24;
  k.fx = k.fy = 16;
  k.cx = 16, k.cy = 12;
  return k;
}

// The resume key the proto target signs and verifies with (32 bytes), and
// the clock it verifies at: the seeds' tokens are issued 1 s before it, so
// they stay valid however old the corpus is.
inline std::string FuzzResumeKey() { return std::string(32, 'f'); }
inline constexpr int64_t kFuzzNowUnixMs = 1'800'000'001'000;

}  // namespace floc::fuzz

#endif  // FLOC_TESTS_FUZZ_FUZZ_FIXTURES_H_
