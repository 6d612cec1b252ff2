// Import of raster architectural drawings: a scanned or exported plan sheet
// (walls drawn as thick ink, plus text, dimension and grid lines, hatching,
// door swings, a title block and margins) -> a clean occupancy Floorplan.
//
// The method, in the sheet's pixels (row 0 at the top):
//  1. Ink: pixels darker than ink_threshold. Automatic: 70 % of the paper
//     level (the 90th percentile grey), so mid-grey partition walls (grey
//     130-160 on white) are ink and light tints (> ~180) are paper.
//  2. Walls are the ink strokes at least wall_stroke_px thick: a disk of that
//     diameter is swept through the ink (a morphological opening, done with
//     two exact distance transforms so its cost is linear in the sheet).
//     Text, dimension and grid lines, hatching and door swings are thinner.
//     Automatic: the stroke widths of the ink's medial pixels are split in
//     two by Otsu's rule when they are clearly bimodal (thin lines vs walls);
//     otherwise (or when the split is above 0.09 m, i.e. between interior
//     and exterior walls) the thinnest plausible wall, 0.05 m at the stated
//     resolution.
//  3. Wall pieces whose bounding box is smaller than min_wall_extent_m on
//     both sides (bold text, arrowheads, symbols) are dropped.
//  4. The building's footprint: the walls closed by a disk of max_gap_m
//     (bridging entrances and glazing gaps; only wall pieces at least
//     max_gap_m long take part, so that leftover ticks and symbols near the
//     building enclose nothing); everything connected to the
//     sheet's border outside it is OUTSIDE (unknown), the rest not wall is
//     free.
//     A sheet frame (a thin ring along the sheet's edges) is not a wall, and
//     parts enclosed apart from the largest one (title-block boxes, legends)
//     are outside too.
//  5. Crop to the footprint plus margin_m. The world frame is kept: a pixel
//     keeps its world position (the crop's lower-left corner becomes the map
//     origin, offset from 'world_from_sheet').
//
// Frames and units: metres, radians; world x right, y up, yaw CCW from +x.
// 'world_from_sheet' is the pose of the sheet's lower-left corner in the
// world (ROS map_server `origin` semantics).
// Thread-safety: functions are reentrant.
#ifndef FLOC_CORE_DRAWING_IMPORT_H_
#define FLOC_CORE_DRAWING_IMPORT_H_

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>

#include "absl/status/statusor.h"
#include "core/floorplan.h"
#include "core/geometry.h"

namespace floc::core {

struct DrawingImportOptions {
  int ink_threshold = 0;      // grey level; pixels below are ink; 0 = automatic
  double wall_stroke_px = 0;  // thinnest wall stroke, pixels; 0 = automatic
  double min_wall_extent_m = 0.25;
  double max_gap_m = 2.0;  // widest opening in the outer wall the footprint bridges
  bool crop = true;
  double margin_m = 0.5;            // kept around the footprint when cropping
  int64_t max_pixels = 64'000'000;  // the sheet's size limit (memory ~20 bytes/pixel)
  // PDF sheets only (core/drawing_sheet.h renders them): the page, 1-based,
  // and the drawing's scale denominator (100 for 1:100), required for a PDF.
  int pdf_page = 1;
  double pdf_scale = 0;
  absl::Status Validate() const;
};

// The options as the API (DrawingImportOptions proto) and the CLI carry
// them: 0 / false keeps the default. One resolution for both, so that
// `floc floorplan import` previews exactly what flocd will do.
struct DrawingImportOverrides {
  int ink_threshold = 0;
  double wall_stroke_px = 0;
  double min_wall_extent_m = 0;
  double max_gap_m = 0;
  double margin_m = 0;
  bool no_crop = false;
  int pdf_page = 0;  // 0 = the first page
  double pdf_scale = 0;
  DrawingImportOptions Resolve() const;
};

// What the import decided, for the user to check (and override).
struct DrawingImportReport {
  int sheet_width = 0, sheet_height = 0;  // pixels
  int paper_level = 0;                    // grey level of the paper
  int ink_threshold = 0;                  // used
  bool ink_threshold_automatic = true;
  double wall_stroke_px = 0;  // used
  // How the stroke split was chosen: "override", "bimodal" (thin lines vs
  // walls) or "resolution" (no clear split: 0.05 m at the stated scale).
  std::string wall_stroke_rule;
  double thin_stroke_px = 0;  // median width of the strokes classed as not walls
  double wall_width_px = 0;   // median width of the strokes classed as walls
  int64_t ink_pixels = 0;
  int64_t wall_pixels = 0;         // ink kept as walls
  int64_t removed_ink_pixels = 0;  // text, lines, hatching, swings, small pieces
  int removed_components = 0;      // small wall pieces dropped (step 3)
  int removed_frames = 0;          // sheet frames dropped (thin rings along the sheet's edges)
  int detached_parts = 0;          // enclosed parts apart from the building (title block boxes)
  // The crop in sheet pixels (x0, y0 from the top-left; the whole sheet when
  // not cropping).
  int crop_x = 0, crop_y = 0, crop_width = 0, crop_height = 0;
  double outside_fraction = 0;                                    // of the sheet
  int64_t free_cells = 0, occupied_cells = 0, unknown_cells = 0;  // of the result
};

struct ImportedDrawing {
  Floorplan floorplan;
  DrawingImportReport report;
  // Per sheet pixel (CV_8U, the sheet's size): 0 wall, 1 free, 2 outside,
  // 3 removed ink (inside or outside), for previews.
  cv::Mat labels;
};

// 'sheet' is any image GreyLevels accepts, row 0 at the top.
// InvalidArgument for bad options, an empty or oversized sheet, a bad
// resolution or pose, or a sheet with no enclosed free space (the message
// says which threshold to change).
absl::StatusOr<ImportedDrawing> ImportDrawing(const cv::Mat& sheet, double resolution_m,
                                              const Pose2& world_from_sheet,
                                              const DrawingImportOptions& options = {},
                                              const FloorplanLimits& limits = {});

// A BGR preview of the import at the sheet's size: walls black, free white,
// outside light grey, removed ink red, the crop outlined in blue.
cv::Mat RenderDrawingImportPreview(const ImportedDrawing& imported);

}  // namespace floc::core

#endif  // FLOC_CORE_DRAWING_IMPORT_H_
