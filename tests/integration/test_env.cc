#include "tests/integration/test_env.h"

#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "core/testing/model_dirs.h"
#include "server/conversions.h"
#include "server/options.h"

namespace floc::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  const char* tmp = std::getenv("TMPDIR");
  std::string tmpl = absl::StrCat(tmp != nullptr ? tmp : "/tmp", "/floc-test-XXXXXX");
  char* made = mkdtemp(tmpl.data());
  path_ = made != nullptr ? made : "/tmp/floc-test-fallback";
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

std::string TestDataset(const DatasetSpec& spec) {
  static std::mutex mu;
  static std::map<std::string, std::string>* cache = new std::map<std::string, std::string>();
  static TempDir* root = new TempDir();  // lives for the process (removed at exit is not needed)
  const std::string key = absl::StrCat(spec.frames, "-", spec.min_size_m, "-", spec.max_size_m, "-",
                                       spec.width, "x", spec.height, "-", spec.hfov_deg, "-",
                                       spec.seed, "-", spec.style, "-", spec.tilt_sigma_deg);
  std::lock_guard<std::mutex> lock(mu);
  auto it = cache->find(key);
  if (it != cache->end()) return it->second;
  const std::string out = absl::StrCat(root->path(), "/", cache->size());
  const std::string cmd =
      absl::StrCat(FLOC_SYNTH_BIN, " --out ", out, " --buildings 1 --sequences 1 --frames ",
                   spec.frames, " --style ", spec.style, " --seed ", spec.seed,
                   " --trajectory t --format f3loc --width ", spec.width, " --height ", spec.height,
                   " --hfov ", spec.hfov_deg, " --min-size ", spec.min_size_m, " --max-size ",
                   spec.max_size_m, " --tilt-sigma ", spec.tilt_sigma_deg, " --threads 2 --quiet");
  if (std::system(cmd.c_str()) != 0) return "";
  (*cache)[key] = out + "/f3loc";
  return out + "/f3loc";
}

absl::StatusOr<sim::F3LocScene> LoadFirstScene(const std::string& root) {
  absl::StatusOr<sim::F3LocDatasetReader> reader = sim::F3LocDatasetReader::Open(root);
  if (!reader.ok()) return reader.status();
  if (reader->scenes().empty()) return absl::NotFoundError("no scenes");
  return reader->LoadScene(reader->scenes().front());
}

std::string TestModelDir() {
  return core::testing::ModelDirFromEnv("FLOC_MODEL_DIR", FLOC_DEFAULT_MODEL_DIR);
}

std::string TestFusedModelDir() {
  return core::testing::ModelDirFromEnv("FLOC_FUSED_MODEL_DIR", FLOC_DEFAULT_FUSED_MODEL_DIR);
}

v1::ServerOptions TestServerOptions(const std::string& data_dir) {
  v1::ServerOptions o = server::DefaultServerOptions();
  o.set_listen_address("127.0.0.1:0");
  o.set_metrics_address("");
  o.set_data_dir(data_dir);
  o.set_log_level("warn");
  o.set_shutdown_grace_s(2);
  o.mutable_workers()->set_num_workers(4);
  return o;
}

std::unique_ptr<server::FlocServer> StartServer(const v1::ServerOptions& options) {
  absl::StatusOr<std::unique_ptr<server::FlocServer>> s = server::FlocServer::Start(options);
  if (!s.ok()) return nullptr;
  return std::move(*s);
}

absl::StatusOr<v1::UploadFloorplanResponse> UploadScene(sdk::FlocClient& client,
                                                        const sim::F3LocScene& scene,
                                                        const std::string& id) {
  absl::StatusOr<std::string> yaml = core::ReadFile(scene.path + "/map_ros.yaml");
  if (!yaml.ok()) return yaml.status();
  absl::StatusOr<std::string> png = core::ReadFile(scene.path + "/map_ros.png");
  if (!png.ok()) return png.status();
  v1::UploadMetadata meta;
  meta.set_id(id);
  meta.set_display_name("test building");
  meta.set_format(v1::FLOORPLAN_FORMAT_ROS_YAML);
  return client.UploadFloorplan(meta, *png, *yaml, 64 << 10);
}

v1::CreateSessionRequest SessionRequest(const std::string& floorplan_id,
                                        const core::PinholeIntrinsics& k,
                                        v1::ObservationKind kind) {
  v1::CreateSessionRequest req;
  req.set_floorplan_id(floorplan_id);
  req.set_observation_kind(kind);
  server::ToProto(k, req.mutable_intrinsics());
  return req;
}

bool MakeTestCertificates(const std::string& dir) {
  const std::string script = absl::StrCat(
      "set -e; cd '", dir, "'; ",
      // CA, and a second CA that signed nothing of ours.
      "for ca in ca other; do openssl req -x509 -newkey rsa:2048 -nodes -days 2 ",
      "-subj /CN=floc-test-$ca -keyout $ca.key -out $ca.pem; done; ",
      // Server certificate for 127.0.0.1 / localhost, signed by ca.
      "openssl req -newkey rsa:2048 -nodes -subj /CN=localhost -keyout server.key ",
      "-out server.csr; printf 'subjectAltName=IP:127.0.0.1,DNS:localhost' > san.ext; ",
      "openssl x509 -req -in server.csr -CA ca.pem -CAkey ca.key -CAcreateserial -days 2 ",
      "-extfile san.ext -out server.pem; ",
      // Client certificate signed by ca.
      "openssl req -newkey rsa:2048 -nodes -subj /CN=floc-client -keyout client.key ",
      "-out client.csr; openssl x509 -req -in client.csr -CA ca.pem -CAkey ca.key ",
      "-CAcreateserial -days 2 -out client.pem", " > openssl.log 2>&1");
  return std::system(script.c_str()) == 0;
}

}  // namespace floc::testing
