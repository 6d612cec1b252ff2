// 3D scenes from buildings: walls extruded to the ceiling, floor and ceiling,
// furniture that is NOT in the floorplan (boxes, tables, shelves, cabinets,
// counters, cylinders, free-standing columns; knee height to full height;
// against walls and free-standing), posters, lights and per-room materials.
//
// Frames and units: the building's world frame, metres, x right, y up, z up
// from the floor (z = 0) to the ceiling (z = ceiling_height).
// Furniture never blocks a door and never disconnects the walkable space:
// each item is accepted only if every door stays reachable from every other
// for a body of radius SceneOptions::clearance_m (checked on a 0.1 m grid),
// so every room stays reachable.
// Thread-safety: Scene is immutable after BuildScene; safe for concurrent reads.
#ifndef FLOC_SIM_SCENE_H_
#define FLOC_SIM_SCENE_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "sim/building.h"
#include "sim/texture.h"

namespace floc::sim {

struct Box {
  Eigen::Vector3f lo, hi;
  int material = 0;  // index into Scene::materials; walls use -1 (per-room wall material)
  int item = -1;     // furniture item index; -1 for walls and pillars
};

struct Cylinder {  // vertical
  float cx = 0, cy = 0, r = 0, z0 = 0, z1 = 0;
  int material = 0;
  int item = -1;
};

// A poster on the wall face x = c (axis 0) or y = c (axis 1) facing
// 'normal_sign'; 'u' runs along the other horizontal axis.
struct Decal {
  int room = -1;
  int axis = 0;
  float c = 0;
  int normal_sign = 1;
  float u0 = 0, u1 = 0, z0 = 0, z1 = 0;
  int material = 0;
};

struct Light {
  Eigen::Vector3f position;
  Eigen::Vector3f colour;  // linear RGB radiance scale
};

enum class FurnitureKind { kBox, kTable, kShelf, kCabinet, kCounter, kCylinder, kColumn };

struct FurnitureItem {
  FurnitureKind kind = FurnitureKind::kBox;
  Rect footprint;
  double height = 0;
  bool against_wall = false;
  int room = -1;
};

struct RoomLook {
  int wall_material = 0, floor_material = 0, ceiling_material = 0;
};

struct SceneOptions {
  // Furniture items per 8 m^2 of room floor (corridors get a third of it); 0 = empty rooms.
  double clutter_density = 1.0;  // [0, 4]
  bool posters = true;
  double clearance_m = 0.25;  // body radius kept walkable; [0.1, 0.6]
  absl::Status Validate() const;
};

// Surface ids in rendered id images: 0 nothing, 1 floor, 2 ceiling,
// 3 + i box i (walls and pillars first: i < num_wall_boxes), then
// 3 + boxes.size() + j cylinder j.
enum class SurfaceKind { kNone, kFloor, kCeiling, kWall, kFurniture };

struct Scene {
  Building building;
  uint64_t seed = 0;
  SceneOptions options;
  float ceiling = 2.7f;
  std::vector<Box> boxes;
  int num_wall_boxes = 0;
  std::vector<Cylinder> cylinders;
  std::vector<Material> materials;
  std::vector<RoomLook> room_looks;  // per room
  RoomLook default_look;
  std::vector<Decal> decals;
  std::vector<std::vector<int>> room_decals;  // per room
  std::vector<Light> lights;
  Eigen::Vector3f ambient{0.2f, 0.2f, 0.2f};
  float light_falloff_m = 3.0f;
  std::vector<FurnitureItem> items;

  // Lookup raster (0.1 m) over the building: the nearest room and up to four
  // lights of that room, for every point.
  double lookup_res = 0.1;
  double lookup_x0 = 0, lookup_y0 = 0;
  int lookup_w = 0, lookup_h = 0;
  std::vector<int16_t> lookup_room;
  std::vector<std::array<int16_t, 4>> lookup_lights;  // -1 = none

  int LookupIndex(float x, float y) const;
  int RoomAt(float x, float y) const { return lookup_room[LookupIndex(x, y)]; }
  SurfaceKind KindOfSurface(int32_t id) const;
  int32_t num_surface_ids() const {
    return 3 + static_cast<int32_t>(boxes.size() + cylinders.size());
  }
};

absl::StatusOr<Scene> BuildScene(const Building& building, uint64_t seed,
                                 const SceneOptions& options = {});

// The albedo (linear RGB) of surface 'id' at world point 'p' with outward
// normal 'n', as the renderer shades it (per-room walls, posters, furniture).
Eigen::Vector3f SurfaceAlbedo(const Scene& scene, int32_t id, const Eigen::Vector3f& p,
                              const Eigen::Vector3f& n, float footprint_m);

// Cells where a body of radius 'clearance_m' fits (away from walls, pillars
// and furniture), on a grid of 'res' metres over the building bounds.
struct WalkGrid {
  double res = 0.1, x0 = 0, y0 = 0;
  int width = 0, height = 0;
  std::vector<uint8_t> cells;  // 1 = walkable, row-major, row 0 at y0

  bool InBounds(int ix, int iy) const { return ix >= 0 && iy >= 0 && ix < width && iy < height; }
  bool Walkable(int ix, int iy) const {
    return InBounds(ix, iy) && cells[static_cast<size_t>(iy) * width + ix];
  }
  bool Walkable(const Eigen::Vector2d& p) const {
    const auto c = Cell(p);
    return Walkable(c.x(), c.y());
  }
  Eigen::Vector2i Cell(const Eigen::Vector2d& p) const {
    return {static_cast<int>(std::floor((p.x() - x0) / res)),
            static_cast<int>(std::floor((p.y() - y0) / res))};
  }
  Eigen::Vector2d Centre(int ix, int iy) const {
    return {x0 + (ix + 0.5) * res, y0 + (iy + 0.5) * res};
  }
  // Every cell on the straight segment a-b is walkable (sampled at res / 2).
  bool SegmentWalkable(const Eigen::Vector2d& a, const Eigen::Vector2d& b) const;
};

// The walkable grid with the scene's clearance; 'extra_clearance_m' adds to it.
absl::StatusOr<WalkGrid> ComputeWalkGrid(const Scene& scene, double extra_clearance_m = 0.0);

}  // namespace floc::sim

#endif  // FLOC_SIM_SCENE_H_
