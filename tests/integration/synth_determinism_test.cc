// floc-synth's promise (docs/sim.md): the same arguments give byte-identical
// files. Two runs into different folders, every file compared by SHA-256;
// a different seed must change the renders.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/file_util.h"
#include "tests/integration/test_env.h"

namespace floc::testing {
namespace {

namespace fs = std::filesystem;

std::map<std::string, std::string> HashTree(const std::string& root) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    auto bytes = core::ReadFile(e.path().string());
    EXPECT_TRUE(bytes.ok()) << e.path();
    out[fs::relative(e.path(), root).string()] = core::Sha256Hex(bytes.ok() ? *bytes : "");
  }
  return out;
}

std::string Synth(const std::string& out, int seed) {
  const std::string cmd = absl::StrCat(
      FLOC_SYNTH_BIN, " --out ", out, " --buildings 2 --sequences 1 --frames 12 --style mix",
      " --seed ", seed, " --trajectory t --width 96 --height 72 --format f3loc,scannet",
      " --ply-spacing 0.2 --min-size 8 --max-size 10 --threads 2 --quiet");
  return std::system(cmd.c_str()) == 0 ? out : "";
}

TEST(SynthDeterminismTest, SameArgumentsGiveByteIdenticalFiles) {
  TempDir dir;
  const std::string a = Synth(dir.path() + "/a", 11);
  const std::string b = Synth(dir.path() + "/b", 11);
  const std::string c = Synth(dir.path() + "/c", 12);
  ASSERT_FALSE(a.empty() || b.empty() || c.empty()) << "floc-synth failed";
  const auto ha = HashTree(a), hb = HashTree(b), hc = HashTree(c);
  ASSERT_GT(ha.size(), 20u);
  EXPECT_EQ(ha, hb);
  // Another seed: the same file names, different renders.
  ASSERT_EQ(ha.size(), hc.size());
  int differ = 0;
  for (const auto& [name, hash] : ha) differ += hc.count(name) && hc.at(name) != hash;
  EXPECT_GT(differ, static_cast<int>(ha.size()) / 2);
}

// A terminal floor beyond ~99 m cannot be an F3Loc map.png at 0.01 m/px
// under the floorplan pixel limit: refused with the way out, before the
// (minutes-long) scene is built.
TEST(SynthDeterminismTest, AVeryLargeFloorInTheF3LocLayoutIsRefusedUpFront) {
  TempDir dir;
  const std::string log = dir.path() + "/stderr.txt";
  const std::string cmd = absl::StrCat(
      FLOC_SYNTH_BIN, " --out ", dir.path(), "/out --buildings 1 --sequences 1 --frames 4",
      " --style terminal --min-size 150 --max-size 200 --seed 3 --width 64 --height 48",
      " --format f3loc --quiet 2> ", log);
  EXPECT_NE(std::system(cmd.c_str()), 0);
  auto text = core::ReadFile(log);
  ASSERT_TRUE(text.ok());
  EXPECT_NE(text->find("terminal floor of"), std::string::npos) << *text;
  EXPECT_NE(text->find("--format scannet"), std::string::npos) << *text;
}

}  // namespace
}  // namespace floc::testing
