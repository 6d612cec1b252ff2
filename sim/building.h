// Procedural buildings: footprints, rooms by recursive splitting, corridors,
// doors, walls with thickness, and their rasterisation into core floorplans.
//
// Frames and units: the building's world frame, metres, x right, y up, yaw
// CCW from +x; the building's bounding box is centred on the origin. All
// generated coordinates are whole centimetres, so that rasters at 0.01 m or
// 0.05 m represent walls exactly. Walls are full height (floor to ceiling);
// a door is a full-height gap through a wall (no lintel), so the floorplan
// matches what a camera sees at any height.
// Thread-safety: Building is a plain value type; the functions are reentrant.
#ifndef FLOC_SIM_BUILDING_H_
#define FLOC_SIM_BUILDING_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/floorplan.h"

namespace floc::sim {

// kTerminal: a very large floor (100-200 m: an airport terminal, a mall's
// wings, a campus building) with a network of wide concourses and blocks of
// offices, shops and halls between them.
enum class BuildingStyle { kApartment, kOffice, kHall, kMall, kTerminal };
const char* BuildingStyleName(BuildingStyle style);
absl::StatusOr<BuildingStyle> ParseBuildingStyle(const std::string& name);

// Axis-aligned rectangle [x0, x1] x [y0, y1] in metres.
struct Rect {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  double area() const { return width() * height(); }
  Eigen::Vector2d centre() const { return {(x0 + x1) / 2, (y0 + y1) / 2}; }
  bool Contains(const Eigen::Vector2d& p) const {
    return p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1;
  }
  bool Overlaps(const Rect& o) const { return x0 < o.x1 && o.x0 < x1 && y0 < o.y1 && o.y0 < y1; }
  Rect Expanded(double m) const { return {x0 - m, y0 - m, x1 + m, y1 + m}; }
};

enum class RoomKind { kRoom, kCorridor, kHall, kShop };

struct Room {
  int id = 0;
  RoomKind kind = RoomKind::kRoom;
  Rect rect;      // at wall centre lines
  Rect interior;  // free floor inside the walls
};

struct Door {
  int room_a = 0, room_b = 0;
  Rect opening;                     // the gap cut through the wall (spans its thickness)
  bool in_horizontal_wall = false;  // wall runs along x (door passes along y)
  double width = 0;                 // clear width, metres
};

struct WallBox {
  Rect rect;  // footprint; extruded from the floor to the ceiling
  bool exterior = false;
  bool pillar = false;
};

struct Building {
  uint64_t seed = 0;
  BuildingStyle style = BuildingStyle::kApartment;
  double ceiling_height = 2.7;
  double interior_wall_thickness = 0.12;
  double exterior_wall_thickness = 0.25;
  std::vector<Rect>
      footprint;  // disjoint rectangles whose union is the outline (wall centre lines)
  Rect bounds;    // outer bounds of all walls
  std::vector<Room> rooms;
  std::vector<Door> doors;
  std::vector<WallBox> walls;

  bool InsideFootprint(const Eigen::Vector2d& p) const;
  // Room whose interior contains 'p', or -1.
  int RoomAt(const Eigen::Vector2d& p) const;
  // True when 'p' lies inside a wall box.
  bool InWall(const Eigen::Vector2d& p) const;
};

struct BuildingOptions {
  double min_size_m = 8.0;   // larger side of the footprint, [6, 200]
  double max_size_m = 60.0;  // >= min_size_m; each style draws in its own range within these
  double min_ceiling_m = 2.4;
  double max_ceiling_m = 3.5;
  absl::Status Validate() const;
};

// Deterministic in (seed, style, options). Every room is reachable from every
// other through doors (checked on a raster before returning).
absl::StatusOr<Building> GenerateBuilding(uint64_t seed, BuildingStyle style,
                                          const BuildingOptions& options = {});

// Rasterises the walls: occupied = wall, free = inside the footprint, outside
// = unknown ('outside_unknown') or occupied. The grid is centred on the world
// origin (world_from_map = (-W/2 res, -H/2 res, 0), W and H even) with
// 'margin_m' around the walls. A pixel is a wall when its centre lies in a
// wall box (walls thinner than a pixel still get one pixel).
absl::StatusOr<core::Floorplan> RasterizeBuilding(const Building& building, double resolution_m,
                                                  double margin_m = 0.3,
                                                  bool outside_unknown = true);

// Checks that the free space of 'floorplan' inside the footprint forms one
// 4-connected component and that every room's interior has free pixels in
// it. Returns FailedPrecondition naming the first unreachable room.
absl::Status CheckAllRoomsReachable(const Building& building, const core::Floorplan& floorplan);

}  // namespace floc::sim

#endif  // FLOC_SIM_BUILDING_H_
