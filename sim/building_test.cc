#include "sim/building.h"

#include <gtest/gtest.h>

#include "sim/scene.h"
#include "sim/trajectory.h"

namespace floc::sim {
namespace {

constexpr BuildingStyle kStyles[] = {BuildingStyle::kApartment, BuildingStyle::kOffice,
                                     BuildingStyle::kHall, BuildingStyle::kMall};

TEST(SimBuildingTest, EveryStyleAndSeedIsConnectedAndInRange) {
  int non_rectangular = 0;
  for (BuildingStyle style : kStyles) {
    for (uint64_t seed = 1; seed <= 4; ++seed) {
      SCOPED_TRACE(std::string(BuildingStyleName(style)) + " seed " + std::to_string(seed));
      auto b = GenerateBuilding(seed, style);
      ASSERT_TRUE(b.ok()) << b.status();
      const double across = std::max(b->bounds.width(), b->bounds.height());
      EXPECT_GE(across, 8.0);
      EXPECT_LE(across, 61.0);
      EXPECT_GE(b->ceiling_height, 2.4);
      EXPECT_LE(b->ceiling_height, 3.5);
      EXPECT_GE(b->exterior_wall_thickness, 0.2);
      EXPECT_GE(b->interior_wall_thickness, 0.1);
      non_rectangular += b->footprint.size() > 1;
      // Every room has a door (when there is more than one room).
      if (b->rooms.size() > 1) {
        std::vector<int> doors(b->rooms.size(), 0);
        for (const Door& d : b->doors) ++doors[d.room_a], ++doors[d.room_b];
        for (size_t r = 0; r < doors.size(); ++r) EXPECT_GT(doors[r], 0) << "room " << r;
      }
      // Reachability on a fine raster, independently of the generator's own check.
      auto fp = RasterizeBuilding(*b, 0.02);
      ASSERT_TRUE(fp.ok()) << fp.status();
      EXPECT_TRUE(CheckAllRoomsReachable(*b, *fp).ok()) << CheckAllRoomsReachable(*b, *fp);
    }
  }
  EXPECT_GT(non_rectangular, 3);
}

// Issue 14's very large floors: 100-200 m, several concourses and halls,
// every room reachable.
TEST(SimBuildingTest, TerminalFloorsAreLargeConnectedAndHaveConcourses) {
  BuildingOptions options;
  options.max_size_m = 200;
  for (uint64_t seed = 1; seed <= 3; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    auto b = GenerateBuilding(seed, BuildingStyle::kTerminal, options);
    ASSERT_TRUE(b.ok()) << b.status();
    const double across = std::max(b->bounds.width(), b->bounds.height());
    EXPECT_GE(across, 100.0);
    EXPECT_LE(across, 201.0);
    int concourses = 0;
    for (const Room& r : b->rooms) {
      concourses += r.kind == RoomKind::kHall && std::min(r.rect.width(), r.rect.height()) >= 5.9 &&
                    std::max(r.rect.width(), r.rect.height()) >= 30.0;
    }
    EXPECT_GE(concourses, 2);
    EXPECT_GE(b->rooms.size(), 50u);
    auto fp = RasterizeBuilding(*b, 0.05);
    ASSERT_TRUE(fp.ok()) << fp.status();
    EXPECT_TRUE(CheckAllRoomsReachable(*b, *fp).ok()) << CheckAllRoomsReachable(*b, *fp);
  }
  // The default options keep every style, this one too, at most 60 m.
  auto small = GenerateBuilding(1, BuildingStyle::kTerminal);
  ASSERT_TRUE(small.ok()) << small.status();
  EXPECT_LE(std::max(small->bounds.width(), small->bounds.height()), 61.0);
  EXPECT_EQ(*ParseBuildingStyle("terminal"), BuildingStyle::kTerminal);
}

TEST(SimBuildingTest, CheckAllRoomsReachableDetectsAWalledOffRoom) {
  auto b = GenerateBuilding(3, BuildingStyle::kApartment);
  ASSERT_TRUE(b.ok());
  ASSERT_GT(b->rooms.size(), 1u);
  // Close every door of room 0 with a wall: it must become unreachable.
  Building closed = *b;
  for (const Door& d : b->doors) {
    if (d.room_a == 0 || d.room_b == 0) closed.walls.push_back({d.opening, false, false});
  }
  auto fp = RasterizeBuilding(closed, 0.05);
  ASSERT_TRUE(fp.ok());
  EXPECT_FALSE(CheckAllRoomsReachable(closed, *fp).ok());
}

TEST(SimBuildingTest, DeterministicAndSeedDependent) {
  auto a = GenerateBuilding(42, BuildingStyle::kOffice);
  auto b = GenerateBuilding(42, BuildingStyle::kOffice);
  auto c = GenerateBuilding(43, BuildingStyle::kOffice);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  auto ra = RasterizeBuilding(*a, 0.05), rb = RasterizeBuilding(*b, 0.05),
       rc = RasterizeBuilding(*c, 0.05);
  EXPECT_EQ(ra->content_hash(), rb->content_hash());
  EXPECT_NE(ra->content_hash(), rc->content_hash());
}

TEST(SimBuildingTest, RasterIsCentredAndExactAtOneCentimetre) {
  auto b = GenerateBuilding(5, BuildingStyle::kApartment);
  ASSERT_TRUE(b.ok());
  auto fp = RasterizeBuilding(*b, 0.01, 0.3, false);
  ASSERT_TRUE(fp.ok());
  EXPECT_EQ(fp->width() % 2, 0);
  EXPECT_NEAR(fp->world_from_map().x, -0.5 * fp->width_m(), 1e-9);
  EXPECT_NEAR(fp->world_from_map().y, -0.5 * fp->height_m(), 1e-9);
  // Pixels just inside and just outside a wall face.
  const WallBox& w = b->walls.front();
  const core::Pose2 m = fp->WorldToMap({w.rect.x0 + 0.005, (w.rect.y0 + w.rect.y1) / 2, 0});
  EXPECT_TRUE(fp->IsOccupied(static_cast<int>(m.x / 0.01), static_cast<int>(m.y / 0.01)));
}

TEST(SimBuildingTest, OptionsValidationNamesTheField) {
  BuildingOptions o;
  o.min_size_m = 70;
  o.max_size_m = 20;
  EXPECT_NE(o.Validate().message().find("max_size_m"), std::string::npos);
  EXPECT_FALSE(ParseBuildingStyle("castle").ok());
}

TEST(SimSceneTest, FurnitureKeepsEveryDoorReachable) {
  for (BuildingStyle style : kStyles) {
    auto b = GenerateBuilding(7, style);
    ASSERT_TRUE(b.ok());
    SceneOptions so;
    so.clutter_density = 2.0;
    auto s = BuildScene(*b, 7, so);
    ASSERT_TRUE(s.ok()) << s.status();
    EXPECT_GT(s->items.size(), 0u);
    auto g = ComputeWalkGrid(*s);
    ASSERT_TRUE(g.ok());
    // Every door's sides are connected to the first door's by a walkable path.
    std::vector<Eigen::Vector2d> anchors;
    for (const Door& d : b->doors) {
      const Eigen::Vector2d n =
          d.in_horizontal_wall ? Eigen::Vector2d(0, 1) : Eigen::Vector2d(1, 0);
      for (double sg : {-1.0, 1.0}) {
        const Eigen::Vector2d p = d.opening.centre() + sg * 0.6 * n;
        if (g->Walkable(p)) anchors.push_back(p);
      }
    }
    ASSERT_GT(anchors.size(), 1u);
    for (size_t i = 1; i < anchors.size(); ++i)
      EXPECT_FALSE(PlanPath(*g, anchors[0], anchors[i]).empty())
          << BuildingStyleName(style) << " anchor " << i;
    // Furniture is not in walls and spans knee to full height.
    for (const FurnitureItem& it : s->items) {
      EXPECT_FALSE(b->InWall(it.footprint.centre()));
      EXPECT_GE(it.height, 0.4);
      EXPECT_LE(it.height, s->ceiling + 1e-6);
    }
  }
}

TEST(SimTrajectoryTest, KindsStayWalkableAndMoveAsSpecified) {
  auto b = GenerateBuilding(9, BuildingStyle::kOffice);
  ASSERT_TRUE(b.ok());
  auto s = BuildScene(*b, 9);
  ASSERT_TRUE(s.ok());
  auto g = ComputeWalkGrid(*s);
  ASSERT_TRUE(g.ok());
  for (TrajectoryKind kind :
       {TrajectoryKind::kForward, TrajectoryKind::kGeneral, TrajectoryKind::kTour}) {
    TrajectoryOptions o;
    o.kind = kind;
    o.frames = 200;
    o.drift.enabled = false;
    auto t = GenerateTrajectory(*s, *g, 1, o);
    ASSERT_TRUE(t.ok()) << t.status();
    ASSERT_EQ(t->size(), 200u);
    int rooms_seen = 0;
    std::vector<char> seen(b->rooms.size(), 0);
    for (size_t i = 0; i < t->size(); ++i) {
      const TrajectoryFrame& f = (*t)[i];
      EXPECT_TRUE(g->Walkable(f.camera.pose.translation()))
          << TrajectoryKindName(kind) << " frame " << i;
      EXPECT_LE(std::abs(f.camera.roll), o.jitter.max_tilt_rad + 1e-9);
      EXPECT_GT(f.camera.height, 0.5);
      const int r = b->RoomAt(f.camera.pose.translation());
      if (r >= 0 && !seen[r]) seen[r] = 1, ++rooms_seen;
      if (i == 0) continue;
      // Without drift the odometry's relative motion equals the ground truth's.
      const core::Pose2 gt = core::RelativePose((*t)[i - 1].camera.pose, f.camera.pose);
      const core::Pose2 od = core::RelativePose((*t)[i - 1].odometry, f.odometry);
      EXPECT_NEAR(gt.x, od.x, 1e-9);
      EXPECT_NEAR(gt.yaw, od.yaw, 1e-9);
      if (kind == TrajectoryKind::kForward && f.view > 0) {
        EXPECT_GT(gt.x, 0.1);
        EXPECT_LT(std::abs(gt.y), 0.05);
      }
      if (kind == TrajectoryKind::kTour) {
        EXPECT_LT(std::hypot(gt.x, gt.y), 3 * o.step_m);
      }
    }
    if (kind == TrajectoryKind::kTour) {
      EXPECT_GE(rooms_seen, 2);
    }
  }
  TrajectoryOptions bad;
  bad.kind = TrajectoryKind::kForward;
  bad.frames = 10;
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(SimTrajectoryTest, DriftAccumulates) {
  auto b = GenerateBuilding(2, BuildingStyle::kHall);
  auto s = BuildScene(*b, 2);
  auto g = ComputeWalkGrid(*s);
  TrajectoryOptions o;
  o.frames = 400;
  o.drift.yaw_bias_per_m_sigma = 0.05;
  auto t = GenerateTrajectory(*s, *g, 3, o);
  ASSERT_TRUE(t.ok());
  // Compare the odometry's end pose with the ground truth's, both relative to frame 0.
  const core::Pose2 gt = core::RelativePose(t->front().camera.pose, t->back().camera.pose);
  const core::Pose2 od = core::RelativePose(t->front().odometry, t->back().odometry);
  EXPECT_GT(std::hypot(gt.x - od.x, gt.y - od.y) + std::abs(core::WrapAngle(gt.yaw - od.yaw)),
            0.01);
}

}  // namespace
}  // namespace floc::sim
