// floc session create | get | close, floc posterior, and the session request
// that `localize` shares (see commands.h).
#include <cmath>
#include <cstdio>
#include <optional>
#include <utility>
#include <vector>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "client/commands.h"
#include "core/file_util.h"
#include "core/localizer.h"

namespace floc::client {
namespace {

constexpr char kScaleHelp[] =
    "log-likelihood per metre of mean ray cost (0 = default; 1 for plans that differ from the "
    "building, docs/plans.md)";

// "" = the server model's default.
std::optional<v1::ObservationModel> ParseModel(const std::string& model) {
  if (model.empty()) return v1::OBSERVATION_MODEL_UNSPECIFIED;
  if (model == "mono") return v1::OBSERVATION_MODEL_MONO;
  if (model == "multi") return v1::OBSERVATION_MODEL_MULTI;
  if (model == "fused") return v1::OBSERVATION_MODEL_FUSED;
  if (model == "hard_rule") return v1::OBSERVATION_MODEL_HARD_RULE;
  return std::nullopt;
}

std::optional<v1::RobustCost> ParseCost(const std::string& cost) {
  static const std::pair<const char*, v1::RobustCost> kCosts[] = {
      {"l1", v1::ROBUST_COST_L1},
      {"truncated_l1", v1::ROBUST_COST_TRUNCATED_L1},
      {"asymmetric", v1::ROBUST_COST_ASYMMETRIC},
      {"beam_mixture", v1::ROBUST_COST_BEAM_MIXTURE}};
  for (const auto& [name, value] : kCosts) {
    if (cost == name) return value;
  }
  return std::nullopt;
}

absl::StatusOr<core::PinholeIntrinsics> ParseIntrinsics(const std::string& text) {
  const std::vector<std::string> p = absl::StrSplit(text, ',');
  double v[6];
  bool ok = p.size() == 6;
  for (int i = 0; ok && i < 6; ++i) ok = absl::SimpleAtod(p[i], &v[i]);
  if (!ok) {
    return absl::InvalidArgumentError("give --dataset or --intrinsics fx,fy,cx,cy,width,height");
  }
  core::PinholeIntrinsics k;
  k.fx = v[0], k.fy = v[1], k.cx = v[2], k.cy = v[3];
  k.width = static_cast<int>(v[4]), k.height = static_cast<int>(v[5]);
  return k;
}

// SessionFlags with the plan-tolerant preset filled in where not given.
SessionFlags WithPreset(SessionFlags f) {
  if (!f.plan_tolerant) return f;
  using P = core::PlanTolerantPreset;
  static_assert(P::kCost == core::RobustCost::kTruncatedL1);
  if (f.likelihood_scale == 0) f.likelihood_scale = P::kLikelihoodScale;
  if (f.cost.empty()) f.cost = "truncated_l1";
  if (f.truncation_m == 0) f.truncation_m = P::kTruncationM;
  if (f.wall_crossing == 0) f.wall_crossing = P::kWallCrossingProbability;
  return f;
}
}  // namespace

absl::StatusOr<sim::F3LocScene> LoadScene(const std::string& dataset, std::string* scene) {
  absl::StatusOr<sim::F3LocDatasetReader> reader = sim::F3LocDatasetReader::Open(dataset);
  if (!reader.ok()) return reader.status();
  if (scene->empty()) {
    const auto& test = reader->split("test");
    const auto& all = test.empty() ? reader->scenes() : test;
    if (all.empty()) return absl::NotFoundError(absl::StrCat("no scenes in ", dataset));
    *scene = all.front();
  }
  return reader->LoadScene(*scene);
}

v1::ObservationKind ParseObservationKind(const std::string& kind) {
  if (kind == "depth") return v1::OBSERVATION_KIND_DEPTH;
  if (kind == "rays") return v1::OBSERVATION_KIND_RAYS;
  if (kind == "rgb") return v1::OBSERVATION_KIND_RGB;
  return v1::OBSERVATION_KIND_UNSPECIFIED;
}

void SessionFlags::AddTo(CLI::App* cmd) {
  cmd->add_option("--model", model,
                  "rgb: mono | multi | fused | hard_rule (default: the server model's own)");
  cmd->add_option("--likelihood-scale", likelihood_scale, kScaleHelp);
  cmd->add_option("--cost", cost, "l1 | truncated_l1 | asymmetric | beam_mixture");
  cmd->add_option("--truncation", truncation_m,
                  "robust costs' cap, metres (plans that differ from the building: 1 with "
                  "--cost truncated_l1 --likelihood-scale 1 --wall-crossing 0.3; docs/plans.md)");
  cmd->add_option("--wall-crossing", wall_crossing,
                  "probability that the belief walks through a plan wall at most 0.3 m thick (a "
                  "door the plan draws closed), in [0, 1]");
  cmd->add_flag("--plan-tolerant", plan_tolerant,
                "the plan may differ from the building (walls missing or added, doors drawn "
                "closed): --likelihood-scale 1 --cost truncated_l1 --truncation 1 "
                "--wall-crossing 0.3, each unless given; says `tracking` less often but hardly "
                "ever wrongly (docs/plans.md)");
}

absl::StatusOr<v1::CreateSessionRequest> MakeSessionRequest(const SessionFlags& flags,
                                                            const core::PinholeIntrinsics& k) {
  const SessionFlags f = WithPreset(flags);
  v1::CreateSessionRequest req;
  req.set_floorplan_id(f.floorplan);
  req.set_observation_kind(ParseObservationKind(f.kind));
  if (req.observation_kind() == v1::OBSERVATION_KIND_UNSPECIFIED) {
    return absl::InvalidArgumentError("--kind must be depth, rays or rgb");
  }
  const std::optional<v1::ObservationModel> model = ParseModel(f.model);
  if (!model.has_value()) {
    return absl::InvalidArgumentError("--model must be mono, multi, fused or hard_rule");
  }
  req.set_observation_model(*model);
  if (f.likelihood_scale < 0 || !std::isfinite(f.likelihood_scale))
    return absl::InvalidArgumentError("--likelihood-scale must be >= 0");
  req.mutable_filter()->set_likelihood_scale(f.likelihood_scale);
  if (f.truncation_m < 0 || !std::isfinite(f.truncation_m))
    return absl::InvalidArgumentError("--truncation must be >= 0");
  req.mutable_filter()->set_truncation_m(f.truncation_m);
  if (!(f.wall_crossing >= 0 && f.wall_crossing <= 1))
    return absl::InvalidArgumentError("--wall-crossing must be in [0, 1]");
  req.mutable_filter()->set_wall_crossing_probability(f.wall_crossing);
  if (!f.cost.empty()) {
    const std::optional<v1::RobustCost> cost = ParseCost(f.cost);
    if (!cost.has_value()) {
      return absl::InvalidArgumentError(
          "--cost must be l1, truncated_l1, asymmetric or beam_mixture");
    }
    req.mutable_filter()->set_cost(*cost);
  }
  v1::CameraIntrinsics* in = req.mutable_intrinsics();
  in->set_fx(k.fx);
  in->set_fy(k.fy);
  in->set_cx(k.cx);
  in->set_cy(k.cy);
  in->set_width(k.width);
  in->set_height(k.height);
  return req;
}

void AddSessionCreateOptions(CLI::App* sc, SessionCreateArgs* a) {
  sc->add_option("--floorplan", a->session.floorplan)->required();
  sc->add_option("--kind", a->session.kind, "depth | rays | rgb");
  a->session.AddTo(sc);
  sc->add_option("--intrinsics", a->intrinsics, "fx,fy,cx,cy,width,height");
  sc->add_option("--dataset", a->dataset, "take the intrinsics from this dataset's scene");
  sc->add_option("--scene", a->scene);
}

int RunSessionCreate(sdk::FlocClient& client, SessionCreateArgs a) {
  core::PinholeIntrinsics k;
  if (!a.dataset.empty()) {
    absl::StatusOr<sim::F3LocScene> scene = LoadScene(a.dataset, &a.scene);
    if (!scene.ok()) return Fail(scene.status());
    k = scene->intrinsics;
  } else {
    absl::StatusOr<core::PinholeIntrinsics> parsed = ParseIntrinsics(a.intrinsics);
    if (!parsed.ok()) {
      std::fprintf(stderr, "floc: %s\n", std::string(parsed.status().message()).c_str());
      return 2;
    }
    k = *parsed;
  }
  absl::StatusOr<v1::CreateSessionRequest> req = MakeSessionRequest(a.session, k);
  if (!req.ok()) return Fail(req.status());
  absl::StatusOr<v1::SessionInfo> r = client.CreateSession(*req);
  if (!r.ok()) return Fail(r.status());
  std::printf("%s\n", r->session_id().c_str());
  return 0;
}

int RunSessionGet(sdk::FlocClient& client, const std::string& id) {
  absl::StatusOr<v1::SessionInfo> r = client.GetSession(id);
  if (!r.ok()) return Fail(r.status());
  std::printf("%s\n", r->DebugString().c_str());
  return 0;
}

int RunSessionClose(sdk::FlocClient& client, const std::string& id) {
  absl::StatusOr<v1::CloseSessionResponse> r = client.CloseSession(id);
  if (!r.ok()) return Fail(r.status());
  std::printf("closed %s after %llu frames\n", id.c_str(),
              static_cast<unsigned long long>(r->frames()));
  return 0;
}

int RunPosterior(sdk::FlocClient& client, const std::string& session, const std::string& out) {
  absl::StatusOr<v1::GetPosteriorResponse> r = client.GetPosterior(session);
  if (!r.ok()) return Fail(r.status());
  if (absl::Status s = core::WriteFileAtomic(out, r->png()); !s.ok()) return Fail(s);
  std::printf("posterior: %s (%ux%u, %.3f m/px)\n", out.c_str(), r->width_px(), r->height_px(),
              r->metres_per_pixel());
  return 0;
}

}  // namespace floc::client
