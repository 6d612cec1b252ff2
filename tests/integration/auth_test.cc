// Bearer tokens and roles against a real in-process flocd: every RPC with no
// token, an unknown token and a token of too small a role; sessions belong
// to the principal that created them.
#include "server/auth.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "sdk/dataset_frames.h"
#include "sdk/floc_client.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

// The fixture server's sessions.max_sessions_per_principal and
// limits.max_floorplans_per_principal.
constexpr int kSessionsPerPrincipal = 2;
constexpr int kFloorplansPerPrincipal = 2;

using sdk::FlocClient;
constexpr auto kTimeout = std::chrono::seconds(20);

class AuthTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = TestDataset();
    ASSERT_FALSE(root_.empty());
    auto scene = LoadFirstScene(root_);
    ASSERT_TRUE(scene.ok()) << scene.status();
    scene_ = std::move(*scene);
    const std::string tokens = absl::StrCat(
        "# test principals\n", server::TokenHash("alice-secret"), " alice admin\n",
        server::TokenHash("bob-secret"), " bob localize\n", server::TokenHash("carol-secret"),
        "   carol   localize,read\n", server::TokenHash("dave-secret"), " dave read\n",
        server::TokenHash("erin-secret"), " erin admin\n");
    const std::string file = data_.path() + "/tokens";
    ASSERT_TRUE(core::WriteFileAtomic(file, tokens).ok());
    options_ = TestServerOptions(data_.path() + "/data");
    options_.mutable_auth()->set_token_file(file);
    options_.mutable_sessions()->set_max_sessions_per_principal(kSessionsPerPrincipal);
    options_.mutable_limits()->set_max_floorplans_per_principal(kFloorplansPerPrincipal);
    server_ = StartServer(options_);
    ASSERT_NE(server_, nullptr);
  }
  // Stops the server and starts it again on the same data directory with
  // 'options' (what an operator's config change and restart does).
  void Restart(const v1::ServerOptions& options) {
    server_.reset();
    options_ = options;
    server_ = StartServer(options_);
    ASSERT_NE(server_, nullptr);
  }
  std::unique_ptr<FlocClient> As(const std::string& token) {
    auto c = std::make_unique<FlocClient>(server_->address(), kTimeout);
    c->set_token(token);
    return c;
  }
  v1::CreateSessionRequest Request() const {
    return SessionRequest("bldg", scene_.intrinsics, v1::OBSERVATION_KIND_DEPTH);
  }
  // The status of a Localize stream's first frame for 'session'.
  absl::Status FirstFrame(FlocClient& c, const std::string& session) {
    auto stream = c.OpenLocalize(session, std::chrono::seconds(20));
    if (!stream.ok()) return stream.status();
    auto frame = sdk::BuildFrame(scene_, 0, sdk::FrameBuildOptions{});
    if (!frame.ok()) return frame.status();
    return (*stream)->Step(*frame).status();
  }

  TempDir data_;
  v1::ServerOptions options_;
  std::string root_;
  sim::F3LocScene scene_;
  std::unique_ptr<server::FlocServer> server_;
};

TEST_F(AuthTest, EveryRpcNeedsAKnownTokenWithItsRole) {
  auto alice = As("alice-secret");
  ASSERT_TRUE(UploadScene(*alice, scene_, "bldg").ok());
  auto bob = As("bob-secret");
  auto bob_session = bob->CreateSession(Request());
  ASSERT_TRUE(bob_session.ok()) << bob_session.status();
  const std::string sid = bob_session->session_id();

  for (const std::string& token : {std::string(), std::string("not-a-token")}) {
    SCOPED_TRACE(token.empty() ? "no token" : "unknown token");
    auto c = As(token);
    const auto kUnauth = absl::StatusCode::kUnauthenticated;
    EXPECT_EQ(UploadScene(*c, scene_, "other").status().code(), kUnauth);
    EXPECT_EQ(c->GetFloorplan("bldg").status().code(), kUnauth);
    EXPECT_EQ(c->ListFloorplans().status().code(), kUnauth);
    EXPECT_EQ(c->DeleteFloorplan("bldg", true).status().code(), kUnauth);
    EXPECT_EQ(c->CreateSession(Request()).status().code(), kUnauth);
    EXPECT_EQ(FirstFrame(*c, sid).code(), kUnauth);
    EXPECT_EQ(c->GetSession(sid).status().code(), kUnauth);
    EXPECT_EQ(c->GetPosterior(sid).status().code(), kUnauth);
    EXPECT_EQ(c->CloseSession(sid).status().code(), kUnauth);
    auto health = c->CheckHealth();  // exempt
    ASSERT_TRUE(health.ok()) << health.status();
    EXPECT_TRUE(*health);
  }
  // read: floorplans only.
  auto dave = As("dave-secret");
  const auto kDenied = absl::StatusCode::kPermissionDenied;
  EXPECT_TRUE(dave->ListFloorplans().ok());
  EXPECT_TRUE(dave->GetFloorplan("bldg").ok());
  EXPECT_EQ(UploadScene(*dave, scene_, "other").status().code(), kDenied);
  EXPECT_EQ(dave->DeleteFloorplan("bldg", true).status().code(), kDenied);
  EXPECT_EQ(dave->CreateSession(Request()).status().code(), kDenied);
  EXPECT_EQ(FirstFrame(*dave, sid).code(), kDenied);
  EXPECT_EQ(dave->GetSession(sid).status().code(), kDenied);
  EXPECT_EQ(dave->GetPosterior(sid).status().code(), kDenied);
  EXPECT_EQ(dave->CloseSession(sid).status().code(), kDenied);
  // localize: sessions, not floorplan admin.
  absl::Status upload = UploadScene(*bob, scene_, "other").status();
  EXPECT_EQ(upload.code(), kDenied);
  EXPECT_THAT(std::string(upload.message()), ::testing::HasSubstr("'admin'"));
  EXPECT_EQ(bob->DeleteFloorplan("bldg", true).status().code(), kDenied);
  EXPECT_TRUE(bob->ListFloorplans().ok());
  EXPECT_TRUE(FirstFrame(*bob, sid).ok());
  EXPECT_TRUE(bob->GetSession(sid).ok());
  EXPECT_TRUE(bob->CloseSession(sid).ok());
  // admin: everything.
  EXPECT_TRUE(alice->DeleteFloorplan("bldg", true).ok());
}

TEST_F(AuthTest, AnotherPrincipalCannotSeeOrUseASession) {
  auto alice = As("alice-secret");
  ASSERT_TRUE(UploadScene(*alice, scene_, "bldg").ok());
  auto bob = As("bob-secret");
  auto carol = As("carol-secret");
  auto session = bob->CreateSession(Request());
  ASSERT_TRUE(session.ok());
  const std::string sid = session->session_id();
  ASSERT_TRUE(FirstFrame(*bob, sid).ok());
  const auto kNotFound = absl::StatusCode::kNotFound;
  EXPECT_EQ(carol->GetSession(sid).status().code(), kNotFound);
  EXPECT_EQ(carol->GetPosterior(sid).status().code(), kNotFound);
  EXPECT_EQ(FirstFrame(*carol, sid).code(), kNotFound);
  EXPECT_EQ(carol->CloseSession(sid).status().code(), kNotFound);
  // Even an admin is another principal here.
  EXPECT_EQ(alice->GetSession(sid).status().code(), kNotFound);
  // Bob's session is untouched by all that.
  auto info = bob->GetSession(sid);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->frames(), 1u);
}

TEST_F(AuthTest, EachPrincipalHoldsAtMostItsQuotaOfSessions) {
  auto alice = As("alice-secret");
  ASSERT_TRUE(UploadScene(*alice, scene_, "bldg").ok());
  auto bob = As("bob-secret");
  std::vector<std::string> ids;
  for (int i = 0; i < kSessionsPerPrincipal; ++i) {
    auto s = bob->CreateSession(Request());
    ASSERT_TRUE(s.ok()) << s.status();
    ids.push_back(s->session_id());
  }
  auto over = bob->CreateSession(Request());
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(over.status().message()),
              ::testing::HasSubstr("sessions.max_sessions_per_principal"));
  // Another principal is not held back by bob's sessions.
  EXPECT_TRUE(As("carol-secret")->CreateSession(Request()).ok());
  // Closing one frees bob's slot.
  ASSERT_TRUE(bob->CloseSession(ids.front()).ok());
  EXPECT_TRUE(bob->CreateSession(Request()).ok());
}

TEST_F(AuthTest, EachPrincipalOwnsAtMostItsQuotaOfFloorplans) {
  const auto kExhausted = absl::StatusCode::kResourceExhausted;
  auto alice = As("alice-secret");
  auto erin = As("erin-secret");
  ASSERT_TRUE(UploadScene(*alice, scene_, "a1").ok());
  ASSERT_TRUE(UploadScene(*alice, scene_, "a2").ok());
  auto over = UploadScene(*alice, scene_, "a3");
  EXPECT_EQ(over.status().code(), kExhausted);
  EXPECT_THAT(std::string(over.status().message()),
              ::testing::HasSubstr("limits.max_floorplans_per_principal"));
  EXPECT_EQ(alice->GetFloorplan("a3").status().code(), absl::StatusCode::kNotFound);
  // Replacing an id it owns is not one more.
  EXPECT_TRUE(UploadScene(*alice, scene_, "a1").ok());
  // Another principal has its own quota; replacing alice's id moves it.
  ASSERT_TRUE(UploadScene(*erin, scene_, "e1").ok());
  auto moved = UploadScene(*erin, scene_, "a2");
  ASSERT_TRUE(moved.ok()) << moved.status();
  EXPECT_EQ(moved->floorplan().owner(), "erin");
  EXPECT_EQ(UploadScene(*erin, scene_, "e2").status().code(), kExhausted);
  auto a1 = alice->GetFloorplan("a1");
  ASSERT_TRUE(a1.ok());
  EXPECT_EQ(a1->owner(), "alice");
  ASSERT_TRUE(UploadScene(*alice, scene_, "a3").ok());  // alice owns a1 and a3 now
  // Deleting frees the slot.
  ASSERT_TRUE(erin->DeleteFloorplan("e1", false).ok());
  EXPECT_TRUE(UploadScene(*erin, scene_, "e2").ok());
}

// Uploads racing each other each pass the early checks; the check at
// publication keeps the owner within its quota anyway.
TEST_F(AuthTest, ConcurrentUploadsCannotOvershootTheFloorplanQuota) {
  constexpr int kUploads = 5;
  // Room for every upload on the precompute pool: refusals are the quota's.
  v1::ServerOptions o = options_;
  o.mutable_workers()->set_precompute_workers(2);
  o.mutable_workers()->set_precompute_queue(kUploads);
  Restart(o);
  std::vector<absl::Status> results(kUploads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kUploads; ++i) {
    threads.emplace_back([&, i] {
      results[i] = UploadScene(*As("alice-secret"), scene_, absl::StrCat("c", i)).status();
    });
  }
  for (std::thread& t : threads) t.join();
  int ok = 0;
  for (const absl::Status& r : results) {
    if (r.ok()) {
      ++ok;
      continue;
    }
    EXPECT_EQ(r.code(), absl::StatusCode::kResourceExhausted) << r;
    EXPECT_THAT(std::string(r.message()),
                ::testing::HasSubstr("limits.max_floorplans_per_principal"));
  }
  EXPECT_EQ(ok, kFloorplansPerPrincipal);
  auto list = As("alice-secret")->ListFloorplans();
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->floorplans_size(), kFloorplansPerPrincipal);
}

TEST_F(AuthTest, ByteQuotaCountsSourceAndRayTableAndOwnersSurviveRestart) {
  auto alice = As("alice-secret");
  auto first = UploadScene(*alice, scene_, "a1");
  ASSERT_TRUE(first.ok()) << first.status();
  const v1::FloorplanInfo& info = first->floorplan();
  EXPECT_EQ(info.owner(), "alice");
  const int64_t table = info.precompute().table_bytes();
  ASSERT_GT(table, 0);
  // Source bytes: the PNG and the YAML that were sent.
  EXPECT_GT(info.stored_bytes(), table);
  EXPECT_LT(info.stored_bytes(), table + (int64_t{64} << 20));

  // Room for two such floorplans, not three; no count quota.
  v1::ServerOptions o = options_;
  o.mutable_limits()->set_max_floorplans_per_principal(0);
  o.mutable_limits()->set_max_floorplan_bytes_per_principal(info.stored_bytes() * 5 / 2);
  Restart(o);
  alice = As("alice-secret");
  auto reloaded = alice->GetFloorplan("a1");
  ASSERT_TRUE(reloaded.ok()) << reloaded.status();
  EXPECT_EQ(reloaded->owner(), "alice");
  EXPECT_EQ(reloaded->stored_bytes(), info.stored_bytes());
  ASSERT_TRUE(UploadScene(*alice, scene_, "a2").ok());
  auto over = UploadScene(*alice, scene_, "a3");
  EXPECT_EQ(over.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_THAT(std::string(over.status().message()),
              ::testing::HasSubstr("limits.max_floorplan_bytes_per_principal"));
  EXPECT_TRUE(UploadScene(*As("erin-secret"), scene_, "e1").ok());
}

// An operator edits the token file and reloads (flocd: SIGHUP): new calls
// and the next frame of an open stream see the new tokens; a file that does
// not load changes nothing.
TEST_F(AuthTest, TokenReloadTakesEffectWithoutRestart) {
  const auto kUnauth = absl::StatusCode::kUnauthenticated;
  ASSERT_TRUE(UploadScene(*As("alice-secret"), scene_, "bldg").ok());
  auto bob = As("bob-secret");
  auto session = bob->CreateSession(Request());
  ASSERT_TRUE(session.ok()) << session.status();
  auto stream = bob->OpenLocalize(session->session_id(), std::chrono::seconds(20));
  ASSERT_TRUE(stream.ok());
  auto f0 = sdk::BuildFrame(scene_, 0, sdk::FrameBuildOptions{});
  auto f1 = sdk::BuildFrame(scene_, 1, sdk::FrameBuildOptions{});
  ASSERT_TRUE(f0.ok() && f1.ok());
  ASSERT_TRUE((*stream)->Step(*f0).ok());

  // bob's token revoked, frank's added.
  const std::string file = options_.auth().token_file();
  ASSERT_TRUE(core::WriteFileAtomic(
                  file, absl::StrCat(server::TokenHash("alice-secret"), " alice admin\n",
                                     server::TokenHash("frank-secret"), " frank localize\n"))
                  .ok());
  ASSERT_TRUE(server_->ReloadTokens().ok());
  EXPECT_EQ(bob->CreateSession(Request()).status().code(), kUnauth);
  auto next = (*stream)->Step(*f1);
  EXPECT_EQ(next.status().code(), kUnauth) << next.status();
  EXPECT_THAT(std::string(next.status().message()), ::testing::HasSubstr("revoked"));
  auto frank = As("frank-secret");
  EXPECT_TRUE(frank->CreateSession(Request()).ok());
  // bob's session is still his: frank cannot see it.
  EXPECT_EQ(frank->GetSession(session->session_id()).status().code(), absl::StatusCode::kNotFound);

  ASSERT_TRUE(core::WriteFileAtomic(file, "garbage line\n").ok());
  absl::Status bad = server_->ReloadTokens();
  EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bad.message()), ::testing::HasSubstr(":1:"));
  EXPECT_TRUE(frank->CreateSession(Request()).ok());
  EXPECT_EQ(bob->CreateSession(Request()).status().code(), kUnauth);
}

TEST(TokenFileTest, BadLinesAreNamedAndRolesImplyTheWeakerOnes) {
  auto bad = server::TokenAuthenticator::Parse("abc alice admin\n", "tokens");
  EXPECT_THAT(std::string(bad.status().message()), ::testing::HasSubstr("tokens:1:"));
  const std::string h = server::TokenHash("t");
  auto role = server::TokenAuthenticator::Parse("\n# c\n" + h + " alice root\n", "tokens");
  EXPECT_THAT(std::string(role.status().message()), ::testing::HasSubstr("tokens:3: unknown role"));
  auto dup = server::TokenAuthenticator::Parse(h + " a read\n" + h + " b read\n", "f");
  EXPECT_THAT(std::string(dup.status().message()), ::testing::HasSubstr("twice"));
  auto ok = server::TokenAuthenticator::Parse(h + " alice admin\n", "f");
  ASSERT_TRUE(ok.ok());
  std::multimap<grpc::string_ref, grpc::string_ref> md;
  const std::string value = "Bearer t";
  md.emplace("authorization", value);
  server::Principal p;
  EXPECT_TRUE((*ok)->Authorize(md, server::Role::kRead, "M", &p).ok());
  EXPECT_TRUE(p.Has(server::Role::kLocalize));
  EXPECT_EQ(p.name, "alice");
}

}  // namespace
}  // namespace floc::testing
