// The `floc floorplan import` command and the drawing options shared with
// `floc floorplan upload --drawing`: wall extraction from a raster drawing,
// run locally (no server), with a preview PNG and a report, so that a user
// sees what will be walls, free and unknown before uploading.
//
// Frames and units: metres, radians; world x right, y up, yaw CCW from +x;
// --origin is the pose of the sheet's lower-left corner in the world.
// Thread-safety: none needed (CLI).
#ifndef FLOC_CLIENT_FLOORPLAN_IMPORT_H_
#define FLOC_CLIENT_FLOORPLAN_IMPORT_H_

#include <CLI/CLI.hpp>
#include <string>

#include "absl/status/statusor.h"
#include "core/drawing_import.h"
#include "core/geometry.h"
#include "floc/v1/floorplan_admin.pb.h"

namespace floc::client {

// Drawing options as CLI flags (0 = automatic, as in the proto).
struct DrawingFlags {
  core::DrawingImportOverrides values;
  void AddTo(CLI::App* app);
  v1::DrawingImportOptions ToProto() const;
  core::DrawingImportOptions ToCore() const { return values.Resolve(); }  // as flocd resolves them
};

struct ImportArgs {
  std::string image;
  double resolution_m = 0;
  std::string origin = "0,0,0";
  std::string preview_png;  // optional
  std::string out_yaml;     // optional: also write the result as a ROS map (YAML + PNG)
  DrawingFlags drawing;
};
void AddImportOptions(CLI::App* cmd, ImportArgs* args);

// Parses "x,y,yaw".
absl::StatusOr<core::Pose2> ParsePose(const std::string& text, const std::string& flag);

// Runs the import and prints its report and the plausibility warnings.
// Returns the process exit code (0 ok, 1 import failed, 2 bad arguments).
int RunFloorplanImport(const ImportArgs& args);

// Prints a floorplan's plausibility warnings and its drawing import (if any)
// to stdout, one line each.
void PrintFloorplanCheck(const v1::FloorplanInfo& info);

}  // namespace floc::client

#endif  // FLOC_CLIENT_FLOORPLAN_IMPORT_H_
