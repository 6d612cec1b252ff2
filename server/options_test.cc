#include "server/options.h"

#include <gmock/gmock.h>
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "core/file_util.h"

namespace floc::server {
namespace {

using ::testing::HasSubstr;

TEST(OptionsTest, DefaultsValidate) {
  EXPECT_TRUE(ValidateServerOptions(DefaultServerOptions()).ok());
}

TEST(OptionsTest, ShippedConfigParsesValidatesAndEqualsDefaults) {
  // Tests run from the source root (floc_cc_test's WORKING_DIRECTORY).
  absl::StatusOr<v1::ServerOptions> o = LoadServerOptionsFile("deploy/config/flocd.textproto");
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_TRUE(ValidateServerOptions(*o).ok());
  std::string diff;
  google::protobuf::util::MessageDifferencer d;
  d.ReportDifferencesToString(&diff);
  EXPECT_TRUE(d.Compare(DefaultServerOptions(), *o)) << diff;
}

TEST(OptionsTest, KubernetesConfigParsesAndValidates) {
  absl::StatusOr<v1::ServerOptions> o = LoadServerOptionsFile("deploy/k8s/base/flocd.textproto");
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_TRUE(ValidateServerOptions(*o).ok()) << ValidateServerOptions(*o);
  EXPECT_EQ(o->registry().url().rfind("postgresql://", 0), 0u);
}

TEST(OptionsTest, RegistryUrlMustBePostgres) {
  v1::ServerOptions o = DefaultServerOptions();
  o.mutable_registry()->set_url("mysql://db/floc");
  absl::Status s = ValidateServerOptions(o);
  EXPECT_TRUE(absl::IsInvalidArgument(s));
  EXPECT_NE(s.message().find("registry.url"), std::string::npos) << s;
  o.mutable_registry()->set_url("postgres://floc@db/floc");
  EXPECT_TRUE(ValidateServerOptions(o).ok());
  o.mutable_registry()->set_reconcile_interval_s(0.5);
  EXPECT_NE(ValidateServerOptions(o).message().find("registry.reconcile_interval_s"),
            std::string::npos);
}

TEST(OptionsTest, UnknownFieldsAreRejectedWithTheirPosition) {
  auto t = ParseServerOptions("listen_address: \"a:1\"\nbogus_field: 3\n", /*json=*/false);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(std::string(t.status().message()), HasSubstr("line 2"));
  EXPECT_THAT(std::string(t.status().message()), HasSubstr("bogus_field"));
  auto j = ParseServerOptions(R"({"listenAddress": "a:1", "bogus": 1})", /*json=*/true);
  ASSERT_FALSE(j.ok());
  EXPECT_THAT(std::string(j.status().message()), HasSubstr("bogus"));
}

TEST(OptionsTest, FileFieldsOverrideDefaults) {
  auto o = ParseServerOptions(R"({"sessions": {"maxSessions": 5}})", /*json=*/true);
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->sessions().max_sessions(), 5);
  EXPECT_EQ(o->sessions().idle_timeout_s(), 600);  // default kept
  EXPECT_EQ(o->sessions().max_belief_bytes(), 48 << 20);
  EXPECT_EQ(o->listen_address(), "127.0.0.1:50051");
}

TEST(OptionsTest, ValidationNamesTheField) {
  struct Case {
    const char* text;
    const char* field;
  } cases[] = {
      {"workers { num_workers: -1 }", "workers.num_workers"},
      {"workers { num_workers: 0 }", "workers.num_workers"},  // explicit 0 is not "unset"
      {"sessions { max_sessions: 0 }", "sessions.max_sessions"},
      {"sessions { max_sessions: 4 max_sessions_per_principal: 5 }",
       "sessions.max_sessions_per_principal"},
      {"sessions { max_sessions_per_principal: -1 }", "sessions.max_sessions_per_principal"},
      {"sessions { max_belief_bytes: 65535 }", "sessions.max_belief_bytes"},
      {"sessions { max_belief_bytes: -1 }", "sessions.max_belief_bytes"},
      {"ray_table { num_headings: 0 }", "ray_table"},
      {"workers { queue_capacity: -5 }", "workers.queue_capacity"},
      {"sessions { idle_timeout_s: -1 }", "sessions.idle_timeout_s"},
      {"limits { max_image_dimension: 3 }", "limits.max_image_dimension"},
      {"limits { max_message_bytes: 10 }", "limits.max_message_bytes"},
      {"limits { max_rays: 100 max_matched_rays: 200 }", "limits.max_matched_rays"},
      {"limits { max_floorplans_per_principal: -1 }", "limits.max_floorplans_per_principal"},
      {"limits { max_floorplan_bytes_per_principal: -1 }",
       "limits.max_floorplan_bytes_per_principal"},
      {"log_level: \"loud\"", "log_level"},
      {"listen_address: \"nowhere\"", "listen_address"},
      {"ray_table { num_headings: 2 }", "ray_table"},
      {"default_filter { truncation_m: -1 }", "default_filter.truncation_m"},
      {"default_filter { wall_crossing_probability: 1.5 }",
       "default_filter.wall_crossing_probability"},
  };
  for (const Case& c : cases) {
    auto o = ParseServerOptions(c.text, false);
    ASSERT_TRUE(o.ok()) << c.text;
    absl::Status s = ValidateServerOptions(*o);
    EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument) << c.text;
    EXPECT_THAT(std::string(s.message()), HasSubstr(c.field)) << c.text;
  }
}

TEST(OptionsTest, FilterOverridesLayer) {
  v1::FilterOptions base, session;
  base.set_likelihood_scale(20);
  base.set_truncation_m(2);
  session.set_likelihood_scale(5);
  session.set_disable_refinement(true);
  session.set_wall_crossing_probability(0.25);
  auto lo = ToCoreLocalizerOptions(base, session);
  ASSERT_TRUE(lo.ok());
  EXPECT_EQ(lo->likelihood.scale, 5);
  EXPECT_EQ(lo->filter.wall_crossing.crossing_probability, 0.25);
  EXPECT_EQ(lo->likelihood.truncation_m, 2);
  EXPECT_FALSE(lo->refine_with_observation);
  EXPECT_EQ(lo->filter.motion.sigma_xy_m, core::MotionNoise{}.sigma_xy_m);
}

TEST(OptionsTest, ModelDirResolution) {
  const std::string existing = std::filesystem::temp_directory_path().string();
  EXPECT_EQ(ResolveModelDir("", existing), existing);  // unset: the shipped model if present
  EXPECT_EQ(ResolveModelDir("", "/nonexistent/floc-model"), "");
  EXPECT_EQ(ResolveModelDir("", ""), "");
  EXPECT_EQ(ResolveModelDir("none", existing), "");                // disabled
  EXPECT_EQ(ResolveModelDir("/my/model", existing), "/my/model");  // explicit: must load
  EXPECT_EQ(ResolveModelDir("/nonexistent/x", ""), "/nonexistent/x");
}

TEST(OptionsTest, MissingFileIsNotFound) {
  EXPECT_EQ(LoadServerOptionsFile("/nonexistent/flocd.textproto").status().code(),
            absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace floc::server
