#include "core/drawing_sheet.h"

#include <poppler/cpp/poppler-document.h>
#include <poppler/cpp/poppler-global.h>
#include <poppler/cpp/poppler-image.h>
#include <poppler/cpp/poppler-page-renderer.h>
#include <poppler/cpp/poppler-page.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/synchronization/mutex.h"
#include "core/image_io.h"

namespace floc::core {
namespace {

constexpr double kMetresPerInch = 0.0254;
constexpr double kPointsPerInch = 72.0;
constexpr double kMmPerInch = 25.4;
constexpr double kMinDpi = 10, kMaxDpi = 4800;

// poppler keeps global state (its GlobalParams, font caches) and is not
// documented as safe across threads; uploads are rare, so one at a time.
absl::Mutex& PopplerMutex() {
  static absl::Mutex* mu = new absl::Mutex();
  return *mu;
}

// poppler reports syntax errors of damaged files on stderr by default; they
// go to the log instead (the caller gets a Status).
void RoutePopplerMessages() {
  static const bool once = [] {
    poppler::set_debug_error_function(
        [](const std::string& msg, void*) { spdlog::debug("poppler: {}", msg); }, nullptr);
    return true;
  }();
  (void)once;
}

absl::StatusOr<cv::Mat> ToGrey(const poppler::image& img) {
  if (!img.is_valid() || img.width() <= 0 || img.height() <= 0)
    return absl::InvalidArgumentError("PDF page rendered to an empty image");
  // poppler's buffer is not const-correct; the Mat only reads it before clone().
  void* data = const_cast<char*>(img.const_data());
  const size_t stride = static_cast<size_t>(img.bytes_per_row());
  cv::Mat grey;
  switch (img.format()) {
    case poppler::image::format_gray8:
      return cv::Mat(img.height(), img.width(), CV_8UC1, data, stride).clone();
    case poppler::image::format_rgb24:
      cv::cvtColor(cv::Mat(img.height(), img.width(), CV_8UC3, data, stride), grey,
                   cv::COLOR_RGB2GRAY);
      return grey;
    case poppler::image::format_bgr24:
      cv::cvtColor(cv::Mat(img.height(), img.width(), CV_8UC3, data, stride), grey,
                   cv::COLOR_BGR2GRAY);
      return grey;
    case poppler::image::format_argb32:  // little-endian ARGB = B, G, R, A in memory
      cv::cvtColor(cv::Mat(img.height(), img.width(), CV_8UC4, data, stride), grey,
                   cv::COLOR_BGRA2GRAY);
      return grey;
    default:
      return absl::InvalidArgumentError("PDF page rendered to an unsupported pixel format");
  }
}

// The page's scale denominator: the given one, else the one its text states.
absl::StatusOr<double> PageScale(const poppler::page& page, const DrawingImportOptions& options) {
  if (options.pdf_scale > 0) return options.pdf_scale;
  const poppler::byte_array utf8 = page.text().to_utf8();
  const std::vector<double> found = FindDrawingScales(std::string_view(utf8.data(), utf8.size()));
  if (found.size() == 1) return found[0];
  std::string listed;
  for (double f : found) absl::StrAppend(&listed, listed.empty() ? "" : ", ", "1:", f);
  return absl::InvalidArgumentError(absl::StrCat(
      "a PDF drawing needs its scale to be metric: set drawing.pdf_scale (floc: --pdf-scale), "
      "the denominator printed in the title block (100 for 1:100); page ",
      options.pdf_page, found.empty() ? " states none" : " states several (" + listed + ")"));
}

struct PaperSize {
  double width_mm = 0, height_mm = 0;  // as rendered: after the page's /Rotate
};

absl::StatusOr<PaperSize> PagePaperSize(const poppler::page& page) {
  const poppler::rectf box = page.page_rect(poppler::crop_box);
  double w_pt = box.width(), h_pt = box.height();
  const poppler::page::orientation_enum o = page.orientation();
  if (o == poppler::page::landscape || o == poppler::page::seascape) std::swap(w_pt, h_pt);
  if (!(w_pt > 0 && h_pt > 0 && std::isfinite(w_pt) && std::isfinite(h_pt)))
    return absl::InvalidArgumentError("PDF page has no area");
  return PaperSize{w_pt / kPointsPerInch * kMmPerInch, h_pt / kPointsPerInch * kMmPerInch};
}

// ResourceExhausted when the page at 'dpi' would exceed 'max_pixels', naming
// the resolution that fits.
absl::Status CheckRenderSize(const PaperSize& paper, int page, double resolution_m, double dpi,
                             int64_t max_pixels) {
  const double w_px = std::ceil(paper.width_mm / kMmPerInch * dpi);
  const double h_px = std::ceil(paper.height_mm / kMmPerInch * dpi);
  if (w_px * h_px <= static_cast<double>(max_pixels)) return absl::OkStatus();
  const double fit = resolution_m * std::sqrt(w_px * h_px / static_cast<double>(max_pixels));
  return absl::ResourceExhaustedError(absl::StrFormat(
      "PDF page %d (%.0f x %.0f mm) at %g m per pixel (%.1f dpi) would be %.0f x %.0f = %.0f "
      "pixels, over the limit of %d; use a resolution of at least %.4f m",
      page, paper.width_mm, paper.height_mm, resolution_m, dpi, w_px, h_px, w_px * h_px, max_pixels,
      fit));
}

absl::StatusOr<DrawingSheet> RenderPdf(std::string_view bytes, double resolution_m,
                                       const DrawingImportOptions& options, int64_t max_pixels) {
  if (bytes.size() > static_cast<size_t>(INT_MAX))
    return absl::InvalidArgumentError("PDF is over 2 GiB");
  if (!poppler::page_renderer::can_render())
    return absl::FailedPreconditionError("this poppler build cannot render pages");
  RoutePopplerMessages();
  absl::MutexLock lock(&PopplerMutex());
  std::unique_ptr<poppler::document> doc(
      poppler::document::load_from_raw_data(bytes.data(), static_cast<int>(bytes.size())));
  if (doc == nullptr) return absl::InvalidArgumentError("PDF does not parse");
  if (doc->is_locked())
    return absl::InvalidArgumentError("PDF is password-protected; upload an unlocked copy");
  const int pages = doc->pages();
  if (options.pdf_page > pages)
    return absl::InvalidArgumentError(absl::StrCat("drawing.pdf_page is ", options.pdf_page,
                                                   " but the PDF has ", pages, " page(s)"));
  std::unique_ptr<poppler::page> page(doc->create_page(options.pdf_page - 1));
  if (page == nullptr)
    return absl::InvalidArgumentError(
        absl::StrCat("PDF page ", options.pdf_page, " does not parse"));
  const bool scale_from_text = options.pdf_scale == 0;
  absl::StatusOr<double> scale = PageScale(*page, options);
  if (!scale.ok()) return scale.status();
  const double dpi = *scale * kMetresPerInch / resolution_m;
  if (!(dpi >= kMinDpi && dpi <= kMaxDpi))
    return absl::InvalidArgumentError(absl::StrFormat(
        "drawing scale 1:%g at %g m per pixel means rendering at %.1f dpi; it must be %g..%g "
        "(is the scale or the resolution off?)",
        *scale, resolution_m, dpi, kMinDpi, kMaxDpi));
  absl::StatusOr<PaperSize> paper = PagePaperSize(*page);
  if (!paper.ok()) return paper.status();
  if (absl::Status s = CheckRenderSize(*paper, options.pdf_page, resolution_m, dpi, max_pixels);
      !s.ok())
    return s;
  poppler::page_renderer renderer;
  renderer.set_image_format(poppler::image::format_gray8);
  renderer.set_render_hint(poppler::page_renderer::antialiasing, true);
  renderer.set_render_hint(poppler::page_renderer::text_antialiasing, true);
  renderer.set_paper_color(0xffffffff);  // opaque white paper, whatever the PDF leaves blank
  absl::StatusOr<cv::Mat> grey = ToGrey(renderer.render_page(page.get(), dpi, dpi));
  if (!grey.ok()) return grey.status();
  DrawingSheet sheet;
  sheet.grey = *std::move(grey);
  sheet.from_pdf = true;
  sheet.pdf_pages = pages;
  sheet.pdf_scale = *scale;
  sheet.pdf_scale_from_text = scale_from_text;
  sheet.dpi = dpi;
  sheet.page_width_mm = paper->width_mm;
  sheet.page_height_mm = paper->height_mm;
  return sheet;
}

}  // namespace

bool IsPdf(std::string_view bytes) { return bytes.substr(0, 5) == "%PDF-"; }

std::vector<double> FindDrawingScales(std::string_view text) {
  static constexpr int kScales[] = {20, 25, 50, 75, 100, 125, 150, 200, 250, 500, 1000};
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  std::vector<double> found;
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != '1' ||
        (i > 0 && (digit(text[i - 1]) || text[i - 1] == '.' || text[i - 1] == ':')))
      continue;
    size_t j = i + 1;
    while (j < text.size() && text[j] == ' ') ++j;
    if (j >= text.size() || text[j] != ':') continue;
    ++j;
    while (j < text.size() && text[j] == ' ') ++j;
    int n = 0;
    size_t digits = 0;
    while (j < text.size() && digit(text[j]) && digits < 6)
      n = 10 * n + (text[j++] - '0'), ++digits;
    if (digits == 0 ||
        (j < text.size() && (digit(text[j]) || text[j] == ':' ||
                             (text[j] == '.' && j + 1 < text.size() && digit(text[j + 1])))))
      continue;
    for (int s : kScales) {
      if (n == s) found.push_back(s);
    }
  }
  std::sort(found.begin(), found.end());
  found.erase(std::unique(found.begin(), found.end()), found.end());
  return found;
}

absl::StatusOr<DrawingSheet> DecodeDrawingSheet(std::string_view bytes, double resolution_m,
                                                const DrawingImportOptions& options,
                                                int64_t max_pixels) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  max_pixels = std::min(max_pixels, options.max_pixels);
  if (max_pixels <= 0) return absl::InvalidArgumentError("the sheet pixel limit must be > 0");
  if (!(resolution_m > 0) || !std::isfinite(resolution_m))
    return absl::InvalidArgumentError(
        absl::StrCat("drawing resolution must be > 0 metres per pixel, got ", resolution_m));
  if (IsPdf(bytes)) return RenderPdf(bytes, resolution_m, options, max_pixels);
  absl::StatusOr<cv::Mat> grey = DecodeImage(bytes, max_pixels, cv::IMREAD_GRAYSCALE);
  if (!grey.ok()) return grey.status();
  DrawingSheet sheet;
  sheet.grey = *std::move(grey);
  return sheet;
}

}  // namespace floc::core
