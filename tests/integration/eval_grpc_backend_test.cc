// eval's GrpcBackend against a real flocd: the same evaluation measures the
// deployed service. Sessions over a RAYS stream must localize as the
// in-process engine does, Reset must start a fresh segment, and a floorplan
// is uploaded once per content however many sessions use it.
#include <gtest/gtest.h>

#include <cmath>

#include "core/file_util.h"
#include "core/observation.h"
#include "core/raymap.h"
#include "eval/backend.h"
#include "eval/grpc_backend.h"
#include "server/auth.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Exact rays from a world-frame pose (11 rays 10 deg apart).
core::Rays OracleRays(const core::Floorplan& fp, const core::Pose2& world) {
  core::Rays r;
  r.bearings = core::EquiangularBearings(11, 10 * kDeg);
  const core::Pose2 m = fp.WorldToMap(world);
  for (double b : r.bearings)
    r.ranges.push_back(core::CastRay(fp, m.translation(), m.yaw + b, 10.0));
  return r;
}

// Runs the scene's frames through a session; returns the last estimates.
std::vector<core::PoseEstimate> RunFrames(eval::BackendSessionInterface& session,
                                          const sim::F3LocScene& scene, size_t frames) {
  std::vector<core::PoseEstimate> out;
  EXPECT_TRUE(session.Reset().ok());
  for (size_t i = 0; i < frames; ++i) {
    std::optional<core::Pose2> motion;
    if (i > 0) motion = core::RelativePose(scene.frames[i - 1].pose, scene.frames[i].pose);
    absl::StatusOr<eval::StepOutput> s =
        session.Step(motion, OracleRays(*scene.map, scene.frames[i].pose));
    EXPECT_TRUE(s.ok()) << s.status();
    if (!s.ok()) break;
    out.push_back(s->estimate);
  }
  return out;
}

double Error(const core::PoseEstimate& e, const core::Pose2& truth) {
  return std::hypot(e.pose.x - truth.x, e.pose.y - truth.y);
}

TEST(EvalGrpcBackendTest, RemoteSessionsLocalizeLikeTheInProcessEngineAndShareOneUpload) {
  TempDir dir;
  std::unique_ptr<server::FlocServer> server = StartServer(TestServerOptions(dir.path()));
  ASSERT_NE(server, nullptr);
  absl::StatusOr<sim::F3LocScene> scene = LoadFirstScene(TestDataset());
  ASSERT_TRUE(scene.ok()) << scene.status();
  const size_t n = std::min<size_t>(scene->frames.size(), 40);
  ASSERT_GE(n, 30u);

  eval::GrpcBackendOptions go;
  go.address = server->address();
  go.intrinsics = scene->intrinsics;
  eval::GrpcBackend remote(go);
  eval::InProcessBackend local(core::LocalizerOptions{}, core::RayTableOptions{}, nullptr);

  auto rs = remote.CreateSession(scene->map);
  ASSERT_TRUE(rs.ok()) << rs.status();
  auto ls = local.CreateSession(scene->map);
  ASSERT_TRUE(ls.ok()) << ls.status();
  const std::vector<core::PoseEstimate> r = RunFrames(**rs, *scene, n);
  const std::vector<core::PoseEstimate> l = RunFrames(**ls, *scene, n);
  ASSERT_EQ(r.size(), n);
  ASSERT_EQ(l.size(), n);
  const core::Pose2& truth = scene->frames[n - 1].pose;
  EXPECT_LT(Error(r.back(), truth), 0.15);
  EXPECT_LT(Error(l.back(), truth), 0.15);
  EXPECT_EQ(r.back().status, core::TrackStatus::kTracking);
  EXPECT_EQ(r.back().status, l.back().status);
  EXPECT_LT(std::hypot(r.back().pose.x - l.back().pose.x, r.back().pose.y - l.back().pose.y), 0.1);
  // The estimate comes from the service (its filter counted the updates).
  EXPECT_GT(r.back().steps, 0);

  // Reset starts a fresh segment (a new session from a uniform prior): the
  // first estimate after it is not yet tracking, whatever came before.
  ASSERT_TRUE((*rs)->Reset().ok());
  absl::StatusOr<eval::StepOutput> first =
      (*rs)->Step(std::nullopt, OracleRays(*scene->map, scene->frames[0].pose));
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_NE(first->estimate.status, core::TrackStatus::kTracking);

  // A second session on the same plan reuses the upload.
  auto rs2 = remote.CreateSession(scene->map);
  ASSERT_TRUE(rs2.ok()) << rs2.status();
  EXPECT_EQ(RunFrames(**rs2, *scene, 5).size(), 5u);
  sdk::FlocClient client(server->address(), std::chrono::seconds(10));
  absl::StatusOr<v1::ListFloorplansResponse> list = client.ListFloorplans();
  ASSERT_TRUE(list.ok()) << list.status();
  EXPECT_EQ(list->floorplans_size(), 1);
}

// floc-eval --server against a flocd that requires mutual TLS and tokens:
// with the CA, a client certificate and a localize token the evaluation
// streams as over plaintext; without the token the service refuses it.
TEST(EvalGrpcBackendTest, SpeaksMutualTlsWithABearerToken) {
  TempDir dir;
  if (!MakeTestCertificates(dir.path())) GTEST_SKIP() << "openssl could not make certificates";
  const std::string tokens = dir.path() + "/tokens";
  ASSERT_TRUE(core::WriteFileAtomic(tokens, server::TokenHash("eval-admin") + " ops admin\n" +
                                                server::TokenHash("eval-read") + " dash read\n")
                  .ok());
  v1::ServerOptions o = TestServerOptions(dir.path() + "/data");
  o.mutable_tls()->set_cert_file(dir.path() + "/server.pem");
  o.mutable_tls()->set_key_file(dir.path() + "/server.key");
  o.mutable_tls()->set_client_ca_file(dir.path() + "/ca.pem");
  o.mutable_auth()->set_token_file(tokens);
  std::unique_ptr<server::FlocServer> server = StartServer(o);
  ASSERT_NE(server, nullptr);
  absl::StatusOr<sim::F3LocScene> scene = LoadFirstScene(TestDataset());
  ASSERT_TRUE(scene.ok()) << scene.status();

  eval::GrpcBackendOptions go;
  go.address = server->address();
  go.intrinsics = scene->intrinsics;
  absl::StatusOr<std::shared_ptr<grpc::ChannelCredentials>> credentials =
      sdk::ChannelCredentialsFor(
          {dir.path() + "/ca.pem", dir.path() + "/client.pem", dir.path() + "/client.key"});
  ASSERT_TRUE(credentials.ok()) << credentials.status();
  go.credentials = *credentials;
  // An admin token uploads the plan and streams a segment that tracks.
  go.token = "eval-admin";
  eval::GrpcBackend remote(go);
  auto session = remote.CreateSession(scene->map);
  ASSERT_TRUE(session.ok()) << session.status();
  const size_t n = std::min<size_t>(scene->frames.size(), 30);
  const std::vector<core::PoseEstimate> r = RunFrames(**session, *scene, n);
  ASSERT_EQ(r.size(), n);
  EXPECT_EQ(r.back().status, core::TrackStatus::kTracking);
  EXPECT_LT(Error(r.back(), scene->frames[n - 1].pose), 0.15);
  // A read token may not upload; no token is refused outright.
  go.token = "eval-read";
  EXPECT_EQ(eval::GrpcBackend(go).CreateSession(scene->map).status().code(),
            absl::StatusCode::kPermissionDenied);
  go.token = "";
  EXPECT_EQ(eval::GrpcBackend(go).CreateSession(scene->map).status().code(),
            absl::StatusCode::kUnauthenticated);
}

}  // namespace
}  // namespace floc::testing
