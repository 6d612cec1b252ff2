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

int RunEvalCli(const EvalCliArgs& args, const std::string& program, const std::string& command) {
  auto fail = [&](const std::string& what) {
    std::fprintf(stderr, "%s: %s\n", program.c_str(), what.c_str());
    return 1;
  };
  const auto& datasets = args.datasets;
  const auto& suite_data = args.suite_data;
  const auto& split = args.split;
  const auto& suite_path = args.suite_path;
  const auto& experiment_json = args.experiment_json;
  const auto& only = args.only;
  const auto& out_dir = args.out_dir;
  const auto& title = args.title;
  int threads = args.threads;
  const bool no_plots = args.no_plots, quiet = args.quiet;
  const auto& server = args.server;
  // Experiments: from the suite, then from --experiment, else one default.
  std::vector<floc::eval::SuiteExperiment> experiments;
  std::string suite_name;
  std::vector<std::string> suite_scenes;  // in suite order
  if (!suite_path.empty()) {
    absl::StatusOr<floc::eval::Suite> suite = floc::eval::LoadSuite(suite_path);
    if (!suite.ok()) return fail(suite.status().ToString());
    suite_name = suite->name;
    for (const floc::eval::SuiteScene& s : suite->scenes) suite_scenes.push_back(s.name);
    for (floc::eval::SuiteExperiment& e : suite->experiments) {
      if (!only.empty() && std::find(only.begin(), only.end(), e.config.name) == only.end()) {
        continue;
      }
      experiments.push_back(std::move(e));
    }
  }
  for (const std::string& text : experiment_json) {
    floc::eval::SuiteExperiment e;
    if (absl::Status s = floc::eval::ApplyExperimentJson(text, &e.config); !s.ok()) {
      return fail(s.ToString());
    }
    experiments.push_back(std::move(e));
  }
  if (experiments.empty()) {
    floc::eval::SuiteExperiment e;
    e.config.name = "oracle";
    e.config.description = "oracle rays, default options";
    experiments.push_back(std::move(e));
  }

  // Scenes from every dataset root (labelled "LABEL/scene" when given as
  // LABEL=ROOT), plus the suite's groups under --suite-data.
  std::vector<std::pair<std::string, std::string>> roots;  // (label, root)
  for (const std::string& d : datasets) {
    const size_t eq = d.find('=');
    if (eq == std::string::npos) {
      roots.emplace_back("", d);
    } else {
      roots.emplace_back(d.substr(0, eq), d.substr(eq + 1));
    }
  }
  if (!suite_data.empty()) {
    if (suite_scenes.empty()) return fail("--suite-data needs --suite");
    for (const std::string& group : suite_scenes) {
      roots.emplace_back(group, absl::StrCat(suite_data, "/", group, "/f3loc"));
    }
  }
  if (roots.empty()) return fail("give --dataset or --suite with --suite-data");
  std::vector<std::unique_ptr<floc::eval::SceneInterface>> owned;
  for (const auto& [label, root] : roots) {
    absl::StatusOr<std::vector<std::unique_ptr<floc::eval::SceneInterface>>> scenes =
        floc::eval::OpenF3LocScenes(root, split, label);
    if (!scenes.ok()) return fail(scenes.status().ToString());
    for (auto& s : *scenes) owned.push_back(std::move(s));
  }
  if (owned.empty()) return fail("no scenes to evaluate");
  // An experiment's "scenes" names suite groups: a scene "G/x" belongs to G.
  auto group_of = [](const std::string& scene_name) {
    const size_t slash = scene_name.find('/');
    return slash == std::string::npos ? scene_name : scene_name.substr(0, slash);
  };
  if (!quiet) {
    std::fprintf(stderr, "%s: %zu scenes, %zu experiments\n", program.c_str(), owned.size(),
                 experiments.size());
  }

  // ParallelFor runs chunks on the calling thread too, so 'threads' in total
  // means threads - 1 pool workers (no pool for 1).
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::unique_ptr<floc::core::ThreadPool> pool_owner;
  if (threads > 1) pool_owner = std::make_unique<floc::core::ThreadPool>(threads - 1);
  floc::core::ThreadPool* const pool = pool_owner.get();

  std::vector<std::string> notes;  // run-level notes for the report
  std::unique_ptr<floc::eval::LocalizationBackendInterface> remote;
  if (!server.empty()) {
#ifdef FLOC_EVAL_WITH_GRPC
    absl::StatusOr<floc::eval::EvalFrame> first = owned.front()->Frame(0, {});
    if (!first.ok()) return fail(first.status().ToString());
    floc::eval::GrpcBackendOptions g;
    g.address = server;
    g.intrinsics = first->intrinsics;
    remote = std::make_unique<floc::eval::GrpcBackend>(g);
    notes.push_back(absl::StrCat(
        "sequences ran on flocd at ", server,
        " with the server's ray table and filter options: the floc.v1 API has no field for an "
        "experiment's robust cost, scale or heading count, so those settings apply to the "
        "single-frame (in-process) figures only"));
#else
    return fail("--server needs floc-eval built with the server (FLOC_BUILD_SERVER=ON)");
#endif
  }
  std::vector<floc::eval::ExperimentResult> results;
  for (const floc::eval::SuiteExperiment& e : experiments) {
    std::vector<const floc::eval::SceneInterface*> scenes;
    if (!quiet) {
      std::fprintf(stderr, "%s: experiment %s (%s)\n", program.c_str(), e.config.name.c_str(),
                   e.config.description.c_str());
    }
    for (const auto& s : owned) {
      if (e.scenes.empty() ||
          std::find(e.scenes.begin(), e.scenes.end(), group_of(s->name())) != e.scenes.end()) {
        scenes.push_back(s.get());
      }
    }
    absl::StatusOr<floc::eval::ExperimentResult> r =
        floc::eval::RunExperiment(e.config, scenes, remote.get(), pool, !quiet);
    if (!r.ok()) {
      if (e.config.source == floc::eval::SourceKind::kEncoder &&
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

  floc::eval::ReportOptions report;
  report.out_dir = out_dir;
  report.title = title;
  report.command = command;
  report.suite = suite_name;
  report.write_plots = !no_plots;
  report.notes = notes;
  absl::StatusOr<std::vector<std::string>> files = floc::eval::WriteReport(results, report);
  if (!files.ok()) return fail(files.status().ToString());
  if (!quiet) {
    std::fprintf(stderr, "%s: wrote %s\n", program.c_str(), absl::StrJoin(*files, ", ").c_str());
  }
  return 0;
}

}  // namespace floc::eval
