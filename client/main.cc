// floc: command-line client for flocd.
//   floc [--server host:port] [--timeout s] [--tls-ca ca.pem [--tls-cert c.pem --tls-key c.key]]
//        floorplan upload|import|list|get|delete ...
//   floc session create|get|close ...
//   floc localize --floorplan ID --dataset DIR [--scene S] [--rate HZ] [--png out.png]
//   floc posterior --session ID --out file.png
// Exit codes: 0 ok, 1 RPC/data error, 2 bad arguments.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/floorplan_import.h"
#include "client/trajectory_png.h"
#include "core/file_util.h"
#include "core/geometry.h"
#include "eval/eval_cli.h"
#include "sdk/dataset_frames.h"
#include "sdk/floc_client.h"
#include "sim/dataset_f3loc.h"

namespace {

using floc::sdk::FlocClient;
namespace v1 = floc::v1;

int Fail(const absl::Status& s) {
  std::fprintf(stderr, "floc: error: %s: %s\n", absl::StatusCodeToString(s.code()).c_str(),
               std::string(s.message()).c_str());
  return 1;
}

const char* StatusName(v1::TrackStatus s) {
  switch (s) {
    case v1::TRACK_STATUS_CONVERGING:
      return "converging";
    case v1::TRACK_STATUS_AMBIGUOUS:
      return "ambiguous";
    case v1::TRACK_STATUS_TRACKING:
      return "tracking";
    case v1::TRACK_STATUS_LOST:
      return "lost";
    default:
      return "unknown";
  }
}

void PrintFloorplan(const v1::FloorplanInfo& f) {
  std::printf(
      "%s  version=%s  %.1f x %.1f m  res=%.3f m  cells=%lld free=%lld table=%.1f MiB  "
      "build=%.0f ms%s  sessions=%d  name=\"%s\"\n",
      f.id().c_str(), f.version().substr(0, 16).c_str(), f.width_m(), f.height_m(),
      f.resolution_m(), static_cast<long long>(f.precompute().grid_cells()),
      static_cast<long long>(f.precompute().free_cells()), f.precompute().table_bytes() / 1048576.0,
      f.precompute().build_ms(), f.precompute().loaded_from_cache() ? " (cached)" : "",
      f.active_sessions(), f.display_name().c_str());
}

// "" = the server model's default.
std::optional<v1::ObservationModel> ParseModel(const std::string& model) {
  if (model.empty()) return v1::OBSERVATION_MODEL_UNSPECIFIED;
  if (model == "mono") return v1::OBSERVATION_MODEL_MONO;
  if (model == "multi") return v1::OBSERVATION_MODEL_MULTI;
  if (model == "fused") return v1::OBSERVATION_MODEL_FUSED;
  if (model == "hard_rule") return v1::OBSERVATION_MODEL_HARD_RULE;
  return std::nullopt;
}

v1::ObservationKind ParseKind(const std::string& kind) {
  if (kind == "depth") return v1::OBSERVATION_KIND_DEPTH;
  if (kind == "rays") return v1::OBSERVATION_KIND_RAYS;
  if (kind == "rgb") return v1::OBSERVATION_KIND_RGB;
  return v1::OBSERVATION_KIND_UNSPECIFIED;
}

absl::StatusOr<floc::sim::F3LocScene> LoadScene(const std::string& dataset, std::string* scene) {
  absl::StatusOr<floc::sim::F3LocDatasetReader> reader =
      floc::sim::F3LocDatasetReader::Open(dataset);
  if (!reader.ok()) return reader.status();
  if (scene->empty()) {
    const auto& test = reader->split("test");
    const auto& all = test.empty() ? reader->scenes() : test;
    if (all.empty()) return absl::NotFoundError(absl::StrCat("no scenes in ", dataset));
    *scene = all.front();
  }
  return reader->LoadScene(*scene);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"floc: client for the flocd floorplan localization server"};
  app.require_subcommand(1);
  std::string server = "127.0.0.1:50051";
  double timeout_s = 30;
  app.add_option("--server", server, "flocd address host:port")->envname("FLOC_SERVER");
  app.add_option("--timeout", timeout_s, "deadline of every call, seconds")
      ->check(CLI::PositiveNumber);
  floc::sdk::TlsFiles tls;
  app.add_option("--tls-ca", tls.ca_file, "PEM CA of the server's certificate (enables TLS)")
      ->envname("FLOC_TLS_CA");
  app.add_option("--tls-cert", tls.cert_file, "PEM client certificate, for mTLS servers")
      ->envname("FLOC_TLS_CERT");
  app.add_option("--tls-key", tls.key_file, "PEM key of --tls-cert")->envname("FLOC_TLS_KEY");
  std::string token;
  app.add_option("--token", token, "bearer token for servers with auth (prefer FLOC_TOKEN)")
      ->envname("FLOC_TOKEN");

  // floorplan ...
  CLI::App* fp = app.add_subcommand("floorplan", "manage floorplans");
  fp->require_subcommand(1);
  CLI::App* up =
      fp->add_subcommand("upload", "upload a floorplan (ROS YAML, F3Loc map.png or raw image)");
  std::string up_id, up_name, up_ros, up_f3loc, up_image, up_origin = "0,0,0";
  double up_res = 0;
  bool up_row0_bottom = false;
  up->add_option("--id", up_id, "floorplan id ([a-z0-9][a-z0-9._-]*)")->required();
  up->add_option("--name", up_name, "display name");
  auto* o_ros = up->add_option("--ros-yaml", up_ros, "ROS map_server YAML (its image is read too)");
  auto* o_f3 = up->add_option("--f3loc-png", up_f3loc, "F3Loc map.png");
  auto* o_img = up->add_option("--image", up_image, "raw occupancy image (needs --resolution)");
  std::string up_drawing;
  auto* o_dr = up->add_option("--drawing", up_drawing,
                              "raw architectural drawing: the server extracts the walls and crops "
                              "it (needs --resolution; preview with `floc floorplan import`)");
  o_ros->excludes(o_f3)->excludes(o_img)->excludes(o_dr);
  o_f3->excludes(o_img)->excludes(o_dr);
  o_img->excludes(o_dr);
  up->add_option("--resolution", up_res,
                 "raw image, drawing: metres per pixel; F3Loc map.png: metres per pixel if not "
                 "F3Loc's 0.01");
  up->add_option("--origin", up_origin,
                 "raw image, drawing: x,y,yaw of the lower-left corner (m, m, rad)");
  up->add_flag("--row0-bottom", up_row0_bottom, "raw image: row 0 is the bottom of the map");
  floc::client::DrawingFlags up_drawing_flags;
  up_drawing_flags.AddTo(up);
  CLI::App* imp = fp->add_subcommand(
      "import", "extract the walls of a raw drawing locally: report, warnings, preview PNG");
  floc::client::ImportArgs im_args;
  floc::client::AddImportOptions(imp, &im_args);
  CLI::App* ls = fp->add_subcommand("list", "list floorplans");
  CLI::App* get = fp->add_subcommand("get", "show one floorplan");
  std::string get_id;
  get->add_option("id", get_id)->required();
  CLI::App* del = fp->add_subcommand("delete", "delete a floorplan");
  std::string del_id;
  bool del_force = false;
  del->add_option("id", del_id)->required();
  del->add_flag("--force", del_force, "also close the sessions using it");

  // session ...
  CLI::App* ss = app.add_subcommand("session", "manage sessions");
  ss->require_subcommand(1);
  CLI::App* sc = ss->add_subcommand("create", "create a session (prints its id)");
  std::string sc_fp, sc_kind = "depth", sc_intr, sc_dataset, sc_scene, sc_model;
  sc->add_option("--floorplan", sc_fp)->required();
  sc->add_option("--kind", sc_kind, "depth | rays | rgb");
  sc->add_option("--model", sc_model,
                 "rgb: mono | multi | fused | hard_rule (default: the server model's own)");
  sc->add_option("--intrinsics", sc_intr, "fx,fy,cx,cy,width,height");
  sc->add_option("--dataset", sc_dataset, "take the intrinsics from this dataset's scene");
  sc->add_option("--scene", sc_scene);
  // Matching overrides shared by `session create` and `localize`.
  double match_scale = 0;
  std::string match_cost;
  sc->add_option("--likelihood-scale", match_scale,
                 "log-likelihood per metre of mean ray cost (0 = default; 1 for plans that "
                 "differ from the building, docs/plans.md)");
  sc->add_option("--cost", match_cost, "l1 | truncated_l1 | asymmetric | beam_mixture");
  CLI::App* sg = ss->add_subcommand("get", "show a session");
  std::string sg_id;
  sg->add_option("id", sg_id)->required();
  CLI::App* sx = ss->add_subcommand("close", "close a session");
  std::string sx_id;
  sx->add_option("id", sx_id)->required();

  // localize
  CLI::App* lz = app.add_subcommand("localize", "stream a dataset sequence through a session");
  std::string lz_fp, lz_dataset, lz_scene, lz_kind = "depth", lz_png, lz_session, lz_posterior,
                                           lz_model;
  double lz_rate = 0;
  int lz_max = 0;
  bool lz_no_odo = false, lz_quiet = false, lz_keep = false;
  lz->add_option("--floorplan", lz_fp, "floorplan id (a new session is created)");
  lz->add_option("--session", lz_session, "use this existing session instead");
  lz->add_option("--dataset", lz_dataset, "F3Loc-format dataset root (floc-synth output)")
      ->required();
  lz->add_option("--scene", lz_scene, "scene name (default: the first test scene)");
  lz->add_option("--kind", lz_kind,
                 "depth | rays | rgb (rgb: the images go through the server's learned encoder)");
  lz->add_option("--model", lz_model,
                 "rgb: mono | multi | fused | hard_rule (default: the server model's own)");
  lz->add_option("--rate", lz_rate, "frames per second (0 = as fast as possible)");
  lz->add_option("--max-frames", lz_max, "stop after this many frames (0 = all)");
  lz->add_option("--png", lz_png, "write the floorplan with true and estimated trajectories here");
  lz->add_option("--posterior", lz_posterior, "write the final belief heatmap PNG here");
  lz->add_flag("--no-odometry", lz_no_odo, "send no relative poses");
  lz->add_flag("--quiet", lz_quiet, "print only the summary");
  lz->add_flag("--keep-session", lz_keep, "do not close the session at the end");
  lz->add_option("--likelihood-scale", match_scale,
                 "log-likelihood per metre of mean ray cost (0 = default; 1 for plans that "
                 "differ from the building, docs/plans.md)");
  lz->add_option("--cost", match_cost, "l1 | truncated_l1 | asymmetric | beam_mixture");
  bool lz_calibrate = false;
  lz->add_flag("--calibrate-scale", lz_calibrate,
               "calibrate the floorplan's scale on this walk (needs odometry); prints the "
               "estimate and the resolution to re-upload with");

  CLI::App* hc = app.add_subcommand("health", "exit 0 when flocd reports SERVING (grpc.health.v1)");
  std::string hc_service;
  hc->add_option("--service", hc_service, "service name (default: the whole server)");

  CLI::App* ev = app.add_subcommand(
      "eval", "evaluate datasets with the papers' metrics through this flocd (see floc-eval)");
  floc::eval::EvalCliArgs eval_args;
  bool eval_in_process = false;
  floc::eval::AddEvalCliOptions(ev, &eval_args, /*with_server_option=*/false);
  ev->add_flag("--in-process", eval_in_process,
               "run the engine in this process instead of through flocd");

  CLI::App* po = app.add_subcommand("posterior", "write a session's belief as a PNG");
  std::string po_id, po_out;
  po->add_option("--session", po_id)->required();
  po->add_option("--out", po_out)->required();

  CLI11_PARSE(app, argc, argv);
  if (*ev) {
    // Sequences go through the flocd given by --server unless --in-process.
    if (!eval_in_process) eval_args.server = server;
    return floc::eval::RunEvalCli(eval_args, "floc eval",
                                  floc::eval::QuoteCommand(argc, argv, 1, "floc"));
  }
  if (*imp) return floc::client::RunFloorplanImport(im_args);
  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials =
      floc::sdk::ChannelCredentialsFor(tls);
  if (!credentials.ok()) {
    std::fprintf(stderr, "floc: %s\n", std::string(credentials.status().message()).c_str());
    return 2;
  }
  FlocClient client(server, std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)),
                    *credentials);
  client.set_token(token);

  if (*hc) {
    absl::StatusOr<bool> serving = client.CheckHealth(hc_service);
    if (!serving.ok()) return Fail(serving.status());
    std::printf("%s\n", *serving ? "SERVING" : "NOT_SERVING");
    return *serving ? 0 : 1;
  }
  if (*up) {
    v1::UploadMetadata meta;
    meta.set_id(up_id);
    meta.set_display_name(up_name.empty() ? up_id : up_name);
    std::string image, yaml;
    if (!up_ros.empty()) {
      meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
      absl::StatusOr<std::string> y = floc::core::ReadFile(up_ros, 1 << 20);
      if (!y.ok()) return Fail(y.status());
      yaml = *y;
      // The image the YAML names, relative to the YAML's folder.
      std::string image_name;
      for (absl::string_view line : absl::StrSplit(yaml, '\n')) {
        line = absl::StripAsciiWhitespace(line);
        if (absl::ConsumePrefix(&line, "image:"))
          image_name = std::string(absl::StripAsciiWhitespace(line));
      }
      if (image_name.empty())
        return Fail(absl::InvalidArgumentError(up_ros + " has no image: line"));
      if (image_name.size() >= 2 && (image_name.front() == '"' || image_name.front() == '\'')) {
        image_name = image_name.substr(1, image_name.size() - 2);
      }
      const size_t slash = up_ros.rfind('/');
      const std::string dir = slash == std::string::npos ? "" : up_ros.substr(0, slash + 1);
      absl::StatusOr<std::string> im = floc::core::ReadFile(
          image_name.front() == '/' ? image_name : dir + image_name, 512 << 20);
      if (!im.ok()) return Fail(im.status());
      image = *im;
    } else if (!up_f3loc.empty() || !up_image.empty() || !up_drawing.empty()) {
      const bool raw = !up_image.empty(), drawing = !up_drawing.empty();
      meta.set_format(raw       ? v1::FLOORPLAN_FORMAT_RAW_IMAGE
                      : drawing ? v1::FLOORPLAN_FORMAT_DRAWING
                                : v1::FLOORPLAN_FORMAT_F3LOC_PNG);
      absl::StatusOr<std::string> im = floc::core::ReadFile(raw       ? up_image
                                                            : drawing ? up_drawing
                                                                      : up_f3loc,
                                                            512 << 20);
      if (!im.ok()) return Fail(im.status());
      image = *im;
      meta.set_resolution_m(up_res);
      if (raw || drawing) {
        absl::StatusOr<floc::core::Pose2> origin = floc::client::ParsePose(up_origin, "--origin");
        if (!origin.ok()) {
          std::fprintf(stderr, "floc: %s\n", std::string(origin.status().message()).c_str());
          return 2;
        }
        meta.mutable_origin()->set_x_m(origin->x);
        meta.mutable_origin()->set_y_m(origin->y);
        meta.mutable_origin()->set_yaw_rad(origin->yaw);
        meta.set_row0_is_bottom(up_row0_bottom);
      }
      if (drawing) *meta.mutable_drawing() = up_drawing_flags.ToProto();
    } else {
      std::fprintf(stderr, "floc: give one of --ros-yaml, --f3loc-png, --image or --drawing\n");
      return 2;
    }
    absl::StatusOr<v1::UploadFloorplanResponse> r = client.UploadFloorplan(meta, image, yaml);
    if (!r.ok()) return Fail(r.status());
    std::printf("uploaded%s: ", r->unchanged() ? " (unchanged)" : "");
    PrintFloorplan(r->floorplan());
    floc::client::PrintFloorplanCheck(r->floorplan());
    return 0;
  }
  if (*ls) {
    absl::StatusOr<v1::ListFloorplansResponse> r = client.ListFloorplans();
    if (!r.ok()) return Fail(r.status());
    for (const auto& f : r->floorplans()) PrintFloorplan(f);
    if (r->floorplans().empty()) std::printf("(no floorplans)\n");
    return 0;
  }
  if (*get) {
    absl::StatusOr<v1::FloorplanInfo> r = client.GetFloorplan(get_id);
    if (!r.ok()) return Fail(r.status());
    PrintFloorplan(*r);
    floc::client::PrintFloorplanCheck(*r);
    return 0;
  }
  if (*del) {
    absl::StatusOr<v1::DeleteFloorplanResponse> r = client.DeleteFloorplan(del_id, del_force);
    if (!r.ok()) return Fail(r.status());
    std::printf("deleted %s (closed %d sessions)\n", del_id.c_str(), r->closed_sessions());
    return 0;
  }
  if (*sg || *sx) {
    if (*sx) {
      absl::StatusOr<v1::CloseSessionResponse> r = client.CloseSession(sx_id);
      if (!r.ok()) return Fail(r.status());
      std::printf("closed %s after %llu frames\n", sx_id.c_str(),
                  static_cast<unsigned long long>(r->frames()));
      return 0;
    }
    absl::StatusOr<v1::SessionInfo> r = client.GetSession(sg_id);
    if (!r.ok()) return Fail(r.status());
    std::printf("%s\n", r->DebugString().c_str());
    return 0;
  }

  // Both `session create` and `localize` build a CreateSessionRequest.
  auto make_request =
      [&](const std::string& floorplan, const std::string& kind_name,
          const floc::core::PinholeIntrinsics& k,
          const std::string& model_name) -> absl::StatusOr<v1::CreateSessionRequest> {
    v1::CreateSessionRequest req;
    req.set_floorplan_id(floorplan);
    req.set_observation_kind(ParseKind(kind_name));
    if (req.observation_kind() == v1::OBSERVATION_KIND_UNSPECIFIED) {
      return absl::InvalidArgumentError("--kind must be depth, rays or rgb");
    }
    const std::optional<v1::ObservationModel> model = ParseModel(model_name);
    if (!model.has_value()) {
      return absl::InvalidArgumentError("--model must be mono, multi, fused or hard_rule");
    }
    req.set_observation_model(*model);
    if (match_scale < 0 || !std::isfinite(match_scale))
      return absl::InvalidArgumentError("--likelihood-scale must be >= 0");
    req.mutable_filter()->set_likelihood_scale(match_scale);
    if (!match_cost.empty()) {
      static const std::pair<const char*, v1::RobustCost> kCosts[] = {
          {"l1", v1::ROBUST_COST_L1},
          {"truncated_l1", v1::ROBUST_COST_TRUNCATED_L1},
          {"asymmetric", v1::ROBUST_COST_ASYMMETRIC},
          {"beam_mixture", v1::ROBUST_COST_BEAM_MIXTURE}};
      bool found = false;
      for (const auto& [name, cost] : kCosts) {
        if (match_cost == name) req.mutable_filter()->set_cost(cost), found = true;
      }
      if (!found)
        return absl::InvalidArgumentError(
            "--cost must be l1, truncated_l1, asymmetric or beam_mixture");
    }
    auto* in = req.mutable_intrinsics();
    in->set_fx(k.fx);
    in->set_fy(k.fy);
    in->set_cx(k.cx);
    in->set_cy(k.cy);
    in->set_width(k.width);
    in->set_height(k.height);
    return req;
  };

  if (*sc) {
    floc::core::PinholeIntrinsics k;
    if (!sc_dataset.empty()) {
      absl::StatusOr<floc::sim::F3LocScene> scene = LoadScene(sc_dataset, &sc_scene);
      if (!scene.ok()) return Fail(scene.status());
      k = scene->intrinsics;
    } else {
      std::vector<std::string> p = absl::StrSplit(sc_intr, ',');
      double v[6];
      bool ok = p.size() == 6;
      for (int i = 0; ok && i < 6; ++i) ok = absl::SimpleAtod(p[i], &v[i]);
      if (!ok) {
        std::fprintf(stderr, "floc: give --dataset or --intrinsics fx,fy,cx,cy,width,height\n");
        return 2;
      }
      k.fx = v[0], k.fy = v[1], k.cx = v[2], k.cy = v[3];
      k.width = static_cast<int>(v[4]), k.height = static_cast<int>(v[5]);
    }
    absl::StatusOr<v1::CreateSessionRequest> req = make_request(sc_fp, sc_kind, k, sc_model);
    if (!req.ok()) return Fail(req.status());
    absl::StatusOr<v1::SessionInfo> r = client.CreateSession(*req);
    if (!r.ok()) return Fail(r.status());
    std::printf("%s\n", r->session_id().c_str());
    return 0;
  }

  if (*po) {
    absl::StatusOr<v1::GetPosteriorResponse> r = client.GetPosterior(po_id);
    if (!r.ok()) return Fail(r.status());
    if (absl::Status s = floc::core::WriteFileAtomic(po_out, r->png()); !s.ok()) return Fail(s);
    std::printf("posterior: %s (%ux%u, %.3f m/px)\n", po_out.c_str(), r->width_px(), r->height_px(),
                r->metres_per_pixel());
    return 0;
  }

  // localize
  if (lz_fp.empty() == lz_session.empty()) {
    std::fprintf(stderr, "floc localize: give exactly one of --floorplan or --session\n");
    return 2;
  }
  absl::StatusOr<floc::sim::F3LocScene> scene = LoadScene(lz_dataset, &lz_scene);
  if (!scene.ok()) return Fail(scene.status());
  floc::sdk::FrameBuildOptions build;
  build.kind = ParseKind(lz_kind);
  build.use_odometry = !lz_no_odo;
  if (build.kind == v1::OBSERVATION_KIND_UNSPECIFIED) {
    std::fprintf(stderr, "floc localize: --kind must be depth, rays or rgb\n");
    return 2;
  }
  std::string session = lz_session;
  if (session.empty()) {
    absl::StatusOr<v1::CreateSessionRequest> req =
        make_request(lz_fp, lz_kind, scene->intrinsics, lz_model);
    if (!req.ok()) return Fail(req.status());
    if (lz_calibrate) req->mutable_scale_calibration()->set_enabled(true);
    absl::StatusOr<v1::SessionInfo> info = client.CreateSession(*req);
    if (!info.ok()) return Fail(info.status());
    session = info->session_id();
  }
  const size_t n =
      lz_max > 0 ? std::min<size_t>(lz_max, scene->frames.size()) : scene->frames.size();
  std::printf("session %s: scene %s, %zu frames, %s observations\n", session.c_str(),
              lz_scene.c_str(), n, lz_kind.c_str());
  const auto stream_timeout = std::chrono::milliseconds(
      static_cast<int64_t>((timeout_s + (lz_rate > 0 ? n / lz_rate : 0) + n * timeout_s) * 1000));
  absl::StatusOr<std::unique_ptr<FlocClient::LocalizeStream>> stream = client.OpenLocalize(
      session, std::min(stream_timeout, std::chrono::milliseconds(24LL * 3600 * 1000)));
  if (!stream.ok()) return Fail(stream.status());
  floc::client::TrajectoryPlot plot;
  std::vector<double> errors;
  int converged_at = -1;
  size_t dropped = 0;  // frames the server answered DROPPED_BUSY
  const auto period =
      lz_rate > 0 ? std::chrono::duration<double>(1.0 / lz_rate) : std::chrono::duration<double>(0);
  auto next = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    absl::StatusOr<v1::Frame> frame = floc::sdk::BuildFrame(*scene, i, build);
    if (!frame.ok()) return Fail(frame.status());
    absl::StatusOr<v1::Estimate> est = (*stream)->Step(*frame);
    if (!est.ok()) return Fail(est.status());
    if (est->disposition() != v1::FRAME_DISPOSITION_PROCESSED) {
      // The server skipped the frame under overload (its motion is carried
      // into the next one): nothing to score, keep streaming.
      ++dropped;
      if (!lz_quiet) {
        std::printf("seq %4llu  %s\n", static_cast<unsigned long long>(est->sequence()),
                    est->disposition_detail().c_str());
      }
      continue;
    }
    const floc::core::Pose2 p{est->pose().x_m(), est->pose().y_m(), est->pose().yaw_rad()};
    const floc::core::Pose2& truth = scene->frames[i].pose;
    const double err = std::hypot(p.x - truth.x, p.y - truth.y);
    const double yaw_err =
        std::abs(floc::core::WrapAngle(p.yaw - truth.yaw)) * 180.0 / floc::core::kPi;
    const bool tracking = est->status() == v1::TRACK_STATUS_TRACKING;
    if (tracking && converged_at < 0) converged_at = static_cast<int>(i);
    if (!tracking)
      converged_at =
          converged_at >= 0 && est->status() == v1::TRACK_STATUS_LOST ? -1 : converged_at;
    if (converged_at >= 0) errors.push_back(err);
    plot.truth.push_back(truth);
    plot.estimates.push_back(p);
    plot.tracking.push_back(tracking);
    if (!lz_quiet) {
      std::printf(
          "seq %4llu  pose (%7.2f, %7.2f, %6.1f deg)  r68 %5.2f m  %-10s  err %5.2f m %5.1f deg  "
          "server %5.1f ms\n",
          static_cast<unsigned long long>(est->sequence()), p.x, p.y,
          p.yaw * 180.0 / floc::core::kPi, est->horizontal_radius_68_m(), StatusName(est->status()),
          err, yaw_err, est->timings().total_ms());
    }
    if (lz_rate > 0) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  }
  if (absl::Status s = (*stream)->Finish(); !s.ok()) return Fail(s);
  if (!lz_posterior.empty()) {
    absl::StatusOr<v1::GetPosteriorResponse> r = client.GetPosterior(session);
    if (!r.ok()) return Fail(r.status());
    if (absl::Status s = floc::core::WriteFileAtomic(lz_posterior, r->png()); !s.ok())
      return Fail(s);
    std::printf("posterior: %s\n", lz_posterior.c_str());
  }
  if (lz_calibrate) {
    absl::StatusOr<v1::SessionInfo> info = client.GetSession(session);
    if (!info.ok()) return Fail(info.status());
    const v1::ScaleCalibrationStatus& c = info->scale_calibration();
    std::printf(
        "scale: %.4f (68 %%: %.3f-%.3f, %s) after %.1f m over %u frames; re-upload with "
        "resolution %.5f m/px\n",
        c.scale(), c.interval_low(), c.interval_high(),
        c.resolved() ? "resolved" : "NOT resolved: walk further", c.travelled_m(), c.frames(),
        c.suggested_resolution_m());
  }
  if (lz_session.empty() && !lz_keep) (void)client.CloseSession(session);
  if (!lz_png.empty()) {
    if (absl::Status s = floc::client::WriteTrajectoryPng(*scene->map, plot, lz_png); !s.ok())
      return Fail(s);
  }
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const double final_err = plot.estimates.empty()
                               ? NAN
                               : std::hypot(plot.estimates.back().x - plot.truth.back().x,
                                            plot.estimates.back().y - plot.truth.back().y);
  if (converged_at >= 0 && !sorted.empty()) {
    double mean = 0;
    for (double e : sorted) mean += e;
    mean /= sorted.size();
    std::printf(
        "converged at frame %d of %zu: after convergence mean error %.2f m, median %.2f m, "
        "max %.2f m; final error %.2f m\n",
        converged_at + 1, n, mean, sorted[sorted.size() / 2], sorted.back(), final_err);
  } else {
    std::printf("did not converge in %zu frames; final error %.2f m\n", n, final_err);
  }
  if (dropped > 0) {
    std::printf("%zu of %zu frames dropped by a busy server (not scored)\n", dropped, n);
  }
  if (!lz_png.empty()) std::printf("trajectory PNG: %s\n", lz_png.c_str());
  return converged_at >= 0 ? 0 : 3;
}
