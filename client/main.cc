// floc: command-line client for flocd.
//   floc [--server host:port] [--timeout s] [--tls-ca ca.pem [--tls-cert c.pem --tls-key c.key]]
//        floorplan upload|import|list|get|delete ...
//   floc session create|get|close ...
//   floc localize --floorplan ID --dataset DIR [--scene S] [--rate HZ] [--png out.png]
//   floc posterior --session ID --out file.png
// Exit codes: 0 ok, 1 RPC/data error, 2 bad arguments.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <string>

#include "client/commands.h"
#include "client/floorplan_import.h"
#include "eval/eval_cli.h"
#include "sdk/floc_client.h"

int main(int argc, char** argv) {
  namespace client = floc::client;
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

  CLI::App* fp = app.add_subcommand("floorplan", "manage floorplans");
  fp->require_subcommand(1);
  client::UploadArgs upload;
  CLI::App* up =
      fp->add_subcommand("upload", "upload a floorplan (ROS YAML, F3Loc map.png or raw image)");
  client::AddUploadOptions(up, &upload);
  client::ImportArgs import;
  CLI::App* imp = fp->add_subcommand(
      "import", "extract the walls of a raw drawing locally: report, warnings, preview PNG");
  client::AddImportOptions(imp, &import);
  CLI::App* ls = fp->add_subcommand("list", "list floorplans");
  std::string get_id, del_id;
  CLI::App* get = fp->add_subcommand("get", "show one floorplan");
  get->add_option("id", get_id)->required();
  CLI::App* del = fp->add_subcommand("delete", "delete a floorplan");
  bool del_force = false;
  del->add_option("id", del_id)->required();
  del->add_flag("--force", del_force, "also close the sessions using it");

  CLI::App* ss = app.add_subcommand("session", "manage sessions");
  ss->require_subcommand(1);
  client::SessionCreateArgs create;
  CLI::App* sc = ss->add_subcommand("create", "create a session (prints its id)");
  client::AddSessionCreateOptions(sc, &create);
  std::string sg_id, sx_id;
  CLI::App* sg = ss->add_subcommand("get", "show a session");
  sg->add_option("id", sg_id)->required();
  CLI::App* sx = ss->add_subcommand("close", "close a session");
  sx->add_option("id", sx_id)->required();

  client::LocalizeArgs localize;
  CLI::App* lz = app.add_subcommand("localize", "stream a dataset sequence through a session");
  client::AddLocalizeOptions(lz, &localize);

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
  // The commands that need no server connection.
  if (*ev) {
    // Sequences go through the flocd given by --server unless --in-process.
    if (!eval_in_process) {
      eval_args.server = server;
      eval_args.tls_ca = tls.ca_file, eval_args.tls_cert = tls.cert_file;
      eval_args.tls_key = tls.key_file, eval_args.token = token;
    }
    return floc::eval::RunEvalCli(eval_args, "floc eval",
                                  floc::eval::QuoteCommand(argc, argv, 1, "floc"));
  }
  if (*imp) return client::RunFloorplanImport(import);

  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials =
      floc::sdk::ChannelCredentialsFor(tls);
  if (!credentials.ok()) {
    std::fprintf(stderr, "floc: %s\n", std::string(credentials.status().message()).c_str());
    return 2;
  }
  floc::sdk::FlocClient flocd(
      server, std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)), *credentials);
  flocd.set_token(token);
  if (*hc) {
    absl::StatusOr<bool> serving = flocd.CheckHealth(hc_service);
    if (!serving.ok()) return client::Fail(serving.status());
    std::printf("%s\n", *serving ? "SERVING" : "NOT_SERVING");
    return *serving ? 0 : 1;
  }
  if (*up) return client::RunUpload(flocd, upload);
  if (*ls) return client::RunListFloorplans(flocd);
  if (*get) return client::RunGetFloorplan(flocd, get_id);
  if (*del) return client::RunDeleteFloorplan(flocd, del_id, del_force);
  if (*sc) return client::RunSessionCreate(flocd, create);
  if (*sg) return client::RunSessionGet(flocd, sg_id);
  if (*sx) return client::RunSessionClose(flocd, sx_id);
  if (*po) return client::RunPosterior(flocd, po_id, po_out);
  return client::RunLocalize(flocd, localize, timeout_s);
}
