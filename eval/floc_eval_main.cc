// floc-eval: runs F3Loc-format datasets through the engine (in process, or
// a running flocd with --server) and writes the papers' metrics as
// results.md, results.json and PNG plots. `floc eval` is the same command
// inside the floc CLI (eval/eval_cli.h).
//
//   floc-eval --suite eval/suites/benchmark.json --suite-data data/eval-suite --out out/eval
//   floc-eval --dataset DIR --experiment '{"name":"oracle","source":"oracle"}' --out out/x
//
// With --suite-data, suite scene S is read from <suite-data>/S/f3loc (what
// scripts/eval_suite.sh has floc-synth write) and its scenes are named
// "S/<scene>"; --dataset LABEL=DIR labels a dataset the same way.
//
// Progress goes to stderr; the exit status is non-zero on any error.
#include <CLI/CLI.hpp>

#include "eval/eval_cli.h"

int main(int argc, char** argv) {
  CLI::App app{"floc-eval: evaluate floorplan localization with F3Loc's metrics"};
  floc::eval::EvalCliArgs args;
  floc::eval::AddEvalCliOptions(&app, &args, /*with_server_option=*/true);
  CLI11_PARSE(app, argc, argv);
  return floc::eval::RunEvalCli(args, "floc-eval",
                                floc::eval::QuoteCommand(argc, argv, 1, "floc-eval"));
}
