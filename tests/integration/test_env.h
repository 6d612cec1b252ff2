// Shared fixtures for the service integration tests and the benchmark: temp
// directories, a synthetic dataset written by floc-synth, an in-process
// flocd on 127.0.0.1:0, and floorplan upload from a dataset scene.
// Thread-safety: TestDataset() is safe to call from several threads.
#ifndef FLOC_TESTS_INTEGRATION_TEST_ENV_H_
#define FLOC_TESTS_INTEGRATION_TEST_ENV_H_

#include <functional>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "sdk/floc_client.h"
#include "server/server.h"
#include "sim/dataset_f3loc.h"

namespace floc::testing {

// A fresh directory under $TMPDIR (removed by the destructor).
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

struct DatasetSpec {
  int frames = 40;
  double min_size_m = 14, max_size_m = 18;
  int width = 160, height = 120;
  double hfov_deg = 90;
  uint64_t seed = 7;
  std::string style = "apartment";
  double tilt_sigma_deg = 3;
};

// Runs floc-synth (once per spec and process) and returns the F3Loc root.
std::string TestDataset(const DatasetSpec& spec = {});
absl::StatusOr<sim::F3LocScene> LoadFirstScene(const std::string& root);

// The model directory for RGB tests: $FLOC_MODEL_DIR, else the shipped default
// mono model of the source tree (FLOC_DEFAULT_MODEL_DIR, set once in the
// top-level CMakeLists.txt).
std::string TestModelDir();
// The multi-frame model: $FLOC_FUSED_MODEL_DIR, else the shipped fused model.
std::string TestFusedModelDir();

// Options for a test server: 127.0.0.1:0, no metrics endpoint, 'data_dir'.
v1::ServerOptions TestServerOptions(const std::string& data_dir);
std::unique_ptr<server::FlocServer> StartServer(const v1::ServerOptions& options);

// Uploads the scene's map_ros.yaml + png as 'id'.
absl::StatusOr<v1::UploadFloorplanResponse> UploadScene(sdk::FlocClient& client,
                                                        const sim::F3LocScene& scene,
                                                        const std::string& id);

// Test certificates made by the openssl CLI in 'dir': ca.pem/.key, a second
// CA other.pem/.key that signed nothing of ours, server.pem/.key for
// 127.0.0.1 and localhost, client.pem/.key; all signed by ca, valid 2 days.
// False when openssl failed (its output is in dir/openssl.log).
bool MakeTestCertificates(const std::string& dir);

v1::CreateSessionRequest SessionRequest(const std::string& floorplan_id,
                                        const core::PinholeIntrinsics& k, v1::ObservationKind kind);

}  // namespace floc::testing

#endif  // FLOC_TESTS_INTEGRATION_TEST_ENV_H_
