// Writes the seed corpus of every fuzz target (tests/fuzz/corpus/<target>/):
// one valid input per parser path, so fuzzing starts from inputs that reach
// deep code. Run once when a target or a format changes and commit the
// output.
// Usage: floc_fuzz_seeds CORPUS_DIR
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/drawing_import.h"
#include "core/drawing_sheet.h"
#include "core/file_util.h"
#include "core/gravity.h"
#include "core/image_io.h"
#include "core/testing/pdf_writer.h"
#include "floc/v1/localization.pb.h"
#include "floc/v1/resume.pb.h"
#include "server/resume_token.h"
#include "tests/fuzz/fuzz_fixtures.h"

namespace {

namespace fs = std::filesystem;
using floc::core::WriteFileAtomic;

bool Write(const fs::path& dir, const std::string& name, char selector, const std::string& body) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  // Byte 0 selects the target's parser path (see each fuzz_*.cc).
  const absl::Status s = WriteFileAtomic((dir / name).string(), std::string(1, selector) + body);
  if (!s.ok()) std::fprintf(stderr, "seeds: %s\n", std::string(s.message()).c_str());
  return s.ok();
}

std::string Png(const cv::Mat& m) { return *floc::core::EncodePng(m); }

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: floc_fuzz_seeds CORPUS_DIR\n");
    return 2;
  }
  const fs::path root = argv[1];
  const floc::core::Floorplan plan = floc::fuzz::TinyFloorplan();
  bool ok = true;

  // floorplan: ROS (yaml \0 pgm), F3Loc PNG, raw drawing.
  const fs::path tmp = fs::temp_directory_path() / "floc-fuzz-seeds";
  fs::create_directories(tmp);
  ok &= floc::core::WriteRosMap(plan, (tmp / "map.yaml").string(), "map.pgm").ok();
  const std::string yaml = *floc::core::ReadFile((tmp / "map.yaml").string(), 1 << 20);
  const std::string pgm = *floc::core::ReadFile((tmp / "map.pgm").string(), 1 << 20);
  fs::remove_all(tmp);
  ok &= Write(root / "floorplan", "ros", 0, yaml + std::string(1, '\0') + pgm);
  cv::Mat f3(60, 80, CV_8UC1, cv::Scalar(255));
  cv::rectangle(f3, {0, 0}, {79, 59}, cv::Scalar(0), 2);
  cv::rectangle(f3, {30, 20}, {40, 30}, cv::Scalar(0), cv::FILLED);
  ok &= Write(root / "floorplan", "f3loc", 1, Png(f3));
  cv::Mat sheet(100, 120, CV_8UC1, cv::Scalar(255));
  cv::rectangle(sheet, {10, 10}, {110, 90}, cv::Scalar(0), 3);
  cv::line(sheet, {60, 10}, {60, 50}, cv::Scalar(140), 2);
  ok &= Write(root / "floorplan", "drawing", 2, Png(sheet));
  // A 1:20 vector PDF of a 2 x 2 m room (paper 100 x 100 mm, 10 mm = 0.2 m
  // walls: 4 px at 10.16 dpi) and a thin grid line through it.
  floc::core::testing::PdfPage pdf_page;
  pdf_page.width_mm = pdf_page.height_mm = 120;
  pdf_page.rects = {{10, 10, 100, 10}, {10, 100, 100, 10}, {10, 10, 10, 100}, {100, 10, 10, 100}};
  pdf_page.lines = {{5, 60, 115, 60, 0.3}};
  const std::string pdf = floc::core::testing::MakeTestPdf({pdf_page});
  ok &= Write(root / "floorplan", "drawing-pdf", 2, pdf);

  // ray_table: a valid cache file of the tiny floorplan.
  absl::StatusOr<floc::core::RayTable> table =
      floc::core::RayTable::Build(plan, floc::fuzz::TinyTableOptions());
  const fs::path table_path = root / "ray_table" / "tiny";
  fs::create_directories(table_path.parent_path());
  ok &= table.ok() && table->Save(table_path.string()).ok();

  // frame_decode: 16-bit depth PNG, raw float depth, RGB PNG and JPEG.
  const floc::core::PinholeIntrinsics k = floc::fuzz::FuzzCamera();
  cv::Mat depth_mm(k.height, k.width, CV_16UC1, cv::Scalar(1500));
  depth_mm(cv::Rect(0, 0, k.width / 2, k.height)).setTo(2500);
  ok &= Write(root / "frame_decode", "depth-png", 0, Png(depth_mm));
  cv::Mat depth_m;
  depth_mm.convertTo(depth_m, CV_32F, 1e-3);
  ok &= Write(root / "frame_decode", "depth-raw", 1,
              std::string(reinterpret_cast<const char*>(depth_m.data), depth_m.total() * 4));
  cv::Mat rgb(k.height, k.width, CV_8UC3, cv::Scalar(40, 120, 200));
  ok &= Write(root / "frame_decode", "rgb-png", 2, Png(rgb));
  std::vector<uchar> jpeg;
  cv::imencode(".jpg", rgb, jpeg);
  ok &= Write(root / "frame_decode", "rgb-jpeg", 2, std::string(jpeg.begin(), jpeg.end()));

  // proto: frames of each observation, and a CreateSessionRequest.
  floc::v1::Frame frame;
  frame.set_session_id("s-1");
  frame.set_sequence(3);
  frame.set_timestamp_s(0.5);
  frame.mutable_gravity()->set_y(1.0);
  frame.mutable_relative_pose()->mutable_rotation()->set_w(1.0);
  frame.mutable_relative_pose()->mutable_translation_m()->set_z(0.2);
  floc::v1::Frame depth_frame = frame;
  depth_frame.mutable_depth()->set_encoding(floc::v1::DepthImage::ENCODING_PNG16_MM);
  depth_frame.mutable_depth()->set_data(Png(depth_mm));
  ok &= Write(root / "proto", "frame-depth", 0, depth_frame.SerializeAsString());
  floc::v1::Frame raw_frame = frame;
  raw_frame.mutable_depth()->set_encoding(floc::v1::DepthImage::ENCODING_RAW_FLOAT32);
  raw_frame.mutable_depth()->set_width(k.width);
  raw_frame.mutable_depth()->set_height(k.height);
  raw_frame.mutable_depth()->set_data(
      std::string(reinterpret_cast<const char*>(depth_m.data), depth_m.total() * 4));
  ok &= Write(root / "proto", "frame-raw", 0, raw_frame.SerializeAsString());
  floc::v1::Frame rays_frame = frame;
  for (int i = 0; i < 5; ++i) {
    rays_frame.mutable_rays()->add_bearings_rad(-0.4 + 0.2 * i);
    rays_frame.mutable_rays()->add_ranges_m(1.0 + 0.1 * i);
  }
  ok &= Write(root / "proto", "frame-rays", 0, rays_frame.SerializeAsString());
  floc::v1::Frame rgb_frame = frame;
  rgb_frame.mutable_rgb()->set_data(std::string(jpeg.begin(), jpeg.end()));
  ok &= Write(root / "proto", "frame-rgb", 0, rgb_frame.SerializeAsString());
  floc::v1::CreateSessionRequest request;
  request.set_floorplan_id("plan");
  request.set_observation_kind(floc::v1::OBSERVATION_KIND_DEPTH);
  floc::v1::CameraIntrinsics* in = request.mutable_intrinsics();
  in->set_fx(k.fx), in->set_fy(k.fy), in->set_cx(k.cx), in->set_cy(k.cy);
  in->set_width(k.width), in->set_height(k.height);
  request.mutable_initial_pose()->mutable_pose()->set_x_m(1.0);
  request.mutable_initial_pose()->set_sigma_xy_m(0.5);
  request.mutable_initial_pose()->set_sigma_yaw_rad(0.3);
  ok &= Write(root / "proto", "create-session", 1, request.SerializeAsString());
  // Resume: a state as a server signs it, and a request carrying a token of
  // it under the fuzz key (the target verifies with the same key).
  floc::v1::ResumeState state;
  state.set_session_id("s-0123456789abcdef0123456789abcdef");
  state.set_floorplan_id("plan");
  state.set_floorplan_version(std::string(64, 'a'));
  state.mutable_pose()->set_x_m(1.0);
  state.set_sigma_xy_m(0.3);
  state.set_sigma_yaw_rad(0.1);
  state.set_sequence(7);
  state.set_issued_unix_ms(floc::fuzz::kFuzzNowUnixMs - 1000);
  state.set_gravity_y(1.0);
  ok &= Write(root / "proto", "resume-state", 3, state.SerializeAsString());
  auto signer = floc::server::ResumeSigner::FromKey(floc::fuzz::FuzzResumeKey());
  floc::v1::CreateSessionRequest resumed = request;
  resumed.clear_floorplan_id();
  resumed.clear_initial_pose();
  resumed.set_resume_token(signer.ok() ? (*signer)->SignSerialized(state.SerializeAsString()) : "");
  ok &= signer.ok() && Write(root / "proto", "create-resumed", 2, resumed.SerializeAsString());
  // The seeds must pass the parsers they are for, or fuzzing starts shallow.
  floc::core::FloorplanLimits limits;
  limits.max_pixels = 1 << 16;
  limits.max_extent_m = 100.0;
  const auto check = [&ok](const absl::Status& s, const char* what) {
    if (!s.ok())
      std::fprintf(stderr, "seeds: %s does not parse: %s\n", what,
                   std::string(s.message()).c_str());
    ok &= s.ok();
  };
  check(floc::core::ParseRosMap(yaml, pgm, limits).status(), "ros");
  check(floc::core::DecodeF3LocMap(Png(f3), limits).status(), "f3loc");
  check(floc::core::ImportDrawing(sheet, 0.05, floc::core::Pose2{}, {}, limits).status(),
        "drawing");
  {
    const floc::core::DrawingImportOptions options = floc::fuzz::FuzzDrawingOptions();
    absl::StatusOr<floc::core::DrawingSheet> rendered = floc::core::DecodeDrawingSheet(
        pdf, floc::fuzz::kFuzzDrawingResolutionM, options, floc::fuzz::kFuzzDrawingMaxPixels);
    check(rendered.ok()
              ? floc::core::ImportDrawing(rendered->grey, floc::fuzz::kFuzzDrawingResolutionM,
                                          floc::core::Pose2{}, options, limits)
                    .status()
              : rendered.status(),
          "drawing-pdf");
  }
  check(floc::core::RayTable::Load(table_path.string(), plan.content_hash(),
                                   floc::fuzz::TinyTableOptions())
            .status(),
        "ray table");
  check(floc::core::RaysFromDepthImage(depth_mm, k, Eigen::Vector3d(0.05, 0.99, 0.1).normalized(),
                                       floc::core::DefaultMatchingBearings(k))
            .status(),
        "depth");
  std::printf("seeds: %s\n", ok ? "written" : "FAILED");
  return ok ? 0 : 1;
}
