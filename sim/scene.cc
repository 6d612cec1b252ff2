#include "sim/scene.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "sim/random.h"

namespace floc::sim {
namespace {

constexpr double kGridRes = 0.1;

// Walkable cells away from walls (not furniture) on the grid over the bounds.
WalkGrid WallWalkGrid(const Building& b, double clearance) {
  WalkGrid g;
  g.res = kGridRes;
  g.x0 = std::floor((b.bounds.x0 - 0.2) / g.res) * g.res;
  g.y0 = std::floor((b.bounds.y0 - 0.2) / g.res) * g.res;
  g.width = static_cast<int>(std::ceil((b.bounds.x1 + 0.2 - g.x0) / g.res));
  g.height = static_cast<int>(std::ceil((b.bounds.y1 + 0.2 - g.y0) / g.res));
  cv::Mat free(g.height, g.width, CV_8U, cv::Scalar(0));
  auto fill = [&](const Rect& r, uint8_t v) {
    int x0 = static_cast<int>(std::lround((r.x0 - g.x0) / g.res));
    int x1 = static_cast<int>(std::lround((r.x1 - g.x0) / g.res));
    int y0 = static_cast<int>(std::lround((r.y0 - g.y0) / g.res));
    int y1 = static_cast<int>(std::lround((r.y1 - g.y0) / g.res));
    if (x1 <= x0) x1 = x0 + 1;
    if (y1 <= y0) y1 = y0 + 1;
    x0 = std::clamp(x0, 0, g.width), x1 = std::clamp(x1, 0, g.width);
    y0 = std::clamp(y0, 0, g.height), y1 = std::clamp(y1, 0, g.height);
    if (x1 > x0 && y1 > y0) free(cv::Range(y0, y1), cv::Range(x0, x1)).setTo(v);
  };
  for (const Rect& r : b.footprint) fill(r, 1);
  for (const WallBox& w : b.walls) fill(w.rect, 0);
  cv::Mat dist;
  cv::distanceTransform(free, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  g.cells.assign(static_cast<size_t>(g.width) * g.height, 0);
  for (int y = 0; y < g.height; ++y)
    for (int x = 0; x < g.width; ++x)
      g.cells[static_cast<size_t>(y) * g.width + x] =
          dist.at<float>(y, x) * g.res > clearance ? 1 : 0;
  return g;
}

// Cells whose centre lies within 'r' expanded by 'clearance'.
template <typename Fn>
void ForCells(const WalkGrid& g, const Rect& r, double clearance, Fn fn) {
  const int x0 = std::max(0, static_cast<int>(std::ceil((r.x0 - clearance - g.x0) / g.res - 0.5)));
  const int x1 =
      std::min(g.width - 1, static_cast<int>(std::floor((r.x1 + clearance - g.x0) / g.res - 0.5)));
  const int y0 = std::max(0, static_cast<int>(std::ceil((r.y0 - clearance - g.y0) / g.res - 0.5)));
  const int y1 =
      std::min(g.height - 1, static_cast<int>(std::floor((r.y1 + clearance - g.y0) / g.res - 0.5)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) fn(static_cast<size_t>(y) * g.width + x);
}

// Whether 'anchors' (walkable cells) are connected through walkable cells,
// within 'region' (cell centres in it) when given.
bool AllConnected(const WalkGrid& g, const std::vector<size_t>& anchors, std::vector<int>* stamp,
                  int tag, const Rect* region = nullptr) {
  if (anchors.empty()) return true;
  for (size_t a : anchors)
    if (!g.cells[a]) return false;
  std::vector<size_t> stack = {anchors[0]};
  (*stamp)[anchors[0]] = tag;
  while (!stack.empty()) {
    const size_t i = stack.back();
    stack.pop_back();
    const int x = static_cast<int>(i % g.width), y = static_cast<int>(i / g.width);
    const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
    for (const auto& q : nb) {
      if (!g.Walkable(q[0], q[1])) continue;
      if (region != nullptr && !region->Contains(g.Centre(q[0], q[1]))) continue;
      const size_t j = static_cast<size_t>(q[1]) * g.width + q[0];
      if ((*stamp)[j] != tag) (*stamp)[j] = tag, stack.push_back(j);
    }
  }
  for (size_t a : anchors)
    if ((*stamp)[a] != tag) return false;
  return true;
}

struct Placer {
  const Building& b;
  Scene& scene;
  Rng& rng;
  WalkGrid grid;
  std::vector<size_t> anchors;
  std::vector<Rect> keepout;
  std::vector<int> stamp;
  int tag = 0;

  bool Free(const Rect& r, int room) const {
    for (const WallBox& w : b.walls)
      if (w.rect.Overlaps(r.Expanded(0.005))) return false;
    for (const Rect& k : keepout)
      if (k.Overlaps(r)) return false;
    for (const FurnitureItem& it : scene.items)
      if (it.room == room && it.footprint.Overlaps(r.Expanded(0.08))) return false;
    return true;
  }

  // Whether the room-local check below may stand in for the whole floor's:
  // every door anchor connected before any item, and a clearance small
  // enough that an item outside the doors' keep-outs cannot cut a doorway's
  // channel to its anchor.
  bool local_ok = false;

  // Blocks the item's cells; keeps them blocked if all doors stay connected.
  // An item in 'room' blocks only walkable cells of that room (cells within
  // the clearance of its walls were never walkable, and the keep-outs keep
  // it from the doorways), so when the anchors of the room's doors stay
  // connected inside the room, every path that crossed it still can: the
  // decision is the flood fill of the whole floor's, at the cost of one
  // room. Otherwise that flood fill decides, as it always did.
  bool TryBlock(const Rect& r, const Room& room) {
    std::vector<size_t> changed;
    ForCells(grid, r, scene.options.clearance_m, [&](size_t i) {
      if (grid.cells[i]) grid.cells[i] = 0, changed.push_back(i);
    });
    if (local_ok && ConnectedWithin(room.interior.Expanded(0.1))) return true;
    if (AllConnected(grid, anchors, &stamp, ++tag)) return true;
    for (size_t i : changed) grid.cells[i] = 1;
    return false;
  }

  // The anchors inside 'region' are connected through walkable cells whose
  // centres lie in it.
  bool ConnectedWithin(const Rect& region) {
    std::vector<size_t> inside;
    for (size_t a : anchors) {
      const Eigen::Vector2d c =
          grid.Centre(static_cast<int>(a % grid.width), static_cast<int>(a / grid.width));
      if (region.Contains(c)) inside.push_back(a);
    }
    return AllConnected(grid, inside, &stamp, ++tag, &region);
  }
};

void AddItemPrimitives(Scene& s, const FurnitureItem& it, int wall_side, int material, Rng& rng) {
  const int item = static_cast<int>(s.items.size());
  const Rect& f = it.footprint;
  const float h = static_cast<float>(it.height);
  auto box = [&](double x0, double y0, double z0, double x1, double y1, double z1) {
    Box bx;
    bx.lo = {static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(z0)};
    bx.hi = {static_cast<float>(x1), static_cast<float>(y1), static_cast<float>(z1)};
    bx.material = material;
    bx.item = item;
    s.boxes.push_back(bx);
  };
  switch (it.kind) {
    case FurnitureKind::kBox:
    case FurnitureKind::kCabinet:
    case FurnitureKind::kCounter:
      box(f.x0, f.y0, 0, f.x1, f.y1, h);
      break;
    case FurnitureKind::kTable: {
      const double t = 0.04, l = 0.05, in = 0.03;
      box(f.x0, f.y0, h - t, f.x1, f.y1, h);
      for (int k = 0; k < 4; ++k) {
        const double x = (k & 1) ? f.x1 - in - l : f.x0 + in,
                     y = (k & 2) ? f.y1 - in - l : f.y0 + in;
        box(x, y, 0, x + l, y + l, h - t);
      }
      break;
    }
    case FurnitureKind::kShelf: {
      const double p = 0.02;
      // Back panel against the wall side (0: -x, 1: +x, 2: -y, 3: +y).
      switch (wall_side) {
        case 0:
          box(f.x0, f.y0, 0, f.x0 + p, f.y1, h);
          break;
        case 1:
          box(f.x1 - p, f.y0, 0, f.x1, f.y1, h);
          break;
        case 2:
          box(f.x0, f.y0, 0, f.x1, f.y0 + p, h);
          break;
        default:
          box(f.x0, f.y1 - p, 0, f.x1, f.y1, h);
          break;
      }
      if (wall_side < 2) {  // side panels at the y ends
        box(f.x0, f.y0, 0, f.x1, f.y0 + p, h);
        box(f.x0, f.y1 - p, 0, f.x1, f.y1, h);
      } else {
        box(f.x0, f.y0, 0, f.x0 + p, f.y1, h);
        box(f.x1 - p, f.y0, 0, f.x1, f.y1, h);
      }
      const double step = rng.Uniform(0.3, 0.45);
      for (double z = 0.08; z < h - 0.05; z += step) box(f.x0, f.y0, z, f.x1, f.y1, z + p);
      box(f.x0, f.y0, h - p, f.x1, f.y1, h);
      break;
    }
    case FurnitureKind::kCylinder:
    case FurnitureKind::kColumn: {
      Cylinder c;
      c.cx = static_cast<float>((f.x0 + f.x1) / 2);
      c.cy = static_cast<float>((f.y0 + f.y1) / 2);
      c.r = static_cast<float>(f.width() / 2);
      c.z0 = 0;
      c.z1 = h;
      c.material = material;
      c.item = item;
      s.cylinders.push_back(c);
      break;
    }
  }
  s.items.push_back(it);
}

void PlaceFurniture(const Building& b, Scene& s, Rng& rng) {
  Placer pl{b, s, rng, WallWalkGrid(b, s.options.clearance_m), {}, {}, {}, 0};
  pl.stamp.assign(pl.grid.cells.size(), 0);
  for (const Door& d : b.doors) {
    const Eigen::Vector2d c = d.opening.centre();
    const Eigen::Vector2d n = d.in_horizontal_wall ? Eigen::Vector2d(0, 1) : Eigen::Vector2d(1, 0);
    for (double sgn : {-1.0, 1.0}) {
      const Eigen::Vector2i cell = pl.grid.Cell(c + sgn * 0.6 * n);
      if (pl.grid.Walkable(cell.x(), cell.y()))
        pl.anchors.push_back(static_cast<size_t>(cell.y()) * pl.grid.width + cell.x());
    }
    pl.keepout.push_back(d.in_horizontal_wall ? Rect{d.opening.x0 - 0.25, d.opening.y0 - 1.0,
                                                     d.opening.x1 + 0.25, d.opening.y1 + 1.0}
                                              : Rect{d.opening.x0 - 1.0, d.opening.y0 - 0.25,
                                                     d.opening.x1 + 1.0, d.opening.y1 + 0.25});
  }
  if (s.options.clutter_density <= 0) return;
  pl.local_ok =
      s.options.clearance_m <= 0.3 && AllConnected(pl.grid, pl.anchors, &pl.stamp, ++pl.tag);
  for (const Room& room : b.rooms) {
    const Rect& in = room.interior;
    if (in.width() < 1.0 || in.height() < 1.0) continue;
    const bool corridor = room.kind == RoomKind::kCorridor;
    const double mean = s.options.clutter_density * in.area() / 8.0 * (corridor ? 0.33 : 1.0);
    const int count = std::min(400, static_cast<int>(std::floor(mean + rng.Uniform())));
    int placed = 0;
    for (int attempt = 0; attempt < count * 8 && placed < count; ++attempt) {
      // Kind weights: box, table, shelf, cabinet, counter, cylinder, column.
      std::array<double, 7> w = {0.2, 0.2, 0.15, 0.2, 0.0, 0.18, 0.07};
      if (corridor) w = {0.3, 0.0, 0.1, 0.35, 0.0, 0.25, 0.0};
      if (room.kind == RoomKind::kShop) w = {0.2, 0.1, 0.3, 0.1, 0.15, 0.1, 0.05};
      if (room.kind == RoomKind::kHall) w = {0.25, 0.3, 0.1, 0.05, 0.05, 0.15, 0.1};
      FurnitureItem it;
      it.kind = static_cast<FurnitureKind>(rng.Choose(w));
      it.room = room.id;
      double width = 0, depth = 0;
      switch (it.kind) {
        case FurnitureKind::kBox:
          width = rng.Uniform(0.4, 1.6), depth = rng.Uniform(0.4, 1.0),
          it.height = rng.Uniform(0.45, 1.2);
          break;
        case FurnitureKind::kTable:
          width = rng.Uniform(0.8, 2.0), depth = rng.Uniform(0.6, 1.1),
          it.height = rng.Uniform(0.7, 0.78);
          break;
        case FurnitureKind::kShelf:
          width = rng.Uniform(0.8, 2.0), depth = rng.Uniform(0.3, 0.45),
          it.height = rng.Uniform(1.6, s.ceiling);
          break;
        case FurnitureKind::kCabinet:
          width = rng.Uniform(0.6, 1.6), depth = rng.Uniform(0.4, 0.6),
          it.height = rng.Uniform(0.8, 2.1);
          break;
        case FurnitureKind::kCounter:
          width = rng.Uniform(1.2, 3.0), depth = rng.Uniform(0.5, 0.7),
          it.height = rng.Uniform(0.9, 1.1);
          break;
        case FurnitureKind::kCylinder:
          width = depth = 2 * rng.Uniform(0.15, 0.45), it.height = rng.Uniform(0.4, 1.2);
          break;
        case FurnitureKind::kColumn:
          width = depth = 2 * rng.Uniform(0.15, 0.3), it.height = s.ceiling;
          break;
      }
      it.height = std::min<double>(it.height, s.ceiling);
      const bool wall_kind = it.kind == FurnitureKind::kShelf ||
                             it.kind == FurnitureKind::kCabinet ||
                             it.kind == FurnitureKind::kCounter;
      it.against_wall =
          wall_kind || corridor || (it.kind == FurnitureKind::kBox && rng.Bernoulli(0.5));
      int side = -1;
      if (it.against_wall) {
        side = static_cast<int>(
            rng.Choose(std::array<double, 4>{in.height(), in.height(), in.width(), in.width()}));
        const double g = 0.01;
        if (side < 2) {  // against an x wall: depth along x, width along y
          if (width > in.height() - 0.2) continue;
          const double y = rng.Uniform(in.y0 + 0.05, in.y1 - 0.05 - width);
          const double x = side == 0 ? in.x0 + g : in.x1 - g - depth;
          it.footprint = {x, y, x + depth, y + width};
        } else {
          if (width > in.width() - 0.2) continue;
          const double x = rng.Uniform(in.x0 + 0.05, in.x1 - 0.05 - width);
          const double y = side == 2 ? in.y0 + g : in.y1 - g - depth;
          it.footprint = {x, y, x + width, y + depth};
        }
      } else {
        if (rng.Bernoulli(0.5)) std::swap(width, depth);
        const double m = 0.4;
        if (width > in.width() - 2 * m || depth > in.height() - 2 * m) continue;
        const double x = rng.Uniform(in.x0 + m, in.x1 - m - width);
        const double y = rng.Uniform(in.y0 + m, in.y1 - m - depth);
        it.footprint = {x, y, x + width, y + depth};
      }
      if (!pl.Free(it.footprint, room.id)) continue;
      if (!pl.TryBlock(it.footprint, room)) continue;
      AddItemPrimitives(s, it, side, static_cast<int>(s.materials.size()), rng);
      s.materials.push_back(RandomFurnitureMaterial(rng));
      ++placed;
    }
  }
}

void PlacePosters(const Building& b, Scene& s, Rng& rng) {
  s.room_decals.assign(b.rooms.size(), {});
  if (!s.options.posters) return;
  for (const Room& room : b.rooms) {
    const double p = room.kind == RoomKind::kCorridor ? 0.4
                     : room.kind == RoomKind::kRoom   ? 0.5
                                                      : 0.8;
    if (!rng.Bernoulli(p)) continue;
    const int n = static_cast<int>(rng.UniformInt(1, room.kind == RoomKind::kRoom ? 2 : 4));
    const Rect& in = room.interior;
    for (int k = 0; k < n; ++k) {
      const int side = static_cast<int>(rng.UniformInt(0, 3));
      const double w = rng.Uniform(0.4, 1.2), h = rng.Uniform(0.5, 1.2);
      const double z0 = rng.Uniform(0.9, 1.5);
      if (z0 + h > s.ceiling - 0.1) continue;
      Decal d;
      d.room = room.id;
      d.axis = side < 2 ? 0 : 1;
      d.c = static_cast<float>(side == 0 ? in.x0 : side == 1 ? in.x1 : side == 2 ? in.y0 : in.y1);
      d.normal_sign = (side % 2 == 0) ? 1 : -1;
      const double lo = d.axis == 0 ? in.y0 : in.x0, hi = d.axis == 0 ? in.y1 : in.x1;
      if (hi - lo < w + 0.6) continue;
      const double u0 = rng.Uniform(lo + 0.3, hi - 0.3 - w);
      d.u0 = static_cast<float>(u0), d.u1 = static_cast<float>(u0 + w);
      d.z0 = static_cast<float>(z0), d.z1 = static_cast<float>(z0 + h);
      // Not across a door.
      const Rect span = d.axis == 0 ? Rect{d.c - 0.3, u0, d.c + 0.3, u0 + w}
                                    : Rect{u0, d.c - 0.3, u0 + w, d.c + 0.3};
      bool blocked = false;
      for (const Door& door : b.doors) blocked |= door.opening.Overlaps(span);
      if (blocked) continue;
      d.material = static_cast<int>(s.materials.size());
      s.materials.push_back(RandomPosterMaterial(rng));
      s.room_decals[room.id].push_back(static_cast<int>(s.decals.size()));
      s.decals.push_back(d);
    }
  }
}

void PlaceLights(const Building& b, Scene& s, Rng& rng) {
  // Building-wide colour temperature and brightness, small per-light jitter.
  const float warm = static_cast<float>(rng.Uniform());
  const Eigen::Vector3f tint =
      Eigen::Vector3f(1.0f, 0.83f, 0.65f) * (1 - warm) + Eigen::Vector3f(0.85f, 0.92f, 1.0f) * warm;
  const float power = static_cast<float>(rng.Uniform(0.6, 1.6));
  s.ambient = tint * static_cast<float>(rng.Uniform(0.12, 0.35));
  s.light_falloff_m = static_cast<float>(rng.Uniform(2.0, 4.0));
  for (const Room& room : b.rooms) {
    const Rect& in = room.interior;
    const double spacing = rng.Uniform(3.5, 6.0);
    const int nx = std::max(1, static_cast<int>(std::round(in.width() / spacing)));
    const int ny = std::max(1, static_cast<int>(std::round(in.height() / spacing)));
    const float room_power = power * static_cast<float>(rng.Uniform(0.7, 1.3));
    for (int i = 0; i < nx; ++i) {
      for (int j = 0; j < ny; ++j) {
        Light l;
        l.position = {static_cast<float>(in.x0 + (i + 0.5) * in.width() / nx),
                      static_cast<float>(in.y0 + (j + 0.5) * in.height() / ny), s.ceiling - 0.05f};
        const Eigen::Vector3f jitter(static_cast<float>(rng.Uniform(0.93, 1.07)),
                                     static_cast<float>(rng.Uniform(0.93, 1.07)),
                                     static_cast<float>(rng.Uniform(0.93, 1.07)));
        l.colour = tint.cwiseProduct(jitter) * room_power;
        s.lights.push_back(l);
      }
    }
  }
}

void BuildLookup(const Building& b, Scene& s) {
  s.lookup_res = 0.1;
  s.lookup_x0 = b.bounds.x0 - 0.5;
  s.lookup_y0 = b.bounds.y0 - 0.5;
  s.lookup_w = static_cast<int>(std::ceil((b.bounds.width() + 1.0) / s.lookup_res));
  s.lookup_h = static_cast<int>(std::ceil((b.bounds.height() + 1.0) / s.lookup_res));
  const size_t n = static_cast<size_t>(s.lookup_w) * s.lookup_h;
  s.lookup_room.assign(n, -1);
  std::deque<size_t> queue;
  for (const Room& r : b.rooms) {
    for (int y = 0; y < s.lookup_h; ++y) {
      const double cy = s.lookup_y0 + (y + 0.5) * s.lookup_res;
      if (cy < r.interior.y0 || cy > r.interior.y1) continue;
      for (int x = 0; x < s.lookup_w; ++x) {
        const double cx = s.lookup_x0 + (x + 0.5) * s.lookup_res;
        if (cx < r.interior.x0 || cx > r.interior.x1) continue;
        const size_t i = static_cast<size_t>(y) * s.lookup_w + x;
        if (s.lookup_room[i] < 0) s.lookup_room[i] = static_cast<int16_t>(r.id), queue.push_back(i);
      }
    }
  }
  // Breadth-first fill: wall and doorway cells take the nearest room.
  while (!queue.empty()) {
    const size_t i = queue.front();
    queue.pop_front();
    const int x = static_cast<int>(i % s.lookup_w), y = static_cast<int>(i / s.lookup_w);
    const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
    for (const auto& q : nb) {
      if (q[0] < 0 || q[1] < 0 || q[0] >= s.lookup_w || q[1] >= s.lookup_h) continue;
      const size_t j = static_cast<size_t>(q[1]) * s.lookup_w + q[0];
      if (s.lookup_room[j] < 0) s.lookup_room[j] = s.lookup_room[i], queue.push_back(j);
    }
  }
  // Lights per room, then the four nearest of the cell's room.
  std::vector<std::vector<int>> room_lights(b.rooms.size());
  for (size_t li = 0; li < s.lights.size(); ++li) {
    const int r = b.RoomAt({s.lights[li].position.x(), s.lights[li].position.y()});
    if (r >= 0) room_lights[r].push_back(static_cast<int>(li));
  }
  s.lookup_lights.assign(n, {-1, -1, -1, -1});
  for (size_t i = 0; i < n; ++i) {
    const int r = s.lookup_room[i];
    if (r < 0) continue;
    const float cx = static_cast<float>(s.lookup_x0 + (i % s.lookup_w + 0.5) * s.lookup_res);
    const float cy = static_cast<float>(s.lookup_y0 + (i / s.lookup_w + 0.5) * s.lookup_res);
    std::array<std::pair<float, int>, 4> best;
    best.fill({1e30f, -1});
    for (int li : room_lights[r]) {
      const float d = (s.lights[li].position.head<2>() - Eigen::Vector2f(cx, cy)).squaredNorm();
      if (d < best[3].first) {
        best[3] = {d, li};
        std::sort(best.begin(), best.end());
      }
    }
    for (int k = 0; k < 4; ++k) s.lookup_lights[i][k] = static_cast<int16_t>(best[k].second);
  }
}

}  // namespace

absl::Status SceneOptions::Validate() const {
  if (!(clutter_density >= 0 && clutter_density <= 4))
    return absl::InvalidArgumentError("SceneOptions.clutter_density must be in [0, 4]");
  if (!(clearance_m >= 0.1 && clearance_m <= 0.6))
    return absl::InvalidArgumentError("SceneOptions.clearance_m must be in [0.1, 0.6]");
  return absl::OkStatus();
}

int Scene::LookupIndex(float x, float y) const {
  const int ix = std::clamp(static_cast<int>((x - lookup_x0) / lookup_res), 0, lookup_w - 1);
  const int iy = std::clamp(static_cast<int>((y - lookup_y0) / lookup_res), 0, lookup_h - 1);
  return iy * lookup_w + ix;
}

SurfaceKind Scene::KindOfSurface(int32_t id) const {
  if (id == 1) return SurfaceKind::kFloor;
  if (id == 2) return SurfaceKind::kCeiling;
  if (id >= 3 && id < 3 + num_wall_boxes) return SurfaceKind::kWall;
  if (id >= 3 + num_wall_boxes && id < num_surface_ids()) return SurfaceKind::kFurniture;
  return SurfaceKind::kNone;
}

absl::StatusOr<Scene> BuildScene(const Building& building, uint64_t seed,
                                 const SceneOptions& options) {
  if (absl::Status st = options.Validate(); !st.ok()) return st;
  if (building.walls.empty() || building.rooms.empty())
    return absl::InvalidArgumentError("BuildScene: building has no walls or rooms");
  if (building.rooms.size() > 30000)
    return absl::InvalidArgumentError("BuildScene: too many rooms");
  Scene s;
  s.building = building;
  s.seed = seed;
  s.options = options;
  s.ceiling = static_cast<float>(building.ceiling_height);
  Rng rng(DeriveSeed(seed, {0x5CE4E}));
  for (const WallBox& w : building.walls) {
    Box b;
    b.lo = {static_cast<float>(w.rect.x0), static_cast<float>(w.rect.y0), 0.0f};
    b.hi = {static_cast<float>(w.rect.x1), static_cast<float>(w.rect.y1), s.ceiling};
    b.material = -1;
    s.boxes.push_back(b);
  }
  s.num_wall_boxes = static_cast<int>(s.boxes.size());
  // Looks: a few wall / floor / ceiling materials shared by the building,
  // each room picking one (so corridors and rooms differ, but not all).
  auto add = [&](Material m) {
    s.materials.push_back(m);
    return static_cast<int>(s.materials.size() - 1);
  };
  std::vector<int> walls, floors, ceilings;
  for (int k = 0; k < 4; ++k) walls.push_back(add(RandomWallMaterial(rng)));
  for (int k = 0; k < 3; ++k) floors.push_back(add(RandomFloorMaterial(rng)));
  for (int k = 0; k < 2; ++k) ceilings.push_back(add(RandomCeilingMaterial(rng)));
  s.default_look = {walls[0], floors[0], ceilings[0]};
  for (size_t r = 0; r < building.rooms.size(); ++r) {
    RoomLook look;
    look.wall_material = walls[rng.UniformInt(0, 3)];
    look.floor_material = floors[rng.UniformInt(0, 2)];
    look.ceiling_material = ceilings[rng.UniformInt(0, 1)];
    s.room_looks.push_back(look);
  }
  PlaceFurniture(building, s, rng);
  PlacePosters(building, s, rng);
  PlaceLights(building, s, rng);
  BuildLookup(building, s);
  return s;
}

Eigen::Vector3f SurfaceAlbedo(const Scene& s, int32_t id, const Eigen::Vector3f& p,
                              const Eigen::Vector3f& n, float footprint_m) {
  const int32_t num_boxes = static_cast<int32_t>(s.boxes.size());
  if (id <= 0 || id >= s.num_surface_ids()) return Eigen::Vector3f::Zero();
  const Eigen::Vector3f q = p + 0.06f * n;
  const int room = s.RoomAt(q.x(), q.y());
  const RoomLook& look = room >= 0 ? s.room_looks[room] : s.default_look;
  // Texture coordinates from the dominant normal axis.
  int axis = 2;
  if (std::abs(n.x()) > 0.9f)
    axis = 0;
  else if (std::abs(n.y()) > 0.9f)
    axis = 1;
  else if (std::abs(n.z()) < 0.5f)
    axis = 3;  // cylinder side
  float u = 0, v = 0;
  int mat = 0;
  const Cylinder* cyl = id >= 3 + num_boxes ? &s.cylinders[id - 3 - num_boxes] : nullptr;
  switch (axis) {
    case 0:
      u = p.y(), v = p.z();
      break;
    case 1:
      u = p.x(), v = p.z();
      break;
    case 2:
      u = p.x(), v = p.y();
      break;
    default:
      u = std::atan2(n.y(), n.x()) * (cyl ? cyl->r : 1.0f), v = p.z();
      break;
  }
  if (id == 1) {
    mat = look.floor_material;
  } else if (id == 2) {
    mat = look.ceiling_material;
  } else if (cyl) {
    mat = cyl->material;
  } else {
    const int bi = id - 3;
    if (bi < s.num_wall_boxes) {
      mat = look.wall_material;
      if (room >= 0 && axis < 2) {
        const int sign = n[axis] > 0 ? 1 : -1;
        for (int di : s.room_decals[room]) {
          const Decal& dc = s.decals[di];
          if (dc.axis != axis || dc.normal_sign != sign || std::abs(p[axis] - dc.c) > 0.003f)
            continue;
          if (u < dc.u0 || u > dc.u1 || v < dc.z0 || v > dc.z1) continue;
          mat = dc.material;
          u = (u - dc.u0) / (dc.u1 - dc.u0);
          v = 1.0f - (v - dc.z0) / (dc.z1 - dc.z0);
          break;
        }
      }
    } else {
      mat = s.boxes[bi].material;
    }
  }
  return EvalTexture(s.materials[mat], u, v, footprint_m);
}

bool WalkGrid::SegmentWalkable(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const {
  const double len = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(len / (res * 0.5))));
  for (int i = 0; i <= n; ++i)
    if (!Walkable(a + (b - a) * (static_cast<double>(i) / n))) return false;
  return true;
}

absl::StatusOr<WalkGrid> ComputeWalkGrid(const Scene& scene, double extra) {
  if (!(extra >= 0 && extra < 2))
    return absl::InvalidArgumentError("extra_clearance_m must be in [0, 2)");
  const double clearance = scene.options.clearance_m + extra;
  WalkGrid g = WallWalkGrid(scene.building, clearance);
  for (const FurnitureItem& it : scene.items)
    ForCells(g, it.footprint, clearance, [&](size_t i) { g.cells[i] = 0; });
  return g;
}

}  // namespace floc::sim
