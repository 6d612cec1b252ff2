// The evaluation command shared by `floc-eval` (engine in process, or a
// flocd with --server) and `floc eval` (a flocd by default): options and the
// run, so both binaries offer the same flags and write the same reports.
// Thread-safety: RunEvalCli is not reentrant (it prints progress).
#ifndef FLOC_EVAL_EVAL_CLI_H_
#define FLOC_EVAL_EVAL_CLI_H_

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace floc::eval {

struct EvalCliArgs {
  std::vector<std::string> datasets;
  std::string suite_data;
  std::string split = "all";
  std::string suite_path;
  std::vector<std::string> experiment_json;
  std::vector<std::string> only;
  std::string out_dir = "out/eval";
  std::string title = "floc evaluation";
  int threads = 2;
  bool no_plots = false, quiet = false;
  std::string server;  // empty: sequences run in process
  // With server: TLS files (PEM; the CA enables TLS) and a bearer token,
  // as the floc CLI's --tls-ca / --tls-cert / --tls-key / --token.
  std::string tls_ca, tls_cert, tls_key, token;
};

// Adds the evaluation options to 'app' (a program or a subcommand);
// 'with_server_option' adds --server and its TLS / token options (floc eval
// takes the CLI's own).
void AddEvalCliOptions(CLI::App* app, EvalCliArgs* args, bool with_server_option);

// Runs the evaluation and writes the report; returns the exit status and
// prints errors to stderr prefixed with 'program'. 'command' is recorded in
// the report as the command that produced it.
int RunEvalCli(const EvalCliArgs& args, const std::string& program, const std::string& command);

// The command line as a shell would need it quoted.
std::string QuoteCommand(int argc, char** argv, int first, const std::string& program);

}  // namespace floc::eval

#endif  // FLOC_EVAL_EVAL_CLI_H_
