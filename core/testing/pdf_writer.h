// A minimal PDF writer for tests: pages of filled rectangles and stroked
// lines, enough to stand for an architect's vector drawing (walls as filled
// bands, dimension and grid lines as thin strokes) without any PDF library.
//
// Frames and units: millimetres of paper, PDF's frame (origin at the page's
// lower-left corner, x right, y up); grey 0 = black .. 1 = white.
#ifndef FLOC_CORE_TESTING_PDF_WRITER_H_
#define FLOC_CORE_TESTING_PDF_WRITER_H_

#include <cstdio>
#include <string>
#include <vector>

namespace floc::core::testing {

struct PdfRect {
  double x_mm, y_mm, w_mm, h_mm;
  double grey = 0;
};
struct PdfLine {
  double x0_mm, y0_mm, x1_mm, y1_mm;
  double width_mm = 0.2;
};
// Text in Helvetica (one of PDF's standard fonts: nothing embedded); ASCII
// without parentheses or backslashes.
struct PdfText {
  double x_mm, y_mm;
  std::string text;
  double size_pt = 10;
};
// A raster image (8-bit grey, row 0 at the top, uncompressed) placed in the
// rectangle given: what a scanned sheet is, one image filling the page.
struct PdfImage {
  double x_mm = 0, y_mm = 0, w_mm = 0, h_mm = 0;
  int width = 0, height = 0;
  std::string pixels;  // width * height bytes
};
struct PdfPage {
  double width_mm = 210, height_mm = 297;  // A4 portrait
  int rotate = 0;                          // the page's /Rotate, degrees (multiple of 90)
  std::vector<PdfRect> rects;
  std::vector<PdfLine> lines;
  std::vector<PdfText> texts;
  PdfImage image;  // drawn first when width > 0
};

inline std::string PdfNumber(double mm) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", mm * 72.0 / 25.4);  // points
  return buf;
}

// A valid PDF 1.4 with a correct cross-reference table.
inline std::string MakeTestPdf(const std::vector<PdfPage>& pages) {
  std::string out = "%PDF-1.4\n";
  std::vector<size_t> offsets;
  auto object = [&](const std::string& body) {
    offsets.push_back(out.size());
    out += std::to_string(offsets.size()) + " 0 obj\n" + body + "\nendobj\n";
  };
  object("<< /Type /Catalog /Pages 2 0 R >>");
  // Each page is three objects: the page, its content and its image (a null
  // object when it has none).
  std::string kids;
  for (size_t i = 0; i < pages.size(); ++i) kids += std::to_string(3 + 3 * i) + " 0 R ";
  object("<< /Type /Pages /Kids [" + kids + "] /Count " + std::to_string(pages.size()) + " >>");
  for (size_t i = 0; i < pages.size(); ++i) {
    const PdfPage& p = pages[i];
    std::string content;
    const bool has_image = p.image.width > 0;
    if (has_image) {
      content += "q " + PdfNumber(p.image.w_mm) + " 0 0 " + PdfNumber(p.image.h_mm) + " " +
                 PdfNumber(p.image.x_mm) + " " + PdfNumber(p.image.y_mm) + " cm /Im1 Do Q\n";
    }
    for (const PdfRect& r : p.rects) {
      char g[16];
      std::snprintf(g, sizeof(g), "%.3f", r.grey);
      content += std::string(g) + " g " + PdfNumber(r.x_mm) + " " + PdfNumber(r.y_mm) + " " +
                 PdfNumber(r.w_mm) + " " + PdfNumber(r.h_mm) + " re f\n";
    }
    for (const PdfLine& l : p.lines) {
      content += "0 G " + PdfNumber(l.width_mm) + " w " + PdfNumber(l.x0_mm) + " " +
                 PdfNumber(l.y0_mm) + " m " + PdfNumber(l.x1_mm) + " " + PdfNumber(l.y1_mm) +
                 " l S\n";
    }
    for (const PdfText& t : p.texts) {
      content += "BT /F1 " + std::to_string(t.size_pt) + " Tf " + PdfNumber(t.x_mm) + " " +
                 PdfNumber(t.y_mm) + " Td (" + t.text + ") Tj ET\n";
    }
    object("<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " + PdfNumber(p.width_mm) + " " +
           PdfNumber(p.height_mm) + "] /Rotate " + std::to_string(p.rotate) + " /Contents " +
           std::to_string(4 + 3 * i) +
           " 0 R /Resources << /Font << /F1 << /Type /Font /Subtype /Type1 /BaseFont /Helvetica "
           ">> >>" +
           (has_image ? " /XObject << /Im1 " + std::to_string(5 + 3 * i) + " 0 R >>" : "") +
           " >> >>");
    object("<< /Length " + std::to_string(content.size()) + " >>\nstream\n" + content +
           "endstream");
    if (has_image) {
      object("<< /Type /XObject /Subtype /Image /Width " + std::to_string(p.image.width) +
             " /Height " + std::to_string(p.image.height) +
             " /ColorSpace /DeviceGray /BitsPerComponent 8 /Length " +
             std::to_string(p.image.pixels.size()) + " >>\nstream\n" + p.image.pixels +
             "\nendstream");
    } else {
      object("null");
    }
  }
  const size_t xref = out.size();
  out += "xref\n0 " + std::to_string(offsets.size() + 1) + "\n0000000000 65535 f \n";
  for (size_t off : offsets) {
    char line[24];
    std::snprintf(line, sizeof(line), "%010zu 00000 n \n", off);
    out += line;
  }
  out += "trailer\n<< /Size " + std::to_string(offsets.size() + 1) +
         " /Root 1 0 R >>\nstartxref\n" + std::to_string(xref) + "\n%%EOF\n";
  return out;
}

// An 8 x 6 m building of two rooms drawn at 1:100 on A4 portrait: 0.2 m
// outer walls, a 0.15 m partition at x = 4 m with a 0.9 m door, and thin
// dimension and grid lines (0.18-0.25 mm of ink = 0.018-0.025 m, which the
// drawing import removes). The building's lower-left outer corner is 40 mm
// right of and 100 mm above the page's lower-left corner: (4, 10) m in the
// sheet's frame. Its free interior is 7.6 x 5.6 - 0.15 x 4.7 = 41.855 m^2.
inline PdfPage TwoRoomPlanPage() {
  auto mm = [](double m) { return m * 1000 / 100; };  // paper mm of building metres at 1:100
  PdfPage page;
  const double x0 = 40, y0 = 100, w = mm(8), h = mm(6), t = mm(0.2);
  page.rects = {{x0, y0, w, t},
                {x0, y0 + h - t, w, t},
                {x0, y0, t, h},
                {x0 + w - t, y0, t, h},
                {x0 + mm(4), y0 + t, mm(0.15), mm(2.0)},
                {x0 + mm(4), y0 + t + mm(2.9), mm(0.15), h - 2 * t - mm(2.9)}};
  page.lines = {{x0, y0 - 8, x0 + w, y0 - 8, 0.25},                    // a dimension line
                {x0 - 10, y0 + h / 2, x0 + w + 10, y0 + h / 2, 0.18},  // a grid axis through it
                {x0 + w / 4, y0 - 15, x0 + w / 4, y0 + h + 15, 0.18}};
  return page;
}

}  // namespace floc::core::testing

#endif  // FLOC_CORE_TESTING_PDF_WRITER_H_
