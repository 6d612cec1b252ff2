// Renderer throughput: frames per second at 160x120, 320x240 and 640x480
// (90 degree HFoV, RGB + depth, hand-held tour poses), with 1 and 2 threads,
// over one building per style. Usage: floc_sim_bench [frames_per_size]
#include <chrono>
#include <cstdio>
#include <string>

#include "core/parallel.h"
#include "sim/renderer.h"
#include "sim/trajectory.h"

using namespace floc;  // NOLINT: a small benchmark main

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::stoi(argv[1]) : 200;
  const int sizes[3][2] = {{160, 120}, {320, 240}, {640, 480}};
  std::printf("%-10s %-9s %8s %8s\n", "style", "size", "1 thread", "2 threads");
  for (sim::BuildingStyle style : {sim::BuildingStyle::kApartment, sim::BuildingStyle::kOffice,
                                   sim::BuildingStyle::kHall, sim::BuildingStyle::kMall}) {
    auto b = sim::GenerateBuilding(1, style);
    auto s = sim::BuildScene(*b, 1);
    auto g = sim::ComputeWalkGrid(*s);
    sim::TrajectoryOptions o;
    o.frames = frames;
    auto t = sim::GenerateTrajectory(*s, *g, 1, o);
    if (!t.ok()) return 1;
    const sim::Renderer r(*s);
    for (const auto& wh : sizes) {
      const auto k = core::PinholeIntrinsics::FromHorizontalFov(wh[0], wh[1], 3.14159265358979 / 2);
      double fps[2];
      for (int threads = 1; threads <= 2; ++threads) {
        core::ThreadPool pool(threads - 1);
        const auto t0 = std::chrono::steady_clock::now();
        for (const auto& f : *t) {
          auto img = r.Render(k, f.camera, {}, threads > 1 ? &pool : nullptr);
          if (!img.ok()) return 1;
        }
        fps[threads - 1] =
            frames / std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      std::printf("%-10s %4dx%-4d %8.1f %8.1f\n", sim::BuildingStyleName(style), wh[0], wh[1],
                  fps[0], fps[1]);
    }
  }
  return 0;
}
