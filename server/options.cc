#include "server/options.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/json_util.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/filter.h"
#include "server/credentials.h"
#include "server/postgres_store.h"

namespace floc::server {
namespace {

class CollectingErrors : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (!first_.empty()) return;
    first_ = absl::StrCat("line ", line + 1, ", column ", column + 1, ": ", message);
  }
  void AddWarning(int line, int column, const std::string& message) override {
    AddError(line, column, message);  // warnings (e.g. deprecated) are errors here too
  }
  const std::string& first() const { return first_; }

 private:
  std::string first_;
};

absl::Status Field(bool ok, const std::string& field, const std::string& constraint) {
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(absl::StrCat("config: ", field, " ", constraint));
}

bool Finite(double v) { return std::isfinite(v); }

}  // namespace

v1::ServerOptions DefaultServerOptions() {
  v1::ServerOptions o;
  o.set_listen_address("127.0.0.1:50051");
  o.set_reflection(true);
  o.set_data_dir("./floc-data");
  o.set_metrics_address("127.0.0.1:9464");
  o.set_log_level("info");
  o.set_model_dir("");
  o.set_port_file("");
  o.set_shutdown_grace_s(10.0);
  auto* limits = o.mutable_limits();
  limits->set_max_message_bytes(64ll << 20);
  limits->set_max_image_dimension(4096);
  limits->set_max_upload_bytes(256ll << 20);
  limits->set_max_floorplan_pixels(100'000'000);
  limits->set_max_floorplan_extent_m(1000.0);
  limits->set_max_ray_table_cells(200'000'000);
  limits->set_max_rays(4096);
  limits->set_max_matched_rays(64);
  limits->set_max_floorplans_per_principal(0);
  limits->set_max_floorplan_bytes_per_principal(0);
  auto* sessions = o.mutable_sessions();
  sessions->set_max_sessions(64);
  sessions->set_idle_timeout_s(600.0);
  sessions->set_sweep_interval_s(5.0);
  sessions->set_max_sessions_per_principal(0);
  sessions->set_max_belief_bytes(core::FilterWindowOptions{}.max_belief_bytes);
  auto* resume = o.mutable_resume();
  resume->set_enabled(true);
  resume->set_key_file("");
  resume->set_max_age_s(600.0);
  resume->set_follow_new_versions(true);
  auto* registry = o.mutable_registry();
  registry->set_url("");
  registry->set_reconcile_interval_s(30.0);
  registry->set_connect_timeout_s(10.0);
  auto* workers = o.mutable_workers();
  workers->set_num_workers(4);
  workers->set_queue_capacity(64);
  workers->set_compute_threads(0);
  workers->set_precompute_workers(1);
  workers->set_precompute_queue(2);
  auto* rt = o.mutable_ray_table();
  const core::RayTableOptions core_rt;
  ToProto(core_rt, rt);
  return o;
}

std::string ResolveModelDir(const std::string& configured, const std::string& shipped_default) {
  if (configured == kNoModelDir) return "";
  if (!configured.empty()) return configured;
  std::error_code ec;
  if (!shipped_default.empty() && std::filesystem::is_directory(shipped_default, ec)) {
    return shipped_default;
  }
  return "";
}

absl::StatusOr<v1::ServerOptions> ParseServerOptions(const std::string& text, bool json) {
  v1::ServerOptions parsed;
  if (json) {
    google::protobuf::util::JsonParseOptions opts;
    opts.ignore_unknown_fields = false;
    auto st = google::protobuf::util::JsonStringToMessage(text, &parsed, opts);
    if (!st.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("config (JSON): ", st.message().as_string()));
    }
  } else {
    google::protobuf::TextFormat::Parser parser;
    CollectingErrors errors;
    parser.RecordErrorsTo(&errors);
    parser.AllowUnknownField(false);
    parser.AllowUnknownExtension(false);
    if (!parser.ParseFromString(text, &parsed)) {
      return absl::InvalidArgumentError(absl::StrCat("config (textproto): ", errors.first()));
    }
  }
  v1::ServerOptions out = DefaultServerOptions();
  out.MergeFrom(parsed);
  return out;
}

absl::StatusOr<v1::ServerOptions> LoadServerOptionsFile(const std::string& path) {
  absl::StatusOr<std::string> text = core::ReadFile(path, 1 << 20);
  if (!text.ok()) {
    return absl::Status(text.status().code(),
                        absl::StrCat("config file ", path, ": ", text.status().message()));
  }
  absl::StatusOr<v1::ServerOptions> parsed =
      ParseServerOptions(*text, absl::EndsWith(path, ".json"));
  if (!parsed.ok()) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": ", parsed.status().message()));
  }
  return parsed;
}

absl::Status ValidateFilterOptions(const v1::FilterOptions& f, const std::string& prefix) {
  const auto& m = f.motion();
  for (auto [name, value] : {std::pair<const char*, double>{"motion.sigma_xy_m", m.sigma_xy_m()},
                             {"motion.sigma_xy_per_m", m.sigma_xy_per_m()},
                             {"motion.sigma_yaw_rad", m.sigma_yaw_rad()},
                             {"motion.sigma_yaw_per_rad", m.sigma_yaw_per_rad()},
                             {"motion.sigma_yaw_per_m", m.sigma_yaw_per_m()},
                             {"likelihood_scale", f.likelihood_scale()},
                             {"truncation_m", f.truncation_m()},
                             {"tracking_radius_m", f.tracking_radius_m()}}) {
    if (!Finite(value) || value < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(prefix, name, " must be finite and >= 0 (0 = default), got ", value));
    }
  }
  if (!Finite(f.wall_crossing_probability()) || f.wall_crossing_probability() < 0 ||
      f.wall_crossing_probability() > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat(prefix, "wall_crossing_probability must be in [0, 1], got ",
                     f.wall_crossing_probability()));
  }
  if (!v1::RobustCost_IsValid(f.cost())) {
    return absl::InvalidArgumentError(absl::StrCat(prefix, "cost: unknown value ", f.cost()));
  }
  return absl::OkStatus();
}

absl::Status ValidateServerOptions(const v1::ServerOptions& o) {
  if (absl::Status s =
          Field(!o.listen_address().empty() && absl::StrContains(o.listen_address(), ":"),
                "listen_address", "must be host:port");
      !s.ok())
    return s;
  if (absl::Status s = ValidateTransport(o); !s.ok()) return s;
  if (absl::Status s = Field(!o.data_dir().empty(), "data_dir", "must not be empty"); !s.ok())
    return s;
  if (absl::Status s =
          Field(o.metrics_address().empty() || absl::StrContains(o.metrics_address(), ":"),
                "metrics_address", "must be host:port or empty");
      !s.ok())
    return s;
  const std::string& lvl = o.log_level();
  if (absl::Status s = Field(
          lvl == "trace" || lvl == "debug" || lvl == "info" || lvl == "warn" || lvl == "error",
          "log_level", "must be one of trace, debug, info, warn, error");
      !s.ok())
    return s;
  if (absl::Status s = Field(
          Finite(o.shutdown_grace_s()) && o.shutdown_grace_s() >= 0 && o.shutdown_grace_s() <= 3600,
          "shutdown_grace_s", "must be in [0, 3600] seconds");
      !s.ok())
    return s;
  const auto& l = o.limits();
  for (absl::Status s : {
           Field(l.max_message_bytes() >= (1 << 20) && l.max_message_bytes() <= (1ll << 31) - 1,
                 "limits.max_message_bytes", "must be in [1 MiB, 2 GiB)"),
           Field(l.max_image_dimension() >= 16 && l.max_image_dimension() <= 16384,
                 "limits.max_image_dimension", "must be in [16, 16384] pixels"),
           Field(l.max_upload_bytes() >= 1024, "limits.max_upload_bytes", "must be >= 1024"),
           Field(l.max_floorplan_pixels() >= 16, "limits.max_floorplan_pixels", "must be >= 16"),
           Field(Finite(l.max_floorplan_extent_m()) && l.max_floorplan_extent_m() > 0,
                 "limits.max_floorplan_extent_m", "must be > 0 metres"),
           Field(l.max_ray_table_cells() >= 1000, "limits.max_ray_table_cells", "must be >= 1000"),
           Field(l.max_rays() >= 3 && l.max_rays() <= 100000, "limits.max_rays",
                 "must be in [3, 100000]"),
           Field(l.max_matched_rays() >= 3 && l.max_matched_rays() <= l.max_rays(),
                 "limits.max_matched_rays", "must be in [3, limits.max_rays]"),
           Field(l.max_floorplans_per_principal() >= 0, "limits.max_floorplans_per_principal",
                 "must be >= 0 (0 = no quota)"),
           Field(l.max_floorplan_bytes_per_principal() >= 0,
                 "limits.max_floorplan_bytes_per_principal", "must be >= 0 (0 = no quota)"),
           Field(Finite(o.resume().max_age_s()) && o.resume().max_age_s() > 0 &&
                     o.resume().max_age_s() <= 86400,
                 "resume.max_age_s", "must be in (0, 86400] seconds"),
           Field(o.registry().url().empty() || IsPostgresUrl(o.registry().url()), "registry.url",
                 "must be empty (data_dir only) or a postgres:// / postgresql:// URL"),
           Field(Finite(o.registry().reconcile_interval_s()) &&
                     o.registry().reconcile_interval_s() >= 1 &&
                     o.registry().reconcile_interval_s() <= 3600,
                 "registry.reconcile_interval_s", "must be in [1, 3600] seconds"),
           Field(Finite(o.registry().connect_timeout_s()) &&
                     o.registry().connect_timeout_s() >= 1 &&
                     o.registry().connect_timeout_s() <= 300,
                 "registry.connect_timeout_s", "must be in [1, 300] seconds"),
           Field(o.sessions().max_sessions() >= 1, "sessions.max_sessions", "must be >= 1"),
           Field(o.sessions().max_sessions_per_principal() >= 0 &&
                     o.sessions().max_sessions_per_principal() <= o.sessions().max_sessions(),
                 "sessions.max_sessions_per_principal", "must be in [0, sessions.max_sessions]"),
           Field(o.sessions().max_belief_bytes() == 0 || o.sessions().max_belief_bytes() >= 65536,
                 "sessions.max_belief_bytes", "must be 0 (no limit) or >= 65536"),
           Field(Finite(o.sessions().idle_timeout_s()) && o.sessions().idle_timeout_s() > 0,
                 "sessions.idle_timeout_s", "must be > 0 seconds"),
           Field(Finite(o.sessions().sweep_interval_s()) && o.sessions().sweep_interval_s() > 0,
                 "sessions.sweep_interval_s", "must be > 0 seconds"),
           Field(o.workers().num_workers() >= 1 && o.workers().num_workers() <= 256,
                 "workers.num_workers", "must be in [1, 256]"),
           Field(o.workers().queue_capacity() >= 0 && o.workers().queue_capacity() <= 100000,
                 "workers.queue_capacity", "must be in [0, 100000]"),
           Field(o.workers().compute_threads() >= 0 && o.workers().compute_threads() <= 256,
                 "workers.compute_threads", "must be in [0, 256]"),
           Field(o.workers().precompute_workers() >= 1 && o.workers().precompute_workers() <= 64,
                 "workers.precompute_workers", "must be in [1, 64]"),
           Field(o.workers().precompute_queue() >= 0 && o.workers().precompute_queue() <= 1000,
                 "workers.precompute_queue", "must be in [0, 1000]"),
       }) {
    if (!s.ok()) return s;
  }
  // Validate the values as written (ToCoreRayTableOptions maps 0 to the
  // default, which must not hide an explicit 0 in a config file).
  core::RayTableOptions rt;
  rt.cell_size_m = o.ray_table().cell_size_m();
  rt.num_headings = o.ray_table().num_headings();
  rt.max_range_m = o.ray_table().max_range_m();
  if (absl::Status s = rt.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("config: ray_table: ", s.message()));
  }
  if (absl::Status s = ValidateFilterOptions(o.default_filter(), "config: default_filter.");
      !s.ok())
    return s;
  return absl::OkStatus();
}

core::RayTableOptions ToCoreRayTableOptions(const v1::RayTableOptions& options) {
  core::RayTableOptions out;
  if (options.cell_size_m() != 0) out.cell_size_m = options.cell_size_m();
  if (options.num_headings() != 0) out.num_headings = options.num_headings();
  if (options.max_range_m() != 0) out.max_range_m = options.max_range_m();
  return out;
}

void ToProto(const core::RayTableOptions& options, v1::RayTableOptions* out) {
  out->set_cell_size_m(options.cell_size_m);
  out->set_num_headings(options.num_headings);
  out->set_max_range_m(options.max_range_m);
}

absl::StatusOr<core::LocalizerOptions> ToCoreLocalizerOptions(const v1::FilterOptions& base,
                                                              const v1::FilterOptions& overrides) {
  core::LocalizerOptions out;
  for (const v1::FilterOptions* f : {&base, &overrides}) {
    const auto& m = f->motion();
    if (m.sigma_xy_m() > 0) out.filter.motion.sigma_xy_m = m.sigma_xy_m();
    if (m.sigma_xy_per_m() > 0) out.filter.motion.sigma_xy_per_m = m.sigma_xy_per_m();
    if (m.sigma_yaw_rad() > 0) out.filter.motion.sigma_yaw_rad = m.sigma_yaw_rad();
    if (m.sigma_yaw_per_rad() > 0) out.filter.motion.sigma_yaw_per_rad = m.sigma_yaw_per_rad();
    if (m.sigma_yaw_per_m() > 0) out.filter.motion.sigma_yaw_per_m = m.sigma_yaw_per_m();
    if (f->likelihood_scale() > 0) out.likelihood.scale = f->likelihood_scale();
    if (f->truncation_m() > 0) out.likelihood.truncation_m = f->truncation_m();
    if (f->tracking_radius_m() > 0) out.filter.tracking_radius_m = f->tracking_radius_m();
    if (f->wall_crossing_probability() > 0) {
      out.filter.wall_crossing.crossing_probability = f->wall_crossing_probability();
    }
    if (f->disable_relocalization()) out.filter.relocalize_when_lost = false;
    if (f->disable_refinement()) out.refine_with_observation = false;
    switch (f->cost()) {
      case v1::ROBUST_COST_L1:
        out.likelihood.cost = core::RobustCost::kL1;
        break;
      case v1::ROBUST_COST_TRUNCATED_L1:
        out.likelihood.cost = core::RobustCost::kTruncatedL1;
        break;
      case v1::ROBUST_COST_ASYMMETRIC:
        out.likelihood.cost = core::RobustCost::kAsymmetric;
        break;
      case v1::ROBUST_COST_BEAM_MIXTURE:
        out.likelihood.cost = core::RobustCost::kBeamMixture;
        break;
      default:
        break;
    }
  }
  if (absl::Status s = out.Validate(); !s.ok()) {
    return absl::InvalidArgumentError(absl::StrCat("filter: ", s.message()));
  }
  return out;
}

}  // namespace floc::server
