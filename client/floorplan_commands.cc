// floc floorplan upload | list | get | delete (see commands.h).
#include <cstdio>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "client/commands.h"
#include "core/file_util.h"

namespace floc::client {
namespace {

void PrintFloorplan(const v1::FloorplanInfo& f) {
  std::printf(
      "%s  version=%s  %.1f x %.1f m  res=%.3f m  cells=%lld free=%lld table=%.1f MiB  "
      "stored=%.1f MiB  build=%.0f ms%s%s  sessions=%d  owner=%s  name=\"%s\"\n",
      f.id().c_str(), f.version().substr(0, 16).c_str(), f.width_m(), f.height_m(),
      f.resolution_m(), static_cast<long long>(f.precompute().grid_cells()),
      static_cast<long long>(f.precompute().free_cells()), f.precompute().table_bytes() / 1048576.0,
      f.stored_bytes() / 1048576.0, f.precompute().build_ms(),
      f.precompute().loaded_from_cache() ? " (cached)" : "",
      f.approximate() ? "  approximate (plan-tolerant sessions)" : "", f.active_sessions(),
      f.owner().empty() ? "-" : f.owner().c_str(), f.display_name().c_str());
}

// A ROS map: the YAML and the image it names (relative to the YAML's folder).
absl::Status ReadRosMap(const std::string& yaml_path, std::string* yaml, std::string* image) {
  absl::StatusOr<std::string> y = core::ReadFile(yaml_path, 1 << 20);
  if (!y.ok()) return y.status();
  *yaml = *y;
  std::string image_name;
  for (absl::string_view line : absl::StrSplit(*yaml, '\n')) {
    line = absl::StripAsciiWhitespace(line);
    if (absl::ConsumePrefix(&line, "image:"))
      image_name = std::string(absl::StripAsciiWhitespace(line));
  }
  if (image_name.size() >= 2 && (image_name.front() == '"' || image_name.front() == '\'')) {
    image_name = image_name.substr(1, image_name.size() - 2);
  }
  if (image_name.empty()) return absl::InvalidArgumentError(yaml_path + " has no image: line");
  const size_t slash = yaml_path.rfind('/');
  const std::string dir = slash == std::string::npos ? "" : yaml_path.substr(0, slash + 1);
  absl::StatusOr<std::string> im =
      core::ReadFile(image_name.front() == '/' ? image_name : dir + image_name, 512 << 20);
  if (!im.ok()) return im.status();
  *image = *im;
  return absl::OkStatus();
}

}  // namespace

int Fail(const absl::Status& s) {
  std::fprintf(stderr, "floc: error: %s: %s\n", absl::StatusCodeToString(s.code()).c_str(),
               std::string(s.message()).c_str());
  return 1;
}

void AddUploadOptions(CLI::App* up, UploadArgs* a) {
  up->add_option("--id", a->id, "floorplan id ([a-z0-9][a-z0-9._-]*)")->required();
  up->add_option("--name", a->name, "display name");
  auto* o_ros =
      up->add_option("--ros-yaml", a->ros_yaml, "ROS map_server YAML (its image is read too)");
  auto* o_f3 = up->add_option("--f3loc-png", a->f3loc_png, "F3Loc map.png");
  auto* o_img = up->add_option("--image", a->image, "raw occupancy image (needs --resolution)");
  auto* o_dr = up->add_option("--drawing", a->drawing,
                              "raw architectural drawing (PNG, PGM, JPEG or PDF): the server "
                              "extracts the walls and crops it (needs --resolution; a PDF's "
                              "scale is read from its page or given with --pdf-scale; preview "
                              "with `floc floorplan import`)");
  o_ros->excludes(o_f3)->excludes(o_img)->excludes(o_dr);
  o_f3->excludes(o_img)->excludes(o_dr);
  o_img->excludes(o_dr);
  up->add_option("--resolution", a->resolution_m,
                 "raw image, drawing: metres per pixel; F3Loc map.png: metres per pixel if not "
                 "F3Loc's 0.01");
  up->add_option("--origin", a->origin,
                 "raw image, drawing: x,y,yaw of the lower-left corner (m, m, rad)");
  up->add_flag("--row0-bottom", a->row0_bottom, "raw image: row 0 is the bottom of the map");
  up->add_flag("--approximate", a->approximate,
               "the building may differ from this plan (an architect's drawing, an old "
               "revision): its sessions default to the plan-tolerant matching (docs/plans.md)");
  a->drawing_flags.AddTo(up);
}

int RunUpload(sdk::FlocClient& client, const UploadArgs& a) {
  v1::UploadMetadata meta;
  meta.set_id(a.id);
  meta.set_display_name(a.name.empty() ? a.id : a.name);
  meta.set_approximate(a.approximate);
  std::string image, yaml;
  if (!a.ros_yaml.empty()) {
    meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
    if (absl::Status s = ReadRosMap(a.ros_yaml, &yaml, &image); !s.ok()) return Fail(s);
  } else if (!a.f3loc_png.empty() || !a.image.empty() || !a.drawing.empty()) {
    const bool raw = !a.image.empty(), drawing = !a.drawing.empty();
    meta.set_format(raw       ? v1::FLOORPLAN_FORMAT_RAW_IMAGE
                    : drawing ? v1::FLOORPLAN_FORMAT_DRAWING
                              : v1::FLOORPLAN_FORMAT_F3LOC_PNG);
    absl::StatusOr<std::string> im = core::ReadFile(raw       ? a.image
                                                    : drawing ? a.drawing
                                                              : a.f3loc_png,
                                                    512 << 20);
    if (!im.ok()) return Fail(im.status());
    image = *im;
    meta.set_resolution_m(a.resolution_m);
    if (raw || drawing) {
      absl::StatusOr<core::Pose2> origin = ParsePose(a.origin, "--origin");
      if (!origin.ok()) {
        std::fprintf(stderr, "floc: %s\n", std::string(origin.status().message()).c_str());
        return 2;
      }
      meta.mutable_origin()->set_x_m(origin->x);
      meta.mutable_origin()->set_y_m(origin->y);
      meta.mutable_origin()->set_yaw_rad(origin->yaw);
      meta.set_row0_is_bottom(a.row0_bottom);
    }
    if (drawing) *meta.mutable_drawing() = a.drawing_flags.ToProto();
  } else {
    std::fprintf(stderr, "floc: give one of --ros-yaml, --f3loc-png, --image or --drawing\n");
    return 2;
  }
  absl::StatusOr<v1::UploadFloorplanResponse> r = client.UploadFloorplan(meta, image, yaml);
  if (!r.ok()) return Fail(r.status());
  std::printf("uploaded%s: ", r->unchanged() ? " (unchanged)" : "");
  PrintFloorplan(r->floorplan());
  PrintFloorplanCheck(r->floorplan());
  return 0;
}

int RunListFloorplans(sdk::FlocClient& client) {
  absl::StatusOr<v1::ListFloorplansResponse> r = client.ListFloorplans();
  if (!r.ok()) return Fail(r.status());
  for (const auto& f : r->floorplans()) PrintFloorplan(f);
  if (r->floorplans().empty()) std::printf("(no floorplans)\n");
  return 0;
}

int RunGetFloorplan(sdk::FlocClient& client, const std::string& id) {
  absl::StatusOr<v1::FloorplanInfo> r = client.GetFloorplan(id);
  if (!r.ok()) return Fail(r.status());
  PrintFloorplan(*r);
  PrintFloorplanCheck(*r);
  return 0;
}

int RunDeleteFloorplan(sdk::FlocClient& client, const std::string& id, bool force) {
  absl::StatusOr<v1::DeleteFloorplanResponse> r = client.DeleteFloorplan(id, force);
  if (!r.ok()) return Fail(r.status());
  std::printf("deleted %s (closed %d sessions)\n", id.c_str(), r->closed_sessions());
  return 0;
}

}  // namespace floc::client
