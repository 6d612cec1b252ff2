#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "core/raymap.h"
#include "sim/dataset_f3loc.h"
#include "sim/dataset_scannet.h"
#include "sim/renderer.h"
#include "sim/trajectory.h"

namespace floc::sim {
namespace {
namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path p = fs::path(::testing::TempDir()) / ("floc_sim_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

struct Fixture {
  Building building;
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Renderer> renderer;
  std::shared_ptr<const core::Floorplan> map;
  std::vector<TrajectoryFrame> traj;
  core::PinholeIntrinsics k = core::PinholeIntrinsics::FromHorizontalFov(64, 48, 1.8);
};

Fixture Make(TrajectoryKind kind, int frames) {
  Fixture f;
  f.building = *GenerateBuilding(12, BuildingStyle::kApartment);
  f.scene = std::make_unique<Scene>(*BuildScene(f.building, 12));
  f.renderer = std::make_unique<Renderer>(*f.scene);
  f.map = std::make_shared<const core::Floorplan>(*RasterizeBuilding(f.building, 0.01, 0.3, false));
  TrajectoryOptions o;
  o.kind = kind;
  o.frames = frames;
  f.traj = *GenerateTrajectory(*f.scene, *ComputeWalkGrid(*f.scene), 4, o);
  return f;
}

FrameRecord Record(const Fixture& f, size_t i) {
  auto r = f.renderer->Render(f.k, f.traj[i].camera);
  FrameRecord rec;
  rec.name = f.traj[i].name;
  rec.camera = f.traj[i].camera;
  rec.odometry = f.traj[i].odometry;
  rec.rgb = r->rgb;
  rec.depth_mm = r->depth_mm;
  return rec;
}

TEST(SimF3LocDatasetTest, WriteReadRoundTripInCoreFrames) {
  Fixture f = Make(TrajectoryKind::kGeneral, 8);
  const std::string root = TempDir("f3loc");
  auto w = F3LocSceneWriter::Create(root + "/s0", f.map, f.k, f.traj.size(), {});
  ASSERT_TRUE(w.ok()) << w.status();
  for (size_t i = f.traj.size(); i-- > 0;)
    ASSERT_TRUE((*w)->WriteFrame(i, Record(f, i)).ok());  // any order
  ASSERT_TRUE((*w)->Finish().ok());
  ASSERT_TRUE(WriteF3LocSplit(root, {}, {}, {"s0"}).ok());

  auto reader = F3LocDatasetReader::Open(root);
  ASSERT_TRUE(reader.ok()) << reader.status();
  ASSERT_EQ(reader->scenes(), std::vector<std::string>{"s0"});
  EXPECT_EQ(reader->split("test").size(), 1u);
  auto scene = reader->LoadScene("s0");
  ASSERT_TRUE(scene.ok()) << scene.status();
  ASSERT_EQ(scene->frames.size(), 8u);
  EXPECT_TRUE(scene->intrinsics_from_file);
  EXPECT_NEAR(scene->intrinsics.fx, f.k.fx, 1e-5);
  // The map comes back identical in the world frame (the F3Loc mirror undone).
  EXPECT_EQ(scene->map->width(), f.map->width());
  EXPECT_EQ(scene->map->cells(), f.map->cells());
  EXPECT_NEAR(scene->map->world_from_map().y, f.map->world_from_map().y, 1e-9);
  for (size_t i = 0; i < 8; ++i) {
    const F3LocFrame& fr = scene->frames[i];
    EXPECT_EQ(fr.name, f.traj[i].name);
    EXPECT_EQ(fr.chunk, static_cast<int>(i / 4));
    EXPECT_EQ(fr.view, static_cast<int>(i % 4));
    EXPECT_NEAR(fr.pose.x, f.traj[i].camera.pose.x, 1e-5);
    EXPECT_NEAR(fr.pose.y, f.traj[i].camera.pose.y, 1e-5);
    EXPECT_NEAR(core::WrapAngle(fr.pose.yaw - f.traj[i].camera.pose.yaw), 0, 1e-5);
    ASSERT_EQ(fr.depth40.size(), 40u);
    ASSERT_EQ(fr.depth160.size(), 160u);
    // depth40 agrees with core's ray caster in the reader's frames, using
    // floc's left-positive bearings on the image columns as they are.
    const std::vector<double> bearings = core::ColumnBearings(scene->intrinsics, 40);
    const core::Pose2 m = scene->map->WorldToMap(fr.pose);
    for (int c = 0; c < 40; c += 7) {
      const double r = core::CastRay(*scene->map, m.translation(), m.yaw + bearings[c], 100.0);
      EXPECT_NEAR(fr.depth40[c], r * std::cos(bearings[c]), 1e-3);
    }
    // ... and with F3Loc's own formula in the F3Loc frame: depth_i =
    // cast(yaw_f + a_i) cos(a_i), a_i = atan((i - 19.5) / (40 F_W)), on map.png
    // read with row = y_f3loc.
    const core::Pose2 pf = F3LocFromWorldPose(fr.pose);
    const double fw = scene->intrinsics.fx / scene->intrinsics.width;
    for (int c = 0; c < 40; c += 13) {
      const double a = std::atan((c - 19.5) / (40 * fw));
      // map.png read as F3Loc reads it: row = y_f3loc (no flip).
      const cv::Mat png = cv::imread(scene->path + "/map.png", cv::IMREAD_GRAYSCALE);
      auto f3map = core::Floorplan::FromImage(png, core::kF3LocMapResolution,
                                              {-0.005 * png.cols, -0.005 * png.rows, 0.0},
                                              /*row0_is_top=*/false);
      ASSERT_TRUE(f3map.ok());
      const core::Pose2 mf = f3map->WorldToMap(pf);
      const double r = core::CastRay(*f3map, mf.translation(), mf.yaw + a, 100.0);
      EXPECT_NEAR(fr.depth40[c], r * std::cos(a), 1e-3) << "F3Loc convention, column " << c;
    }
    ASSERT_TRUE(fr.gravity.has_value());
    EXPECT_NEAR((*fr.gravity - GravityInCamera(f.traj[i].camera)).norm(), 0, 1e-6);
    ASSERT_TRUE(fr.odometry.has_value());
    EXPECT_NEAR(fr.odometry->x, f.traj[i].odometry.x, 1e-5);
    auto rgb = scene->ReadRgb(i);
    ASSERT_TRUE(rgb.ok());
    EXPECT_EQ(rgb->cols, f.k.width);
    auto depth = scene->ReadDepth(i);
    ASSERT_TRUE(depth.ok());
    EXPECT_EQ(depth->type(), CV_16UC1);
  }
  EXPECT_FALSE(reader->LoadScene("../etc").ok());
  EXPECT_FALSE(reader->LoadScene("missing").ok());
}

TEST(SimF3LocDatasetTest, RejectsInconsistentFiles) {
  Fixture f = Make(TrajectoryKind::kTour, 4);
  const std::string root = TempDir("f3loc_bad");
  auto w = F3LocSceneWriter::Create(root + "/s0", f.map, f.k, 4, {});
  ASSERT_TRUE(w.ok());
  EXPECT_FALSE((*w)->Finish().ok());  // frames missing
  for (size_t i = 0; i < 4; ++i) ASSERT_TRUE((*w)->WriteFrame(i, Record(f, i)).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  // Drop a pose line: the reader must refuse.
  std::ofstream(root + "/s0/poses.txt") << "1 2 3\n";
  auto reader = F3LocDatasetReader::Open(root);  // no split.yaml: folders with poses.txt
  ASSERT_TRUE(reader.ok());
  EXPECT_EQ(reader->scenes().size(), 1u);
  EXPECT_EQ(reader->LoadScene("s0").status().code(), absl::StatusCode::kDataLoss);
}

TEST(SimScanNetDatasetTest, PosesRoundTripAsCameraToWorld) {
  Fixture f = Make(TrajectoryKind::kTour, 5);
  const std::string root = TempDir("scannet");
  auto w = ScanNetScanWriter::Create(root + "/scene0000_00", f.k, 5, {});
  ASSERT_TRUE(w.ok());
  for (size_t i = 0; i < 5; ++i) ASSERT_TRUE((*w)->WriteFrame(i, Record(f, i)).ok());
  ASSERT_TRUE((*w)->Finish().ok());
  auto scans = ListScanNetScans(root);
  ASSERT_TRUE(scans.ok());
  ASSERT_EQ(scans->size(), 1u);
  auto r = ScanNetScanReader::Open(root + "/scene0000_00");
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->num_frames(), 5u);
  EXPECT_NEAR(r->intrinsics().cx, f.k.cx, 1e-6);
  for (size_t i = 0; i < 5; ++i) {
    auto fr = r->ReadFrame(i);
    ASSERT_TRUE(fr.ok()) << fr.status();
    const CameraPose back = CameraPoseFromMatrix(fr->camera_to_world);
    const CameraPose& gt = f.traj[i].camera;
    EXPECT_NEAR(back.pose.x, gt.pose.x, 1e-6);
    EXPECT_NEAR(back.pose.y, gt.pose.y, 1e-6);
    EXPECT_NEAR(core::WrapAngle(back.pose.yaw - gt.pose.yaw), 0, 1e-6);
    EXPECT_NEAR(back.height, gt.height, 1e-6);
    EXPECT_NEAR(back.roll, gt.roll, 1e-6);
    EXPECT_NEAR(back.pitch, gt.pitch, 1e-6);
    // The optical axis of the 4x4 points along the Pose2 heading (core's frames).
    const Eigen::Vector3d z = fr->camera_to_world.block<3, 1>(0, 2);
    EXPECT_NEAR(std::atan2(z.y(), z.x()), gt.pose.yaw, 1e-6);
    EXPECT_NEAR((fr->gravity - GravityInCamera(gt)).norm(), 0, 1e-6);
    // Depth PNG is lossless.
    const auto rec = Record(f, i);
    EXPECT_EQ(cv::norm(fr->depth_mm, rec.depth_mm, cv::NORM_INF), 0);
  }
  EXPECT_FALSE(r->ReadFrame(5).ok());
}

TEST(SimScanNetDatasetTest, PointCloudCoversSurfacesAndRoundTrips) {
  Fixture f = Make(TrajectoryKind::kTour, 4);
  PointCloudOptions o;
  o.spacing_m = 0.1;
  auto pts = SampleSurfacePoints(*f.scene, *f.map, o);
  ASSERT_TRUE(pts.ok());
  ASSERT_GT(pts->size(), 1000u);
  int floor = 0, wall = 0;
  for (const SurfacePoint& p : *pts) {
    floor += p.surface_id == 1;
    if (f.scene->KindOfSurface(p.surface_id) == SurfaceKind::kWall) {
      ++wall;
      // Wall samples face free space.
      const Eigen::Vector3f q = p.position + 0.012f * p.normal;
      bool inside = false;  // strictly inside a wall (samples may lie on another wall's edge line)
      for (const WallBox& wb : f.building.walls)
        inside |= wb.rect.Expanded(-1e-4).Contains({q.x(), q.y()});
      EXPECT_FALSE(inside) << p.position.transpose() << " n " << p.normal.transpose() << " id "
                           << p.surface_id;
    }
  }
  EXPECT_GT(floor, 100);
  EXPECT_GT(wall, 100);
  const std::string path = TempDir("ply") + "/p.ply";
  ASSERT_TRUE(WritePly(path, *pts).ok());
  auto back = ReadPly(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->size(), pts->size());
  EXPECT_EQ((*back)[17].position, (*pts)[17].position);
  EXPECT_EQ((*back)[17].surface_id, (*pts)[17].surface_id);
}

}  // namespace
}  // namespace floc::sim
