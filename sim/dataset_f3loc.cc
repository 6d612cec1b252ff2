#include "sim/dataset_f3loc.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/raymap.h"
#include "sim/io_util.h"

namespace floc::sim {
namespace fs = std::filesystem;

std::vector<double> FloorplanColumnDepths(const core::Floorplan& map, const core::Pose2& world_pose,
                                          const core::PinholeIntrinsics& k, int n,
                                          double max_range) {
  const std::vector<double> bearings = core::ColumnBearings(k, n);
  const core::Pose2 p = map.WorldToMap(world_pose);
  std::vector<double> out(bearings.size());
  for (size_t i = 0; i < bearings.size(); ++i) {
    out[i] =
        core::CastRay(map, p.translation(), p.yaw + bearings[i], max_range) * std::cos(bearings[i]);
  }
  return out;
}

// ------------------------------------------------------------------ writer

absl::Status F3LocWriterOptions::Validate() const {
  if (png_compression < 0 || png_compression > 9)
    return absl::InvalidArgumentError("F3LocWriterOptions.png_compression must be in [0, 9]");
  if (!(ray_max_range_m > 0))
    return absl::InvalidArgumentError("F3LocWriterOptions.ray_max_range_m must be > 0");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<F3LocSceneWriter>> F3LocSceneWriter::Create(
    const std::string& dir, std::shared_ptr<const core::Floorplan> map,
    const core::PinholeIntrinsics& k, size_t num_frames, const F3LocWriterOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = k.Validate(); !s.ok()) return s;
  if (!map || std::abs(map->resolution() - core::kF3LocMapResolution) > 1e-12 ||
      std::abs(map->world_from_map().x + 0.5 * map->width_m()) > 1e-9 ||
      std::abs(map->world_from_map().y + 0.5 * map->height_m()) > 1e-9 ||
      map->world_from_map().yaw != 0) {
    return absl::InvalidArgumentError(
        "F3LocSceneWriter: the map must be 0.01 m/px and centred on the world origin");
  }
  for (const char* sub : {"", "rgb", "depth", "surface"}) {
    if (std::string(sub) == "depth" && !options.write_depth_images) continue;
    if (std::string(sub) == "surface" && !options.write_surface_ids) continue;
    if (auto s = MakeDirs((fs::path(dir) / sub).string()); !s.ok()) return s;
  }
  auto w = std::unique_ptr<F3LocSceneWriter>(new F3LocSceneWriter());
  w->dir_ = dir;
  w->map_ = std::move(map);
  w->intrinsics_ = k;
  w->options_ = options;
  w->num_frames_ = num_frames;
  absl::MutexLock lock(&w->mu_);  // not shared yet; taken for the analysis
  w->lines_.resize(num_frames);
  return w;
}

absl::Status F3LocSceneWriter::WriteFrame(size_t index, const FrameRecord& f) {
  if (index >= num_frames_)
    return absl::OutOfRangeError("F3LocSceneWriter::WriteFrame: index out of range");
  if (f.rgb.empty() || f.rgb.type() != CV_8UC3 || f.rgb.cols != intrinsics_.width ||
      f.rgb.rows != intrinsics_.height)
    return absl::InvalidArgumentError(
        "F3LocSceneWriter::WriteFrame: rgb must be 8UC3 of the intrinsics' size");
  const fs::path dir(dir_);
  const int lvl = options_.png_compression;
  if (auto s = WriteImageAtomic((dir / "rgb" / (f.name + ".png")).string(), f.rgb, lvl); !s.ok())
    return s;
  if (options_.write_depth_images && !f.depth_mm.empty()) {
    if (auto s = WriteImageAtomic((dir / "depth" / (f.name + ".png")).string(), f.depth_mm, lvl);
        !s.ok())
      return s;
  }
  if (options_.write_surface_ids && !f.surface_ids.empty()) {
    double mx = 0;
    cv::minMaxLoc(f.surface_ids, nullptr, &mx);
    if (mx > 65535) return absl::OutOfRangeError("surface ids exceed 16 bits");
    cv::Mat ids16;
    f.surface_ids.convertTo(ids16, CV_16U);
    if (auto s = WriteImageAtomic((dir / "surface" / (f.name + ".png")).string(), ids16, lvl);
        !s.ok())
      return s;
  }
  Lines l;
  l.done = true;
  l.name = f.name;
  const core::Pose2 p = F3LocFromWorldPose(f.camera.pose);
  l.pose = FormatNumbers({p.x, p.y, p.yaw}, 6);
  l.depth40 = FormatNumbers(
      FloorplanColumnDepths(*map_, f.camera.pose, intrinsics_, 40, options_.ray_max_range_m), 4);
  l.depth160 = FormatNumbers(
      FloorplanColumnDepths(*map_, f.camera.pose, intrinsics_, 160, options_.ray_max_range_m), 4);
  const Eigen::Vector3d g = GravityInCamera(f.camera);
  l.gravity = FormatNumbers({g.x(), g.y(), g.z()}, 8);
  l.camera = FormatNumbers({f.camera.height, f.camera.roll, f.camera.pitch}, 6);
  const core::Pose2 o = F3LocFromWorldPose(f.odometry);
  l.odometry = FormatNumbers({o.x, o.y, o.yaw}, 6);
  absl::MutexLock lock(&mu_);
  lines_[index] = std::move(l);
  return absl::OkStatus();
}

absl::Status F3LocSceneWriter::Finish() {
  absl::MutexLock lock(&mu_);
  // Text files list images in name order, as F3Loc's loaders assume.
  std::vector<const Lines*> order;
  for (const Lines& l : lines_) {
    if (!l.done) return absl::FailedPreconditionError("F3LocSceneWriter::Finish: frames missing");
    order.push_back(&l);
  }
  std::sort(order.begin(), order.end(),
            [](const Lines* a, const Lines* b) { return a->name < b->name; });
  std::string poses, d40, d160, grav, cam, odo;
  for (const Lines* l : order) {
    absl::StrAppend(&poses, l->pose, "\n");
    absl::StrAppend(&d40, l->depth40, "\n");
    absl::StrAppend(&d160, l->depth160, "\n");
    absl::StrAppend(&grav, l->gravity, "\n");
    absl::StrAppend(&cam, l->camera, "\n");
    absl::StrAppend(&odo, l->odometry, "\n");
  }
  const fs::path dir(dir_);
  const std::pair<const char*, const std::string*> files[] = {
      {"poses.txt", &poses},  {"depth40.txt", &d40}, {"depth160.txt", &d160},
      {"gravity.txt", &grav}, {"camera.txt", &cam},  {"odometry.txt", &odo}};
  for (const auto& [name, text] : files) {
    if (auto s = core::WriteFileAtomic((dir / name).string(), *text); !s.ok()) return s;
  }
  const core::PinholeIntrinsics& k = intrinsics_;
  if (auto s = core::WriteFileAtomic(
          (dir / "intrinsics.txt").string(),
          absl::StrCat(
              "# fx fy cx cy width height (pixels; pixel (0,0)'s outer corner is the origin)\n",
              FormatNumbers({k.fx, k.fy, k.cx, k.cy}, 6), " ", k.width, " ", k.height, "\n"));
      !s.ok()) {
    return s;
  }
  // map.png in F3Loc's mirrored frame (core/floorplan.h).
  return core::WriteF3LocMap(*map_, (dir / "map.png").string());
}

absl::Status WriteF3LocSplit(const std::string& root, const std::vector<std::string>& train,
                             const std::vector<std::string>& val,
                             const std::vector<std::string>& test) {
  std::string y;
  for (const auto& [key, list] :
       {std::pair{"train", &train}, std::pair{"val", &val}, std::pair{"test", &test}}) {
    absl::StrAppend(&y, key, ":", list->empty() ? " []\n" : "\n");
    for (const std::string& s : *list) absl::StrAppend(&y, "  - ", s, "\n");
  }
  if (auto s = MakeDirs(root); !s.ok()) return s;
  return core::WriteFileAtomic((fs::path(root) / "split.yaml").string(), y);
}

// ------------------------------------------------------------------ reader

absl::Status F3LocReadOptions::Validate() const { return limits.Validate(); }

absl::StatusOr<F3LocDatasetReader> F3LocDatasetReader::Open(const std::string& root) {
  F3LocDatasetReader r;
  r.root_ = root;
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    return absl::NotFoundError(absl::StrCat("F3Loc dataset root not found: ", root));
  const fs::path split = fs::path(root) / "split.yaml";
  if (fs::exists(split, ec)) {
    try {
      const YAML::Node y = YAML::LoadFile(split.string());
      for (const auto& [key, out] : {std::pair{"train", &r.train_}, std::pair{"val", &r.val_},
                                     std::pair{"test", &r.test_}}) {
        if (!y[key]) continue;
        if (!y[key].IsSequence())
          return absl::DataLossError(absl::StrCat(split.string(), ": '", key, "' is not a list"));
        for (const auto& n : y[key]) out->push_back(n.as<std::string>());
      }
    } catch (const YAML::Exception& e) {
      return absl::DataLossError(absl::StrCat(split.string(), ": ", e.what()));
    }
  } else {
    for (const auto& e : fs::directory_iterator(root, ec)) {
      if (e.is_directory() && fs::exists(e.path() / "poses.txt"))
        r.test_.push_back(e.path().filename().string());
    }
    std::sort(r.test_.begin(), r.test_.end());
  }
  std::set<std::string> seen;
  for (const auto* list : {&r.train_, &r.val_, &r.test_})
    for (const std::string& s : *list)
      if (seen.insert(s).second) r.scenes_.push_back(s);
  return r;
}

const std::vector<std::string>& F3LocDatasetReader::split(const std::string& which) const {
  if (which == "train") return train_;
  if (which == "val") return val_;
  if (which == "test") return test_;
  return empty_;
}

absl::StatusOr<F3LocScene> F3LocDatasetReader::LoadScene(const std::string& name,
                                                         const F3LocReadOptions& options) const {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (name.empty() || name.find("..") != std::string::npos || name.find('/') != std::string::npos)
    return absl::InvalidArgumentError(absl::StrCat("bad scene name '", name, "'"));
  F3LocScene scene;
  scene.name = name;
  const fs::path dir = fs::path(root_) / name;
  scene.path = dir.string();
  std::error_code ec;
  if (!fs::is_directory(dir / "rgb", ec))
    return absl::NotFoundError(absl::StrCat(scene.path, ": no rgb/ folder"));
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir / "rgb", ec)) {
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg")
      names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  auto poses = ReadNumberTable((dir / "poses.txt").string());
  if (!poses.ok()) return poses.status();
  if (poses->size() != names.size())
    return absl::DataLossError(
        absl::StrCat(scene.path, ": ", poses->size(), " poses but ", names.size(), " images"));
  auto optional_table = [&](const char* file, size_t cols,
                            std::vector<std::vector<double>>* out) -> absl::Status {
    if (!fs::exists(dir / file, ec)) return absl::OkStatus();
    auto t = ReadNumberTable((dir / file).string());
    if (!t.ok()) return t.status();
    if (t->size() != names.size())
      return absl::DataLossError(absl::StrCat(scene.path, "/", file, ": wrong number of lines"));
    for (const auto& row : *t)
      if (cols && row.size() != cols)
        return absl::DataLossError(
            absl::StrCat(scene.path, "/", file, ": expected ", cols, " numbers per line"));
    *out = std::move(*t);
    return absl::OkStatus();
  };
  std::vector<std::vector<double>> d40, d160, grav, cam, odo, intr;
  if (auto s = optional_table("depth40.txt", 40, &d40); !s.ok()) return s;
  if (auto s = optional_table("depth160.txt", 160, &d160); !s.ok()) return s;
  if (auto s = optional_table("gravity.txt", 3, &grav); !s.ok()) return s;
  if (auto s = optional_table("camera.txt", 3, &cam); !s.ok()) return s;
  if (auto s = optional_table("odometry.txt", 3, &odo); !s.ok()) return s;
  if (options.require_depth_columns && d40.empty())
    return absl::NotFoundError(absl::StrCat(scene.path, ": depth40.txt missing"));
  scene.intrinsics = GibsonIntrinsics();
  if (fs::exists(dir / "intrinsics.txt", ec)) {
    auto t = ReadNumberTable((dir / "intrinsics.txt").string());
    if (!t.ok()) return t.status();
    if (t->size() != 1 || (*t)[0].size() != 6)
      return absl::DataLossError(
          absl::StrCat(scene.path, "/intrinsics.txt: expected one line of 6 numbers"));
    const auto& v = (*t)[0];
    scene.intrinsics = {v[0], v[1], v[2], v[3], static_cast<int>(v[4]), static_cast<int>(v[5])};
    if (auto s = scene.intrinsics.Validate(); !s.ok()) return s;
    scene.intrinsics_from_file = true;
  }
  const bool has_depth = fs::is_directory(dir / "depth", ec);
  for (size_t i = 0; i < names.size(); ++i) {
    F3LocFrame f;
    const std::string stem = fs::path(names[i]).stem().string();
    f.name = stem;
    const size_t dash = stem.find('-');
    try {
      f.chunk = std::stoi(stem.substr(0, dash));
      if (dash != std::string::npos) f.view = std::stoi(stem.substr(dash + 1));
    } catch (...) {
      f.chunk = static_cast<int>(i);
    }
    f.rgb_path = (dir / "rgb" / names[i]).string();
    if (has_depth && fs::exists(dir / "depth" / (stem + ".png"), ec))
      f.depth_path = (dir / "depth" / (stem + ".png")).string();
    const auto& p = (*poses)[i];
    if (p.size() < 3)
      return absl::DataLossError(
          absl::StrCat(scene.path, "/poses.txt: line ", i + 1, " needs x y yaw"));
    f.pose = WorldFromF3LocPose({p[0], p[1], p[2]});
    if (!d40.empty()) f.depth40 = d40[i];
    if (!d160.empty()) f.depth160 = d160[i];
    if (!grav.empty()) f.gravity = Eigen::Vector3d(grav[i][0], grav[i][1], grav[i][2]);
    if (!cam.empty()) f.camera_height = cam[i][0], f.roll = cam[i][1], f.pitch = cam[i][2];
    if (!odo.empty()) f.odometry = WorldFromF3LocPose({odo[i][0], odo[i][1], odo[i][2]});
    scene.frames.push_back(std::move(f));
  }
  if (options.load_map) {
    auto fp = core::LoadF3LocMap((dir / "map.png").string(), options.limits);
    if (!fp.ok()) return fp.status();
    scene.map = std::make_shared<const core::Floorplan>(std::move(*fp));
  }
  return scene;
}

absl::StatusOr<cv::Mat> F3LocScene::ReadRgb(size_t i) const {
  if (i >= frames.size())
    return absl::OutOfRangeError("F3LocScene::ReadRgb: frame index out of range");
  return ReadImage(frames[i].rgb_path, cv::IMREAD_COLOR);
}

absl::StatusOr<cv::Mat> F3LocScene::ReadDepth(size_t i) const {
  if (i >= frames.size())
    return absl::OutOfRangeError("F3LocScene::ReadDepth: frame index out of range");
  if (frames[i].depth_path.empty())
    return absl::NotFoundError(absl::StrCat(name, ": no depth image for ", frames[i].name));
  auto d = ReadImage(frames[i].depth_path, cv::IMREAD_UNCHANGED);
  if (d.ok() && d->type() != CV_16UC1)
    return absl::DataLossError(absl::StrCat(frames[i].depth_path, ": not 16-bit"));
  return d;
}

}  // namespace floc::sim
