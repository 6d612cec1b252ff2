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
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/synchronization/mutex.h"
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
    absl::MutexLock lock(&mu_);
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
  absl::Mutex mu_;
  int last_ ABSL_GUARDED_BY(mu_) = -1;
  std::chrono::steady_clock::time_point start_;
};

int Fail(const std::string& msg) {
  std::fprintf(stderr, "floc-synth: error: %s\n", msg.c_str());
  return 2;
}

std::string Num(double v) { return sim::FormatNumbers({v}, 6); }

void AddOptions(CLI::App& app, Args& a) {
  app.add_option("--out", a.out, "Output folder (created); f3loc/ and scannet/ go inside")
      ->required();
  app.add_option("--buildings", a.buildings, "Number of buildings")->check(CLI::Range(1, 10000));
  app.add_option("--sequences", a.sequences, "Sequences per building")->check(CLI::Range(1, 1000));
  app.add_option("--frames", a.frames, "Frames per sequence (multiple of 4 for f/g)")
      ->check(CLI::Range(4, 200000));
  app.add_option("--style", a.style,
                 "mix (the first four), or a comma list of apartment, office, hall, mall, terminal "
                 "(100-200 m floors; pass --max-size 200)");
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
      ->check(CLI::Range(6.0, 200.0));
  app.add_option("--max-size", a.max_size, "Largest building size, metres")
      ->check(CLI::Range(6.0, 200.0));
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
}

// The validated arguments, as the generators' options.
struct Plan {
  std::vector<sim::BuildingStyle> styles;
  bool f3loc = false, scannet = false;
  core::PinholeIntrinsics camera;
  sim::BuildingOptions building;
  sim::SceneOptions scene;
  sim::TrajectoryOptions trajectory;
  int n_test = 0, n_val = 0;  // the last n_test buildings test, the n_val before them val
};

absl::StatusOr<std::vector<sim::BuildingStyle>> ParseStyles(const std::string& text) {
  if (text == "mix") {
    return std::vector<sim::BuildingStyle>{sim::BuildingStyle::kApartment,
                                           sim::BuildingStyle::kOffice, sim::BuildingStyle::kHall,
                                           sim::BuildingStyle::kMall};
  }
  std::vector<sim::BuildingStyle> styles;
  for (absl::string_view s : absl::StrSplit(text, ',')) {
    absl::StatusOr<sim::BuildingStyle> st = sim::ParseBuildingStyle(std::string(s));
    if (!st.ok())
      return absl::InvalidArgumentError(absl::StrCat("--style: ", st.status().message()));
    styles.push_back(*st);
  }
  return styles;
}

core::PinholeIntrinsics CameraFor(const Args& a) {
  if (a.gibson_camera) return sim::GibsonIntrinsics();
  core::PinholeIntrinsics k;
  k.width = a.width, k.height = a.height;
  if (a.fx > 0) {
    k.fx = a.fx;
  } else {
    const double hfov = a.hfov_deg > 0 ? a.hfov_deg * core::kPi / 180 : 2 * std::atan(4.0 / 3.0);
    k.fx = 0.5 * a.width / std::tan(hfov / 2);
  }
  k.fy = a.fy > 0 ? a.fy : k.fx;
  k.cx = a.cx >= 0 ? a.cx : a.width / 2.0;
  k.cy = a.cy >= 0 ? a.cy : a.height / 2.0;
  return k;
}

// Buildings per split from "train,val,test" fractions (at least one test
// building when its fraction is positive, and the only one when there is one).
absl::Status SplitBuildings(const std::string& text, int buildings, Plan* plan) {
  std::vector<double> split;
  for (absl::string_view s : absl::StrSplit(text, ',')) {
    double v = 0;
    if (!absl::SimpleAtod(s, &v) || v < 0)
      return absl::InvalidArgumentError(
          "--split needs three non-negative numbers, e.g. 0.8,0.1,0.1");
    split.push_back(v);
  }
  if (split.size() != 3 || split[0] + split[1] + split[2] <= 0)
    return absl::InvalidArgumentError(
        "--split needs three non-negative numbers with a positive sum, e.g. 0.8,0.1,0.1");
  const double total = split[0] + split[1] + split[2];
  plan->n_test = buildings == 1
                     ? 1
                     : std::max(split[2] > 0 ? 1 : 0,
                                static_cast<int>(std::lround(buildings * split[2] / total)));
  plan->n_val = std::min(buildings - plan->n_test,
                         static_cast<int>(std::lround(buildings * split[1] / total)));
  return absl::OkStatus();
}

absl::StatusOr<Plan> MakePlan(const Args& a) {
  Plan plan;
  absl::StatusOr<std::vector<sim::BuildingStyle>> styles = ParseStyles(a.style);
  if (!styles.ok()) return styles.status();
  plan.styles = std::move(*styles);
  for (absl::string_view f : absl::StrSplit(a.format, ',')) {
    if (f == "f3loc")
      plan.f3loc = true;
    else if (f == "scannet")
      plan.scannet = true;
    else
      return absl::InvalidArgumentError(
          absl::StrCat("--format: unknown format '", f, "' (f3loc, scannet)"));
  }
  absl::StatusOr<sim::TrajectoryKind> kind = sim::ParseTrajectoryKind(a.trajectory);
  if (!kind.ok()) return kind.status();
  if (*kind != sim::TrajectoryKind::kTour && a.frames % 4 != 0)
    return absl::InvalidArgumentError(absl::StrCat(
        "--frames must be a multiple of 4 for --trajectory ", a.trajectory, " (4-frame chunks)"));
  if (a.min_size > a.max_size)
    return absl::InvalidArgumentError("--min-size must not exceed --max-size");
  if (absl::Status s = SplitBuildings(a.split, a.buildings, &plan); !s.ok()) return s;
  plan.camera = CameraFor(a);
  if (absl::Status s = plan.camera.Validate(); !s.ok())
    return absl::InvalidArgumentError(absl::StrCat("camera: ", s.message()));
  plan.building.min_size_m = a.min_size, plan.building.max_size_m = a.max_size;
  if (absl::Status s = plan.building.Validate(); !s.ok()) return s;
  plan.scene.clutter_density = a.clutter;
  plan.scene.posters = !a.no_posters;
  sim::TrajectoryOptions& topt = plan.trajectory;
  topt.kind = *kind;
  topt.frames = a.frames;
  topt.step_m = a.step;
  topt.jitter.height_mean_m = a.camera_height;
  topt.jitter.tilt_sigma_rad = a.tilt_sigma_deg * core::kPi / 180;
  topt.jitter.tilt_bias_sigma_rad = a.tilt_sigma_deg > 0 ? 0.03 : 0.0;
  topt.drift.enabled = !a.no_drift;
  if (absl::Status s = topt.Validate(); !s.ok()) return s;
  return plan;
}

// One building's generated world, shared by its sequences.
struct BuildingWorld {
  int index = 0;
  uint64_t seed = 0;
  sim::BuildingStyle style = sim::BuildingStyle::kApartment;
  sim::Building building;
  sim::Scene scene;
  sim::WalkGrid grid;
  std::shared_ptr<const core::Floorplan> map;    // 0.01 m, F3Loc's map.png (0.02 m beyond ~99 m)
  std::shared_ptr<const core::Floorplan> map05;  // 0.05 m, the ROS map
};

// Generates the buildings, renders their sequences and writes the layouts.
class Generator {
 public:
  Generator(const Args& args, Plan plan)
      : a_(args),
        plan_(std::move(plan)),
        f3root_(fs::path(args.out) / "f3loc"),
        snroot_(fs::path(args.out) / "scannet"),
        pool_(std::max(0, args.threads - 1)),
        progress_(int64_t{args.buildings} * args.sequences * args.frames, args.quiet) {}

  absl::Status Run() {
    if (absl::Status s = sim::MakeDirs(a_.out); !s.ok()) return s;
    for (int b = 0; b < a_.buildings; ++b) {
      absl::StatusOr<BuildingWorld> world = MakeBuilding(b);
      if (!world.ok()) return world.status();
      const sim::Renderer renderer(world->scene);
      for (int s = 0; s < a_.sequences; ++s) {
        if (absl::Status st = WriteSequence(*world, renderer, s); !st.ok()) return st;
      }
    }
    if (plan_.f3loc) return sim::WriteF3LocSplit(f3root_.string(), train_, val_, test_);
    return absl::OkStatus();
  }

  void PrintSummary() const {
    const double secs = progress_.Seconds();
    uint64_t bytes = 0;
    std::error_code ec;
    for (const fs::path& root : {f3root_, snroot_}) {
      if (!fs::exists(root, ec)) continue;
      for (const auto& e : fs::recursive_directory_iterator(root, ec))
        if (e.is_regular_file(ec)) bytes += e.file_size(ec);
    }
    const core::PinholeIntrinsics& k = plan_.camera;
    const std::string f3 =
        plan_.f3loc ? absl::StrCat(", F3Loc layout in ", f3root_.string()) : std::string();
    const std::string sn = plan_.scannet ? absl::StrCat(", ScanNet layout in ", snroot_.string(),
                                                        " (", total_points_, " surface points)")
                                         : std::string();
    std::fprintf(
        stderr,
        "floc-synth: %d buildings (apartment %d, office %d, hall %d, mall %d, terminal %d), %d "
        "sequences each, %lld frames %dx%d (fx %.1f), %.1f s, %.1f frames/s, %.1f MB%s%s\n",
        a_.buildings, style_counts_[0], style_counts_[1], style_counts_[2], style_counts_[3],
        style_counts_[4], a_.sequences, static_cast<long long>(total_frames_), k.width, k.height,
        k.fx, secs, total_frames_ / std::max(secs, 1e-9), bytes / 1e6, f3.c_str(), sn.c_str());
  }

 private:
  absl::StatusOr<BuildingWorld> MakeBuilding(int b) {
    BuildingWorld w;
    w.index = b;
    sim::Rng pick(sim::DeriveSeed(a_.seed, {static_cast<uint64_t>(b), 0x57}));
    w.style = plan_.styles[pick.UniformInt(0, static_cast<int64_t>(plan_.styles.size()) - 1)];
    ++style_counts_[static_cast<int>(w.style)];
    w.seed = sim::DeriveSeed(a_.seed, {static_cast<uint64_t>(b)});
    const auto in_building = [b](const absl::Status& s) {
      return absl::Status(s.code(), absl::StrCat("building ", b, ": ", s.message()));
    };
    absl::StatusOr<sim::Building> building = sim::GenerateBuilding(w.seed, w.style, plan_.building);
    if (!building.ok()) return in_building(building.status());
    w.building = std::move(*building);
    // F3Loc's map.png is 0.01 m/px; a floor too large for the floorplan pixel
    // limit at that scale (beyond ~99 m, e.g. a terminal) is written in the
    // ScanNet layout only, its point cloud's free-space test on a 0.02 m map.
    // Checked before the scene is built (minutes for a 200 m floor).
    const sim::Rect& bb = w.building.bounds;
    auto pixels_at = [&](double res) {
      const double hx = std::max(std::abs(bb.x0), std::abs(bb.x1)) + 0.3;
      const double hy = std::max(std::abs(bb.y0), std::abs(bb.y1)) + 0.3;
      return (2 * std::ceil(hx / res)) * (2 * std::ceil(hy / res));
    };
    const double limit = static_cast<double>(core::FloorplanLimits{}.max_pixels);
    const double world_res = pixels_at(0.01) <= limit ? 0.01 : 0.02;
    if (world_res != 0.01 && plan_.f3loc) {
      return in_building(absl::InvalidArgumentError(absl::StrCat(
          sim::BuildingStyleName(w.style), " floor of ", std::lround(bb.width()), " m x ",
          std::lround(bb.height()), " m: F3Loc's 0.01 m/px map.png would have ",
          std::llround(pixels_at(0.01) / 1e6), " M pixels, over the floorplan limit of ",
          std::llround(limit / 1e6), " M; write it with --format scannet")));
    }
    absl::StatusOr<sim::Scene> scene = sim::BuildScene(w.building, w.seed, plan_.scene);
    if (!scene.ok()) return in_building(scene.status());
    w.scene = std::move(*scene);
    absl::StatusOr<sim::WalkGrid> grid = sim::ComputeWalkGrid(w.scene);
    if (!grid.ok()) return grid.status();
    w.grid = std::move(*grid);
    absl::StatusOr<core::Floorplan> map01 =
        sim::RasterizeBuilding(w.building, world_res, 0.3, false);
    absl::StatusOr<core::Floorplan> map05 = sim::RasterizeBuilding(w.building, 0.05, 0.3, true);
    if (!map01.ok()) return in_building(map01.status());
    if (!map05.ok()) return in_building(map05.status());
    w.map = std::make_shared<const core::Floorplan>(std::move(*map01));
    w.map05 = std::make_shared<const core::Floorplan>(std::move(*map05));
    return w;
  }

  std::string SceneJson(const BuildingWorld& w, int s) const {
    const core::PinholeIntrinsics& k = plan_.camera;
    return absl::StrCat(
        "{\n  \"generator\": \"floc-synth 1\",\n  \"seed\": ", a_.seed,
        ",\n  \"building\": ", w.index, ",\n  \"sequence\": ", s, ",\n  \"style\": \"",
        sim::BuildingStyleName(w.style),
        "\",\n  \"ceiling_height_m\": ", Num(w.building.ceiling_height),
        ",\n  \"rooms\": ", w.building.rooms.size(), ",\n  \"doors\": ", w.building.doors.size(),
        ",\n  \"furniture_items\": ", w.scene.items.size(), ",\n  \"trajectory\": \"",
        a_.trajectory, "\",\n  \"frames\": ", a_.frames,
        ",\n  \"intrinsics\": {\"fx\": ", Num(k.fx), ", \"fy\": ", Num(k.fy),
        ", \"cx\": ", Num(k.cx), ", \"cy\": ", Num(k.cy), ", \"width\": ", k.width,
        ", \"height\": ", k.height,
        "},\n  \"frames_note\": \"F3Loc files: x_f3loc = x_world, y_f3loc = -y_world, yaw_f3loc "
        "= -yaw_world\"\n}\n");
  }

  // Files both layouts carry: the 0.05 m ROS map and scene.json.
  static absl::Status WriteSceneFiles(const BuildingWorld& w, const std::string& dir,
                                      const std::string& meta) {
    if (absl::Status st =
            core::WriteRosMap(*w.map05, (fs::path(dir) / "map_ros.yaml").string(), "map_ros.png");
        !st.ok())
      return st;
    return core::WriteFileAtomic((fs::path(dir) / "scene.json").string(), meta);
  }

  // The F3Loc scene folder's files other than frames; returns its writer.
  absl::StatusOr<std::unique_ptr<sim::F3LocSceneWriter>> StartF3Loc(const BuildingWorld& w,
                                                                    const std::string& dir,
                                                                    size_t frames,
                                                                    const std::string& meta) {
    sim::F3LocWriterOptions wo;
    wo.write_depth_images = !a_.no_depth_images;
    wo.write_surface_ids = a_.surface_ids;
    auto writer = sim::F3LocSceneWriter::Create(dir, w.map, plan_.camera, frames, wo);
    if (!writer.ok()) return writer.status();
    if (absl::Status st = WriteSceneFiles(w, dir, meta); !st.ok()) return st;
    if (a_.drawings) {
      if (absl::Status st = WriteDrawing(w.building, w.seed, dir); !st.ok()) return st;
    }
    return std::move(*writer);
  }

  // Likewise for the ScanNet scan folder; the point cloud with sequence 0.
  absl::StatusOr<std::unique_ptr<sim::ScanNetScanWriter>> StartScanNet(const BuildingWorld& w,
                                                                       const std::string& dir,
                                                                       const std::string& name,
                                                                       int s, size_t frames,
                                                                       const std::string& meta) {
    sim::ScanNetWriterOptions so;
    so.jpeg_color = !a_.png_color;
    auto writer = sim::ScanNetScanWriter::Create(dir, plan_.camera, frames, so);
    if (!writer.ok()) return writer.status();
    if (absl::Status st = WriteSceneFiles(w, dir, meta); !st.ok()) return st;
    if (s == 0 && !a_.no_ply) {
      sim::PointCloudOptions po;
      po.spacing_m = a_.ply_spacing;
      auto pts = sim::SampleSurfacePoints(w.scene, *w.map, po);
      if (!pts.ok()) return pts.status();
      total_points_ += static_cast<int64_t>(pts->size());
      if (absl::Status st = sim::WritePly((fs::path(dir) / (name + "_points.ply")).string(), *pts);
          !st.ok())
        return st;
    }
    return std::move(*writer);
  }

  absl::Status WriteSequence(const BuildingWorld& w, const sim::Renderer& renderer, int s) {
    const int b = w.index;
    char f3name[64], snname[64];
    std::snprintf(f3name, sizeof(f3name), "synth%04d_%02d", b, s);
    std::snprintf(snname, sizeof(snname), "scene%04d_%02d", b, s);
    const bool is_test = b >= a_.buildings - plan_.n_test,
               is_val = !is_test && b >= a_.buildings - plan_.n_test - plan_.n_val;
    (is_test ? test_ : is_val ? val_ : train_).push_back(f3name);
    const auto in_sequence = [&f3name](const absl::Status& st) {
      return absl::Status(st.code(), absl::StrCat(f3name, ": ", st.message()));
    };
    auto traj = sim::GenerateTrajectory(w.scene, w.grid,
                                        sim::DeriveSeed(w.seed, {static_cast<uint64_t>(s), 0x7}),
                                        plan_.trajectory);
    if (!traj.ok()) return in_sequence(traj.status());
    const std::string meta = SceneJson(w, s);
    std::unique_ptr<sim::F3LocSceneWriter> f3w;
    std::unique_ptr<sim::ScanNetScanWriter> snw;
    if (plan_.f3loc) {
      auto writer = StartF3Loc(w, (f3root_ / f3name).string(), traj->size(), meta);
      if (!writer.ok()) return writer.status();
      f3w = std::move(*writer);
    }
    if (plan_.scannet) {
      auto writer = StartScanNet(w, (snroot_ / snname).string(), snname, s, traj->size(), meta);
      if (!writer.ok()) return writer.status();
      snw = std::move(*writer);
    }
    if (absl::Status st = RenderFrames(renderer, *traj, f3w.get(), snw.get()); !st.ok())
      return in_sequence(st);
    if (f3w) {
      if (absl::Status st = f3w->Finish(); !st.ok()) return st;
    }
    if (snw) {
      if (absl::Status st = snw->Finish(); !st.ok()) return st;
    }
    total_frames_ += static_cast<int64_t>(traj->size());
    return absl::OkStatus();
  }

  // Renders every frame on the pool into the writers (either may be null).
  absl::Status RenderFrames(const sim::Renderer& renderer,
                            const std::vector<sim::TrajectoryFrame>& traj,
                            sim::F3LocSceneWriter* f3w, sim::ScanNetScanWriter* snw) {
    sim::RenderOptions ro;
    ro.surface_ids = a_.surface_ids;
    absl::Mutex err_mu;
    absl::Status first_error;
    core::ParallelFor(&pool_, static_cast<int64_t>(traj.size()), 1, [&](int64_t i0, int64_t i1) {
      for (int64_t i = i0; i < i1; ++i) {
        const sim::TrajectoryFrame& tf = traj[i];
        auto frame = renderer.Render(plan_.camera, tf.camera, ro, nullptr);
        absl::Status st = frame.status();
        if (st.ok()) {
          sim::FrameRecord rec;
          rec.name = tf.name;
          rec.camera = tf.camera;
          rec.odometry = tf.odometry;
          rec.rgb = frame->rgb;
          rec.depth_mm = frame->depth_mm;
          rec.surface_ids = frame->surface_ids;
          if (f3w != nullptr) st.Update(f3w->WriteFrame(static_cast<size_t>(i), rec));
          if (snw != nullptr && st.ok()) st.Update(snw->WriteFrame(static_cast<size_t>(i), rec));
        }
        if (!st.ok()) {
          absl::MutexLock lock(&err_mu);
          first_error.Update(st);
        }
        progress_.Add(1);
      }
    });
    return first_error;
  }

  const Args& a_;
  const Plan plan_;
  const fs::path f3root_, snroot_;
  core::ThreadPool pool_;
  Progress progress_;
  std::vector<std::string> train_, val_, test_;  // F3Loc scene names per split
  int style_counts_[5] = {0, 0, 0, 0, 0};        // by BuildingStyle
  int64_t total_frames_ = 0, total_points_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app{
      "floc-synth: synthetic buildings, renders and datasets (F3Loc Gibson layout, ScanNet "
      "layout)"};
  AddOptions(app, a);
  CLI11_PARSE(app, argc, argv);
  absl::StatusOr<Plan> plan = MakePlan(a);
  if (!plan.ok()) return Fail(std::string(plan.status().message()));
  Generator generator(a, std::move(*plan));
  if (absl::Status s = generator.Run(); !s.ok()) return Fail(std::string(s.message()));
  generator.PrintSummary();
  return 0;
}
