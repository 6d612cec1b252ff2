#include "sim/renderer.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "core/gravity.h"
#include "sim/dataset_f3loc.h"
#include "sim/trajectory.h"

namespace floc::sim {
namespace {

struct World {
  Building building;
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Renderer> renderer;
  WalkGrid grid;
  std::shared_ptr<const core::Floorplan> map;
};

World MakeWorld(uint64_t seed, BuildingStyle style, double clutter) {
  World w;
  w.building = *GenerateBuilding(seed, style);
  SceneOptions so;
  so.clutter_density = clutter;
  w.scene = std::make_unique<Scene>(*BuildScene(w.building, seed, so));
  w.renderer = std::make_unique<Renderer>(*w.scene);
  w.grid = *ComputeWalkGrid(*w.scene, 0.2);
  w.map = std::make_shared<const core::Floorplan>(*RasterizeBuilding(w.building, 0.01, 0.3, false));
  return w;
}

// Some walkable camera positions (fixed seed).
std::vector<CameraPose> Cameras(const World& w, int n, uint64_t seed) {
  TrajectoryOptions o;
  o.kind = TrajectoryKind::kForward;
  o.frames = 4 * n;
  o.jitter.tilt_sigma_rad = o.jitter.tilt_bias_sigma_rad = 0;
  auto t = GenerateTrajectory(*w.scene, w.grid, seed, o);
  std::vector<CameraPose> out;
  for (int i = 0; i < n; ++i) out.push_back((*t)[4 * i].camera);
  return out;
}

TEST(SimRendererTest, WallPixelDepthMatchesAnalyticValue) {
  World w = MakeWorld(4, BuildingStyle::kApartment, 0.0);
  const core::PinholeIntrinsics k = core::PinholeIntrinsics::FromHorizontalFov(64, 48, 1.2);
  int checked = 0;
  for (const Room& room : w.building.rooms) {
    CameraPose cam;
    const Eigen::Vector2d c = room.interior.centre();
    cam.pose = {c.x(), c.y(), 0.0};  // looking along +x
    cam.height = 1.3;
    auto f = w.renderer->Render(k, cam, {true, true, true});
    ASSERT_TRUE(f.ok());
    // Nearest wall face crossed by the line y = c.y beyond the camera.
    double face = 1e9;
    for (const WallBox& wb : w.building.walls)
      if (wb.rect.y0 < c.y() && wb.rect.y1 > c.y() && wb.rect.x0 > c.x())
        face = std::min(face, wb.rect.x0);
    const int u = k.width / 2, v = k.height / 2;  // a pixel close to the optical axis
    const int32_t id = f->surface_ids.at<int32_t>(v, u);
    if (w.scene->KindOfSurface(id) != SurfaceKind::kWall) continue;
    // For yaw 0 every ray has unit x component per unit z-depth: depth = face - x.
    const auto hit = w.renderer->CastPixel(k, cam, u + 0.5, v + 0.5);
    ASSERT_TRUE(hit.has_value());
    if (std::abs(hit->point.y() - c.y()) > 0.2) continue;
    EXPECT_NEAR(hit->depth, face - c.x(), 1e-4);
    EXPECT_NEAR(f->depth_mm.at<uint16_t>(v, u) * 1e-3, face - c.x(), 1e-3);
    ++checked;
  }
  EXPECT_GT(checked, 2);
}

TEST(SimRendererTest, Depth40FromRenderedDepthEqualsFloorplanRays) {
  World w = MakeWorld(6, BuildingStyle::kOffice, 1.0);
  const core::PinholeIntrinsics k =
      core::PinholeIntrinsics::FromHorizontalFov(160, 120, 2 * std::atan(4.0 / 3.0));
  int compared = 0, skipped_furniture = 0;
  for (const CameraPose& cam : Cameras(w, 12, 5)) {
    auto f = w.renderer->Render(k, cam, {false, true, true});
    ASSERT_TRUE(f.ok());
    const std::vector<double> truth = FloorplanColumnDepths(*w.map, cam.pose, k, 40, 100.0);
    const int row = k.height / 2;  // upright camera: this row is (half a pixel from) the horizon
    for (int c = 0; c < 40; ++c) {
      const double uc = (c + 0.5) * k.width / 40.0;  // column centre, continuous pixels
      const int j = static_cast<int>(std::floor(uc - 0.5));
      const double t = uc - 0.5 - j;
      // Pixels j-1..j+2 must see one wall plane (not an edge or a jamb):
      // inverse depth is affine across a plane.
      if (j < 1 || j + 2 >= k.width) continue;
      bool one_plane = true;
      double inv[4];
      for (int q = 0; q < 4; ++q) {
        const int32_t id = f->surface_ids.at<int32_t>(row, j - 1 + q);
        const SurfaceKind kind = w.scene->KindOfSurface(id);
        if (kind == SurfaceKind::kFurniture) ++skipped_furniture;
        one_plane &= kind == SurfaceKind::kWall && id == f->surface_ids.at<int32_t>(row, j);
        inv[q] = 1.0 / (f->depth_mm.at<uint16_t>(row, j - 1 + q) * 1e-3);
      }
      if (!one_plane) continue;
      if (std::abs(inv[0] - 2 * inv[1] + inv[2]) > 2e-3 ||
          std::abs(inv[1] - 2 * inv[2] + inv[3]) > 2e-3)
        continue;
      const double z = 1.0 / ((1 - t) * inv[1] + t * inv[2]);
      EXPECT_NEAR(z, truth[c], 0.012 + 0.002 * truth[c]) << "column " << c;
      ++compared;
    }
  }
  EXPECT_GT(compared, 300);
  EXPECT_GT(skipped_furniture, 0);  // the scene does occlude walls somewhere
}

TEST(SimRendererTest, GravityAlignedTiltedRenderMatchesUprightRender) {
  World w = MakeWorld(8, BuildingStyle::kApartment, 1.0);
  const core::PinholeIntrinsics k = core::PinholeIntrinsics::FromHorizontalFov(120, 90, 1.6);
  for (const CameraPose& upright : Cameras(w, 3, 2)) {
    CameraPose tilted = upright;
    tilted.roll = 0.12;
    tilted.pitch = -0.09;
    const Eigen::Vector3d g = GravityInCamera(tilted);
    EXPECT_LT((g - core::GravityFromRollPitch(tilted.roll, tilted.pitch)).norm(), 1e-9);
    auto a = w.renderer->Render(k, upright, {false, true, false});
    auto b = w.renderer->Render(k, tilted, {false, true, false});
    ASSERT_TRUE(a.ok() && b.ok());
    // Ranges (distance from the camera centre) do not change under rotation,
    // so warp the tilted range image and compare it with the upright one.
    auto range = [&](const cv::Mat& depth) {
      cv::Mat r(depth.size(), CV_32F);
      for (int v = 0; v < k.height; ++v)
        for (int u = 0; u < k.width; ++u) {
          const double x = (u + 0.5 - k.cx) / k.fx, y = (v + 0.5 - k.cy) / k.fy;
          r.at<float>(v, u) =
              static_cast<float>(depth.at<uint16_t>(v, u) * 1e-3 * std::sqrt(1 + x * x + y * y));
        }
      return r;
    };
    cv::Mat mask;
    const cv::Mat ra = range(a->depth_mm);
    auto aligned = core::GravityAlignImage(range(b->depth_mm), k, g, false, &mask);
    ASSERT_TRUE(aligned.ok()) << aligned.status();
    int valid = 0, close = 0;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        if (!mask.at<uint8_t>(v, u)) continue;
        const double za = ra.at<float>(v, u), zb = aligned->at<float>(v, u);
        if (za <= 0 || zb <= 0) continue;
        ++valid;
        close += std::abs(za - zb) < 0.02 * za;  // nearest-neighbour warping moves edges by < 1 px
      }
    ASSERT_GT(valid, k.width * k.height / 2);
    EXPECT_GT(close, 0.9 * valid) << close << " / " << valid;
  }
}

TEST(SimRendererTest, DeterministicAndValidatesInput) {
  World w = MakeWorld(3, BuildingStyle::kHall, 1.0);
  const core::PinholeIntrinsics k = core::PinholeIntrinsics::FromHorizontalFov(80, 60, 1.5);
  const CameraPose cam = Cameras(w, 1, 1)[0];
  core::ThreadPool pool(1);
  auto a = w.renderer->Render(k, cam, {true, true, true}, &pool);
  auto b = w.renderer->Render(k, cam, {true, true, true}, nullptr);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(cv::norm(a->rgb, b->rgb, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a->depth_mm, b->depth_mm, cv::NORM_INF), 0);
  EXPECT_GT(cv::norm(a->rgb, cv::NORM_L1), 0);
  core::PinholeIntrinsics bad = k;
  bad.fx = -1;
  EXPECT_FALSE(w.renderer->Render(bad, cam).ok());
  CameraPose nan = cam;
  nan.height = std::nan("");
  EXPECT_FALSE(w.renderer->Render(k, nan).ok());
}

}  // namespace
}  // namespace floc::sim
