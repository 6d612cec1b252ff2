#include "eval/config.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "absl/strings/match.h"

namespace floc::eval {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr char kSuite[] = R"({
  "name": "tiny",
  "scenes": [{"name": "a", "synth_args": ["--seed", "9000001"]}, {"name": "b"}],
  "defaults": {"headings": 36, "cost": "l1", "segments_per_scene": 2},
  "experiments": [
    {"name": "oracle-36", "source": "oracle"},
    {"name": "depth-asym", "source": "depth", "cost": "asymmetric", "headings": 72,
     "scenes": ["b"], "single_frame": false, "ray_spacing_deg": 5,
     "window_dropped_mass": 1e-3, "window_background_multiple": 0}
  ]
})";

TEST(ConfigTest, ParsesSuiteWithDefaultsAndOverrides) {
  absl::StatusOr<Suite> suite = ParseSuite(kSuite);
  ASSERT_TRUE(suite.ok()) << suite.status();
  EXPECT_EQ(suite->name, "tiny");
  ASSERT_EQ(suite->scenes.size(), 2u);
  EXPECT_THAT(suite->scenes[0].synth_args, ElementsAre("--seed", "9000001"));
  ASSERT_EQ(suite->experiments.size(), 2u);
  const ExperimentConfig& a = suite->experiments[0].config;
  EXPECT_EQ(a.source, SourceKind::kOracle);
  EXPECT_EQ(a.table.num_headings, 36);
  EXPECT_EQ(a.localizer.likelihood.cost, core::RobustCost::kL1);
  EXPECT_EQ(a.sequence.max_segments_per_scene, 2);
  EXPECT_TRUE(suite->experiments[0].scenes.empty());
  const ExperimentConfig& b = suite->experiments[1].config;
  EXPECT_EQ(b.source, SourceKind::kDepthImage);
  EXPECT_EQ(b.table.num_headings, 72);
  EXPECT_EQ(b.localizer.likelihood.cost, core::RobustCost::kAsymmetric);
  EXPECT_FALSE(b.run_single_frame);
  EXPECT_NEAR(b.depth.bearings.spacing_rad, 5 * kDeg, 1e-12);
  EXPECT_EQ(b.localizer.filter.window.dropped_mass, 1e-3);
  EXPECT_EQ(a.localizer.filter.window.dropped_mass, core::FilterWindowOptions{}.dropped_mass);
  EXPECT_EQ(b.localizer.filter.window.background_multiple, 0.0);
  EXPECT_EQ(a.localizer.filter.window.background_multiple,
            core::FilterWindowOptions{}.background_multiple);
  EXPECT_THAT(suite->experiments[1].scenes, ElementsAre("b"));
}

TEST(ConfigTest, RejectsTyposAndInconsistencies) {
  EXPECT_THAT(ParseSuite(R"({"name":"x","scenes":[],"experiments":[{"name":"e","headngs":36}]})")
                  .status()
                  .message(),
              HasSubstr("headngs"));
  EXPECT_THAT(ParseSuite(R"({"name":"x","scenes":[],"experiments":[{"name":"e","scenes":["zz"]}]})")
                  .status()
                  .message(),
              HasSubstr("zz"));
  EXPECT_THAT(ParseSuite(R"({"name":"x","scenes":[],"experiments":[{"name":"e"},{"name":"e"}]})")
                  .status()
                  .message(),
              HasSubstr("duplicate"));
  EXPECT_FALSE(
      ParseSuite(R"({"name":"x","scenes":[],"experiments":[{"name":"e","cost":"l3"}]})").ok());
  EXPECT_FALSE(
      ParseSuite(R"({"name":"x","scenes":[],"experiments":[{"name":"e","headings":"many"}]})")
          .ok());
  EXPECT_FALSE(ParseSuite("not json").ok());
  EXPECT_FALSE(ParseSuite(R"({"name":"x","scenes":[],"experiments":[],"extra":1})").ok());
}

TEST(ConfigTest, NamesRoundTrip) {
  for (core::RobustCost c : {core::RobustCost::kL1, core::RobustCost::kTruncatedL1,
                             core::RobustCost::kAsymmetric, core::RobustCost::kBeamMixture}) {
    absl::StatusOr<core::RobustCost> parsed = ParseRobustCost(RobustCostName(c));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, c);
  }
  for (core::MatchMode m : {core::MatchMode::kF3Loc, core::MatchMode::kGeneral}) {
    absl::StatusOr<core::MatchMode> parsed = ParseMatchMode(MatchModeName(m));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, m);
  }
  for (SourceKind k : {SourceKind::kOracle, SourceKind::kDepthImage, SourceKind::kDepthScan,
                       SourceKind::kColumnDepth, SourceKind::kEncoder}) {
    absl::StatusOr<SourceKind> parsed = ParseSourceKind(SourceKindName(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
}

TEST(ConfigTest, ExperimentJsonAppliesOntoConfig) {
  ExperimentConfig c;
  ASSERT_TRUE(ApplyExperimentJson(R"({"name":"n","mode":"f3loc","oracle_noise_m":0.05})", &c).ok());
  EXPECT_EQ(c.name, "n");
  EXPECT_EQ(c.localizer.likelihood.mode, core::MatchMode::kF3Loc);
  EXPECT_NEAR(c.oracle.range_noise_m, 0.05, 1e-12);
  ASSERT_TRUE(
      ApplyExperimentJson(R"({"truncation_m":1,"wall_crossing_probability":0.3})", &c).ok());
  EXPECT_EQ(c.localizer.likelihood.truncation_m, 1.0);
  EXPECT_EQ(c.localizer.filter.wall_crossing.crossing_probability, 0.3);
  EXPECT_FALSE(ApplyExperimentJson(R"({"scenes":["a"]})", &c).ok());
}

// The suites the repository ships (eval/suites, read from the source tree: ctest runs in it).
// Each loads; every scene names its --seed; a seed names one scene recipe in every suite
// that uses it (probe suites share the benchmark's data directory, so their scenes must be
// the benchmark's own); benchmark suites use held-out seeds (>= 9,000,001, never trained on).
TEST(ConfigTest, ShippedSuitesLoadAndEachSeedNamesOneScene) {
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator("eval/suites")) {
    if (e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 2u) << "run from the source tree";
  std::map<std::string, std::pair<std::string, std::vector<std::string>>> recipe_of_seed;
  for (const auto& f : files) {
    absl::StatusOr<Suite> suite = LoadSuite(f.string());
    ASSERT_TRUE(suite.ok()) << f << ": " << suite.status();
    for (const SuiteScene& sc : suite->scenes) {
      const auto it = std::find(sc.synth_args.begin(), sc.synth_args.end(), "--seed");
      ASSERT_TRUE(it != sc.synth_args.end() && it + 1 != sc.synth_args.end())
          << f << " scene " << sc.name << " has no --seed";
      const std::string& seed = *(it + 1);
      if (absl::StartsWith(suite->name, "floc-benchmark")) {
        EXPECT_GE(std::stoull(seed), 9'000'001u) << f << " scene " << sc.name;
      }
      const auto [known, inserted] = recipe_of_seed.try_emplace(seed, sc.name, sc.synth_args);
      if (!inserted) {
        EXPECT_EQ(known->second.first, sc.name) << f << ": seed " << seed;
        EXPECT_EQ(known->second.second, sc.synth_args) << f << ": seed " << seed;
      }
    }
  }
}

}  // namespace
}  // namespace floc::eval
