#include "core/raymap.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>

#include "core/file_util.h"
#include "core/parallel.h"
#include "core/testing/matchers.h"
#include "core/testing/temp_dir.h"
#include "core/testing/test_maps.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::StatusIs;

// Every code of two tables over the same grid is equal.
bool SameCodes(const RayTable& a, const RayTable& b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int o = 0; o < a.num_headings(); ++o) {
    for (int cy = 0; cy < a.height(); ++cy) {
      for (int cx = 0; cx < a.width(); ++cx) {
        if (a.code(cx, cy, o) != b.code(cx, cy, o)) return false;
      }
    }
  }
  return true;
}

// Independent brute-force reference: march in steps of 1/20 pixel and report
// the first sample inside an occupied pixel. Agrees with exact traversal to
// within the step, so the table must match it to within one map pixel.
double MarchRay(const Floorplan& map, Eigen::Vector2d p, double heading, double max_range) {
  const double step = map.resolution() / 20.0;
  const Eigen::Vector2d d(std::cos(heading), std::sin(heading));
  for (double t = 0; t < max_range; t += step) {
    const Eigen::Vector2d q = p + t * d;
    if (map.IsOccupied(static_cast<int>(std::floor(q.x() / map.resolution())),
                       static_cast<int>(std::floor(q.y() / map.resolution())))) {
      return t;
    }
  }
  return max_range;
}

struct BruteForceCase {
  double res;
  double cell;
  int headings;
};

class RayTableBruteForceTest : public ::testing::TestWithParam<BruteForceCase> {};

TEST_P(RayTableBruteForceTest, MatchesBruteForceWithinOnePixel) {
  const BruteForceCase c = GetParam();
  const Floorplan map = testing::MakeRandomBoxes(6.0, c.res, 12, /*seed=*/42);
  RayTableOptions opt;
  opt.cell_size_m = c.cell;
  opt.num_headings = c.headings;
  opt.max_range_m = 5.0;
  ThreadPool pool(2);
  auto table = RayTable::Build(map, opt, &pool);
  ASSERT_THAT(table, IsOk());
  EXPECT_EQ(table->floorplan_hash(), map.content_hash());
  int checked = 0, exact = 0, far_from_marching = 0;
  for (int cy = 0; cy < table->height(); ++cy) {
    for (int cx = 0; cx < table->width(); ++cx) {
      if (!table->IsFreeCell(cx, cy)) continue;
      for (int o = 0; o < table->num_headings(); ++o) {
        const double yaw = o * table->heading_step();
        const double expected = CastRay(map, table->CellCentre(cx, cy), yaw, opt.max_range_m);
        const double got = table->distance(cx, cy, o);
        // Exact traversal, up to the rounding to the storage quantum.
        const double tol = table->unit_m() / 2 + 1e-9;
        EXPECT_NEAR(got, expected, tol) << "cell " << cx << "," << cy << " o " << o;
        exact += std::abs(got - expected) <= tol;
        const double marched = MarchRay(map, table->CellCentre(cx, cy), yaw, opt.max_range_m);
        far_from_marching += std::abs(got - marched) > c.res + 1e-9;
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 1000);
  EXPECT_EQ(exact, checked);
  // Marching only differs for rays through a pixel corner where two occupied
  // pixels meet diagonally (traversal counts the touch as a hit, marching
  // samples slip past); such grazing rays are rare.
  EXPECT_LE(far_from_marching, checked / 200) << "rays more than a pixel from marching";
}

INSTANTIATE_TEST_SUITE_P(Resolutions, RayTableBruteForceTest,
                         ::testing::Values(BruteForceCase{0.05, 0.1, 36},
                                           BruteForceCase{0.02, 0.1, 36},
                                           BruteForceCase{0.05, 0.2, 7},
                                           BruteForceCase{0.05, 0.1, 72}));

TEST(RayTableTest, CostBoundComesFromTheExtentAtTheCellSize) {
  RayTableOptions o;  // 0.1 m cells, 36 headings
  // 200 m x 200 m at 0.05 m/px: 2000 x 2000 cells x 36.
  EXPECT_EQ(RayTableCostBound(4000, 4000, 0.05, o), int64_t{2000} * 2000 * 36);
  EXPECT_EQ(RayTableCostBound(1001, 10, 0.1, o), int64_t{1001} * 10 * 36);
  EXPECT_EQ(RayTableCostBound(3, 3, 0.05, o), 2 * 2 * 36);  // partial cells count
  EXPECT_TRUE(CheckRayTableCost(4000, 4000, 0.05, o, 200'000'000, "lim").ok());
  const absl::Status s = CheckRayTableCost(10000, 10000, 0.05, o, 200'000'000, "lim");
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(s.message()), ::testing::HasSubstr("lim = 200000000"));
}

TEST(RayTableTest, KnownDistancesInARoom) {
  // 6 x 4 m free inside 0.1 m walls; the cell at (1.05, 2.05) sees the left
  // wall's inner face (x = 0.1) 0.95 m away, the right one (x = 6.1) 5.05 m.
  const Floorplan room = testing::MakeSingleRoom(6.0, 4.0, 0.01);
  RayTableOptions opt;
  auto table = RayTable::Build(room, opt);
  ASSERT_THAT(table, IsOk());
  EXPECT_NEAR(table->distance(10, 20, 18), 0.95, 0.011);  // heading 180 deg
  EXPECT_NEAR(table->distance(10, 20, 0), 5.05, 0.011);   // heading 0 (pillar is elsewhere)
  EXPECT_NEAR(table->distance(10, 20, 9), 2.05, 0.011);   // heading 90 deg: top wall at 4.1
  EXPECT_FALSE(table->IsFreeCell(0, 0));                  // inside the wall
  EXPECT_TRUE(table->IsFreeCell(10, 20));
}

// A 12 x 1 m corridor along x (walls 0.1 m at y < 0.1 and y > 0.9): thin
// cross walls at x in [3, 3.2) and [6, 6.2), a thick one at [8, 8.6), and a
// thin one at [10, 10.2) with unknown space behind it (x >= 10.2).
Floorplan CrossWalledCorridor() {
  const double res = 0.05;
  const int w = static_cast<int>(std::lround(12.0 / res)), h = static_cast<int>(1.0 / res);
  std::vector<Occupancy> cells(static_cast<size_t>(w) * h, Occupancy::kFree);
  for (int iy = 0; iy < h; ++iy) {
    for (int ix = 0; ix < w; ++ix) {
      const double x = (ix + 0.5) * res, y = (iy + 0.5) * res;
      Occupancy& c = cells[static_cast<size_t>(iy) * w + ix];
      if (y < 0.1 || y > 0.9 || x < 0.1 || (x >= 3.0 && x < 3.2) || (x >= 6.0 && x < 6.2) ||
          (x >= 8.0 && x < 8.6) || (x >= 10.0 && x < 10.2)) {
        c = Occupancy::kOccupied;
      } else if (x >= 10.2) {
        c = Occupancy::kUnknown;
      }
    }
  }
  return *Floorplan::FromOccupancy(w, h, res, {}, std::move(cells));
}

TEST(RayTableTest, PassThroughLayerSkipsOneThinWallAndNeverAThickOne) {
  const Floorplan corridor = CrossWalledCorridor();
  RayTableOptions opt;  // 0.1 m cells, 36 headings, 10 m
  auto table = RayTable::Build(corridor, opt);
  ASSERT_THAT(table, IsOk());
  EXPECT_EQ(table->pass_through(), nullptr);
  ASSERT_THAT(table->BuildPassThrough(corridor, 0.3), IsOk());
  const RayTable* pass = table->pass_through();
  ASSERT_NE(pass, nullptr);
  EXPECT_EQ(pass->options().pass_wall_m, 0.3);
  // Cell (20, 5): centre (2.05, 0.55). Heading 0 (+x): the first wall at
  // 3.0, the next behind it at 6.0 (one wall skipped, not two).
  EXPECT_NEAR(table->distance(20, 5, 0), 0.95, 0.011);
  EXPECT_NEAR(pass->distance(20, 5, 0), 3.95, 0.011);
  // Heading 180 (-x): the outer wall at x = 0.1 is followed by the border.
  EXPECT_NEAR(pass->distance(20, 5, 18), table->distance(20, 5, 18), 1e-9);
  // Cell (70, 5) at x = 7.05: the thick wall (0.6 m) is not passed.
  EXPECT_NEAR(pass->distance(70, 5, 0), table->distance(70, 5, 0), 1e-9);
  // Cell (95, 5) at x = 9.55: the thin wall has unknown space behind it.
  EXPECT_NEAR(pass->distance(95, 5, 0), table->distance(95, 5, 0), 1e-9);
  // Along y the corridor's outer walls (0.1 m) end at the map's border.
  EXPECT_NEAR(pass->distance(20, 5, 9), table->distance(20, 5, 9), 1e-9);
  // With a wall limit under the cross walls' 0.2 m nothing is passed.
  auto strict = RayTable::Build(corridor, opt);
  ASSERT_THAT(strict->BuildPassThrough(corridor, 0.15), IsOk());
  EXPECT_NEAR(strict->pass_through()->distance(20, 5, 0), 0.95, 0.011);
}

TEST(RayTableTest, PassThroughLayerMustMatchItsTable) {
  const Floorplan corridor = CrossWalledCorridor();
  const Floorplan room = testing::MakeSingleRoom(4.0, 3.0, 0.05);
  auto table = RayTable::Build(corridor, {});
  ASSERT_THAT(table, IsOk());
  // Another floorplan, a layer without pass-through, bad wall limits.
  EXPECT_THAT(table->BuildPassThrough(room, 0.3), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(table->BuildPassThrough(corridor, 0), StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_THAT(table->BuildPassThrough(corridor, 2.5), StatusIs(absl::StatusCode::kInvalidArgument));
  auto plain = RayTable::Build(corridor, {});
  EXPECT_THAT(table->AttachPassThrough(std::make_shared<const RayTable>(*plain)),
              StatusIs(absl::StatusCode::kInvalidArgument));
  RayTableOptions other;
  other.num_headings = 72;
  other.pass_wall_m = 0.3;
  auto other_grid = RayTable::Build(corridor, other);
  ASSERT_THAT(other_grid, IsOk());
  EXPECT_THAT(table->AttachPassThrough(std::make_shared<const RayTable>(*other_grid)),
              StatusIs(absl::StatusCode::kInvalidArgument));
  EXPECT_EQ(table->pass_through(), nullptr);
}

TEST(RayTableTest, ClipsAtMaxRange) {
  const Floorplan room = testing::MakeSingleRoom(20.0, 3.0, 0.05);
  RayTableOptions opt;
  opt.max_range_m = 4.0;
  auto table = RayTable::Build(room, opt);
  ASSERT_THAT(table, IsOk());
  EXPECT_DOUBLE_EQ(table->distance(5, 15, 0), 4.0);
}

TEST(RayTableTest, RejectsBadOptions) {
  const Floorplan room = testing::MakeSingleRoom(2.0, 2.0, 0.05);
  RayTableOptions opt;
  opt.num_headings = 3;
  EXPECT_THAT(RayTable::Build(room, opt), StatusIs(absl::StatusCode::kInvalidArgument));
  opt = {};
  opt.cell_size_m = 0.0;
  EXPECT_THAT(RayTable::Build(room, opt), StatusIs(absl::StatusCode::kInvalidArgument));
  opt = {};
  opt.cell_size_m = 0.02;  // finer than the map
  EXPECT_THAT(RayTable::Build(room, opt), StatusIs(absl::StatusCode::kInvalidArgument));
  opt = {};
  opt.max_range_m = 100.0;  // beyond uint16 millimetres
  EXPECT_THAT(RayTable::Build(room, opt), StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(RayTableTest, InterpolatesBetweenCellsAndHeadings) {
  const Floorplan room = testing::MakeSingleRoom(6.0, 4.0, 0.01);
  auto table = RayTable::Build(room, {});
  ASSERT_THAT(table, IsOk());
  // Facing the left wall (x = 0.1) from x = 1.0: 0.9 m, linear along x.
  EXPECT_NEAR(table->Interpolate({1.0, 2.0}, kPi), 0.9, 0.012);
  EXPECT_NEAR(table->Interpolate({1.03, 2.0}, kPi), 0.93, 0.012);
  // Halfway between headings 0 and 10 degrees facing the right wall.
  const double expected = 5.1 / std::cos(5.0 * kPi / 180.0);
  EXPECT_NEAR(table->Interpolate({1.0, 2.0}, 5.0 * kPi / 180.0), expected, 0.03);
}

// An L-shaped building in a solid sheet: 20 m x 20 m of which a third is
// floor.
Floorplan MakeLShapedBuilding() {
  return testing::MakeFloorplan(20.0, 20.0, 0.05, [](double x, double y) {
    const bool inside =
        (x > 1.0 && x < 7.0 && y > 1.0 && y < 19.0) || (x > 1.0 && x < 19.0 && y > 1.0 && y < 6.0);
    const bool pillar = x > 3.0 && x < 3.5 && y > 10.0 && y < 12.0;
    return !inside || pillar;
  });
}

// Tiles of walls and of the outside are not stored: the table follows the
// building, not the sheet, and every stored read still matches the cast.
TEST(RayTableTest, StoresOnlyTilesNearFreeCells) {
  const Floorplan map = MakeLShapedBuilding();
  RayTableOptions opt;
  ThreadPool pool(2);
  auto table = RayTable::Build(map, opt, &pool);
  ASSERT_THAT(table, IsOk());
  EXPECT_LT(table->num_stored_tiles(), table->num_tiles() * 3 / 4);
  EXPECT_EQ(RayTable::MemoryBytesFor(map, opt), static_cast<int64_t>(table->memory_bytes()));
  const double bytes_per_free_pose =
      static_cast<double>(table->memory_bytes()) / (table->num_free_cells() * opt.num_headings);
  EXPECT_LE(bytes_per_free_pose, 2.0);
  // Free cells and the cells around them (what bilinear lookups read) are
  // stored and exact.
  int checked = 0;
  for (int cy = 0; cy < table->height(); ++cy) {
    for (int cx = 0; cx < table->width(); ++cx) {
      bool near_free = false;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int x = cx + dx, y = cy + dy;
          near_free |= x >= 0 && y >= 0 && x < table->width() && y < table->height() &&
                       table->IsFreeCell(x, y);
        }
      }
      if (!near_free || map.IsOccupied(static_cast<int>(table->CellCentre(cx, cy).x() / 0.05),
                                       static_cast<int>(table->CellCentre(cx, cy).y() / 0.05))) {
        continue;
      }
      for (int o = 0; o < opt.num_headings; o += 7) {
        const double expected =
            CastRay(map, table->CellCentre(cx, cy), o * table->heading_step(), opt.max_range_m);
        ASSERT_NEAR(table->distance(cx, cy, o), expected, table->unit_m() / 2 + 1e-9);
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 10000);
}

// ReadRun decodes any run of cells, across tile and row boundaries and
// through tiles that are not stored (zeros there), as distance() reads them.
TEST(RayTableTest, ReadRunMatchesDistanceAcrossTilesAndRows) {
  const Floorplan map = MakeLShapedBuilding();
  auto table = RayTable::Build(map, {});
  ASSERT_THAT(table, IsOk());
  std::mt19937 rng(7);
  std::uniform_int_distribution<int64_t> start(0, table->num_cells() - 1);
  std::uniform_int_distribution<int> length(1, 3 * table->width());
  std::vector<float> run;
  for (int trial = 0; trial < 200; ++trial) {
    const int64_t c0 = start(rng);
    const int len = static_cast<int>(std::min<int64_t>(length(rng), table->num_cells() - c0));
    const int o = trial % table->num_headings();
    run.assign(len, -1.0f);
    table->ReadRun(o, c0, len, run.data());
    for (int i = 0; i < len; ++i) {
      const int64_t c = c0 + i;
      const double want = table->distance(static_cast<int>(c % table->width()),
                                          static_cast<int>(c / table->width()), o);
      ASSERT_NEAR(run[i] * RayTable::kMetresPerUnit, want, 1e-6) << "cell " << c;
    }
  }
}

class RayTableCacheTest : public ::testing::Test {
 protected:
  testing::ScopedTempDir tmp_{"floc_raymap_test", /*create=*/false};
  const std::filesystem::path& dir_ = tmp_.path();

  struct Saved {
    RayTable table;
    std::string path;
  };
  // The table of 'room' at default options, saved to dir_/t.bin (nullopt,
  // with the failure recorded, when it cannot be built or saved).
  std::optional<Saved> BuildAndSave(const Floorplan& room) {
    auto table = RayTable::Build(room, {});
    std::filesystem::create_directories(dir_);
    const std::string path = (dir_ / "t.bin").string();
    if (!table.ok() || !table->Save(path).ok()) {
      ADD_FAILURE() << "cannot build and save the table";
      return std::nullopt;
    }
    return Saved{*std::move(table), path};
  }
};

TEST_F(RayTableCacheTest, RoundTripAndRebuildOnCorruption) {
  const Floorplan room = testing::MakeSingleRoom(4.0, 3.0, 0.05);
  RayTableOptions opt;
  bool rebuilt = false;
  auto first = RayTable::LoadOrBuild(room, opt, dir_.string(), nullptr, &rebuilt);
  ASSERT_THAT(first, IsOk());
  EXPECT_TRUE(rebuilt);
  auto second = RayTable::LoadOrBuild(room, opt, dir_.string(), nullptr, &rebuilt);
  ASSERT_THAT(second, IsOk());
  EXPECT_FALSE(rebuilt);
  EXPECT_TRUE(SameCodes(*first, *second));
  EXPECT_EQ(first->free_mask(), second->free_mask());

  // Flip one byte in the payload: checksum mismatch -> DataLoss, then rebuilt.
  const std::string path = (dir_ / RayTable::CacheFileName(room.content_hash(), opt)).string();
  std::string bytes = *ReadFile(path);
  bytes[bytes.size() / 2] ^= 0x5a;
  ASSERT_THAT(WriteFileAtomic(path, bytes), IsOk());
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), opt),
              StatusIs(absl::StatusCode::kDataLoss));
  ASSERT_THAT(RayTable::LoadOrBuild(room, opt, dir_.string(), nullptr, &rebuilt), IsOk());
  EXPECT_TRUE(rebuilt);
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), opt), IsOk());

  // Truncated file.
  ASSERT_THAT(WriteFileAtomic(path, bytes.substr(0, 100)), IsOk());
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), opt),
              StatusIs(absl::StatusCode::kDataLoss));
}

// A loaded table maps its cache file instead of copying it: no private
// memory, copies share the mapping, and the mapping outlives the file being
// replaced (as a rebuild's atomic rename does) or removed.
TEST_F(RayTableCacheTest, LoadedTablesMapTheCacheFileAndShareIt) {
  const Floorplan room = testing::MakeSingleRoom(6.0, 4.0, 0.05);
  RayTableOptions opt;
  auto built = RayTable::Build(room, opt);
  ASSERT_THAT(built, IsOk());
  EXPECT_FALSE(built->is_mapped());
  EXPECT_EQ(built->private_bytes(), built->memory_bytes());
  EXPECT_EQ(RayTable::MemoryBytesFor(room, opt), static_cast<int64_t>(built->memory_bytes()));
  // LoadOrBuild serves what it built from the file it saved.
  bool rebuilt = false;
  auto served = RayTable::LoadOrBuild(room, opt, dir_.string(), nullptr, &rebuilt);
  ASSERT_THAT(served, IsOk());
  EXPECT_TRUE(rebuilt);
  EXPECT_TRUE(served->is_mapped());
  const std::string path = (dir_ / RayTable::CacheFileName(room.content_hash(), opt)).string();
  auto a = RayTable::Load(path, room.content_hash(), opt);
  auto b = RayTable::Load(path, room.content_hash(), opt);
  ASSERT_THAT(a, IsOk());
  ASSERT_THAT(b, IsOk());
  EXPECT_TRUE(a->is_mapped());
  EXPECT_EQ(a->private_bytes(), 0u);
  EXPECT_EQ(a->memory_bytes(), built->memory_bytes());
  const RayTable copy = *a;  // shares the mapping
  EXPECT_TRUE(copy.is_mapped());
  EXPECT_EQ(copy.private_bytes(), 0u);
  std::filesystem::remove(path);
  EXPECT_TRUE(SameCodes(*built, copy));
  EXPECT_TRUE(SameCodes(*built, *b));
  EXPECT_EQ(built->free_mask(), copy.free_mask());
  EXPECT_EQ(built->num_free_cells(), copy.num_free_cells());
  EXPECT_DOUBLE_EQ(copy.Interpolate({1.3, 2.1}, 0.4), built->Interpolate({1.3, 2.1}, 0.4));
}

// A file whose checksum holds but whose tile index is inconsistent (as a
// writer bug or a crafted file would have it) is refused, never read past.
TEST_F(RayTableCacheTest, InconsistentTileIndexIsRejected) {
  const Floorplan room = testing::MakeSingleRoom(4.0, 3.0, 0.05);
  const std::optional<Saved> saved = BuildAndSave(room);
  ASSERT_TRUE(saved.has_value());
  const std::string& path = saved->path;
  const std::string good = *ReadFile(path);
  constexpr size_t kSlots = 128;  // header bytes before the tile index
  auto load_with_slot = [&](int32_t slot) {
    std::string body = good.substr(0, good.size() - 64);
    std::memcpy(body.data() + kSlots, &slot, sizeof(slot));
    EXPECT_THAT(WriteFileAtomic(path, body + Sha256Hex(body)), IsOk());
    return RayTable::Load(path, room.content_hash(), {});
  };
  EXPECT_THAT(load_with_slot(static_cast<int32_t>(saved->table.num_stored_tiles())),
              StatusIs(absl::StatusCode::kDataLoss));
  EXPECT_THAT(load_with_slot(-2), StatusIs(absl::StatusCode::kDataLoss));
  // Tile 0 holds free cells: marking it absent is refused too.
  EXPECT_THAT(load_with_slot(-1), StatusIs(absl::StatusCode::kDataLoss));
  EXPECT_THAT(load_with_slot(0), IsOk());
}

TEST_F(RayTableCacheTest, MismatchedFloorplanOrOptionsAreRejected) {
  const Floorplan room = testing::MakeSingleRoom(4.0, 3.0, 0.05);
  const std::optional<Saved> saved = BuildAndSave(room);
  ASSERT_TRUE(saved.has_value());
  const std::string& path = saved->path;
  RayTableOptions other;
  other.num_headings = 72;
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), other),
              StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(RayTable::Load(path, std::string(64, 'a'), {}),
              StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_THAT(RayTable::Load((dir_ / "none.bin").string(), room.content_hash(), {}),
              StatusIs(absl::StatusCode::kNotFound));
  // Different options give different cache names: both can coexist.
  EXPECT_NE(RayTable::CacheFileName(room.content_hash(), {}),
            RayTable::CacheFileName(room.content_hash(), other));
  // A pass-through table is not a plain one, nor one with another wall limit.
  RayTableOptions pass;
  pass.pass_wall_m = 0.3;
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), pass),
              StatusIs(absl::StatusCode::kFailedPrecondition));
  EXPECT_NE(RayTable::CacheFileName(room.content_hash(), {}),
            RayTable::CacheFileName(room.content_hash(), pass));
}

TEST_F(RayTableCacheTest, PassThroughLayersAreCachedUnderTheirOwnName) {
  const Floorplan room = testing::MakeSingleRoom(4.0, 3.0, 0.05);
  auto table = RayTable::LoadOrBuild(room, {}, dir_.string());
  ASSERT_THAT(table, IsOk());
  ASSERT_THAT(table->BuildPassThrough(room, 0.3, dir_.string()), IsOk());
  RayTableOptions pass;
  pass.pass_wall_m = 0.3;
  const std::string path = (dir_ / RayTable::CacheFileName(room.content_hash(), pass)).string();
  auto loaded = RayTable::Load(path, room.content_hash(), pass);
  ASSERT_THAT(loaded, IsOk());
  EXPECT_EQ(loaded->options().pass_wall_m, 0.3);
  EXPECT_TRUE(SameCodes(*loaded, *table->pass_through()));
  RayTableOptions thinner = pass;
  thinner.pass_wall_m = 0.2;
  EXPECT_THAT(RayTable::Load(path, room.content_hash(), thinner),
              StatusIs(absl::StatusCode::kFailedPrecondition));
}

}  // namespace
}  // namespace floc::core
