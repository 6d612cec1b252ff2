#include "eval/eval_cli.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/parallel.h"
#include "eval/config.h"
#include "eval/f3loc_scene.h"
#include "eval/report.h"
#include "eval/runner.h"
#ifdef FLOC_EVAL_WITH_GRPC
#include "eval/grpc_backend.h"
#endif

namespace floc::eval {

void AddEvalCliOptions(CLI::App* app, EvalCliArgs* a, bool with_server_option) {
  app->add_option("--dataset", a->datasets,
                  "F3Loc-format dataset root, or LABEL=ROOT (repeatable)");
  app->add_option("--suite-data", a->suite_data,
                  "folder with one floc-synth output per suite scene");
  app->add_option("--split", a->split, "scenes to use: test | val | train | all")
      ->capture_default_str();
  app->add_option("--suite", a->suite_path, "benchmark suite JSON (experiments and scene names)");
  app->add_option("--experiment", a->experiment_json,
                  "an experiment as a JSON object (repeatable; see eval/config.h)");
  app->add_option("--only", a->only, "run only these experiments of the suite")->delimiter(',');
  app->add_option("--out", a->out_dir, "output folder")->capture_default_str();
  app->add_option("--title", a->title, "report title")->capture_default_str();
  app->add_option("--threads", a->threads,
                  "threads in total, including the main one (0 = all cores)")
      ->capture_default_str()
      ->check(CLI::Range(0, 256));
  app->add_flag("--no-plots", a->no_plots, "skip the PNG plots");
  if (with_server_option) {
    app->add_option(
        "--server", a->server,
        "run sequences through a running flocd at host:port (single-frame stays in process)");
    app->add_option("--tls-ca", a->tls_ca, "--server: PEM CA of its certificate (enables TLS)")
        ->envname("FLOC_TLS_CA");
    app->add_option("--tls-cert", a->tls_cert, "--server: PEM client certificate, for mTLS")
        ->envname("FLOC_TLS_CERT");
    app->add_option("--tls-key", a->tls_key, "--server: PEM key of --tls-cert")
        ->envname("FLOC_TLS_KEY");
    app->add_option("--token", a->token, "--server: bearer token (prefer FLOC_TOKEN)")
        ->envname("FLOC_TOKEN");
  }
  app->add_flag("--quiet", a->quiet, "no progress lines");
}

std::string QuoteCommand(int argc, char** argv, int first, const std::string& program) {
  std::string command = program;
  for (int i = first; i < argc; ++i) {
    const std::string a = argv[i];
    command += a.find_first_of(" {}\"'") == std::string::npos ? " " + a : " '" + a + "'";
  }
  return command;
}

namespace {

// The experiments to run: the suite's (filtered by --only), then each
// --experiment, else one default oracle experiment.
struct ExperimentPlan {
  std::vector<SuiteExperiment> experiments;
  std::string suite_name;
  std::vector<std::string> suite_scenes;  // the suite's scene groups, in order
};

absl::StatusOr<ExperimentPlan> LoadExperiments(const EvalCliArgs& args) {
  ExperimentPlan plan;
  if (!args.suite_path.empty()) {
    absl::StatusOr<Suite> suite = LoadSuite(args.suite_path);
    if (!suite.ok()) return suite.status();
    plan.suite_name = suite->name;
    for (const SuiteScene& s : suite->scenes) plan.suite_scenes.push_back(s.name);
    for (SuiteExperiment& e : suite->experiments) {
      const auto& only = args.only;
      if (!only.empty() && std::find(only.begin(), only.end(), e.config.name) == only.end()) {
        continue;
      }
      plan.experiments.push_back(std::move(e));
    }
  }
  for (const std::string& text : args.experiment_json) {
    SuiteExperiment e;
    if (absl::Status s = ApplyExperimentJson(text, &e.config); !s.ok()) return s;
    plan.experiments.push_back(std::move(e));
  }
  if (plan.experiments.empty()) {
    SuiteExperiment e;
    e.config.name = "oracle";
    e.config.description = "oracle rays, default options";
    plan.experiments.push_back(std::move(e));
  }
  return plan;
}

// Scenes from every dataset root (labelled "LABEL/scene" when given as
// LABEL=ROOT), plus the suite's groups under --suite-data.
absl::StatusOr<std::vector<std::unique_ptr<SceneInterface>>> OpenScenes(
    const EvalCliArgs& args, const std::vector<std::string>& suite_scenes) {
  std::vector<std::pair<std::string, std::string>> roots;  // (label, root)
  for (const std::string& d : args.datasets) {
    const size_t eq = d.find('=');
    if (eq == std::string::npos) {
      roots.emplace_back("", d);
    } else {
      roots.emplace_back(d.substr(0, eq), d.substr(eq + 1));
    }
  }
  if (!args.suite_data.empty()) {
    if (suite_scenes.empty()) return absl::InvalidArgumentError("--suite-data needs --suite");
    for (const std::string& group : suite_scenes) {
      roots.emplace_back(group, absl::StrCat(args.suite_data, "/", group, "/f3loc"));
    }
  }
  if (roots.empty())
    return absl::InvalidArgumentError("give --dataset or --suite with --suite-data");
  std::vector<std::unique_ptr<SceneInterface>> owned;
  for (const auto& [label, root] : roots) {
    absl::StatusOr<std::vector<std::unique_ptr<SceneInterface>>> scenes =
        OpenF3LocScenes(root, args.split, label);
    if (!scenes.ok()) return scenes.status();
    for (auto& s : *scenes) owned.push_back(std::move(s));
  }
  if (owned.empty()) return absl::InvalidArgumentError("no scenes to evaluate");
  return owned;
}

// The flocd backend for --server (null without it); its caveat goes to 'notes'.
absl::StatusOr<std::unique_ptr<LocalizationBackendInterface>> MakeRemote(
    const EvalCliArgs& args, const SceneInterface& first_scene, std::vector<std::string>* notes) {
  const std::string& server = args.server;
  if (server.empty()) return nullptr;
#ifdef FLOC_EVAL_WITH_GRPC
  absl::StatusOr<EvalFrame> first = first_scene.Frame(0, {});
  if (!first.ok()) return first.status();
  GrpcBackendOptions g;
  g.address = server;
  g.intrinsics = first->intrinsics;
  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials =
      sdk::ChannelCredentialsFor({args.tls_ca, args.tls_cert, args.tls_key});
  if (!credentials.ok()) return credentials.status();
  g.credentials = *credentials;
  g.token = args.token;
  notes->push_back(absl::StrCat(
      "sequences ran on flocd at ", server,
      " with the server's ray table and filter options: the floc.v1 API has no field for an "
      "experiment's robust cost, scale or heading count, so those settings apply to the "
      "single-frame (in-process) figures only"));
  return std::unique_ptr<LocalizationBackendInterface>(std::make_unique<GrpcBackend>(g));
#else
  (void)first_scene;
  (void)notes;
  return absl::FailedPreconditionError(
      "--server needs floc-eval built with the server (FLOC_BUILD_SERVER=ON)");
#endif
}

// The scenes of 'owned' an experiment runs on: its "scenes" name suite
// groups, and a scene "G/x" belongs to G.
std::vector<const SceneInterface*> ScenesFor(
    const SuiteExperiment& e, const std::vector<std::unique_ptr<SceneInterface>>& owned) {
  auto group_of = [](const std::string& scene_name) {
    const size_t slash = scene_name.find('/');
    return slash == std::string::npos ? scene_name : scene_name.substr(0, slash);
  };
  std::vector<const SceneInterface*> scenes;
  for (const auto& s : owned) {
    if (e.scenes.empty() ||
        std::find(e.scenes.begin(), e.scenes.end(), group_of(s->name())) != e.scenes.end()) {
      scenes.push_back(s.get());
    }
  }
  return scenes;
}

}  // namespace

int RunEvalCli(const EvalCliArgs& args, const std::string& program, const std::string& command) {
  auto fail = [&](const std::string& what) {
    std::fprintf(stderr, "%s: %s\n", program.c_str(), what.c_str());
    return 1;
  };
  absl::StatusOr<ExperimentPlan> plan = LoadExperiments(args);
  if (!plan.ok()) return fail(plan.status().ToString());
  absl::StatusOr<std::vector<std::unique_ptr<SceneInterface>>> owned =
      OpenScenes(args, plan->suite_scenes);
  if (!owned.ok()) return fail(std::string(owned.status().message()));
  if (!args.quiet) {
    std::fprintf(stderr, "%s: %zu scenes, %zu experiments\n", program.c_str(), owned->size(),
                 plan->experiments.size());
  }
  // ParallelFor runs chunks on the calling thread too, so 'threads' in total
  // means threads - 1 pool workers (no pool for 1).
  int threads = args.threads;
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::unique_ptr<core::ThreadPool> pool_owner;
  if (threads > 1) pool_owner = std::make_unique<core::ThreadPool>(threads - 1);
  core::ThreadPool* const pool = pool_owner.get();

  std::vector<std::string> notes;  // run-level notes for the report
  absl::StatusOr<std::unique_ptr<LocalizationBackendInterface>> remote =
      MakeRemote(args, *owned->front(), &notes);
  if (!remote.ok()) return fail(std::string(remote.status().message()));
  std::vector<ExperimentResult> results;
  for (const SuiteExperiment& e : plan->experiments) {
    if (!args.quiet) {
      std::fprintf(stderr, "%s: experiment %s (%s)\n", program.c_str(), e.config.name.c_str(),
                   e.config.description.c_str());
    }
    absl::StatusOr<ExperimentResult> r =
        RunExperiment(e.config, ScenesFor(e, *owned), remote->get(), pool, !args.quiet);
    if (!r.ok()) {
      if (e.config.source == SourceKind::kEncoder &&
          (r.status().code() == absl::StatusCode::kFailedPrecondition ||
           r.status().code() == absl::StatusCode::kNotFound)) {
        // No model configured, or its directory is absent (no trained model
        // yet): say so in the report rather than failing the suite.
        std::fprintf(stderr, "%s: skipping %s: %s\n", program.c_str(), e.config.name.c_str(),
                     r.status().ToString().c_str());
        notes.push_back(
            absl::StrCat("experiment `", e.config.name, "` skipped: ", r.status().message()));
        continue;
      }
      return fail(r.status().ToString());
    }
    results.push_back(std::move(*r));
  }

  ReportOptions report;
  report.out_dir = args.out_dir;
  report.title = args.title;
  report.command = command;
  report.suite = plan->suite_name;
  report.write_plots = !args.no_plots;
  report.notes = notes;
  absl::StatusOr<std::vector<std::string>> files = WriteReport(results, report);
  if (!files.ok()) return fail(files.status().ToString());
  if (!args.quiet) {
    std::fprintf(stderr, "%s: wrote %s\n", program.c_str(), absl::StrJoin(*files, ", ").c_str());
  }
  return 0;
}

}  // namespace floc::eval
