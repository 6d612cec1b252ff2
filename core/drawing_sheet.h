// A drawing sheet's bytes -> the grey image ImportDrawing reads: a raster
// (PNG, PGM, JPEG; decoded as DecodeImage does) or one page of a PDF (the
// bytes start with "%PDF-"), rendered with poppler at the resolution that
// the drawing's scale implies.
//
// A PDF page has a physical size (points, 1/72 inch), so a drawing at a
// stated scale 1:N is metric: one inch of paper is N x 0.0254 m of
// building. Rendering at dpi = N x 0.0254 / resolution_m makes each sheet
// pixel 'resolution_m' metres, the resolution ImportDrawing is then given.
// Rows come out top first (row 0 = the page's top edge), as for a raster.
// The scale is drawing.pdf_scale when given; else the one the page's text
// states ("1:100" in the title block; FindDrawingScales), when it states
// exactly one.
//
// Frames and units: metres per pixel, dots per inch, millimetres of paper.
// Thread-safety: DecodeDrawingSheet is safe to call from any thread; PDF
// rendering is serialised inside (poppler's global state), rasters are not.
#ifndef FLOC_CORE_DRAWING_SHEET_H_
#define FLOC_CORE_DRAWING_SHEET_H_

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/drawing_import.h"

namespace floc::core {

struct DrawingSheet {
  cv::Mat grey;  // CV_8U, row 0 at the top
  bool from_pdf = false;
  // PDF only: the document's page count, the rendering's dots per inch and
  // the page's paper size (after its /Rotate).
  int pdf_pages = 0;
  double pdf_scale = 0;              // the scale used (denominator)
  bool pdf_scale_from_text = false;  // read from the page, not given
  double dpi = 0;
  double page_width_mm = 0, page_height_mm = 0;
};

// True when 'bytes' is a PDF (starts with "%PDF-").
bool IsPdf(std::string_view bytes);

// The drawing scales a text states: every "1:N" (spaces around the colon
// allowed, not part of a longer number) whose N is a scale floorplans are
// drawn at (20, 25, 50, 75, 100, 125, 150, 200, 250, 500, 1000); the
// distinct denominators, ascending.
std::vector<double> FindDrawingScales(std::string_view text);

// Decodes a raster or renders page options.pdf_page of a PDF at scale
// options.pdf_scale (see above); the sheet may have at most
// min(max_pixels, options.max_pixels) pixels, checked before decoding or
// rendering. InvalidArgument for invalid options or resolution, a raster
// DecodeImage refuses, a PDF that does not parse, is password-protected or
// has no such page, a PDF without drawing.pdf_scale whose page states no
// scale or several, or a scale that implies a dpi outside 10..4800;
// ResourceExhausted for a PDF page whose rendering would exceed the pixel
// limit (the message gives the pixel count and the resolution that would
// fit); FailedPrecondition when the poppler build cannot render pages.
absl::StatusOr<DrawingSheet> DecodeDrawingSheet(std::string_view bytes, double resolution_m,
                                                const DrawingImportOptions& options,
                                                int64_t max_pixels);

}  // namespace floc::core

#endif  // FLOC_CORE_DRAWING_SHEET_H_
