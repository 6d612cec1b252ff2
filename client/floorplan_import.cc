#include "client/floorplan_import.h"

#include <cstdio>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/drawing_sheet.h"
#include "core/file_util.h"
#include "core/floorplan_checks.h"
#include "core/image_io.h"

namespace floc::client {

void DrawingFlags::AddTo(CLI::App* app) {
  app->add_option("--ink-threshold", values.ink_threshold,
                  "drawing: grey level below which a pixel is ink (0 = 70 % of the paper's)");
  app->add_option("--wall-stroke-px", values.wall_stroke_px,
                  "drawing: thinnest wall stroke in pixels (0 = from the stroke widths)");
  app->add_option("--min-wall-extent", values.min_wall_extent_m,
                  "drawing: wall pieces smaller than this (m) are dropped (0 = 0.25)");
  app->add_option("--max-gap", values.max_gap_m,
                  "drawing: widest opening (m) in the outer wall that still encloses (0 = 2)");
  app->add_option("--margin", values.margin_m,
                  "drawing: metres kept around the footprint (0 = 0.5)");
  app->add_flag("--no-crop", values.no_crop, "drawing: keep the whole sheet");
  app->add_option("--pdf-scale", values.pdf_scale,
                  "drawing, PDF sheets: the drawing's scale denominator, e.g. 100 for 1:100 (0 = "
                  "the one the page states); the page is rendered so that each pixel is "
                  "--resolution metres");
  app->add_option("--pdf-page", values.pdf_page, "drawing, PDF sheets: the page, 1-based (0 = 1)");
}

v1::DrawingImportOptions DrawingFlags::ToProto() const {
  v1::DrawingImportOptions p;
  p.set_ink_threshold(values.ink_threshold);
  p.set_wall_stroke_px(values.wall_stroke_px);
  p.set_min_wall_extent_m(values.min_wall_extent_m);
  p.set_max_gap_m(values.max_gap_m);
  p.set_margin_m(values.margin_m);
  p.set_no_crop(values.no_crop);
  p.set_pdf_page(values.pdf_page);
  p.set_pdf_scale(values.pdf_scale);
  return p;
}

void AddImportOptions(CLI::App* cmd, ImportArgs* args) {
  cmd->add_option("--image", args->image,
                  "the drawing (PNG, PGM, JPEG or PDF; dark ink on light paper)")
      ->required();
  cmd->add_option("--resolution", args->resolution_m,
                  "metres per sheet pixel (a PDF is rendered at this resolution)")
      ->required();
  cmd->add_option("--origin", args->origin,
                  "x,y,yaw of the sheet's lower-left corner in the world (m, m, rad)");
  cmd->add_option("--preview", args->preview_png,
                  "write a preview PNG: walls black, free white, outside grey, removed ink red, "
                  "crop blue");
  cmd->add_option("--out-yaml", args->out_yaml,
                  "also write the result as a ROS map (this YAML and a PNG beside it)");
  args->drawing.AddTo(cmd);
}

absl::StatusOr<core::Pose2> ParsePose(const std::string& text, const std::string& flag) {
  std::vector<std::string> parts = absl::StrSplit(text, ',');
  core::Pose2 p;
  if (parts.size() != 3 || !absl::SimpleAtod(parts[0], &p.x) || !absl::SimpleAtod(parts[1], &p.y) ||
      !absl::SimpleAtod(parts[2], &p.yaw) || !p.IsFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(flag, " must be x,y,yaw (finite numbers)"));
  }
  return p;
}

namespace {

void PrintReport(const core::DrawingImportReport& r, const core::Floorplan& fp) {
  std::printf("sheet %dx%d px: paper grey %d, ink below %d%s, %lld ink pixels\n", r.sheet_width,
              r.sheet_height, r.paper_level, r.ink_threshold,
              r.ink_threshold_automatic ? " (automatic)" : "",
              static_cast<long long>(r.ink_pixels));
  std::printf("walls: strokes >= %.1f px (rule %s; thin strokes ~%.0f px, walls ~%.0f px)\n",
              r.wall_stroke_px, r.wall_stroke_rule.c_str(), r.thin_stroke_px, r.wall_width_px);
  std::printf(
      "removed: %.1f %% of the ink (text, lines, hatching, swings), %d small pieces, "
      "%d sheet frame(s), %d detached part(s)\n",
      r.ink_pixels > 0 ? 100.0 * r.removed_ink_pixels / r.ink_pixels : 0.0, r.removed_components,
      r.removed_frames, r.detached_parts);
  std::printf("crop: x=%d y=%d %dx%d px (%.1f %% of the sheet is outside the building)\n", r.crop_x,
              r.crop_y, r.crop_width, r.crop_height, 100 * r.outside_fraction);
  const core::Pose2& o = fp.world_from_map();
  std::printf(
      "result: %.2f x %.2f m at %.4f m/px, origin (%.3f, %.3f, %.3f); cells free %lld, "
      "wall %lld, unknown %lld\n",
      fp.width_m(), fp.height_m(), fp.resolution(), o.x, o.y, o.yaw,
      static_cast<long long>(r.free_cells), static_cast<long long>(r.occupied_cells),
      static_cast<long long>(r.unknown_cells));
}

void PrintCheck(const core::PlausibilityReport& c) {
  std::printf("check: %.1f %% free, %d door openings (median %.2f m", 100 * c.free_fraction,
              c.openings, c.median_opening_m);
  if (c.estimated_resolution_m > 0) std::printf(", implying %.4f m/px", c.estimated_resolution_m);
  std::printf(")\n");
  for (const core::FloorplanWarning& w : c.warnings)
    std::printf("warning [%s]: %s\n", w.code.c_str(), w.message.c_str());
}

}  // namespace

int RunFloorplanImport(const ImportArgs& args) {
  absl::StatusOr<core::Pose2> origin = ParsePose(args.origin, "--origin");
  if (!origin.ok()) {
    std::fprintf(stderr, "floc: %s\n", std::string(origin.status().message()).c_str());
    return 2;
  }
  const core::DrawingImportOptions options = args.drawing.ToCore();
  if (absl::Status s = options.Validate(); !s.ok()) {
    std::fprintf(stderr, "floc: %s\n", std::string(s.message()).c_str());
    return 2;
  }
  absl::StatusOr<std::string> bytes = core::ReadFile(args.image, int64_t{512} << 20);
  if (!bytes.ok()) {
    std::fprintf(stderr, "floc: error: %s\n", std::string(bytes.status().message()).c_str());
    return 1;
  }
  absl::StatusOr<core::DrawingSheet> sheet =
      core::DecodeDrawingSheet(*bytes, args.resolution_m, options, options.max_pixels);
  if (!sheet.ok()) {
    std::fprintf(stderr, "floc: error: %s: %s\n", args.image.c_str(),
                 std::string(sheet.status().message()).c_str());
    return 1;
  }
  if (sheet->from_pdf) {
    std::printf(
        "pdf: page %d of %d, %.0f x %.0f mm, scale 1:%g (%s), rendered at %.1f dpi for %g m/px\n",
        options.pdf_page, sheet->pdf_pages, sheet->page_width_mm, sheet->page_height_mm,
        sheet->pdf_scale, sheet->pdf_scale_from_text ? "read from the page" : "given", sheet->dpi,
        args.resolution_m);
  }
  absl::StatusOr<core::ImportedDrawing> imported =
      core::ImportDrawing(sheet->grey, args.resolution_m, *origin, options);
  if (!imported.ok()) {
    std::fprintf(stderr, "floc: error: import: %s\n",
                 std::string(imported.status().message()).c_str());
    return 1;
  }
  PrintReport(imported->report, imported->floorplan);
  PrintCheck(core::CheckPlausibility(imported->floorplan));
  if (!args.preview_png.empty()) {
    absl::StatusOr<std::string> png = core::EncodePng(core::RenderDrawingImportPreview(*imported));
    absl::Status s = png.ok() ? core::WriteFileAtomic(args.preview_png, *png) : png.status();
    if (!s.ok()) {
      std::fprintf(stderr, "floc: error: preview: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("preview: %s\n", args.preview_png.c_str());
  }
  if (!args.out_yaml.empty()) {
    std::string png_name = args.out_yaml;
    const size_t slash = png_name.rfind('/');
    png_name = png_name.substr(slash == std::string::npos ? 0 : slash + 1);
    const size_t dot = png_name.rfind('.');
    png_name = (dot == std::string::npos ? png_name : png_name.substr(0, dot)) + ".png";
    if (absl::Status s = core::WriteRosMap(imported->floorplan, args.out_yaml, png_name); !s.ok()) {
      std::fprintf(stderr, "floc: error: %s\n", std::string(s.message()).c_str());
      return 1;
    }
    std::printf("ros map: %s (+ %s)\n", args.out_yaml.c_str(), png_name.c_str());
  }
  return 0;
}

void PrintFloorplanCheck(const v1::FloorplanInfo& info) {
  if (info.has_drawing_import()) {
    const v1::DrawingImportReport& d = info.drawing_import();
    std::printf(
        "  drawing: sheet %dx%d px, ink < %d, walls >= %.1f px (%s), %.0f %% of the ink "
        "removed, crop %dx%d px at (%d, %d)\n",
        d.sheet_width_px(), d.sheet_height_px(), d.ink_threshold(), d.wall_stroke_px(),
        d.wall_stroke_rule().c_str(), 100 * d.removed_ink_fraction(), d.crop_width_px(),
        d.crop_height_px(), d.crop_x_px(), d.crop_y_px());
    if (d.pdf_pages() > 0) {
      std::printf("  pdf: page %d of %d, %.0f x %.0f mm, scale 1:%g (%s), rendered at %.1f dpi\n",
                  d.pdf_page(), d.pdf_pages(), d.pdf_page_width_mm(), d.pdf_page_height_mm(),
                  d.pdf_scale(), d.pdf_scale_from_text() ? "read from the page" : "given",
                  d.pdf_dpi());
    }
  }
  const v1::FloorplanCheck& c = info.check();
  if (c.estimated_resolution_m() > 0) {
    std::printf("  check: %d door openings, median %.2f m -> %.4f m/px estimated\n",
                c.door_openings(), c.median_opening_m(), c.estimated_resolution_m());
  }
  for (const v1::FloorplanWarning& w : c.warnings())
    std::printf("  warning [%s]: %s\n", w.code().c_str(), w.message().c_str());
}

}  // namespace floc::client
