// Building generator. Layout happens on an integer centimetre grid so that
// rooms, walls and doors line up exactly and rasters are exact at 1 cm.
// Styles:
//  * apartment: optional hallway, rooms by recursive splitting, doors along
//    a random spanning tree of the room adjacency graph plus a few loops;
//  * office: double- or single-loaded corridors along each wing, cross
//    corridors in long wings, offices / open-plan areas cut along the corridor;
//  * hall: one large open space per wing, optional side rooms and a grid of
//    structural pillars (pillars are walls: they are in the floorplan);
//  * mall: a wide concourse per wing with shops (wide shop fronts) and back
//    rooms on both sides, optional concourse pillars;
//  * terminal: concourses 6-12 m wide every 35-70 m along both axes, the
//    blocks between them laid out as offices, malls or halls.
#include "sim/building.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "sim/random.h"

namespace floc::sim {
namespace {

struct IRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  int w() const { return x1 - x0; }
  int h() const { return y1 - y0; }
  int64_t area() const { return int64_t{w()} * h(); }
  bool Contains(int x, int y) const { return x >= x0 && x <= x1 && y >= y0 && y <= y1; }
};

struct IRoom {
  IRect r;
  RoomKind kind;
};

struct IDoor {
  int a, b;
  bool horizontal;  // on a line y = c
  int c, centre, width;
};

int Snap(double cm, int grid) { return static_cast<int>(std::lround(cm / grid)) * grid; }

class Generator {
 public:
  Generator(uint64_t seed, BuildingStyle style, const BuildingOptions& options)
      : rng_(seed), style_(style), options_(options) {}

  absl::Status Run(Building* out);

 private:
  bool InsideFootprint(int x, int y) const {
    for (const IRect& z : zones_)
      if (z.Contains(x, y)) return true;
    return false;
  }
  void MakeFootprint(int W, int H);
  void LayoutZone(const IRect& z);
  void LayoutApartment(const IRect& z);
  void LayoutOffice(const IRect& z);
  void LayoutHall(const IRect& z);
  void LayoutMall(const IRect& z);
  void LayoutTerminal(const IRect& z);
  void SplitRecursive(const IRect& r, RoomKind kind, double target_area_cm2, int min_side);
  // Cuts 'r' along its axis 'along_x' into pieces of widths in [lo, hi].
  void CutStrip(const IRect& r, bool along_x, int lo, int hi, RoomKind kind);
  void Transform();
  bool MakeDoors();
  void MakeWalls(std::vector<WallBox>* walls) const;

  Rng rng_;
  BuildingStyle style_;
  BuildingOptions options_;
  int te_ = 26, ti_ = 12;
  std::vector<IRect> zones_;
  std::vector<IRoom> rooms_;
  std::vector<IRect> pillars_;
  std::vector<IDoor> doors_;
};

void Generator::MakeFootprint(int W, int H) {
  zones_.clear();
  const double u = rng_.Uniform();
  const bool small = std::max(W, H) < 1200;
  auto ok = [](const IRect& r) { return r.w() >= 300 && r.h() >= 300; };
  if (u < 0.3) {
    zones_.push_back({0, 0, W, H});
  } else if (u < 0.6 || small) {  // L
    const int nw = Snap(rng_.Uniform(0.3, 0.5) * W, 10), nh = Snap(rng_.Uniform(0.3, 0.5) * H, 10);
    zones_ = {{0, 0, W, H - nh}, {0, H - nh, W - nw, H}};
  } else if (u < 0.8) {  // U: a notch in the middle of the top edge
    const int nw = Snap(rng_.Uniform(0.25, 0.4) * W, 10), nh = Snap(rng_.Uniform(0.3, 0.5) * H, 10);
    const int lw = Snap(rng_.Uniform(0.35, 0.65) * (W - nw), 10);
    zones_ = {{0, 0, W, H - nh}, {0, H - nh, lw, H}, {lw + nw, H - nh, W, H}};
  } else {  // T: both top corners notched
    const int c1 = Snap(rng_.Uniform(0.15, 0.3) * W, 10),
              c2 = Snap(rng_.Uniform(0.15, 0.3) * W, 10);
    const int nh = Snap(rng_.Uniform(0.3, 0.5) * H, 10);
    zones_ = {{0, 0, W, H - nh}, {c1, H - nh, W - c2, H}};
  }
  for (const IRect& z : zones_) {
    if (!ok(z)) {
      zones_ = {{0, 0, W, H}};
      return;
    }
  }
}

void Generator::SplitRecursive(const IRect& r, RoomKind kind, double target, int min_side) {
  const bool can_x = r.w() >= 2 * min_side, can_y = r.h() >= 2 * min_side;
  if (r.area() <= target * 1.4 || (!can_x && !can_y)) {
    rooms_.push_back({r, kind});
    return;
  }
  bool split_x = r.w() >= r.h();  // split perpendicular to the longer side
  if (std::max(r.w(), r.h()) < 1.3 * std::min(r.w(), r.h())) split_x = rng_.Bernoulli(0.5);
  if (split_x && !can_x) split_x = false;
  if (!split_x && !can_y) split_x = true;
  const int len = split_x ? r.w() : r.h();
  int cut = Snap(rng_.Uniform(0.35, 0.65) * len, 5);
  cut = std::clamp(cut, min_side, len - min_side);
  IRect a = r, b = r;
  if (split_x) {
    a.x1 = b.x0 = r.x0 + cut;
  } else {
    a.y1 = b.y0 = r.y0 + cut;
  }
  SplitRecursive(a, kind, target, min_side);
  SplitRecursive(b, kind, target, min_side);
}

void Generator::CutStrip(const IRect& r, bool along_x, int lo, int hi, RoomKind kind) {
  const int len = along_x ? r.w() : r.h();
  std::vector<int> cuts = {0};
  int pos = 0;
  while (len - pos > hi) {
    int w = Snap(rng_.Uniform(lo, hi), 5);
    if (len - pos - w < lo) w = len - pos - lo;
    pos += w;
    cuts.push_back(pos);
  }
  cuts.push_back(len);
  for (size_t i = 0; i + 1 < cuts.size(); ++i) {
    IRect p = r;
    if (along_x) {
      p.x0 = r.x0 + cuts[i];
      p.x1 = r.x0 + cuts[i + 1];
    } else {
      p.y0 = r.y0 + cuts[i];
      p.y1 = r.y0 + cuts[i + 1];
    }
    rooms_.push_back({p, kind});
  }
}

// Splits 'r' across its short side into [0, a), [a, a + w), [a + w, S).
static void SplitAcross(const IRect& r, bool along_x, int a, int w, IRect* p0, IRect* p1,
                        IRect* p2) {
  *p0 = *p1 = *p2 = r;
  if (along_x) {  // long axis x: strips stacked in y
    p0->y1 = p1->y0 = r.y0 + a;
    p1->y1 = p2->y0 = r.y0 + a + w;
  } else {
    p0->x1 = p1->x0 = r.x0 + a;
    p1->x1 = p2->x0 = r.x0 + a + w;
  }
}

void Generator::LayoutApartment(const IRect& z) {
  const bool along_x = z.w() >= z.h();
  const int S = std::min(z.w(), z.h()), L = std::max(z.w(), z.h());
  const double target = rng_.Uniform(9e4, 18e4);
  if (L >= 900 && S >= 700 && rng_.Bernoulli(0.6)) {
    const int hw = Snap(rng_.Uniform(110, 150), 5);
    const int a = Snap(rng_.Uniform(0.35, 0.65) * (S - hw), 5);
    IRect p0, p1, p2;
    SplitAcross(z, along_x, a, hw, &p0, &p1, &p2);
    rooms_.push_back({p1, RoomKind::kCorridor});
    SplitRecursive(p0, RoomKind::kRoom, target, 220);
    SplitRecursive(p2, RoomKind::kRoom, target, 220);
  } else {
    SplitRecursive(z, RoomKind::kRoom, target, 220);
  }
}

void Generator::LayoutOffice(const IRect& z) {
  const bool along_x = z.w() >= z.h();
  const int S = std::min(z.w(), z.h()), L = std::max(z.w(), z.h());
  if (S < 500) {
    SplitRecursive(z, RoomKind::kRoom, rng_.Uniform(12e4, 25e4), 250);
    return;
  }
  const int cw = Snap(rng_.Uniform(170, 240), 10);
  std::vector<IRect> strips;  // room strips along the long axis
  IRect p0, p1, p2;
  if (S >= 1000) {
    const int a = Snap(rng_.Uniform(0.4, 0.6) * (S - cw), 5);
    SplitAcross(z, along_x, a, cw, &p0, &p1, &p2);
    strips = {p0, p2};
  } else if (rng_.Bernoulli(0.5)) {
    SplitAcross(z, along_x, 0, cw, &p0, &p1, &p2);
    strips = {p2};
  } else {
    SplitAcross(z, along_x, S - cw, cw, &p0, &p1, &p2);
    strips = {p0};
  }
  rooms_.push_back({p1, RoomKind::kCorridor});
  // Cross corridors cut the strips in long wings.
  std::vector<int> cross;  // start offsets along the long axis
  if (L > 2400) {
    const int k = L / 1800;
    for (int i = 1; i <= k; ++i)
      cross.push_back(Snap(L * i / (k + 1.0) + rng_.Uniform(-150, 150), 5));
  }
  for (const IRect& s : strips) {
    std::vector<std::pair<int, int>> segs;  // along-axis pieces between cross corridors
    int pos = 0;
    for (int c : cross) {
      segs.push_back({pos, c});
      IRect cc = s;
      if (along_x) {
        cc.x0 = s.x0 + c;
        cc.x1 = s.x0 + c + cw;
      } else {
        cc.y0 = s.y0 + c;
        cc.y1 = s.y0 + c + cw;
      }
      rooms_.push_back({cc, RoomKind::kCorridor});
      pos = c + cw;
    }
    segs.push_back({pos, L});
    const int depth = along_x ? s.h() : s.w();
    for (auto [b, e] : segs) {
      IRect seg = s;
      if (along_x) {
        seg.x0 = s.x0 + b;
        seg.x1 = s.x0 + e;
      } else {
        seg.y0 = s.y0 + b;
        seg.y1 = s.y0 + e;
      }
      // Deep strips get an inner row of rooms (reached through the outer ones).
      std::vector<IRect> rows = {seg};
      if (depth > 800) {
        const int d = Snap(depth * rng_.Uniform(0.45, 0.55), 5);
        IRect q0, q1, q2;
        SplitAcross(seg, along_x, d, 0, &q0, &q1, &q2);
        rows = {q0, q2};
      }
      for (const IRect& row : rows) {
        if (rng_.Bernoulli(0.2) && e - b < 1600) {
          rooms_.push_back({row, RoomKind::kRoom});  // open-plan area
        } else {
          CutStrip(row, along_x, 280, 550, RoomKind::kRoom);
        }
      }
    }
  }
}

void Generator::LayoutHall(const IRect& z) {
  IRect hall = z;
  const bool along_x = z.w() >= z.h();
  const int S = std::min(z.w(), z.h());
  if (S >= 1100 && rng_.Bernoulli(0.7)) {
    const int d = Snap(rng_.Uniform(300, 500), 5);
    IRect p0, p1, p2;
    if (rng_.Bernoulli(0.5)) {
      SplitAcross(z, along_x, d, 0, &p0, &p1, &p2);
      CutStrip(p0, along_x, 300, 600, RoomKind::kRoom);
      hall = p2;
    } else {
      SplitAcross(z, along_x, S - d, 0, &p0, &p1, &p2);
      CutStrip(p2, along_x, 300, 600, RoomKind::kRoom);
      hall = p0;
    }
  }
  rooms_.push_back({hall, RoomKind::kHall});
  if (std::min(hall.w(), hall.h()) >= 800 && rng_.Bernoulli(0.6)) {
    const int sp = Snap(rng_.Uniform(600, 900), 10), sz = Snap(rng_.Uniform(40, 70), 2);
    for (int x = hall.x0 + sp; x + 250 <= hall.x1; x += sp)
      for (int y = hall.y0 + sp; y + 250 <= hall.y1; y += sp)
        pillars_.push_back({x - sz / 2, y - sz / 2, x + sz / 2, y + sz / 2});
  }
}

void Generator::LayoutMall(const IRect& z) {
  const bool along_x = z.w() >= z.h();
  const int S = std::min(z.w(), z.h()), L = std::max(z.w(), z.h());
  int cw = std::max(600, Snap(rng_.Uniform(0.3, 0.45) * S, 10));
  std::vector<IRect> strips;
  IRect p0, p1, p2;
  if (S >= cw + 1000) {
    const int a = Snap(rng_.Uniform(0.4, 0.6) * (S - cw), 5);
    SplitAcross(z, along_x, a, cw, &p0, &p1, &p2);
    strips = {p0, p2};
  } else if (S >= cw + 500) {
    SplitAcross(z, along_x, 0, cw, &p0, &p1, &p2);
    strips = {p2};
  } else {
    rooms_.push_back({z, RoomKind::kHall});
    return;
  }
  rooms_.push_back({p1, RoomKind::kHall});
  if (rng_.Bernoulli(0.5) && cw >= 800) {
    const int sp = Snap(rng_.Uniform(800, 1100), 10), sz = 60;
    const int cx = (p1.x0 + p1.x1) / 2, cy = (p1.y0 + p1.y1) / 2;
    for (int t = sp; t + 300 <= L; t += sp) {
      const int x = along_x ? z.x0 + t : cx, y = along_x ? cy : z.y0 + t;
      pillars_.push_back({x - sz / 2, y - sz / 2, x + sz / 2, y + sz / 2});
    }
  }
  for (const IRect& s : strips) {
    const int depth = along_x ? s.h() : s.w();
    const bool front_first =
        (along_x ? s.y1 == p1.y0 : s.x1 == p1.x0);  // strip below/left of concourse
    if (depth > 1600) {
      const int front = Snap(depth * rng_.Uniform(0.6, 0.75), 5);
      IRect q0, q1, q2;
      SplitAcross(s, along_x, front_first ? depth - front : front, 0, &q0, &q1, &q2);
      CutStrip(front_first ? q2 : q0, along_x, 500, 1100, RoomKind::kShop);
      CutStrip(front_first ? q0 : q2, along_x, 400, 800, RoomKind::kRoom);
    } else {
      CutStrip(s, along_x, 500, 1100, RoomKind::kShop);
    }
  }
}

void Generator::LayoutTerminal(const IRect& z) {
  const int cw = Snap(rng_.Uniform(600, 1200), 10);
  // Blocks along one axis: [begin, end) offsets, a concourse between each two.
  auto blocks_along = [&](int len) {
    std::vector<std::pair<int, int>> out;
    int pos = 0;
    for (;;) {
      const int b = Snap(rng_.Uniform(3500, 7000), 10);
      if (len - pos - b - cw < 2500) {
        out.push_back({pos, len});
        return out;
      }
      out.push_back({pos, pos + b});
      pos += b + cw;
    }
  };
  const auto xs = blocks_along(z.w()), ys = blocks_along(z.h());
  // Concourses: whole strips between the columns of blocks, and between
  // rows of blocks the pieces between those strips (rooms never overlap;
  // MakeDoors opens touching halls into each other).
  for (size_t i = 0; i + 1 < xs.size(); ++i) {
    rooms_.push_back({{z.x0 + xs[i].second, z.y0, z.x0 + xs[i + 1].first, z.y1}, RoomKind::kHall});
  }
  for (size_t j = 0; j + 1 < ys.size(); ++j) {
    for (const auto& [x0, x1] : xs) {
      rooms_.push_back(
          {{z.x0 + x0, z.y0 + ys[j].second, z.x0 + x1, z.y0 + ys[j + 1].first}, RoomKind::kHall});
    }
  }
  for (const auto& [x0, x1] : xs) {
    for (const auto& [y0, y1] : ys) {
      const IRect block{z.x0 + x0, z.y0 + y0, z.x0 + x1, z.y0 + y1};
      const double u = rng_.Uniform();
      if (u < 0.4) {
        LayoutOffice(block);
      } else if (u < 0.75) {
        LayoutMall(block);
      } else {
        LayoutHall(block);
      }
    }
  }
}

void Generator::LayoutZone(const IRect& z) {
  switch (style_) {
    case BuildingStyle::kApartment:
      LayoutApartment(z);
      break;
    case BuildingStyle::kOffice:
      LayoutOffice(z);
      break;
    case BuildingStyle::kHall:
      LayoutHall(z);
      break;
    case BuildingStyle::kMall:
      LayoutMall(z);
      break;
    case BuildingStyle::kTerminal:
      LayoutTerminal(z);
      break;
  }
}

void Generator::Transform() {
  const int rot = static_cast<int>(rng_.UniformInt(0, 3));
  const bool mirror = rng_.Bernoulli(0.5);
  auto tf = [&](IRect r) {
    for (int k = 0; k < rot; ++k) r = {-r.y1, r.x0, -r.y0, r.x1};  // 90 deg CCW
    if (mirror) r = {-r.x1, r.y0, -r.x0, r.y1};
    return r;
  };
  for (IRect& z : zones_) z = tf(z);
  for (IRoom& r : rooms_) r.r = tf(r.r);
  for (IRect& p : pillars_) p = tf(p);
  int x0 = INT32_MAX, y0 = INT32_MAX, x1 = INT32_MIN, y1 = INT32_MIN;
  for (const IRect& z : zones_) {
    x0 = std::min(x0, z.x0), y0 = std::min(y0, z.y0), x1 = std::max(x1, z.x1),
    y1 = std::max(y1, z.y1);
  }
  // Sizes are multiples of 10 cm, so the centre is a whole centimetre.
  const int cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  auto shift = [&](IRect& r) { r = {r.x0 - cx, r.y0 - cy, r.x1 - cx, r.y1 - cy}; };
  for (IRect& z : zones_) shift(z);
  for (IRoom& r : rooms_) shift(r.r);
  for (IRect& p : pillars_) shift(p);
}

bool Generator::MakeDoors() {
  const int n = static_cast<int>(rooms_.size());
  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  struct Adj {
    int a, b;
    bool horizontal;
    int c, lo, hi;  // shared edge on line c over [lo, hi]
  };
  std::vector<Adj> adj;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      const IRect &a = rooms_[i].r, &b = rooms_[j].r;
      if (a.x1 == b.x0 || a.x0 == b.x1) {
        const int lo = std::max(a.y0, b.y0), hi = std::min(a.y1, b.y1);
        if (hi > lo) adj.push_back({i, j, false, a.x1 == b.x0 ? a.x1 : a.x0, lo, hi});
      } else if (a.y1 == b.y0 || a.y0 == b.y1) {
        const int lo = std::max(a.x0, b.x0), hi = std::min(a.x1, b.x1);
        if (hi > lo) adj.push_back({i, j, true, a.y1 == b.y0 ? a.y1 : a.y0, lo, hi});
      }
    }
  }
  const int margin = std::max(te_, ti_) / 2 + 12;
  auto open_kind = [](RoomKind k) { return k == RoomKind::kCorridor || k == RoomKind::kHall; };
  auto add_door = [&](const Adj& e, int width) {
    const int lo = e.lo + margin + width / 2, hi = e.hi - margin - (width - width / 2);
    if (hi < lo) return false;
    const int centre = static_cast<int>(rng_.UniformInt(lo, hi));
    doors_.push_back({e.a, e.b, e.horizontal, e.c, centre, width});
    parent[find(e.a)] = find(e.b);
    return true;
  };
  auto door_width = [&](RoomKind a, RoomKind b) {
    if (a == RoomKind::kShop || b == RoomKind::kShop) {
      return (open_kind(a) || open_kind(b)) ? Snap(rng_.Uniform(250, 500), 10)
                                            : Snap(rng_.Uniform(90, 120), 10);
    }
    if (style_ == BuildingStyle::kApartment) return Snap(rng_.Uniform(80, 90), 2);
    return Snap(rng_.Uniform(90, 110), 2);
  };
  std::vector<Adj> room_room;
  std::vector<char> has_corridor_door(n, 0);
  for (const Adj& e : adj) {
    const RoomKind ka = rooms_[e.a].kind, kb = rooms_[e.b].kind;
    const int usable = e.hi - e.lo - 2 * margin;
    if (open_kind(ka) && open_kind(kb)) {
      if (usable >= 80) add_door(e, usable);  // open passage between corridors / halls
    } else if (open_kind(ka) || open_kind(kb)) {
      const int room = open_kind(ka) ? e.b : e.a;
      if (has_corridor_door[room]) {
        room_room.push_back(e);
        continue;
      }
      const int w = std::min(door_width(ka, kb), usable);
      if (w >= 80 && add_door(e, w)) has_corridor_door[room] = 1;
    } else {
      room_room.push_back(e);
    }
  }
  // Random spanning forest over the remaining adjacencies, then a few loops.
  for (size_t i = room_room.size(); i > 1; --i)
    std::swap(room_room[i - 1], room_room[rng_.UniformInt(0, i - 1)]);
  const double loop_p = style_ == BuildingStyle::kApartment ? 0.15 : 0.08;
  for (const Adj& e : room_room) {
    const int w = door_width(rooms_[e.a].kind, rooms_[e.b].kind);
    if (find(e.a) != find(e.b)) {
      add_door(e, w);
    } else if (rng_.Bernoulli(loop_p)) {
      // A loop door, unless these two rooms already share one.
      bool dup = false;
      for (const IDoor& d : doors_) dup |= (d.a == e.a && d.b == e.b);
      if (!dup) add_door(e, w);
    }
  }
  for (int i = 1; i < n; ++i)
    if (find(i) != find(0)) return false;
  return true;
}

void Generator::MakeWalls(std::vector<WallBox>* walls) const {
  // lines[horizontal][c] = intervals of room edges on that line.
  std::map<int, std::vector<std::pair<int, int>>> lines[2];
  for (const IRoom& r : rooms_) {
    lines[1][r.r.y0].push_back({r.r.x0, r.r.x1});
    lines[1][r.r.y1].push_back({r.r.x0, r.r.x1});
    lines[0][r.r.x0].push_back({r.r.y0, r.r.y1});
    lines[0][r.r.x1].push_back({r.r.y0, r.r.y1});
  }
  for (int h = 0; h < 2; ++h) {
    for (const auto& [line_c, ivs] : lines[h]) {
      const int c = line_c;  // a plain variable: lambdas below capture it
      std::vector<int> bps;
      for (auto [a, b] : ivs) bps.insert(bps.end(), {a, b});
      std::sort(bps.begin(), bps.end());
      bps.erase(std::unique(bps.begin(), bps.end()), bps.end());
      // Elementary pieces: covered, classified exterior / interior.
      struct Piece {
        int a, b;
        bool ext;
      };
      std::vector<Piece> pieces;
      for (size_t i = 0; i + 1 < bps.size(); ++i) {
        const int a = bps[i], b = bps[i + 1], m = (a + b) / 2;
        bool covered = false;
        for (auto [p, q] : ivs) covered |= (p <= a && q >= b);
        if (!covered) continue;
        const bool in1 = h ? InsideFootprint(m, c + 1) : InsideFootprint(c + 1, m);
        const bool in2 = h ? InsideFootprint(m, c - 1) : InsideFootprint(c - 1, m);
        const bool ext = !(in1 && in2);
        if (!pieces.empty() && pieces.back().b == a && pieces.back().ext == ext) {
          pieces.back().b = b;
        } else {
          pieces.push_back({a, b, ext});
        }
      }
      // Cut doors out; ends at a door edge are not extended.
      std::vector<std::pair<int, int>> cuts;
      for (const IDoor& d : doors_)
        if ((d.horizontal == (h == 1)) && d.c == c)
          cuts.push_back({d.centre - d.width / 2, d.centre - d.width / 2 + d.width});
      std::sort(cuts.begin(), cuts.end());
      for (const Piece& p : pieces) {
        const int t = p.ext ? te_ : ti_;
        int a = p.a;
        bool ext_a = true;
        auto emit = [&](int b, bool ext_b) {
          if (b <= a) return;
          const double lo = (a - (ext_a ? t / 2 : 0)) / 100.0,
                       hi = (b + (ext_b ? t / 2 : 0)) / 100.0;
          const double c0 = (c - t / 2) / 100.0, c1 = (c + t / 2) / 100.0;
          WallBox w;
          w.exterior = p.ext;
          w.rect = h ? Rect{lo, c0, hi, c1} : Rect{c0, lo, c1, hi};
          walls->push_back(w);
        };
        for (auto [ca, cb] : cuts) {
          if (cb <= a || ca >= p.b) continue;
          emit(ca, false);
          a = cb;
          ext_a = false;
        }
        emit(p.b, true);
      }
    }
  }
  for (const IRect& q : pillars_) {
    WallBox w;
    w.pillar = true;
    w.rect = {q.x0 / 100.0, q.y0 / 100.0, q.x1 / 100.0, q.y1 / 100.0};
    walls->push_back(w);
  }
}

absl::Status Generator::Run(Building* out) {
  double lo = options_.min_size_m, hi = options_.max_size_m;
  double slo = 8, shi = 18, clo = 2.4, chi = 2.8;
  switch (style_) {
    case BuildingStyle::kApartment:
      break;
    case BuildingStyle::kOffice:
      slo = 18, shi = 45, clo = 2.6, chi = 3.2;
      break;
    case BuildingStyle::kHall:
      slo = 15, shi = 60, clo = 3.0, chi = 3.5;
      break;
    case BuildingStyle::kMall:
      slo = 30, shi = 60, clo = 3.0, chi = 3.5;
      break;
    case BuildingStyle::kTerminal:
      slo = 100, shi = 200, clo = 3.0, chi = 3.5;
      break;
  }
  if (std::max(lo, slo) <= std::min(hi, shi)) lo = std::max(lo, slo), hi = std::min(hi, shi);
  clo = std::clamp(clo, options_.min_ceiling_m, options_.max_ceiling_m);
  chi = std::clamp(chi, options_.min_ceiling_m, options_.max_ceiling_m);
  for (int attempt = 0; attempt < 40; ++attempt) {
    zones_.clear(), rooms_.clear(), pillars_.clear(), doors_.clear();
    const double size = rng_.Uniform(lo, hi);
    const double aspect = rng_.Uniform(1.0, 1.8);
    const int W = Snap(size * 100, 10);
    const int H = std::max(Snap(std::max(lo, size / aspect) * 100, 10), std::min(W, 600));
    te_ = 2 * static_cast<int>(rng_.UniformInt(10, 17));
    ti_ = 2 * static_cast<int>(rng_.UniformInt(5, style_ == BuildingStyle::kApartment ? 7 : 9));
    const double ceiling = std::round(rng_.Uniform(clo, chi) * 100) / 100;
    MakeFootprint(W, H);
    for (const IRect& z : zones_) LayoutZone(z);
    Transform();
    if (!MakeDoors()) continue;

    Building b;
    b.style = style_;
    b.ceiling_height = ceiling;
    b.interior_wall_thickness = ti_ / 100.0;
    b.exterior_wall_thickness = te_ / 100.0;
    for (const IRect& z : zones_)
      b.footprint.push_back({z.x0 / 100.0, z.y0 / 100.0, z.x1 / 100.0, z.y1 / 100.0});
    for (size_t i = 0; i < rooms_.size(); ++i) {
      const IRect& r = rooms_[i].r;
      Room room;
      room.id = static_cast<int>(i);
      room.kind = rooms_[i].kind;
      room.rect = {r.x0 / 100.0, r.y0 / 100.0, r.x1 / 100.0, r.y1 / 100.0};
      auto half = [&](bool outside) { return (outside ? te_ : ti_) / 2; };
      const int mx = (r.x0 + r.x1) / 2, my = (r.y0 + r.y1) / 2;
      room.interior = {(r.x0 + half(!InsideFootprint(r.x0 - 1, my))) / 100.0,
                       (r.y0 + half(!InsideFootprint(mx, r.y0 - 1))) / 100.0,
                       (r.x1 - half(!InsideFootprint(r.x1 + 1, my))) / 100.0,
                       (r.y1 - half(!InsideFootprint(mx, r.y1 + 1))) / 100.0};
      b.rooms.push_back(room);
    }
    for (const IDoor& d : doors_) {
      Door door;
      door.room_a = d.a;
      door.room_b = d.b;
      door.in_horizontal_wall = d.horizontal;
      door.width = d.width / 100.0;
      const double a = (d.centre - d.width / 2) / 100.0, e = a + d.width / 100.0;
      const double c0 = (d.c - ti_ / 2) / 100.0, c1 = (d.c + ti_ / 2) / 100.0;
      door.opening = d.horizontal ? Rect{a, c0, e, c1} : Rect{c0, a, c1, e};
      b.doors.push_back(door);
    }
    MakeWalls(&b.walls);
    b.bounds = b.walls.front().rect;
    for (const WallBox& w : b.walls) {
      b.bounds.x0 = std::min(b.bounds.x0, w.rect.x0),
      b.bounds.y0 = std::min(b.bounds.y0, w.rect.y0);
      b.bounds.x1 = std::max(b.bounds.x1, w.rect.x1),
      b.bounds.y1 = std::max(b.bounds.y1, w.rect.y1);
    }
    // Reachability on a 5 cm raster (doors are >= 80 cm wide).
    auto raster = RasterizeBuilding(b, 0.05, 0.2, true);
    if (!raster.ok()) return raster.status();
    if (!CheckAllRoomsReachable(b, *raster).ok()) continue;
    *out = std::move(b);
    return absl::OkStatus();
  }
  return absl::InternalError("GenerateBuilding: no connected layout after 40 attempts");
}

}  // namespace

const char* BuildingStyleName(BuildingStyle style) {
  switch (style) {
    case BuildingStyle::kApartment:
      return "apartment";
    case BuildingStyle::kOffice:
      return "office";
    case BuildingStyle::kHall:
      return "hall";
    case BuildingStyle::kMall:
      return "mall";
    case BuildingStyle::kTerminal:
      return "terminal";
  }
  return "?";
}

absl::StatusOr<BuildingStyle> ParseBuildingStyle(const std::string& name) {
  for (BuildingStyle s : {BuildingStyle::kApartment, BuildingStyle::kOffice, BuildingStyle::kHall,
                          BuildingStyle::kMall, BuildingStyle::kTerminal}) {
    if (name == BuildingStyleName(s)) return s;
  }
  return absl::InvalidArgumentError(absl::StrCat("unknown building style '", name,
                                                 "' (apartment, office, hall, mall, terminal)"));
}

bool Building::InsideFootprint(const Eigen::Vector2d& p) const {
  for (const Rect& r : footprint)
    if (r.Contains(p)) return true;
  return false;
}

int Building::RoomAt(const Eigen::Vector2d& p) const {
  for (const Room& r : rooms)
    if (r.interior.Contains(p)) return r.id;
  return -1;
}

bool Building::InWall(const Eigen::Vector2d& p) const {
  for (const WallBox& w : walls)
    if (w.rect.Contains(p)) return true;
  return false;
}

absl::Status BuildingOptions::Validate() const {
  if (!(min_size_m >= 6 && min_size_m <= 200))
    return absl::InvalidArgumentError("BuildingOptions.min_size_m must be in [6, 200]");
  if (!(max_size_m >= min_size_m && max_size_m <= 200))
    return absl::InvalidArgumentError("BuildingOptions.max_size_m must be in [min_size_m, 200]");
  if (!(min_ceiling_m >= 2.0 && max_ceiling_m >= min_ceiling_m && max_ceiling_m <= 10.0))
    return absl::InvalidArgumentError(
        "BuildingOptions.min_ceiling_m / max_ceiling_m must satisfy 2 <= min <= max <= 10");
  return absl::OkStatus();
}

absl::StatusOr<Building> GenerateBuilding(uint64_t seed, BuildingStyle style,
                                          const BuildingOptions& options) {
  if (absl::Status s = options.Validate(); !s.ok()) return s;
  Generator g(DeriveSeed(seed, {static_cast<uint64_t>(style), 0xB11D}), style, options);
  Building b;
  if (absl::Status s = g.Run(&b); !s.ok()) return s;
  b.seed = seed;
  return b;
}

absl::StatusOr<core::Floorplan> RasterizeBuilding(const Building& building, double res,
                                                  double margin_m, bool outside_unknown) {
  if (!(res > 0 && res <= 1.0)) return absl::InvalidArgumentError("resolution must be in (0, 1] m");
  if (!(margin_m >= 0)) return absl::InvalidArgumentError("margin must be >= 0");
  const Rect& bb = building.bounds;
  const double hx = std::max(std::abs(bb.x0), std::abs(bb.x1)) + margin_m;
  const double hy = std::max(std::abs(bb.y0), std::abs(bb.y1)) + margin_m;
  const int W = 2 * static_cast<int>(std::ceil(hx / res - 1e-9));
  const int H = 2 * static_cast<int>(std::ceil(hy / res - 1e-9));
  const double ox = -W / 2 * res, oy = -H / 2 * res;
  const core::Occupancy outside =
      outside_unknown ? core::Occupancy::kUnknown : core::Occupancy::kOccupied;
  std::vector<core::Occupancy> cells(static_cast<size_t>(W) * H, outside);
  auto px_range = [&](double lo, double hi, double o, int n, int* a, int* b) {
    *a = static_cast<int>(std::lround((lo - o) / res));
    *b = static_cast<int>(std::lround((hi - o) / res));
    if (*b <= *a) *b = *a + 1;
    *a = std::clamp(*a, 0, n), *b = std::clamp(*b, 0, n);
  };
  auto fill = [&](const Rect& r, core::Occupancy v) {
    int x0, x1, y0, y1;
    px_range(r.x0, r.x1, ox, W, &x0, &x1);
    px_range(r.y0, r.y1, oy, H, &y0, &y1);
    for (int y = y0; y < y1; ++y)
      std::fill(cells.begin() + static_cast<size_t>(y) * W + x0,
                cells.begin() + static_cast<size_t>(y) * W + x1, v);
  };
  for (const Rect& r : building.footprint) fill(r, core::Occupancy::kFree);
  for (const WallBox& w : building.walls) fill(w.rect, core::Occupancy::kOccupied);
  return core::Floorplan::FromOccupancy(W, H, res, core::Pose2{ox, oy, 0.0}, std::move(cells));
}

absl::Status CheckAllRoomsReachable(const Building& building, const core::Floorplan& fp) {
  const int W = fp.width(), H = fp.height();
  std::vector<int> comp(static_cast<size_t>(W) * H, -1);
  std::vector<int> sizes;
  std::vector<int> stack;
  for (int start = 0; start < W * H; ++start) {
    if (comp[start] >= 0 || fp.cells()[start] != core::Occupancy::kFree) continue;
    const int id = static_cast<int>(sizes.size());
    sizes.push_back(0);
    stack.push_back(start);
    comp[start] = id;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      ++sizes[id];
      const int x = i % W, y = i / W;
      const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
      for (const auto& q : nb) {
        if (!fp.IsFree(q[0], q[1])) continue;
        const int j = q[1] * W + q[0];
        if (comp[j] < 0) comp[j] = id, stack.push_back(j);
      }
    }
  }
  if (sizes.empty()) return absl::FailedPreconditionError("floorplan has no free space");
  const int main = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  const core::Pose2 m = fp.world_from_map().Inverse();
  for (const Room& r : building.rooms) {
    // Any free pixel of the room's interior must belong to the main component,
    // and at least one must exist.
    const Eigen::Vector2d a = m.Apply({r.interior.x0, r.interior.y0});
    const Eigen::Vector2d b = m.Apply({r.interior.x1, r.interior.y1});
    const int x0 = std::max(0, static_cast<int>(std::ceil(a.x() / fp.resolution())));
    const int y0 = std::max(0, static_cast<int>(std::ceil(a.y() / fp.resolution())));
    const int x1 = std::min(W, static_cast<int>(b.x() / fp.resolution()));
    const int y1 = std::min(H, static_cast<int>(b.y() / fp.resolution()));
    int seen = 0;
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        const int c = comp[y * W + x];
        if (c < 0) continue;
        if (c != main)
          return absl::FailedPreconditionError(absl::StrCat("room ", r.id, " is not reachable"));
        ++seen;
      }
    }
    if (seen == 0)
      return absl::FailedPreconditionError(absl::StrCat("room ", r.id, " has no free floor"));
  }
  for (size_t c = 0; c < sizes.size(); ++c) {
    if (static_cast<int>(c) != main && sizes[c] > 0)
      return absl::FailedPreconditionError(
          absl::StrCat("free pocket of ", sizes[c], " pixels unreachable from the main area"));
  }
  return absl::OkStatus();
}

}  // namespace floc::sim
