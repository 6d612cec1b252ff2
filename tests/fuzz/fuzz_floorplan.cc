// Fuzz target: the floorplan parsers a client's upload reaches (ROS YAML +
// image, F3Loc map.png, raw drawings through the wall extraction), with
// limits small enough that every input is cheap. Input: byte 0 picks the
// parser; for ROS maps the rest is "yaml\0image"; a drawing sheet is a
// raster or a PDF (DecodeDrawingSheet).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/drawing_import.h"
#include "core/drawing_sheet.h"
#include "core/floorplan.h"
#include "tests/fuzz/fuzz_fixtures.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  floc::core::FloorplanLimits limits;
  limits.max_pixels = 1 << 16;
  limits.max_extent_m = 100.0;
  switch (data[0] % 3) {
    case 0: {
      const size_t split = rest.find('\0');
      const std::string yaml = rest.substr(0, split);
      const std::string image = split == std::string::npos ? "" : rest.substr(split + 1);
      (void)floc::core::RosMapResolution(yaml);
      (void)floc::core::ParseRosMap(yaml, image, limits);
      break;
    }
    case 1:
      (void)floc::core::DecodeF3LocMap(rest, limits);
      break;
    case 2: {
      const floc::core::DrawingImportOptions options = floc::fuzz::FuzzDrawingOptions();
      absl::StatusOr<floc::core::DrawingSheet> sheet = floc::core::DecodeDrawingSheet(
          rest, floc::fuzz::kFuzzDrawingResolutionM, options, floc::fuzz::kFuzzDrawingMaxPixels);
      if (sheet.ok()) {
        (void)floc::core::ImportDrawing(sheet->grey, floc::fuzz::kFuzzDrawingResolutionM,
                                        floc::core::Pose2{}, options, limits);
      }
      break;
    }
  }
  return 0;
}
