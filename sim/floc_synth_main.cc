// floc-synth: generates synthetic buildings, renders camera trajectories
// through them and writes datasets in F3Loc's Gibson layout and/or a
// ScanNet-style RGB-D layout (see docs/sim.md). The same arguments give
// byte-identical output.
//
// Example:
//   floc-synth --out data/synth --buildings 2 --sequences 3 --style mix --seed 7
//     --trajectory t --frames 300 --width 320 --height 240 --hfov 90 --format f3loc,scannet
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "core/file_util.h"
#include "core/image_io.h"
#include "core/parallel.h"
#include "sim/building.h"
#include "sim/camera.h"
#include "sim/dataset_f3loc.h"
#include "sim/dataset_scannet.h"
#include "sim/io_util.h"
#include "sim/plan_variants.h"
#include "sim/random.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/trajectory.h"

namespace fs = std::filesystem;
using namespace floc;  // NOLINT: a small main

namespace {

// drawing.png (the raw sheet) and drawing.txt (how to import it) in 'dir'.
absl::Status WriteDrawing(const sim::Building& building, uint64_t seed, const std::string& dir) {
  sim::DrawingOptions options;
  options.seed = seed;
  absl::StatusOr<sim::Drawing> drawing = sim::RenderDrawing(building, options);
  if (!drawing.ok()) return drawing.status();
  absl::StatusOr<std::string> png = core::EncodePng(drawing->sheet);
  if (!png.ok()) return png.status();
  if (auto st = core::WriteFileAtomic((fs::path(dir) / "drawing.png").string(), *png); !st.ok())
    return st;
  const core::Pose2& o = drawing->world_from_sheet;
  return core::WriteFileAtomic(
      (fs::path(dir) / "drawing.txt").string(),
      absl::StrCat("# floc floorplan import --image drawing.png --resolution ",
                   drawing->resolution_m, " --origin ", o.x, ",", o.y, ",", o.yaw, "\n",
                   "resolution_m ", drawing->resolution_m, "\norigin ", o.x, " ", o.y, " ", o.yaw,
                   "\n"));
}

struct Args {
  std::string out;
  int buildings = 1, sequences = 1, frames = 300;
  std::string style = "mix", trajectory = "t", format = "f3loc";
  uint64_t seed = 0;
  int width = 320, height = 240;
  double hfov_deg = 0, fx = 0, fy = 0, cx = -1, cy = -1;
  bool gibson_camera = false;
  double clutter = 1.0, camera_height = 1.4, tilt_sigma_deg = 2.3, step = 0.2;
  double min_size = 8, max_size = 60;
  bool no_drift = false, no_posters = false, surface_ids = false, no_depth_images = false;
  bool no_ply = false, png_color = false, quiet = false, drawings = false;
  double ply_spacing = 0.02;
  std::string split = "0.8,0.1,0.1";
  int threads = 2;
};

class Progress {
 public:
  Progress(int64_t total, bool quiet)
      : total_(total), quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0) {
    start_ = std::chrono::steady_clock::now();
  }
  void Add(int64_t n) {
    const int64_t done = done_.fetch_add(n) + n;
    if (quiet_) return;
    std::lock_guard<std::mutex> lock(mu_);
    const int pct = static_cast<int>(100 * done / std::max<int64_t>(1, total_));
    if (tty_) {
      if (pct == last_ && done != total_) return;
      last_ = pct;
      const int bar = pct * 30 / 100;
      std::fprintf(stderr, "\r[%.*s%*s] %3d%% %lld/%lld frames, %.1f fps ", bar,
                   "##############################", 30 - bar, "", pct,
                   static_cast<long long>(done), static_cast<long long>(total_), Fps(done));
      if (done == total_) std::fprintf(stderr, "\n");
    } else if (pct / 10 != last_ / 10 || done == total_) {
      last_ = pct;
      std::fprintf(stderr, "floc-synth: %3d%% (%lld/%lld frames, %.1f fps)\n", pct,
                   static_cast<long long>(done), static_cast<long long>(total_), Fps(done));
    }
  }
  double Seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  double Fps(int64_t done) const { return done / std::max(1e-9, Seconds()); }

 private:
  int64_t total_;
  bool quiet_, tty_;
  std::atomic<int64_t> done_{0};
  std::mutex mu_;
  int last_ = -1;
  std::chrono::steady_clock::time_point start_;
};

int Fail(const std::string& msg) {
  std::fprintf(stderr, "floc-synth: error: %s\n", msg.c_str());
  return 2;
}

std::string Num(double v) { return sim::FormatNumbers({v}, 6); }

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app{
      "floc-synth: synthetic buildings, renders and datasets (F3Loc Gibson layout, ScanNet "
      "layout)"};
  app.add_option("--out", a.out, "Output folder (created); f3loc/ and scannet/ go inside")
      ->required();
  app.add_option("--buildings", a.buildings, "Number of buildings")->check(CLI::Range(1, 10000));
  app.add_option("--sequences", a.sequences, "Sequences per building")->check(CLI::Range(1, 1000));
  app.add_option("--frames", a.frames, "Frames per sequence (multiple of 4 for f/g)")
      ->check(CLI::Range(4, 200000));
  app.add_option("--style", a.style, "mix, or a comma list of apartment, office, hall, mall");
  app.add_option("--seed", a.seed, "Seed; the same seed gives byte-identical output");
  app.add_option("--trajectory", a.trajectory,
                 "f (forward 4-frame chunks), g (general chunks), t (long tours)")
      ->check(CLI::IsMember({"f", "g", "t"}));
  app.add_option("--format", a.format, "Comma list of f3loc, scannet");
  app.add_option("--width", a.width, "Image width, pixels")->check(CLI::Range(16, 4096));
  app.add_option("--height", a.height, "Image height, pixels")->check(CLI::Range(16, 4096));
  app.add_option("--hfov", a.hfov_deg,
                 "Horizontal field of view, degrees (default: Gibson's F_W = 3/8, 106.26)")
      ->check(CLI::Range(10.0, 170.0));
  app.add_option("--fx", a.fx, "Focal length x, pixels (overrides --hfov)")
      ->check(CLI::PositiveNumber);
  app.add_option("--fy", a.fy, "Focal length y, pixels (default fx)")->check(CLI::PositiveNumber);
  app.add_option("--cx", a.cx, "Principal point x, pixels (default width/2)");
  app.add_option("--cy", a.cy, "Principal point y, pixels (default height/2)");
  app.add_flag("--gibson-camera", a.gibson_camera, "F3Loc's Gibson camera: 640x480, f = 240");
  app.add_option("--clutter", a.clutter, "Furniture density (items per 8 m^2), 0 = none")
      ->check(CLI::Range(0.0, 4.0));
  app.add_option("--camera-height", a.camera_height, "Mean camera height, metres")
      ->check(CLI::Range(0.3, 3.0));
  app.add_option("--tilt-sigma", a.tilt_sigma_deg, "Roll/pitch wobble sigma, degrees (0 = upright)")
      ->check(CLI::Range(0.0, 20.0));
  app.add_option("--step", a.step, "Tour step per frame, metres")->check(CLI::Range(0.01, 1.0));
  app.add_option("--min-size", a.min_size, "Smallest building size, metres")
      ->check(CLI::Range(6.0, 120.0));
  app.add_option("--max-size", a.max_size, "Largest building size, metres")
      ->check(CLI::Range(6.0, 120.0));
  app.add_flag("--no-drift", a.no_drift, "Odometry without VIO drift");
  app.add_flag("--no-posters", a.no_posters, "No posters on walls");
  app.add_flag("--surface-ids", a.surface_ids,
               "Also write per-pixel surface ids (16-bit PNG, f3loc surface/)");
  app.add_flag("--no-depth-images", a.no_depth_images, "F3Loc layout without the depth/ extra");
  app.add_flag("--no-ply", a.no_ply, "ScanNet layout without the surface point cloud");
  app.add_option("--ply-spacing", a.ply_spacing, "Point cloud sample spacing, metres")
      ->check(CLI::Range(0.005, 0.5));
  app.add_flag("--png-color", a.png_color, "ScanNet colour as PNG instead of JPEG");
  app.add_flag("--drawings", a.drawings,
               "Also write each building as a raw architect's drawing (f3loc scenes: "
               "drawing.png at 0.02 m/px with text, grid and dimension lines; drawing.txt gives "
               "the resolution and origin for `floc floorplan import`)");
  app.add_option("--split", a.split, "train,val,test fractions of buildings (F3Loc split.yaml)");
  app.add_option("--threads", a.threads, "Render threads")->check(CLI::Range(1, 64));
  app.add_flag("--quiet", a.quiet, "No progress output");
  CLI11_PARSE(app, argc, argv);

  // ---- semantic validation
  std::vector<sim::BuildingStyle> styles;
  if (a.style == "mix") {
    styles = {sim::BuildingStyle::kApartment, sim::BuildingStyle::kOffice,
              sim::BuildingStyle::kHall, sim::BuildingStyle::kMall};
  } else {
    for (absl::string_view s : absl::StrSplit(a.style, ',')) {
      auto st = sim::ParseBuildingStyle(std::string(s));
      if (!st.ok()) return Fail(absl::StrCat("--style: ", st.status().message()));
      styles.push_back(*st);
    }
  }
  bool want_f3loc = false, want_scannet = false;
  for (absl::string_view f : absl::StrSplit(a.format, ',')) {
    if (f == "f3loc")
      want_f3loc = true;
    else if (f == "scannet")
      want_scannet = true;
    else
      return Fail(absl::StrCat("--format: unknown format '", f, "' (f3loc, scannet)"));
  }
  auto kind = sim::ParseTrajectoryKind(a.trajectory);
  if (!kind.ok()) return Fail(std::string(kind.status().message()));
  if (*kind != sim::TrajectoryKind::kTour && a.frames % 4 != 0)
    return Fail(absl::StrCat("--frames must be a multiple of 4 for --trajectory ", a.trajectory,
                             " (4-frame chunks)"));
  if (a.min_size > a.max_size) return Fail("--min-size must not exceed --max-size");
  std::vector<double> split;
  for (absl::string_view s : absl::StrSplit(a.split, ',')) {
    double v = 0;
    if (!absl::SimpleAtod(s, &v) || v < 0)
      return Fail("--split needs three non-negative numbers, e.g. 0.8,0.1,0.1");
    split.push_back(v);
  }
  if (split.size() != 3 || split[0] + split[1] + split[2] <= 0)
    return Fail("--split needs three non-negative numbers with a positive sum, e.g. 0.8,0.1,0.1");
  core::PinholeIntrinsics K;
  if (a.gibson_camera) {
    K = sim::GibsonIntrinsics();
  } else {
    K.width = a.width, K.height = a.height;
    if (a.fx > 0) {
      K.fx = a.fx;
    } else {
      const double hfov = a.hfov_deg > 0 ? a.hfov_deg * core::kPi / 180 : 2 * std::atan(4.0 / 3.0);
      K.fx = 0.5 * a.width / std::tan(hfov / 2);
    }
    K.fy = a.fy > 0 ? a.fy : K.fx;
    K.cx = a.cx >= 0 ? a.cx : a.width / 2.0;
    K.cy = a.cy >= 0 ? a.cy : a.height / 2.0;
  }
  if (auto s = K.Validate(); !s.ok()) return Fail(absl::StrCat("camera: ", s.message()));
  sim::BuildingOptions bopt;
  bopt.min_size_m = a.min_size, bopt.max_size_m = a.max_size;
  if (auto s = bopt.Validate(); !s.ok()) return Fail(std::string(s.message()));
  sim::SceneOptions sopt;
  sopt.clutter_density = a.clutter;
  sopt.posters = !a.no_posters;
  sim::TrajectoryOptions topt;
  topt.kind = *kind;
  topt.frames = a.frames;
  topt.step_m = a.step;
  topt.jitter.height_mean_m = a.camera_height;
  topt.jitter.tilt_sigma_rad = a.tilt_sigma_deg * core::kPi / 180;
  topt.jitter.tilt_bias_sigma_rad = a.tilt_sigma_deg > 0 ? 0.03 : 0.0;
  topt.drift.enabled = !a.no_drift;
  if (auto s = topt.Validate(); !s.ok()) return Fail(std::string(s.message()));
  if (auto s = sim::MakeDirs(a.out); !s.ok()) return Fail(std::string(s.message()));

  const fs::path f3root = fs::path(a.out) / "f3loc", snroot = fs::path(a.out) / "scannet";
  core::ThreadPool pool(std::max(0, a.threads - 1));
  Progress progress(int64_t{a.buildings} * a.sequences * a.frames, a.quiet);
  std::vector<std::string> train, val, test;
  const double total_split = split[0] + split[1] + split[2];
  const int n_test =
      a.buildings == 1
          ? 1
          : std::max(split[2] > 0 ? 1 : 0,
                     static_cast<int>(std::lround(a.buildings * split[2] / total_split)));
  const int n_val = std::min(a.buildings - n_test,
                             static_cast<int>(std::lround(a.buildings * split[1] / total_split)));
  int style_counts[4] = {0, 0, 0, 0};
  int64_t total_frames = 0, total_points = 0;

  for (int b = 0; b < a.buildings; ++b) {
    sim::Rng pick(sim::DeriveSeed(a.seed, {static_cast<uint64_t>(b), 0x57}));
    const sim::BuildingStyle style =
        styles[pick.UniformInt(0, static_cast<int64_t>(styles.size()) - 1)];
    ++style_counts[static_cast<int>(style)];
    const uint64_t bseed = sim::DeriveSeed(a.seed, {static_cast<uint64_t>(b)});
    auto building = sim::GenerateBuilding(bseed, style, bopt);
    if (!building.ok())
      return Fail(absl::StrCat("building ", b, ": ", building.status().message()));
    auto scene = sim::BuildScene(*building, bseed, sopt);
    if (!scene.ok()) return Fail(absl::StrCat("building ", b, ": ", scene.status().message()));
    auto grid = sim::ComputeWalkGrid(*scene);
    if (!grid.ok()) return Fail(std::string(grid.status().message()));
    auto map01 = sim::RasterizeBuilding(*building, 0.01, 0.3, false);
    auto map05 = sim::RasterizeBuilding(*building, 0.05, 0.3, true);
    if (!map01.ok() || !map05.ok()) return Fail("rasterising the floorplan failed");
    auto map = std::make_shared<const core::Floorplan>(std::move(*map01));
    const sim::Renderer renderer(*scene);
    for (int s = 0; s < a.sequences; ++s) {
      char f3name[64], snname[64];
      std::snprintf(f3name, sizeof(f3name), "synth%04d_%02d", b, s);
      std::snprintf(snname, sizeof(snname), "scene%04d_%02d", b, s);
      const bool is_test = b >= a.buildings - n_test,
                 is_val = !is_test && b >= a.buildings - n_test - n_val;
      (is_test ? test : is_val ? val : train).push_back(f3name);
      auto traj = sim::GenerateTrajectory(
          *scene, *grid, sim::DeriveSeed(bseed, {static_cast<uint64_t>(s), 0x7}), topt);
      if (!traj.ok()) return Fail(absl::StrCat(f3name, ": ", traj.status().message()));
      std::unique_ptr<sim::F3LocSceneWriter> f3w;
      std::unique_ptr<sim::ScanNetScanWriter> snw;
      const std::string f3dir = (f3root / f3name).string(), sndir = (snroot / snname).string();
      const std::string meta = absl::StrCat(
          "{\n  \"generator\": \"floc-synth 1\",\n  \"seed\": ", a.seed, ",\n  \"building\": ", b,
          ",\n  \"sequence\": ", s, ",\n  \"style\": \"", sim::BuildingStyleName(style),
          "\",\n  \"ceiling_height_m\": ", Num(building->ceiling_height),
          ",\n  \"rooms\": ", building->rooms.size(), ",\n  \"doors\": ", building->doors.size(),
          ",\n  \"furniture_items\": ", scene->items.size(), ",\n  \"trajectory\": \"",
          a.trajectory, "\",\n  \"frames\": ", a.frames,
          ",\n  \"intrinsics\": {\"fx\": ", Num(K.fx), ", \"fy\": ", Num(K.fy),
          ", \"cx\": ", Num(K.cx), ", \"cy\": ", Num(K.cy), ", \"width\": ", K.width,
          ", \"height\": ", K.height,
          "},\n  \"frames_note\": \"F3Loc files: x_f3loc = x_world, y_f3loc = -y_world, yaw_f3loc "
          "= -yaw_world\"\n}\n");
      if (want_f3loc) {
        sim::F3LocWriterOptions wo;
        wo.write_depth_images = !a.no_depth_images;
        wo.write_surface_ids = a.surface_ids;
        auto w = sim::F3LocSceneWriter::Create(f3dir, map, K, traj->size(), wo);
        if (!w.ok()) return Fail(std::string(w.status().message()));
        f3w = std::move(*w);
        if (auto st = core::WriteRosMap(*map05, (fs::path(f3dir) / "map_ros.yaml").string(),
                                        "map_ros.png");
            !st.ok())
          return Fail(std::string(st.message()));
        if (auto st = core::WriteFileAtomic((fs::path(f3dir) / "scene.json").string(), meta);
            !st.ok())
          return Fail(std::string(st.message()));
        if (a.drawings) {
          if (auto st = WriteDrawing(*building, bseed, f3dir); !st.ok())
            return Fail(std::string(st.message()));
        }
      }
      if (want_scannet) {
        sim::ScanNetWriterOptions so;
        so.jpeg_color = !a.png_color;
        auto w = sim::ScanNetScanWriter::Create(sndir, K, traj->size(), so);
        if (!w.ok()) return Fail(std::string(w.status().message()));
        snw = std::move(*w);
        if (auto st = core::WriteRosMap(*map05, (fs::path(sndir) / "map_ros.yaml").string(),
                                        "map_ros.png");
            !st.ok())
          return Fail(std::string(st.message()));
        if (auto st = core::WriteFileAtomic((fs::path(sndir) / "scene.json").string(), meta);
            !st.ok())
          return Fail(std::string(st.message()));
        if (s == 0 && !a.no_ply) {
          sim::PointCloudOptions po;
          po.spacing_m = a.ply_spacing;
          auto pts = sim::SampleSurfacePoints(*scene, *map, po);
          if (!pts.ok()) return Fail(std::string(pts.status().message()));
          total_points += static_cast<int64_t>(pts->size());
          if (auto st = sim::WritePly(
                  (fs::path(sndir) / (std::string(snname) + "_points.ply")).string(), *pts);
              !st.ok())
            return Fail(std::string(st.message()));
        }
      }
      sim::RenderOptions ro;
      ro.surface_ids = a.surface_ids;
      std::mutex err_mu;
      absl::Status first_error;
      core::ParallelFor(&pool, static_cast<int64_t>(traj->size()), 1, [&](int64_t i0, int64_t i1) {
        for (int64_t i = i0; i < i1; ++i) {
          const sim::TrajectoryFrame& tf = (*traj)[i];
          auto frame = renderer.Render(K, tf.camera, ro, nullptr);
          absl::Status st = frame.status();
          if (st.ok()) {
            sim::FrameRecord rec;
            rec.name = tf.name;
            rec.camera = tf.camera;
            rec.odometry = tf.odometry;
            rec.rgb = frame->rgb;
            rec.depth_mm = frame->depth_mm;
            rec.surface_ids = frame->surface_ids;
            if (f3w) st.Update(f3w->WriteFrame(static_cast<size_t>(i), rec));
            if (snw && st.ok()) st.Update(snw->WriteFrame(static_cast<size_t>(i), rec));
          }
          if (!st.ok()) {
            std::lock_guard<std::mutex> lock(err_mu);
            first_error.Update(st);
          }
          progress.Add(1);
        }
      });
      if (!first_error.ok()) return Fail(absl::StrCat(f3name, ": ", first_error.message()));
      if (f3w) {
        if (auto st = f3w->Finish(); !st.ok()) return Fail(std::string(st.message()));
      }
      if (snw) {
        if (auto st = snw->Finish(); !st.ok()) return Fail(std::string(st.message()));
      }
      total_frames += static_cast<int64_t>(traj->size());
    }
  }
  if (want_f3loc) {
    if (auto st = sim::WriteF3LocSplit(f3root.string(), train, val, test); !st.ok())
      return Fail(std::string(st.message()));
  }
  const double secs = progress.Seconds();
  uint64_t bytes = 0;
  std::error_code ec;
  for (const fs::path& root : {f3root, snroot}) {
    if (!fs::exists(root, ec)) continue;
    for (const auto& e : fs::recursive_directory_iterator(root, ec))
      if (e.is_regular_file(ec)) bytes += e.file_size(ec);
  }
  std::fprintf(
      stderr,
      "floc-synth: %d buildings (apartment %d, office %d, hall %d, mall %d), %d sequences each, "
      "%lld frames %dx%d (fx %.1f), %.1f s, %.1f frames/s, %.1f MB%s%s\n",
      a.buildings, style_counts[0], style_counts[1], style_counts[2], style_counts[3], a.sequences,
      static_cast<long long>(total_frames), K.width, K.height, K.fx, secs,
      total_frames / std::max(secs, 1e-9), bytes / 1e6,
      want_f3loc ? absl::StrCat(", F3Loc layout in ", f3root.string()).c_str() : "",
      want_scannet ? absl::StrCat(", ScanNet layout in ", snroot.string(), " (", total_points,
                                  " surface points)")
                         .c_str()
                   : "");
  return 0;
}
