#include "server/floorplan_registry.h"

#include <google/protobuf/util/json_util.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <random>
#include <utility>

#include "absl/container/flat_hash_set.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/drawing_import.h"
#include "core/drawing_sheet.h"
#include "core/file_util.h"
#include "core/floorplan_checks.h"
#include "core/image_io.h"
#include "core/localizer.h"
#include "server/conversions.h"
#include "server/options.h"

namespace floc::server {
namespace fs = std::filesystem;
namespace {

constexpr char kImageFile[] = "image.bin";
constexpr char kYamlFile[] = "map.yaml";
constexpr char kMetaFile[] = "meta.json";
constexpr char kCurrentFile[] = "CURRENT";

std::string RandomHex() {
  static absl::Mutex mu(absl::kConstInit);
  static std::mt19937_64 rng{std::random_device{}()};  // guarded by mu
  absl::MutexLock lock(&mu);
  return absl::StrCat(absl::Hex(rng(), absl::kZeroPad16));
}

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

bool IsHex64(const std::string& s) {
  if (s.size() != 64) return false;
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

void RemoveAllQuietly(const fs::path& p) {
  std::error_code ec;
  fs::remove_all(p, ec);
  if (ec) spdlog::warn("event=remove_failed path={} error=\"{}\"", p.string(), ec.message());
}

// Probes an image header and checks the pixel limit before any decoding.
absl::StatusOr<core::ImageHeader> CheckImageSize(const std::string& bytes,
                                                 const core::FloorplanLimits& limits) {
  absl::StatusOr<core::ImageHeader> header = core::ProbeImage(bytes);
  if (!header.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("floorplan image: ", header.status().message()));
  }
  const int64_t pixels = static_cast<int64_t>(header->width) * header->height;
  if (pixels > limits.max_pixels) {
    return absl::ResourceExhaustedError(
        absl::StrCat("floorplan image is ", header->width, "x", header->height, " = ", pixels,
                     " pixels, over limits.max_floorplan_pixels = ", limits.max_pixels));
  }
  return header;
}

double F3LocResolution(const v1::UploadMetadata& meta) {
  return meta.resolution_m() > 0 ? meta.resolution_m() : core::kF3LocMapResolution;
}

core::DrawingImportOptions DrawingOptionsFromProto(const v1::DrawingImportOptions& p) {
  return core::DrawingImportOverrides{.ink_threshold = p.ink_threshold(),
                                      .wall_stroke_px = p.wall_stroke_px(),
                                      .min_wall_extent_m = p.min_wall_extent_m(),
                                      .max_gap_m = p.max_gap_m(),
                                      .margin_m = p.margin_m(),
                                      .no_crop = p.no_crop(),
                                      .pdf_page = p.pdf_page(),
                                      .pdf_scale = p.pdf_scale()}
      .Resolve();
}

void ToProto(const core::DrawingImportReport& r, v1::DrawingImportReport* out) {
  out->set_sheet_width_px(r.sheet_width);
  out->set_sheet_height_px(r.sheet_height);
  out->set_paper_level(r.paper_level);
  out->set_ink_threshold(r.ink_threshold);
  out->set_wall_stroke_px(r.wall_stroke_px);
  out->set_wall_stroke_rule(r.wall_stroke_rule);
  out->set_removed_ink_fraction(r.ink_pixels > 0 ? static_cast<double>(r.removed_ink_pixels) /
                                                       static_cast<double>(r.ink_pixels)
                                                 : 0.0);
  out->set_crop_x_px(r.crop_x);
  out->set_crop_y_px(r.crop_y);
  out->set_crop_width_px(r.crop_width);
  out->set_crop_height_px(r.crop_height);
  out->set_outside_fraction(r.outside_fraction);
}

void ToProto(const core::DrawingSheet& sheet, int page, v1::DrawingImportReport* out) {
  out->set_pdf_page(page);
  out->set_pdf_pages(sheet.pdf_pages);
  out->set_pdf_dpi(sheet.dpi);
  out->set_pdf_page_width_mm(sheet.page_width_mm);
  out->set_pdf_page_height_mm(sheet.page_height_mm);
  out->set_pdf_scale(sheet.pdf_scale);
  out->set_pdf_scale_from_text(sheet.pdf_scale_from_text);
}

void ToProto(const core::PlausibilityReport& r, v1::FloorplanCheck* out) {
  for (const core::FloorplanWarning& w : r.warnings) {
    v1::FloorplanWarning* p = out->add_warnings();
    p->set_code(w.code);
    p->set_message(w.message);
  }
  out->set_free_fraction(r.free_fraction);
  out->set_door_openings(r.openings);
  out->set_median_opening_m(r.median_opening_m);
  out->set_estimated_resolution_m(r.estimated_resolution_m);
}

// Metres per pixel as the upload declares it (ROS: its YAML; F3Loc: 0.01
// unless the metadata says otherwise).
absl::StatusOr<double> DeclaredResolution(const v1::UploadMetadata& meta,
                                          const std::string& yaml_text) {
  switch (meta.format()) {
    case v1::FLOORPLAN_FORMAT_ROS_YAML:
      return core::RosMapResolution(yaml_text);
    case v1::FLOORPLAN_FORMAT_F3LOC_PNG:
      return F3LocResolution(meta);
    case v1::FLOORPLAN_FORMAT_RAW_IMAGE:
    case v1::FLOORPLAN_FORMAT_DRAWING:
      if (!(meta.resolution_m() > 0) || !std::isfinite(meta.resolution_m())) {
        return absl::InvalidArgumentError("metadata.resolution_m must be > 0 metres per pixel");
      }
      return meta.resolution_m();
    default:
      return absl::InvalidArgumentError("unknown floorplan format");
  }
}

// The upload metadata as stored in meta.json and the shared store.
std::string MetadataJson(const v1::UploadMetadata& meta) {
  std::string json;
  google::protobuf::util::JsonPrintOptions print;
  print.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(meta, &json, print);
  return json;
}

absl::Status WithContext(const absl::Status& s, const std::string& context) {
  if (s.ok()) return s;
  return absl::Status(s.code(), absl::StrCat(context, ": ", s.message()));
}

}  // namespace

absl::Status ValidateFloorplanId(const std::string& id) {
  auto lower_alnum = [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9'); };
  bool ok = !id.empty() && id.size() <= 64 && lower_alnum(id[0]);
  for (size_t i = 1; ok && i < id.size(); ++i) {
    ok = lower_alnum(id[i]) || id[i] == '.' || id[i] == '_' || id[i] == '-';
  }
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("floorplan id '", id.substr(0, 80), "' must match [a-z0-9][a-z0-9._-]{0,63}"));
  }
  return absl::OkStatus();
}

void ToProto(const FloorplanEntry& e, v1::FloorplanInfo* out) {
  out->set_id(e.id);
  out->set_display_name(e.display_name);
  out->set_approximate(e.approximate);
  out->set_version(e.version);
  out->set_format(e.format);
  out->set_width_m(e.floorplan->width_m());
  out->set_height_m(e.floorplan->height_m());
  out->set_resolution_m(e.floorplan->resolution());
  out->set_width_px(static_cast<uint32_t>(e.floorplan->width()));
  out->set_height_px(static_cast<uint32_t>(e.floorplan->height()));
  ToProto(e.floorplan->world_from_map(), out->mutable_world_from_map());
  *out->mutable_precompute() = e.precompute;
  *out->mutable_check() = e.check;
  if (e.format == v1::FLOORPLAN_FORMAT_DRAWING) *out->mutable_drawing_import() = e.drawing_import;
  out->set_created_unix_ms(e.created_unix_ms);
  out->set_owner(e.owner);
  out->set_stored_bytes(e.stored_bytes);
}

// ---------------------------------------------------------------- Upload

FloorplanRegistry::Upload::Upload(v1::UploadMetadata meta, std::string owner, std::string temp_dir)
    : meta_(std::move(meta)), owner_(std::move(owner)), temp_dir_(std::move(temp_dir)) {}

FloorplanRegistry::Upload::~Upload() {
  image_.close();
  yaml_.close();
  if (!committed_) RemoveAllQuietly(temp_dir_);
}

absl::Status FloorplanRegistry::Upload::Append(v1::UploadPart part, int64_t offset,
                                               const std::string& data) {
  std::ofstream* out = nullptr;
  int64_t* received = nullptr;
  int64_t declared = 0;
  const char* name = "";
  if (part == v1::UPLOAD_PART_IMAGE) {
    out = &image_, received = &image_received_, declared = meta_.image_bytes(), name = "image";
  } else if (part == v1::UPLOAD_PART_ROS_YAML && meta_.format() == v1::FLOORPLAN_FORMAT_ROS_YAML) {
    out = &yaml_, received = &yaml_received_, declared = meta_.yaml_bytes(), name = "yaml";
  } else {
    return absl::InvalidArgumentError(absl::StrCat("chunk.part ", v1::UploadPart_Name(part),
                                                   " is not expected for format ",
                                                   v1::FloorplanFormat_Name(meta_.format())));
  }
  if (data.empty()) return absl::InvalidArgumentError("chunk.data must not be empty");
  if (offset != *received) {
    return absl::InvalidArgumentError(absl::StrCat("chunk out of order: ", name, " offset ", offset,
                                                   " but ", *received, " bytes received so far"));
  }
  if (*received + static_cast<int64_t>(data.size()) > declared) {
    return absl::InvalidArgumentError(
        absl::StrCat("chunk overruns the declared ", name, " size of ", declared, " bytes"));
  }
  out->write(data.data(), static_cast<std::streamsize>(data.size()));
  if (!*out) return absl::InternalError(absl::StrCat("writing upload ", name, " failed"));
  *received += static_cast<int64_t>(data.size());
  return absl::OkStatus();
}

// ---------------------------------------------------------------- Registry

FloorplanRegistry::FloorplanRegistry(Options options, core::ThreadPool* compute)
    : options_(std::move(options)), compute_(compute) {}

absl::StatusOr<std::unique_ptr<FloorplanRegistry>> FloorplanRegistry::Open(
    const Options& options, core::ThreadPool* compute) {
  if (options.data_dir.empty()) return absl::InvalidArgumentError("data_dir must not be empty");
  if (absl::Status s = options.ray_table.Validate(); !s.ok()) return WithContext(s, "ray_table");
  std::error_code ec;
  for (const char* sub : {"tmp", "floorplans", "raytables"}) {
    fs::create_directories(fs::path(options.data_dir) / sub, ec);
    if (ec) {
      return absl::FailedPreconditionError(absl::StrCat(
          "cannot create ", (fs::path(options.data_dir) / sub).string(), ": ", ec.message()));
    }
  }
  auto registry = std::unique_ptr<FloorplanRegistry>(new FloorplanRegistry(options, compute));
  if (absl::Status s = registry->LoadAll(); !s.ok()) return s;
  if (options.shared != nullptr) {
    absl::StatusOr<SyncReport> sync = registry->SyncFromShared();
    if (!sync.ok()) return sync.status();
    spdlog::info(
        "event=registry_synced store={} floorplans={} installed={} removed={} migrated={} "
        "failed={}",
        options.shared->description(), registry->size(), sync->installed, sync->removed,
        sync->migrated, sync->failed);
  }
  return registry;
}

std::string FloorplanRegistry::IdDir(const std::string& id) const {
  return (fs::path(options_.data_dir) / "floorplans" / id).string();
}

absl::Status FloorplanRegistry::LoadAll() {
  std::error_code ec;
  // Leftovers of uploads (and deletes) interrupted by a crash.
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "tmp", ec)) {
    spdlog::info("event=drop_incomplete_upload path={}", e.path().string());
    RemoveAllQuietly(e.path());
  }
  std::vector<fs::path> id_dirs;
  for (const auto& e : fs::directory_iterator(fs::path(options_.data_dir) / "floorplans", ec)) {
    if (e.is_directory()) id_dirs.push_back(e.path());
  }
  if (ec) return absl::InternalError(absl::StrCat("listing floorplans: ", ec.message()));
  for (const fs::path& dir : id_dirs) {
    const std::string id = dir.filename().string();
    if (!ValidateFloorplanId(id).ok()) {
      spdlog::warn("event=skip_foreign_dir path={}", dir.string());
      continue;
    }
    absl::StatusOr<std::string> current = core::ReadFile((dir / kCurrentFile).string(), 256);
    std::string version = current.ok() ? std::string(absl::StripAsciiWhitespace(*current)) : "";
    if (!IsHex64(version) || !fs::is_directory(dir / version)) {
      spdlog::info("event=drop_incomplete_floorplan id={}", id);
      RemoveAllQuietly(dir);
      continue;
    }
    // Older versions: no session survives a restart, so nothing uses them.
    for (const auto& v : fs::directory_iterator(dir, ec)) {
      if (v.is_directory() && v.path().filename() != version) RemoveAllQuietly(v.path());
    }
    const fs::path vdir = dir / version;
    absl::StatusOr<std::string> meta_text = core::ReadFile((vdir / kMetaFile).string(), 1 << 20);
    nlohmann::json meta_json;
    v1::UploadMetadata meta;
    bool meta_ok = meta_text.ok();
    if (meta_ok) {
      meta_json = nlohmann::json::parse(*meta_text, nullptr, /*allow_exceptions=*/false);
      meta_ok =
          meta_json.is_object() && meta_json.contains("metadata") &&
          google::protobuf::util::JsonStringToMessage(meta_json["metadata"].dump(), &meta).ok();
    }
    if (!meta_ok) {
      spdlog::error("event=floorplan_meta_unreadable id={} version={}", id, version);
      continue;
    }
    absl::StatusOr<SourceFiles> src = ReadSources(meta.format(), vdir.string());
    absl::StatusOr<std::shared_ptr<FloorplanEntry>> entry =
        src.ok() ? Materialize(meta, *src, /*owner=*/nullptr) : src.status();
    if (!entry.ok()) {
      spdlog::error("event=floorplan_load_failed id={} error=\"{}\"", id,
                    entry.status().ToString());
      continue;
    }
    if ((*entry)->version != version) {
      spdlog::error("event=floorplan_hash_mismatch id={} expected={} got={}", id, version,
                    (*entry)->version);
      continue;
    }
    (*entry)->created_unix_ms = meta_json.value("created_unix_ms", int64_t{0});
    (*entry)->owner = meta_json.value("owner", std::string());
    (*entry)->generation = meta_json.value("generation", int64_t{0});
    spdlog::info("event=floorplan_loaded id={} version={} table_from_cache={}", id, version,
                 (*entry)->precompute.loaded_from_cache());
    absl::MutexLock lock(&mu_);
    entries_[id] = std::move(*entry);
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<FloorplanRegistry::Upload>> FloorplanRegistry::BeginUpload(
    const v1::UploadMetadata& meta, const std::string& owner) {
  if (absl::Status s = ValidateFloorplanId(meta.id()); !s.ok()) return s;
  if (meta.display_name().size() > 256) {
    return absl::InvalidArgumentError("metadata.display_name must be at most 256 bytes");
  }
  switch (meta.format()) {
    case v1::FLOORPLAN_FORMAT_ROS_YAML:
      if (meta.yaml_bytes() <= 0) {
        return absl::InvalidArgumentError("metadata.yaml_bytes must be > 0 for ROS_YAML");
      }
      break;
    case v1::FLOORPLAN_FORMAT_F3LOC_PNG:
      if (!std::isfinite(meta.resolution_m()) || meta.resolution_m() < 0) {
        return absl::InvalidArgumentError(
            "metadata.resolution_m must be 0 (F3Loc's 0.01) or > 0 for F3LOC_PNG");
      }
      break;
    case v1::FLOORPLAN_FORMAT_DRAWING:
      if (absl::Status s = DrawingOptionsFromProto(meta.drawing()).Validate(); !s.ok())
        return absl::InvalidArgumentError(absl::StrCat("metadata.", s.message()));
      [[fallthrough]];
    case v1::FLOORPLAN_FORMAT_RAW_IMAGE: {
      if (!std::isfinite(meta.resolution_m()) || meta.resolution_m() <= 0) {
        return absl::InvalidArgumentError(
            "metadata.resolution_m must be finite and > 0 for RAW_IMAGE and DRAWING");
      }
      if (absl::StatusOr<core::Pose2> p = Pose2FromProto(meta.origin(), "metadata.origin"); !p.ok())
        return p.status();
      break;
    }
    default:
      return absl::InvalidArgumentError(
          "metadata.format must be ROS_YAML, F3LOC_PNG, RAW_IMAGE or DRAWING");
  }
  if (meta.format() != v1::FLOORPLAN_FORMAT_ROS_YAML && meta.yaml_bytes() != 0) {
    return absl::InvalidArgumentError("metadata.yaml_bytes is only allowed with ROS_YAML");
  }
  if (meta.image_bytes() <= 0)
    return absl::InvalidArgumentError("metadata.image_bytes must be > 0");
  if (meta.image_bytes() + meta.yaml_bytes() > options_.max_upload_bytes) {
    return absl::ResourceExhaustedError(
        absl::StrCat("upload of ", meta.image_bytes() + meta.yaml_bytes(),
                     " bytes exceeds limits.max_upload_bytes = ", options_.max_upload_bytes));
  }
  // Early, on the declared sizes (the ray table is not known yet), so an
  // upload over quota is refused before its bytes are sent.
  if (absl::Status s = CheckQuota(owner, meta.id(), meta.image_bytes() + meta.yaml_bytes());
      !s.ok())
    return s;
  const fs::path dir = TempDir();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("creating ", dir.string(), ": ", ec.message()));
  auto upload = std::unique_ptr<Upload>(new Upload(meta, owner, dir.string()));
  upload->image_.open(dir / kImageFile, std::ios::binary | std::ios::trunc);
  if (meta.format() == v1::FLOORPLAN_FORMAT_ROS_YAML) {
    upload->yaml_.open(dir / kYamlFile, std::ios::binary | std::ios::trunc);
  }
  if (!upload->image_ || (meta.format() == v1::FLOORPLAN_FORMAT_ROS_YAML && !upload->yaml_)) {
    return absl::InternalError("cannot open upload files");
  }
  return upload;
}

absl::StatusOr<FloorplanRegistry::SourceFiles> FloorplanRegistry::ReadSources(
    v1::FloorplanFormat format, const std::string& dir) const {
  SourceFiles src;
  absl::StatusOr<std::string> image =
      core::ReadFile((fs::path(dir) / kImageFile).string(), options_.max_upload_bytes);
  if (!image.ok()) return WithContext(image.status(), "floorplan image");
  src.image = std::move(*image);
  if (format == v1::FLOORPLAN_FORMAT_ROS_YAML) {
    absl::StatusOr<std::string> yaml =
        core::ReadFile((fs::path(dir) / kYamlFile).string(), options_.max_upload_bytes);
    if (!yaml.ok()) return WithContext(yaml.status(), "floorplan yaml");
    src.yaml = std::move(*yaml);
  }
  return src;
}

absl::StatusOr<std::shared_ptr<FloorplanEntry>> FloorplanRegistry::Materialize(
    const v1::UploadMetadata& meta, const SourceFiles& src, const std::string* owner) {
  const bool drawing = meta.format() == v1::FLOORPLAN_FORMAT_DRAWING;
  // A PDF drawing has no raster header; DecodeDrawingSheet checks the pixel
  // limit from its page size before rendering.
  const bool pdf = drawing && core::IsPdf(src.image);
  absl::StatusOr<core::ImageHeader> header =
      pdf ? core::ImageHeader{} : CheckImageSize(src.image, options_.limits);
  if (!header.ok()) return header.status();
  // The precompute's cost is bounded from the header and the declared
  // resolution, before decoding: a small PNG of a huge free area must not
  // keep a worker busy for minutes.
  absl::StatusOr<double> resolution = DeclaredResolution(meta, src.yaml);
  if (!resolution.ok()) return resolution.status();
  // A drawing is cropped to its building first (the import is linear in the
  // sheet, which the pixel limit bounds), so its table cost is checked on
  // the result.
  if (!drawing) {
    if (absl::Status s =
            core::CheckRayTableCost(header->width, header->height, *resolution, options_.ray_table,
                                    options_.max_ray_table_cells, "limits.max_ray_table_cells");
        !s.ok())
      return s;
  }
  absl::StatusOr<core::Floorplan> fp = absl::InternalError("unreachable");
  v1::DrawingImportReport drawing_report;
  switch (meta.format()) {
    case v1::FLOORPLAN_FORMAT_ROS_YAML: {
      fp = core::ParseRosMap(src.yaml, src.image, options_.limits);
      break;
    }
    case v1::FLOORPLAN_FORMAT_F3LOC_PNG:
      fp = core::DecodeF3LocMap(src.image, options_.limits, F3LocResolution(meta));
      break;
    case v1::FLOORPLAN_FORMAT_DRAWING: {
      const core::DrawingImportOptions drawing_options = DrawingOptionsFromProto(meta.drawing());
      absl::StatusOr<core::DrawingSheet> sheet = core::DecodeDrawingSheet(
          src.image, meta.resolution_m(), drawing_options, options_.limits.max_pixels);
      if (!sheet.ok()) return WithContext(sheet.status(), "floorplan image");
      absl::StatusOr<core::ImportedDrawing> imported =
          core::ImportDrawing(sheet->grey, meta.resolution_m(), FromProto(meta.origin()),
                              drawing_options, options_.limits);
      if (!imported.ok()) return WithContext(imported.status(), "drawing import");
      ToProto(imported->report, &drawing_report);
      if (sheet->from_pdf) ToProto(*sheet, drawing_options.pdf_page, &drawing_report);
      const core::Floorplan& f = imported->floorplan;
      if (absl::Status s =
              core::CheckRayTableCost(f.width(), f.height(), f.resolution(), options_.ray_table,
                                      options_.max_ray_table_cells, "limits.max_ray_table_cells");
          !s.ok())
        return s;
      fp = std::move(imported->floorplan);
      break;
    }
    case v1::FLOORPLAN_FORMAT_RAW_IMAGE: {
      absl::StatusOr<cv::Mat> img =
          core::DecodeImage(src.image, options_.limits.max_pixels, cv::IMREAD_GRAYSCALE);
      if (!img.ok()) return WithContext(img.status(), "floorplan image");
      fp = core::Floorplan::FromImage(*img, meta.resolution_m(), FromProto(meta.origin()),
                                      /*row0_is_top=*/!meta.row0_is_bottom(), {}, options_.limits);
      break;
    }
    default:
      return absl::InvalidArgumentError("unknown floorplan format");
  }
  if (!fp.ok()) {
    // Parse failures are the client's input; keep the code core chose for
    // limits (ResourceExhausted/InvalidArgument) and name the stage.
    return WithContext(fp.status(), "floorplan does not parse");
  }
  // An approximate floorplan's sessions are plan-tolerant and match with the
  // table's pass-through layer too (core::PlanTolerantPreset): a second table
  // of the same size.
  const int64_t table_bytes = core::RayTable::MemoryBytesFor(*fp, options_.ray_table);
  const int64_t stored_bytes = static_cast<int64_t>(src.image.size() + src.yaml.size()) +
                               (meta.approximate() ? 2 : 1) * table_bytes;
  if (owner != nullptr) {
    // Before the table is built: its size is known from the parsed plan.
    if (absl::Status s = CheckQuota(*owner, meta.id(), stored_bytes); !s.ok()) return s;
  }
  auto entry = std::make_shared<FloorplanEntry>();
  entry->id = meta.id();
  entry->display_name = meta.display_name();
  entry->approximate = meta.approximate();
  entry->format = meta.format();
  entry->version = fp->content_hash();
  entry->drawing_import = std::move(drawing_report);
  ToProto(core::CheckPlausibility(*fp), &entry->check);
  auto floorplan = std::make_shared<const core::Floorplan>(std::move(*fp));
  const auto t0 = std::chrono::steady_clock::now();
  bool rebuilt = false;
  const std::string table_dir = (fs::path(options_.data_dir) / "raytables").string();
  absl::StatusOr<core::RayTable> table =
      core::RayTable::LoadOrBuild(*floorplan, options_.ray_table, table_dir, compute_, &rebuilt);
  if (!table.ok()) return WithContext(table.status(), "ray table");
  if (meta.approximate()) {
    if (absl::Status s = table->BuildPassThrough(*floorplan, core::PlanTolerantPreset::kPassWallM,
                                                 table_dir, compute_);
        !s.ok()) {
      return WithContext(s, "ray table's pass-through layer");
    }
  }
  const double build_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  absl::StatusOr<core::RayCaster> caster = core::RayCaster::Create(*floorplan);
  if (!caster.ok()) return WithContext(caster.status(), "ray caster");
  entry->caster = std::make_shared<const core::RayCaster>(std::move(*caster));
  entry->floorplan = std::move(floorplan);
  entry->table = std::make_shared<const core::RayTable>(std::move(*table));
  ToProto(options_.ray_table, entry->precompute.mutable_ray_table());
  entry->precompute.set_grid_cells(entry->table->num_cells());
  entry->precompute.set_free_cells(entry->table->num_free_cells());
  const core::RayTable* layer = entry->table->pass_through();
  entry->precompute.set_table_bytes(
      static_cast<int64_t>(entry->table->memory_bytes() + (layer ? layer->memory_bytes() : 0)));
  entry->precompute.set_build_ms(build_ms);
  entry->precompute.set_loaded_from_cache(!rebuilt);
  entry->stored_bytes = stored_bytes;
  return entry;
}

absl::StatusOr<std::shared_ptr<const FloorplanEntry>> FloorplanRegistry::Commit(
    std::unique_ptr<Upload> upload, bool* unchanged) {
  const v1::UploadMetadata& meta = upload->meta_;
  if (upload->image_received_ != meta.image_bytes()) {
    return absl::InvalidArgumentError(absl::StrCat("upload ended after ", upload->image_received_,
                                                   " of ", meta.image_bytes(), " image bytes"));
  }
  if (upload->yaml_received_ != meta.yaml_bytes()) {
    return absl::InvalidArgumentError(absl::StrCat("upload ended after ", upload->yaml_received_,
                                                   " of ", meta.yaml_bytes(), " yaml bytes"));
  }
  // close() on a stream that was never opened (no YAML part) sets failbit.
  const bool has_yaml = upload->yaml_.is_open();
  upload->image_.close();
  if (has_yaml) upload->yaml_.close();
  if (upload->image_.fail() || (has_yaml && upload->yaml_.fail())) {
    return absl::InternalError("closing upload files failed");
  }
  absl::StatusOr<SourceFiles> src = ReadSources(meta.format(), upload->temp_dir_);
  if (!src.ok()) return src.status();
  absl::StatusOr<std::shared_ptr<FloorplanEntry>> entry = Materialize(meta, *src, &upload->owner_);
  if (!entry.ok()) return entry.status();
  (*entry)->created_unix_ms = NowUnixMs();
  (*entry)->owner = upload->owner_;
  // With a store, publishing there and here is one step for SyncFromShared
  // (it never sees the store ahead of this replica's own commit).
  std::optional<absl::MutexLock> sync_lock;
  if (options_.shared != nullptr) sync_lock.emplace(&sync_mu_);
  if (options_.shared != nullptr) {
    // The store first: a version is current here only once every replica
    // can fetch it. Its quota check is the authoritative one (store-wide).
    StoredFloorplan stored;
    stored.id = meta.id();
    stored.version = (*entry)->version;
    stored.metadata_json = MetadataJson(meta);
    stored.image = std::move(src->image);
    stored.yaml = std::move(src->yaml);
    stored.owner = (*entry)->owner;
    stored.stored_bytes = (*entry)->stored_bytes;
    stored.created_unix_ms = (*entry)->created_unix_ms;
    absl::StatusOr<int64_t> generation = options_.shared->Publish(stored, Quota());
    if (!generation.ok()) return generation.status();
    (*entry)->generation = *generation;
  }
  bool moved = false;
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> published =
      PublishLocally(std::move(*entry), meta, upload->temp_dir_, &moved, unchanged);
  if (moved) upload->committed_ = true;
  return published;
}

absl::StatusOr<std::shared_ptr<const FloorplanEntry>> FloorplanRegistry::PublishLocally(
    std::shared_ptr<FloorplanEntry> entry, const v1::UploadMetadata& meta,
    const std::string& temp_dir, bool* moved, bool* unchanged) {
  nlohmann::json j;
  j["metadata"] = nlohmann::json::parse(MetadataJson(meta), nullptr, false);
  j["version"] = entry->version;
  j["created_unix_ms"] = entry->created_unix_ms;
  j["owner"] = entry->owner;
  j["generation"] = entry->generation;
  const std::string meta_text = j.dump(2);

  const fs::path id_dir = IdDir(meta.id());
  const fs::path final_dir = id_dir / entry->version;
  std::error_code ec;
  absl::MutexLock lock(&mu_);
  auto it = entries_.find(meta.id());
  if (options_.shared != nullptr) {
    // A sync may have installed a newer version while this one was being
    // published (or the other way round): the higher generation wins.
    if (it != entries_.end() && it->second->generation > entry->generation) {
      if (unchanged != nullptr) *unchanged = it->second->version == entry->version;
      return it->second;
    }
  } else if (absl::Status s = CheckQuotaLocked(entry->owner, meta.id(), entry->stored_bytes);
             !s.ok()) {
    // The authoritative local check: concurrent uploads of one owner each
    // passed the earlier ones against the state before the others published.
    return s;
  }
  fs::create_directories(id_dir, ec);
  if (ec)
    return absl::InternalError(absl::StrCat("creating ", id_dir.string(), ": ", ec.message()));
  if (fs::is_directory(final_dir)) {
    // Same content again: refresh the metadata in place (atomic), drop the temp copy.
    if (absl::Status s = core::WriteFileAtomic((final_dir / kMetaFile).string(), meta_text);
        !s.ok())
      return s;
  } else {
    if (absl::Status s =
            core::WriteFileAtomic((fs::path(temp_dir) / kMetaFile).string(), meta_text);
        !s.ok())
      return s;
    fs::rename(temp_dir, final_dir, ec);
    if (ec)
      return absl::InternalError(
          absl::StrCat("publishing ", final_dir.string(), ": ", ec.message()));
    *moved = true;
  }
  // The version becomes current only with this atomic write: a crash before
  // it leaves the previous state (and the orphan version is removed on start).
  if (absl::Status s =
          core::WriteFileAtomic((id_dir / kCurrentFile).string(), entry->version + "\n");
      !s.ok())
    return s;
  const bool same = it != entries_.end() && it->second->version == entry->version;
  if (unchanged != nullptr) *unchanged = same;
  if (it != entries_.end() && !same) {
    // Running sessions hold the old entry in memory; its files can go.
    RemoveAllQuietly(id_dir / it->second->version);
  }
  std::shared_ptr<const FloorplanEntry> published = std::move(entry);
  entries_[meta.id()] = published;
  return published;
}

absl::StatusOr<std::shared_ptr<const FloorplanEntry>> FloorplanRegistry::Get(
    const std::string& id) const {
  if (absl::Status s = ValidateFloorplanId(id); !s.ok()) return s;
  absl::MutexLock lock(&mu_);
  auto it = entries_.find(id);
  if (it == entries_.end())
    return absl::NotFoundError(absl::StrCat("floorplan '", id, "' not found"));
  return it->second;
}

std::vector<std::shared_ptr<const FloorplanEntry>> FloorplanRegistry::List() const {
  std::vector<std::shared_ptr<const FloorplanEntry>> out;
  {
    absl::MutexLock lock(&mu_);
    for (const auto& [id, e] : entries_) out.push_back(e);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a->id < b->id; });
  return out;
}

absl::Status FloorplanRegistry::Delete(const std::string& id) {
  if (absl::Status s = ValidateFloorplanId(id); !s.ok()) return s;
  // With a store, the store first; a NotFound there (deleted elsewhere, not
  // yet synced here) still removes the local copy. NotFound only when
  // neither held it.
  std::optional<absl::MutexLock> sync_lock;
  absl::Status in_store = absl::OkStatus();
  if (options_.shared != nullptr) {
    sync_lock.emplace(&sync_mu_);
    in_store = options_.shared->Delete(id);
    if (!in_store.ok() && !absl::IsNotFound(in_store)) return in_store;
  }
  absl::MutexLock lock(&mu_);
  if (!entries_.contains(id)) {
    if (options_.shared != nullptr && in_store.ok()) return absl::OkStatus();
    return absl::NotFoundError(absl::StrCat("floorplan '", id, "' not found"));
  }
  return RemoveLocked(id);
}

absl::Status FloorplanRegistry::CheckQuota(const std::string& owner, const std::string& id,
                                           int64_t stored_bytes) const {
  absl::MutexLock lock(&mu_);
  return CheckQuotaLocked(owner, id, stored_bytes);
}

absl::Status FloorplanRegistry::CheckQuotaLocked(const std::string& owner, const std::string& id,
                                                 int64_t stored_bytes) const {
  const OwnerQuota quota = Quota();
  if (quota.max_floorplans == 0 && quota.max_bytes == 0) return absl::OkStatus();
  std::vector<OwnerHolding> holdings;
  for (const auto& [eid, e] : entries_) {
    if (e->owner == owner) holdings.push_back({eid, e->stored_bytes});
  }
  return CheckOwnerQuota(holdings, id, stored_bytes, quota);
}

std::string FloorplanRegistry::TempDir() const {
  return (fs::path(options_.data_dir) / "tmp" / ("upload-" + RandomHex())).string();
}

void FloorplanRegistry::RemoveLocally(const std::string& id) {
  absl::MutexLock lock(&mu_);
  if (!entries_.contains(id)) return;
  if (absl::Status s = RemoveLocked(id); !s.ok()) {
    spdlog::warn("event=floorplan_remove_failed id={} error=\"{}\"", id, s.ToString());
  }
}

absl::Status FloorplanRegistry::RemoveLocked(const std::string& id) {
  // Move the directory out of floorplans/ in one rename (a crash after it
  // leaves only a tmp/ leftover, dropped on start), then remove it.
  const fs::path trash = fs::path(options_.data_dir) / "tmp" / ("deleted-" + RandomHex());
  std::error_code ec;
  fs::rename(IdDir(id), trash, ec);
  if (ec) return absl::InternalError(absl::StrCat("deleting floorplan '", id, "': ", ec.message()));
  entries_.erase(id);
  RemoveAllQuietly(trash);
  return absl::OkStatus();
}

absl::Status FloorplanRegistry::InstallFromShared(const std::string& id) {
  absl::StatusOr<StoredFloorplan> fp = options_.shared->Fetch(id);
  if (!fp.ok()) return fp.status();
  v1::UploadMetadata meta;
  if (!google::protobuf::util::JsonStringToMessage(fp->metadata_json, &meta).ok() ||
      meta.id() != id) {
    return absl::DataLossError(absl::StrCat("shared floorplan '", id, "': unreadable metadata"));
  }
  const std::string dir = TempDir();
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::InternalError(absl::StrCat("creating ", dir, ": ", ec.message()));
  struct Cleanup {
    std::string dir;
    bool keep = false;
    ~Cleanup() {
      if (!keep) RemoveAllQuietly(dir);
    }
  } cleanup{dir};
  if (absl::Status s = core::WriteFileAtomic((fs::path(dir) / kImageFile).string(), fp->image);
      !s.ok())
    return s;
  if (meta.format() == v1::FLOORPLAN_FORMAT_ROS_YAML) {
    if (absl::Status s = core::WriteFileAtomic((fs::path(dir) / kYamlFile).string(), fp->yaml);
        !s.ok())
      return s;
  }
  // Re-parsed and re-hashed here: a replica serves only what it verified.
  absl::StatusOr<std::shared_ptr<FloorplanEntry>> entry =
      Materialize(meta, SourceFiles{std::move(fp->image), std::move(fp->yaml)}, nullptr);
  if (!entry.ok()) return entry.status();
  if ((*entry)->version != fp->version) {
    return absl::DataLossError(absl::StrCat("shared floorplan '", id, "' hashes to ",
                                            (*entry)->version, ", not its version ", fp->version));
  }
  (*entry)->owner = fp->owner;
  (*entry)->created_unix_ms = fp->created_unix_ms;
  (*entry)->generation = fp->generation;
  bool moved = false;
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> published =
      PublishLocally(std::move(*entry), meta, dir, &moved, nullptr);
  cleanup.keep = moved;
  return published.status();
}

absl::StatusOr<SyncReport> FloorplanRegistry::SyncFromShared() {
  if (options_.shared == nullptr) {
    return absl::FailedPreconditionError("no shared registry configured");
  }
  // Commits and deletes here hold this too, so the listing is never behind
  // what this replica has made current.
  absl::MutexLock sync_lock(&sync_mu_);
  absl::StatusOr<std::vector<StoredHead>> heads = options_.shared->ListHeads();
  if (!heads.ok()) return heads.status();
  SyncReport report;
  absl::flat_hash_set<std::string> stored;
  for (const StoredHead& h : *heads) {
    stored.insert(h.id);
    absl::StatusOr<std::shared_ptr<const FloorplanEntry>> local = Get(h.id);
    if (local.ok() && (*local)->version == h.version && (*local)->generation >= h.generation) {
      continue;
    }
    if (absl::Status s = InstallFromShared(h.id); s.ok()) {
      ++report.installed;
    } else if (!absl::IsNotFound(s)) {  // NotFound: deleted since the listing
      ++report.failed;
      spdlog::error("event=registry_sync_failed id={} error=\"{}\"", h.id, s.ToString());
    }
  }
  for (const std::shared_ptr<const FloorplanEntry>& e : List()) {
    if (stored.contains(e->id)) continue;
    if (e->generation == 0) {
      // Never in a store: uploaded while data_dir alone was the registry.
      // Moved into the store rather than dropped, so switching a replica
      // to a shared registry loses nothing.
      if (absl::Status s = MigrateToShared(*e); s.ok()) {
        ++report.migrated;
        spdlog::info("event=floorplan_migrated_to_shared id={} version={}", e->id, e->version);
      } else {
        ++report.failed;
        spdlog::error("event=floorplan_migration_failed id={} kept=local error=\"{}\"", e->id,
                      s.ToString());
      }
      continue;
    }
    RemoveLocally(e->id);
    ++report.removed;
  }
  return report;
}

absl::Status FloorplanRegistry::MigrateToShared(const FloorplanEntry& entry) {
  const fs::path vdir = fs::path(IdDir(entry.id)) / entry.version;
  absl::StatusOr<std::string> meta_text = core::ReadFile((vdir / kMetaFile).string(), 1 << 20);
  if (!meta_text.ok()) return meta_text.status();
  nlohmann::json j = nlohmann::json::parse(*meta_text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("metadata")) {
    return absl::DataLossError(absl::StrCat("unreadable ", (vdir / kMetaFile).string()));
  }
  StoredFloorplan stored;
  stored.id = entry.id;
  stored.version = entry.version;
  stored.metadata_json = j["metadata"].dump();
  absl::StatusOr<SourceFiles> src = ReadSources(entry.format, vdir.string());
  if (!src.ok()) return src.status();
  stored.image = std::move(src->image);
  stored.yaml = std::move(src->yaml);
  stored.owner = entry.owner;
  stored.stored_bytes = entry.stored_bytes;
  stored.created_unix_ms = entry.created_unix_ms;
  // Existing holdings are not judged against quotas (as at a restart).
  absl::StatusOr<int64_t> generation = options_.shared->Publish(stored, OwnerQuota{});
  if (!generation.ok()) return generation.status();
  // Installed back from the store: the same content, now with its generation.
  return InstallFromShared(entry.id);
}

int FloorplanRegistry::size() const {
  absl::MutexLock lock(&mu_);
  return static_cast<int>(entries_.size());
}

}  // namespace floc::server
