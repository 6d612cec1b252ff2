#include "sim/plan_variants.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "sim/random.h"

namespace floc::sim {
namespace {

// Maps world metres to sheet pixels (row 0 at the top).
struct SheetFrame {
  double x0, y0, res;
  int height;
  cv::Point Px(double x, double y) const {
    return {static_cast<int>(std::lround((x - x0) / res)),
            static_cast<int>(std::lround(height - (y - y0) / res))};
  }
  int Len(double m) const { return std::max(1, static_cast<int>(std::lround(m / res))); }
};

void DashedLine(cv::Mat& img, cv::Point a, cv::Point b, int grey, int dash_px) {
  const double len = std::hypot(b.x - a.x, b.y - a.y);
  const int n = std::max(1, static_cast<int>(len / dash_px));
  for (int i = 0; i < n; i += 2) {
    const double t0 = static_cast<double>(i) / n, t1 = std::min(1.0, (i + 1.0) / n);
    cv::line(img,
             {a.x + static_cast<int>((b.x - a.x) * t0), a.y + static_cast<int>((b.y - a.y) * t0)},
             {a.x + static_cast<int>((b.x - a.x) * t1), a.y + static_cast<int>((b.y - a.y) * t1)},
             grey, 1);
  }
}

// Text of about 'height_m' metres, thin strokes.
void Text(cv::Mat& img, const SheetFrame& f, const std::string& s, double x, double y,
          double height_m, int thickness = 1) {
  const double scale = f.Len(height_m) / 22.0;
  cv::putText(img, s, f.Px(x, y), cv::FONT_HERSHEY_SIMPLEX, scale, 0, thickness, cv::LINE_8);
}

}  // namespace

absl::StatusOr<Drawing> RenderDrawing(const Building& b, const DrawingOptions& o) {
  if (!(o.resolution_m > 0.002 && o.resolution_m <= 0.2))
    return absl::InvalidArgumentError("drawing resolution must be in (0.002, 0.2] m/px");
  if (!(o.margin_m >= 0 && o.title_block_m >= 0))
    return absl::InvalidArgumentError("drawing margins must be >= 0");
  const double sx0 = b.bounds.x0 - o.margin_m, sy0 = b.bounds.y0 - o.margin_m;
  const double sx1 = b.bounds.x1 + o.margin_m + o.title_block_m, sy1 = b.bounds.y1 + o.margin_m;
  const int W = static_cast<int>(std::ceil((sx1 - sx0) / o.resolution_m));
  const int H = static_cast<int>(std::ceil((sy1 - sy0) / o.resolution_m));
  if (int64_t{W} * H > 80'000'000) return absl::InvalidArgumentError("drawing too large");
  const SheetFrame f{sx0, sy0, o.resolution_m, H};
  Rng rng(DeriveSeed(o.seed, {b.seed, 0xD4A3}));
  cv::Mat img(H, W, CV_8U, cv::Scalar(255));

  // Thin things first: walls are drawn over them, as ink would be.
  if (o.hatching) {
    for (const Room& room : b.rooms) {
      if (!rng.Bernoulli(0.2)) continue;
      const Rect& r = room.interior;
      const cv::Rect clip(f.Px(r.x0, r.y1), f.Px(r.x1, r.y0));
      cv::Mat roi = img(clip & cv::Rect(0, 0, W, H));
      const int step = f.Len(0.3);
      for (int k = -roi.rows; k < roi.cols; k += step)
        cv::line(roi, {k, roi.rows}, {k + roi.rows, 0}, 110, 1);
    }
  }
  if (o.grid) {
    int label = 0;
    for (double x = std::ceil(b.bounds.x0 / 6.0) * 6.0; x <= b.bounds.x1; x += 6.0, ++label) {
      DashedLine(img, f.Px(x, sy0 + 1.0), f.Px(x, sy1 - 1.5), 70, f.Len(0.6));
      cv::circle(img, f.Px(x, sy1 - 1.1), f.Len(0.4), 0, 1);
      Text(img, f, std::string(1, static_cast<char>('A' + label % 26)), x - 0.12, sy1 - 1.25, 0.25);
    }
    label = 1;
    for (double y = std::ceil(b.bounds.y0 / 6.0) * 6.0; y <= b.bounds.y1; y += 6.0, ++label) {
      DashedLine(img, f.Px(sx0 + 1.5, y), f.Px(b.bounds.x1 + 1.0, y), 70, f.Len(0.6));
      cv::circle(img, f.Px(sx0 + 1.1, y), f.Len(0.4), 0, 1);
      Text(img, f, std::to_string(label), sx0 + 0.98, y - 0.12, 0.25);
    }
  }
  if (o.dimensions) {
    // A chain of dimensions below the building at every room boundary.
    std::vector<double> xs = {b.bounds.x0, b.bounds.x1};
    for (const Room& r : b.rooms) xs.push_back(r.rect.x0), xs.push_back(r.rect.x1);
    std::sort(xs.begin(), xs.end());
    xs.erase(std::unique(xs.begin(), xs.end(), [](double a, double c) { return c - a < 0.3; }),
             xs.end());
    const double yd = b.bounds.y0 - 1.6;
    cv::line(img, f.Px(xs.front(), yd), f.Px(xs.back(), yd), 0, 1);
    for (size_t i = 0; i < xs.size(); ++i) {
      cv::line(img, f.Px(xs[i] - 0.12, yd - 0.12), f.Px(xs[i] + 0.12, yd + 0.12), 0, 2);
      cv::line(img, f.Px(xs[i], yd - 0.3), f.Px(xs[i], b.bounds.y0 - 0.3), 0, 1);
      if (i + 1 < xs.size() && xs[i + 1] - xs[i] > 1.2)
        Text(img, f, absl::StrFormat("%.0f", (xs[i + 1] - xs[i]) * 1000),
             (xs[i] + xs[i + 1]) / 2 - 0.4, yd + 0.12, 0.22);
    }
  }
  if (o.door_swings) {
    for (const Door& d : b.doors) {
      const Rect& r = d.opening;
      // Hinge at one jamb, leaf and quarter arc into one room.
      const bool up = rng.Bernoulli(0.5);
      if (d.in_horizontal_wall) {
        const double hy = up ? r.y1 : r.y0, s = up ? 1 : -1;
        cv::line(img, f.Px(r.x0, hy), f.Px(r.x0, hy + s * d.width), 0, 1);
        cv::ellipse(img, f.Px(r.x0, hy), {f.Len(d.width), f.Len(d.width)}, 0, up ? -90 : 0,
                    up ? 0 : 90, 0, 1);
      } else {
        const double hx = up ? r.x1 : r.x0, s = up ? 1 : -1;
        cv::line(img, f.Px(hx, r.y0), f.Px(hx + s * d.width, r.y0), 0, 1);
        cv::ellipse(img, f.Px(hx, r.y0), {f.Len(d.width), f.Len(d.width)}, 0, up ? -90 : 180,
                    up ? 0 : 270, 0, 1);
      }
    }
  }
  if (o.text) {
    for (const Room& room : b.rooms) {
      if (room.interior.width() < 1.5 || room.interior.height() < 1.0) continue;
      const Eigen::Vector2d c = room.interior.centre();
      const char* kind = room.kind == RoomKind::kCorridor ? "CORR."
                         : room.kind == RoomKind::kHall   ? "HALL"
                         : room.kind == RoomKind::kShop   ? "SHOP"
                                                          : "ROOM";
      Text(img, f, absl::StrCat(kind, " ", room.id), c.x() - 0.6, c.y() + 0.05, 0.22);
      Text(img, f, absl::StrFormat("%.1f m2", room.interior.area()), c.x() - 0.5, c.y() - 0.3,
           0.16);
    }
  }
  if (o.title_block) {
    const double tx0 = b.bounds.x1 + o.margin_m * 0.6, tx1 = sx1 - 0.8;
    const double ty0 = sy0 + 0.8, ty1 = ty0 + 4.0;
    cv::rectangle(img, f.Px(tx0, ty1), f.Px(tx1, ty0), 0, 2);
    for (double y = ty0 + 1.0; y < ty1; y += 1.0) cv::line(img, f.Px(tx0, y), f.Px(tx1, y), 0, 1);
    Text(img, f, "FLOC-SYNTH", tx0 + 0.2, ty0 + 3.3, 0.35, 2);
    Text(img, f, absl::StrCat("BUILDING ", b.seed), tx0 + 0.2, ty0 + 2.3, 0.25);
    Text(img, f, "GROUND FLOOR  1:100", tx0 + 0.2, ty0 + 1.3, 0.25);
    Text(img, f, "DRAWN: SIM  REV A", tx0 + 0.2, ty0 + 0.3, 0.25);
  }
  // Walls: filled ink; some interior partitions in grey.
  for (const WallBox& w : b.walls) {
    const int grey =
        (!w.exterior && !w.pillar && rng.Bernoulli(o.partition_fraction)) ? o.partition_grey : 0;
    cv::Point p0 = f.Px(w.rect.x0, w.rect.y1), p1 = f.Px(w.rect.x1, w.rect.y0);
    cv::rectangle(img, p0, {std::max(p0.x, p1.x - 1), std::max(p0.y, p1.y - 1)}, grey, cv::FILLED);
  }
  if (o.frame) {
    const int m = f.Len(0.4);
    cv::rectangle(img, {m, m}, {W - 1 - m, H - 1 - m}, 0, f.Len(0.08));
  }
  return Drawing{img, o.resolution_m, core::Pose2{sx0, sy0, 0.0}};
}

absl::Status PlanPerturbation::Validate() const {
  for (double v : {remove_wall_fraction, add_wall_fraction, close_door_fraction})
    if (!(v >= 0 && v <= 1))
      return absl::InvalidArgumentError("perturbation fractions must be in [0, 1]");
  if (!(shift_m >= 0 && shift_m <= 2))
    return absl::InvalidArgumentError("shift_m must be in [0, 2]");
  return absl::OkStatus();
}

absl::StatusOr<Building> PerturbPlan(const Building& building, const PlanPerturbation& o) {
  if (absl::Status s = o.Validate(); !s.ok()) return s;
  Rng rng(DeriveSeed(o.seed, {building.seed, 0x9E27}));
  Building plan = building;
  plan.walls.clear();
  int interior = 0;
  for (const WallBox& w : building.walls) {
    if (w.exterior || w.pillar) {
      plan.walls.push_back(w);
      continue;
    }
    ++interior;
    if (rng.Bernoulli(o.remove_wall_fraction)) continue;
    WallBox moved = w;
    if (o.shift_m > 0) {
      const double d = rng.Uniform(-o.shift_m, o.shift_m);
      // Across the wall: walls along x move in y, and the reverse.
      if (w.rect.width() >= w.rect.height())
        moved.rect.y0 += d, moved.rect.y1 += d;
      else
        moved.rect.x0 += d, moved.rect.x1 += d;
    }
    plan.walls.push_back(moved);
  }
  // Added partitions: a wall across a random room, at a random position.
  const int to_add = static_cast<int>(std::lround(o.add_wall_fraction * interior));
  for (int k = 0; k < to_add && !building.rooms.empty(); ++k) {
    const Room& room = building.rooms[rng.UniformInt(0, building.rooms.size() - 1)];
    const Rect& r = room.interior;
    const double t = building.interior_wall_thickness;
    WallBox w;
    if (rng.Bernoulli(0.5)) {
      const double y = rng.Uniform(r.y0 + 0.6, std::max(r.y0 + 0.6, r.y1 - 0.6));
      w.rect = {r.x0, y - t / 2, r.x0 + rng.Uniform(0.4, 1.0) * r.width(), y + t / 2};
    } else {
      const double x = rng.Uniform(r.x0 + 0.6, std::max(r.x0 + 0.6, r.x1 - 0.6));
      w.rect = {x - t / 2, r.y0, x + t / 2, r.y0 + rng.Uniform(0.4, 1.0) * r.height()};
    }
    plan.walls.push_back(w);
  }
  for (const Door& d : building.doors) {
    if (!rng.Bernoulli(o.close_door_fraction)) continue;
    plan.walls.push_back(WallBox{d.opening, false, false});
  }
  return plan;
}

}  // namespace floc::sim
