#include "sim/dataset_scannet.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "sim/io_util.h"

namespace floc::sim {
namespace fs = std::filesystem;

namespace {

std::string Matrix4Text(const Eigen::Matrix4d& m) {
  std::string s;
  for (int r = 0; r < 4; ++r)
    absl::StrAppend(&s, FormatNumbers({m(r, 0), m(r, 1), m(r, 2), m(r, 3)}, 8), "\n");
  return s;
}

absl::StatusOr<Eigen::Matrix4d> ReadMatrix4(const std::string& path) {
  auto t = ReadNumberTable(path);
  if (!t.ok()) return t.status();
  if (t->size() != 4) return absl::DataLossError(absl::StrCat(path, ": expected a 4x4 matrix"));
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    if ((*t)[r].size() != 4)
      return absl::DataLossError(absl::StrCat(path, ": expected a 4x4 matrix"));
    for (int c = 0; c < 4; ++c) m(r, c) = (*t)[r][c];
  }
  if (!m.allFinite()) return absl::DataLossError(absl::StrCat(path, ": non-finite entries"));
  return m;
}

Eigen::Matrix4d KMatrix(const core::PinholeIntrinsics& k) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = k.fx, m(1, 1) = k.fy, m(0, 2) = k.cx - 0.5, m(1, 2) = k.cy - 0.5;
  return m;
}

}  // namespace

absl::Status ScanNetWriterOptions::Validate() const {
  if (jpeg_quality < 50 || jpeg_quality > 100)
    return absl::InvalidArgumentError("ScanNetWriterOptions.jpeg_quality must be in [50, 100]");
  if (png_compression < 0 || png_compression > 9)
    return absl::InvalidArgumentError("ScanNetWriterOptions.png_compression must be in [0, 9]");
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<ScanNetScanWriter>> ScanNetScanWriter::Create(
    const std::string& dir, const core::PinholeIntrinsics& k, size_t n,
    const ScanNetWriterOptions& options) {
  if (auto s = options.Validate(); !s.ok()) return s;
  if (auto s = k.Validate(); !s.ok()) return s;
  for (const char* sub : {"color", "depth", "pose", "gravity", "intrinsic"})
    if (auto s = MakeDirs((fs::path(dir) / sub).string()); !s.ok()) return s;
  auto w = std::unique_ptr<ScanNetScanWriter>(new ScanNetScanWriter());
  w->dir_ = dir;
  w->intrinsics_ = k;
  w->options_ = options;
  w->num_frames_ = n;
  return w;
}

absl::Status ScanNetScanWriter::WriteFrame(size_t i, const FrameRecord& f) {
  if (i >= num_frames_)
    return absl::OutOfRangeError("ScanNetScanWriter::WriteFrame: index out of range");
  if (f.rgb.empty() || f.depth_mm.empty())
    return absl::InvalidArgumentError("ScanNetScanWriter::WriteFrame: needs rgb and depth");
  const fs::path d(dir_);
  const std::string idx = std::to_string(i);
  if (auto s =
          WriteImageAtomic((d / "color" / (idx + (options_.jpeg_color ? ".jpg" : ".png"))).string(),
                           f.rgb, options_.png_compression, options_.jpeg_quality);
      !s.ok()) {
    return s;
  }
  if (auto s = WriteImageAtomic((d / "depth" / (idx + ".png")).string(), f.depth_mm,
                                options_.png_compression);
      !s.ok())
    return s;
  if (auto s =
          core::WriteFileAtomic((d / "pose" / (idx + ".txt")).string(),
                                Matrix4Text(CameraToWorld(f.camera)), core::Durability::kNoSync);
      !s.ok()) {
    return s;
  }
  const Eigen::Vector3d g = GravityInCamera(f.camera);
  return core::WriteFileAtomic((d / "gravity" / (idx + ".txt")).string(),
                               FormatNumbers({g.x(), g.y(), g.z()}, 8) + "\n",
                               core::Durability::kNoSync);
}

absl::Status ScanNetScanWriter::Finish() {
  const fs::path d(dir_);
  const core::PinholeIntrinsics& k = intrinsics_;
  const std::string K = Matrix4Text(KMatrix(k)), I = Matrix4Text(Eigen::Matrix4d::Identity());
  for (const auto& [name, text] :
       {std::pair{"intrinsic_color.txt", &K}, std::pair{"intrinsic_depth.txt", &K},
        std::pair{"extrinsic_color.txt", &I}, std::pair{"extrinsic_depth.txt", &I}}) {
    if (auto s = core::WriteFileAtomic((d / "intrinsic" / name).string(), *text); !s.ok()) return s;
  }
  const std::string scan = d.filename().string();
  const std::string meta = absl::StrCat(
      "axisAlignment = 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n", "colorHeight = ", k.height, "\n",
      "colorWidth = ", k.width, "\n", "depthHeight = ", k.height, "\n", "depthWidth = ", k.width,
      "\n", "fx_color = ", FormatNumbers({k.fx}, 6), "\n", "fx_depth = ", FormatNumbers({k.fx}, 6),
      "\n", "fy_color = ", FormatNumbers({k.fy}, 6), "\n", "fy_depth = ", FormatNumbers({k.fy}, 6),
      "\n", "mx_color = ", FormatNumbers({k.cx - 0.5}, 6), "\n",
      "mx_depth = ", FormatNumbers({k.cx - 0.5}, 6), "\n",
      "my_color = ", FormatNumbers({k.cy - 0.5}, 6), "\n",
      "my_depth = ", FormatNumbers({k.cy - 0.5}, 6), "\n", "numColorFrames = ", num_frames_, "\n",
      "numDepthFrames = ", num_frames_, "\n", "numIMUmeasurements = 0\n",
      "sceneType = floc-synth\n");
  return core::WriteFileAtomic((d / (scan + ".txt")).string(), meta);
}

absl::StatusOr<ScanNetScanReader> ScanNetScanReader::Open(const std::string& dir) {
  ScanNetScanReader r;
  r.dir_ = dir;
  std::error_code ec;
  if (!fs::is_directory(fs::path(dir) / "pose", ec))
    return absl::NotFoundError(absl::StrCat(dir, ": no pose/ folder"));
  while (fs::exists(fs::path(dir) / "pose" / (std::to_string(r.num_frames_) + ".txt"), ec))
    ++r.num_frames_;
  if (r.num_frames_ == 0) return absl::NotFoundError(absl::StrCat(dir, ": no frames"));
  r.color_ext_ = fs::exists(fs::path(dir) / "color" / "0.jpg", ec) ? ".jpg" : ".png";
  auto K = ReadMatrix4((fs::path(dir) / "intrinsic" / "intrinsic_color.txt").string());
  if (!K.ok()) return K.status();
  auto first = ReadImage((fs::path(dir) / "depth" / "0.png").string(), cv::IMREAD_UNCHANGED);
  if (!first.ok()) return first.status();
  r.intrinsics_ = {(*K)(0, 0),       (*K)(1, 1),  (*K)(0, 2) + 0.5,
                   (*K)(1, 2) + 0.5, first->cols, first->rows};
  if (auto s = r.intrinsics_.Validate(); !s.ok()) return s;
  return r;
}

absl::StatusOr<Eigen::Matrix4d> ScanNetScanReader::ReadPose(size_t i) const {
  if (i >= num_frames_) return absl::OutOfRangeError("ScanNetScanReader: frame index out of range");
  return ReadMatrix4((fs::path(dir_) / "pose" / (std::to_string(i) + ".txt")).string());
}

absl::StatusOr<ScanNetFrame> ScanNetScanReader::ReadFrame(size_t i) const {
  if (i >= num_frames_) return absl::OutOfRangeError("ScanNetScanReader: frame index out of range");
  ScanNetFrame f;
  const fs::path d(dir_);
  const std::string idx = std::to_string(i);
  auto c = ReadImage((d / "color" / (idx + color_ext_)).string(), cv::IMREAD_COLOR);
  if (!c.ok()) return c.status();
  auto z = ReadImage((d / "depth" / (idx + ".png")).string(), cv::IMREAD_UNCHANGED);
  if (!z.ok()) return z.status();
  if (z->type() != CV_16UC1)
    return absl::DataLossError(absl::StrCat(dir_, ": depth ", idx, " is not 16-bit"));
  auto p = ReadPose(i);
  if (!p.ok()) return p.status();
  f.color = std::move(*c);
  f.depth_mm = std::move(*z);
  f.camera_to_world = *p;
  f.gravity = f.camera_to_world.topLeftCorner<3, 3>().transpose() * Eigen::Vector3d(0, 0, -1);
  std::error_code ec;
  if (fs::exists(d / "gravity" / (idx + ".txt"), ec)) {
    auto g = ReadNumberTable((d / "gravity" / (idx + ".txt")).string());
    if (!g.ok()) return g.status();
    if (g->size() != 1 || (*g)[0].size() != 3)
      return absl::DataLossError(absl::StrCat(dir_, ": bad gravity ", idx));
    f.gravity = Eigen::Vector3d((*g)[0][0], (*g)[0][1], (*g)[0][2]);
  }
  return f;
}

absl::StatusOr<std::vector<std::string>> ListScanNetScans(const std::string& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    return absl::NotFoundError(absl::StrCat("ScanNet root not found: ", root));
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(root, ec))
    if (e.is_directory() && fs::is_directory(e.path() / "pose"))
      out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// ---------------------------------------------------------------- points

absl::Status PointCloudOptions::Validate() const {
  if (!(spacing_m >= 0.005 && spacing_m <= 0.5))
    return absl::InvalidArgumentError("PointCloudOptions.spacing_m must be in [0.005, 0.5]");
  return absl::OkStatus();
}

absl::StatusOr<std::vector<SurfacePoint>> SampleSurfacePoints(const Scene& scene,
                                                              const core::Floorplan& map,
                                                              const PointCloudOptions& o) {
  if (auto s = o.Validate(); !s.ok()) return s;
  const double sp = o.spacing_m;
  const core::Pose2 to_map = map.world_from_map().Inverse();
  auto free_at = [&](double x, double y) {
    const Eigen::Vector2d m = to_map.Apply({x, y});
    return map.IsFree(static_cast<int>(std::floor(m.x() / map.resolution())),
                      static_cast<int>(std::floor(m.y() / map.resolution())));
  };
  std::vector<SurfacePoint> pts;
  auto emit = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& n, int32_t id) {
    SurfacePoint q;
    q.position = p;
    q.normal = n;
    q.surface_id = id;
    const Eigen::Vector3f a = SurfaceAlbedo(scene, id, p, n, static_cast<float>(sp));
    auto g8 = [](float v) {
      return static_cast<uint8_t>(
          std::lround(255.0 * std::pow(std::clamp(v, 0.0f, 1.0f), 1 / 2.2)));
    };
    q.r = g8(a.x()), q.g = g8(a.y()), q.b = g8(a.z());
    pts.push_back(q);
  };
  const float H = scene.ceiling;
  const Rect& bb = scene.building.bounds;
  // Floor and ceiling over free floor.
  for (double y = bb.y0 + sp / 2; y < bb.y1; y += sp) {
    for (double x = bb.x0 + sp / 2; x < bb.x1; x += sp) {
      if (!free_at(x, y)) continue;
      emit({static_cast<float>(x), static_cast<float>(y), 0.0f}, {0, 0, 1}, 1);
      if (o.ceiling) emit({static_cast<float>(x), static_cast<float>(y), H}, {0, 0, -1}, 2);
    }
  }
  // Box faces; wall faces only where they face free space.
  for (size_t i = 0; i < scene.boxes.size(); ++i) {
    const Box& b = scene.boxes[i];
    const bool wall = static_cast<int>(i) < scene.num_wall_boxes;
    const int32_t id = 3 + static_cast<int32_t>(i);
    for (int face = 0; face < 6; ++face) {
      const int axis = face / 2;
      const float sign = (face % 2) ? 1.0f : -1.0f;
      if (axis == 2 && (wall || (sign < 0 && b.lo.z() < 1e-3f)))
        continue;  // no wall tops, no bottoms on the floor
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = sign;
      const float c = sign > 0 ? b.hi[axis] : b.lo[axis];
      for (double s1 = b.lo[a1] + sp / 2; s1 < b.hi[a1]; s1 += sp) {
        for (double s2 = b.lo[a2] + sp / 2; s2 < b.hi[a2]; s2 += sp) {
          Eigen::Vector3f p;
          p[axis] = c, p[a1] = static_cast<float>(s1), p[a2] = static_cast<float>(s2);
          if (wall && !free_at(p.x() + 0.015 * n.x(), p.y() + 0.015 * n.y())) continue;
          emit(p, n, id);
        }
      }
    }
  }
  const int32_t base = 3 + static_cast<int32_t>(scene.boxes.size());
  for (size_t i = 0; i < scene.cylinders.size(); ++i) {
    const Cylinder& c = scene.cylinders[i];
    const int na = std::max(8, static_cast<int>(std::ceil(core::kTwoPi * c.r / sp)));
    for (int k = 0; k < na; ++k) {
      const float a = static_cast<float>(core::kTwoPi * (k + 0.5) / na);
      const Eigen::Vector3f n(std::cos(a), std::sin(a), 0);
      for (double z = c.z0 + sp / 2; z < c.z1; z += sp)
        emit({c.cx + c.r * n.x(), c.cy + c.r * n.y(), static_cast<float>(z)}, n,
             base + static_cast<int32_t>(i));
    }
    if (c.z1 < H - 1e-3f) {
      for (double y = c.cy - c.r + sp / 2; y < c.cy + c.r; y += sp)
        for (double x = c.cx - c.r + sp / 2; x < c.cx + c.r; x += sp)
          if ((x - c.cx) * (x - c.cx) + (y - c.cy) * (y - c.cy) <= c.r * c.r)
            emit({static_cast<float>(x), static_cast<float>(y), c.z1}, {0, 0, 1},
                 base + static_cast<int32_t>(i));
    }
  }
  return pts;
}

absl::Status WritePly(const std::string& path, const std::vector<SurfacePoint>& pts) {
  std::string out = absl::StrCat(
      "ply\nformat binary_little_endian 1.0\ncomment floc-synth surface samples; metres, world "
      "frame, z up\n",
      "element vertex ", pts.size(), "\n", "property float x\nproperty float y\nproperty float z\n",
      "property float nx\nproperty float ny\nproperty float nz\n",
      "property uchar red\nproperty uchar green\nproperty uchar blue\n",
      "property int surface\nend_header\n");
  const size_t header = out.size();
  constexpr size_t kRec = 6 * 4 + 3 + 4;
  out.resize(header + pts.size() * kRec);
  char* w = out.data() + header;
  static_assert(std::endian::native == std::endian::little,
                "PLY writer assumes a little-endian host");
  for (const SurfacePoint& p : pts) {
    const float f[6] = {p.position.x(), p.position.y(), p.position.z(),
                        p.normal.x(),   p.normal.y(),   p.normal.z()};
    std::memcpy(w, f, 24);
    w[24] = static_cast<char>(p.r), w[25] = static_cast<char>(p.g), w[26] = static_cast<char>(p.b);
    std::memcpy(w + 27, &p.surface_id, 4);
    w += kRec;
  }
  return core::WriteFileAtomic(path, out);
}

absl::StatusOr<std::vector<SurfacePoint>> ReadPly(const std::string& path) {
  auto bytes = core::ReadFile(path, int64_t{1} << 34);
  if (!bytes.ok()) return bytes.status();
  const std::string& s = *bytes;
  const size_t end = s.find("end_header\n");
  if (!absl::StartsWith(s, "ply\n") || end == std::string::npos)
    return absl::DataLossError(absl::StrCat(path, ": not a PLY file"));
  const std::string head = s.substr(0, end);
  const size_t v = head.find("element vertex ");
  if (v == std::string::npos || head.find("property int surface") == std::string::npos ||
      head.find("binary_little_endian") == std::string::npos) {
    return absl::DataLossError(absl::StrCat(path, ": not a floc-synth point cloud"));
  }
  const size_t n = std::stoull(head.substr(v + 15));
  constexpr size_t kRec = 31;
  const size_t body = end + 11;
  if (s.size() != body + n * kRec) return absl::DataLossError(absl::StrCat(path, ": truncated"));
  std::vector<SurfacePoint> pts(n);
  for (size_t i = 0; i < n; ++i) {
    const char* r = s.data() + body + i * kRec;
    float f[6];
    std::memcpy(f, r, 24);
    pts[i].position = {f[0], f[1], f[2]};
    pts[i].normal = {f[3], f[4], f[5]};
    pts[i].r = static_cast<uint8_t>(r[24]), pts[i].g = static_cast<uint8_t>(r[25]),
    pts[i].b = static_cast<uint8_t>(r[26]);
    std::memcpy(&pts[i].surface_id, r + 27, 4);
  }
  return pts;
}

}  // namespace floc::sim
