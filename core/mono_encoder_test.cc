// Tests of the model manifest and the mono encoder. The model-dependent tests
// use the directory named by the environment variable FLOC_MODEL_DIR, else
// the shipped model (FLOC_DEFAULT_MODEL_DIR, models/floc-mono-v1), and skip
// when neither exists. Its fixtures.json pins the Python reference's outputs.
#include "core/mono_encoder.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "core/file_util.h"
#include "core/gravity.h"
#include "core/model_manifest.h"
#include "core/ray_encoder.h"
#include "core/testing/manifest_json.h"
#include "core/testing/matchers.h"
#include "core/testing/model_dirs.h"
#include "core/testing/temp_dir.h"

namespace floc::core {
namespace {

using ::floc::core::testing::IsOk;
using ::floc::core::testing::ScopedTempDir;
using ::floc::core::testing::StatusIs;
using ::testing::HasSubstr;
using Json = nlohmann::json;

#ifndef FLOC_DEFAULT_MODEL_DIR
#define FLOC_DEFAULT_MODEL_DIR ""
#endif

std::string ModelDir() {
  return testing::ModelDirFromEnv("FLOC_MODEL_DIR", FLOC_DEFAULT_MODEL_DIR);
}

#define SKIP_WITHOUT_MODEL(dir)                                               \
  if (!testing::HasModelManifest(dir))                                        \
  GTEST_SKIP() << "no model directory at '" << dir                            \
               << "' (set FLOC_MODEL_DIR to a floc model, e.g. an export of " \
                  "training/export_mono.py)"

struct Fixture {
  std::string name;
  cv::Mat rgb;      // RGB order
  cv::Mat aligned;  // RGB order, what Python's gravity_align produced
  cv::Mat mask;     // CV_8U, 255 = valid
  PinholeIntrinsics k;
  Eigen::Vector3d gravity;
  std::vector<double> column_depths, column_std;
};

struct Fixtures {
  double tolerance_rel = 0;
  std::vector<Fixture> fixtures;
};

cv::Mat ReadRgb(const std::string& path) {
  cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
  cv::Mat rgb;
  if (!bgr.empty()) cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  return rgb;
}

// Loads fixtures.json of 'dir' (fails the test on a malformed file).
Fixtures LoadFixtures(const std::string& dir) {
  Fixtures out;
  absl::StatusOr<std::string> text = ReadFile(dir + "/fixtures.json");
  EXPECT_TRUE(text.ok()) << text.status();
  if (!text.ok()) return out;
  const Json j = Json::parse(*text);
  out.tolerance_rel = j.at("tolerance_rel").get<double>();
  for (const Json& f : j.at("fixtures")) {
    Fixture x;
    x.name = f.at("rgb").get<std::string>();
    x.rgb = ReadRgb(dir + "/" + x.name);
    x.aligned = ReadRgb(dir + "/" + f.at("aligned").get<std::string>());
    x.mask = cv::imread(dir + "/" + f.at("mask").get<std::string>(), cv::IMREAD_UNCHANGED);
    const Json& k = f.at("intrinsics");
    x.k.fx = k.at(0).get<double>();
    x.k.fy = k.at(1).get<double>();
    x.k.cx = k.at(2).get<double>();
    x.k.cy = k.at(3).get<double>();
    x.k.width = k.at(4).get<int>();
    x.k.height = k.at(5).get<int>();
    const Json& g = f.at("gravity");
    x.gravity = {g.at(0).get<double>(), g.at(1).get<double>(), g.at(2).get<double>()};
    x.column_depths = f.at("column_depths").get<std::vector<double>>();
    x.column_std = f.at("column_std").get<std::vector<double>>();
    EXPECT_FALSE(x.rgb.empty() || x.aligned.empty() || x.mask.empty()) << x.name;
    out.fixtures.push_back(std::move(x));
  }
  EXPECT_FALSE(out.fixtures.empty());
  return out;
}

EncoderFrame FrameOf(const Fixture& f) {
  EncoderFrame e;
  e.rgb = f.rgb;
  e.intrinsics = f.k;
  e.gravity = f.gravity;
  return e;
}

double RelErr(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

// One encoder per test binary: loading imports and warms up the network.
MonoRayEncoder* SharedEncoder() {
  static MonoRayEncoder* encoder = [] {
    MonoEncoderOptions o;
    o.max_networks = 4;
    absl::StatusOr<std::unique_ptr<MonoRayEncoder>> e = MonoRayEncoder::Load(ModelDir(), o);
    EXPECT_TRUE(e.ok()) << e.status();
    return e.ok() ? e->release() : nullptr;
  }();
  return encoder;
}

const Fixtures& SharedFixtures() {
  static const Fixtures* f = new Fixtures(LoadFixtures(ModelDir()));
  return *f;
}

// ---------------------------------------------------------------------------
// With the model.

TEST(MonoEncoderTest, LoadsAndReportsTheManifestVersion) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  absl::StatusOr<ModelManifest> m = ReadModelManifest(dir);
  ASSERT_THAT(m, IsOk());
  absl::StatusOr<std::unique_ptr<RayEncoderInterface>> any = LoadRayEncoder(dir);
  ASSERT_THAT(any, IsOk());
  EXPECT_EQ((*any)->version(), m->version);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->version(), m->version);
  EXPECT_EQ(e->manifest().output.columns, m->output.columns);
  EXPECT_EQ(e->num_networks(), 1);  // the one Load checked
}

TEST(MonoEncoderTest, ColumnPredictionsMatchThePythonReference) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  const Fixtures& fx = SharedFixtures();
  ASSERT_GT(fx.tolerance_rel, 0);
  double worst_depth = 0, worst_std = 0;
  for (const Fixture& f : fx.fixtures) {
    absl::StatusOr<MonoPrediction> p = e->PredictColumns(FrameOf(f));
    ASSERT_THAT(p, IsOk()) << f.name;
    ASSERT_EQ(p->column_depths.size(), f.column_depths.size()) << f.name;
    ASSERT_EQ(p->column_std.size(), f.column_std.size()) << f.name;
    for (size_t c = 0; c < f.column_depths.size(); ++c) {
      const double ed = RelErr(p->column_depths[c], f.column_depths[c]);
      const double es = RelErr(p->column_std[c], f.column_std[c]);
      worst_depth = std::max(worst_depth, ed);
      worst_std = std::max(worst_std, es);
      EXPECT_LE(ed, fx.tolerance_rel) << f.name << " column " << c << ": depth "
                                      << p->column_depths[c] << " vs " << f.column_depths[c];
      EXPECT_LE(es, fx.tolerance_rel)
          << f.name << " column " << c << ": std " << p->column_std[c] << " vs " << f.column_std[c];
    }
  }
  std::printf(
      "[ parity   ] %zu fixtures: max relative error depth %.3g, std %.3g (tolerance %.3g)\n",
      fx.fixtures.size(), worst_depth, worst_std, fx.tolerance_rel);
}

TEST(MonoEncoderTest, GravityAlignmentAgreesWithThePythonReference) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  const Fixtures& fx = SharedFixtures();
  int64_t total = 0, differing = 0, mask_differing = 0;
  int max_abs = 0;
  for (const Fixture& f : fx.fixtures) {
    cv::Mat mask;
    absl::StatusOr<cv::Mat> aligned = GravityAlignImage(f.rgb, f.k, f.gravity, true, &mask);
    ASSERT_THAT(aligned, IsOk()) << f.name;
    ASSERT_EQ(aligned->size(), f.aligned.size()) << f.name;
    ASSERT_EQ(aligned->type(), f.aligned.type()) << f.name;
    ASSERT_EQ(mask.size(), f.mask.size()) << f.name;
    ASSERT_EQ(mask.type(), f.mask.type()) << f.name;
    cv::Mat diff;
    cv::absdiff(*aligned, f.aligned, diff);
    double mx = 0;
    cv::minMaxLoc(diff.reshape(1), nullptr, &mx);
    max_abs = std::max(max_abs, static_cast<int>(mx));
    differing += cv::countNonZero(diff.reshape(1));
    total += static_cast<int64_t>(diff.total()) * diff.channels();
    cv::Mat mdiff;
    cv::compare(mask, f.mask, mdiff, cv::CMP_NE);
    mask_differing += cv::countNonZero(mdiff);
  }
  std::printf(
      "[ align    ] %zu fixtures: max abs difference %d grey levels, %lld of %lld values "
      "differ, %lld mask pixels differ\n",
      fx.fixtures.size(), max_abs, static_cast<long long>(differing), static_cast<long long>(total),
      static_cast<long long>(mask_differing));
  EXPECT_LE(max_abs, 1);
  EXPECT_LT(static_cast<double>(differing), 1e-3 * total);
  EXPECT_EQ(mask_differing, 0);
}

TEST(MonoEncoderTest, RaysComeFromTheColumnPrediction) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  const Fixture& f = SharedFixtures().fixtures.front();
  absl::StatusOr<MonoPrediction> p = e->PredictColumns(FrameOf(f));
  ASSERT_THAT(p, IsOk());
  // Default bearings.
  absl::StatusOr<Rays> rays = e->EncodeFrame(FrameOf(f));
  ASSERT_THAT(rays, IsOk());
  absl::StatusOr<Rays> expected =
      RaysFromColumnDepths(p->column_depths, f.k, DefaultMatchingBearings(f.k));
  ASSERT_THAT(expected, IsOk());
  EXPECT_EQ(rays->bearings, expected->bearings);
  EXPECT_EQ(rays->ranges, expected->ranges);
  EXPECT_TRUE(rays->weights.empty());  // weighting is off by default
  EXPECT_THAT(rays->Validate(), IsOk());
  // Requested bearings, one outside the image (invalid).
  EncoderFrame frame = FrameOf(f);
  frame.bearings = {0.3, 0.0, -0.2, 1.5};
  rays = e->EncodeFrame(frame);
  ASSERT_THAT(rays, IsOk());
  ASSERT_EQ(rays->size(), 4u);
  EXPECT_EQ(rays->bearings, frame.bearings);
  EXPECT_TRUE(rays->is_valid(0) && rays->is_valid(1) && rays->is_valid(2));
  EXPECT_FALSE(rays->is_valid(3));
}

TEST(MonoEncoderTest, UncertaintyWeightsFollowTheSpread) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoEncoderOptions o;
  o.max_networks = 1;
  o.weight_by_uncertainty = true;
  o.uncertainty_relative_sigma = 0.5;
  absl::StatusOr<std::unique_ptr<MonoRayEncoder>> e = MonoRayEncoder::Load(dir, o);
  ASSERT_THAT(e, IsOk());
  const Fixture& f = SharedFixtures().fixtures.front();
  absl::StatusOr<MonoPrediction> p = (*e)->PredictColumns(FrameOf(f));
  ASSERT_THAT(p, IsOk());
  EncoderFrame frame = FrameOf(f);
  frame.bearings = ColumnBearings(f.k, static_cast<int>(p->column_depths.size()));
  absl::StatusOr<Rays> rays = (*e)->EncodeFrame(frame);
  ASSERT_THAT(rays, IsOk());
  ASSERT_EQ(rays->weights.size(), rays->size());
  // At the column centres the interpolation is the identity.
  for (size_t c = 0; c < rays->size(); ++c) {
    ASSERT_TRUE(rays->is_valid(c));
    const double rel = p->column_std[c] / (0.5 * p->column_depths[c]);
    EXPECT_NEAR(rays->weights[c], 1.0 / (1.0 + rel * rel), 1e-5) << c;
    EXPECT_GT(rays->weights[c], 0.0f);
    EXPECT_LE(rays->weights[c], 1.0f);
  }
}

TEST(MonoEncoderTest, ConcurrentEncodingMatchesSequential) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  const std::vector<Fixture>& fixtures = SharedFixtures().fixtures;
  std::vector<MonoPrediction> sequential;
  for (const Fixture& f : fixtures) {
    absl::StatusOr<MonoPrediction> p = e->PredictColumns(FrameOf(f));
    ASSERT_THAT(p, IsOk());
    sequential.push_back(*p);
  }
  constexpr int kThreads = 4;
  const int n = static_cast<int>(fixtures.size());
  std::vector<std::vector<MonoPrediction>> got(kThreads, std::vector<MonoPrediction>(n));
  std::vector<std::vector<absl::Status>> status(kThreads, std::vector<absl::Status>(n));
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      // Each thread starts at a different fixture, so at any moment the
      // threads encode different frames (of different cameras).
      for (int i = 0; i < n; ++i) {
        const int idx = (i + t * n / kThreads) % n;
        absl::StatusOr<MonoPrediction> p = e->PredictColumns(FrameOf(fixtures[idx]));
        status[t][idx] = p.status();
        if (p.ok()) got[t][idx] = *p;
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < kThreads; ++t) {
    for (int i = 0; i < n; ++i) {
      ASSERT_THAT(status[t][i], IsOk());
      EXPECT_EQ(got[t][i].column_depths, sequential[i].column_depths) << "thread " << t << " " << i;
      EXPECT_EQ(got[t][i].column_std, sequential[i].column_std) << "thread " << t << " " << i;
    }
  }
  EXPECT_GE(e->num_networks(), 1);
  EXPECT_LE(e->num_networks(), 4);  // max_networks of the shared encoder
}

TEST(MonoEncoderTest, RejectsBadFrames) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  const Fixture& f = SharedFixtures().fixtures.front();
  EncoderFrame frame = FrameOf(f);
  frame.rgb = cv::Mat();
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame = FrameOf(f);
  cv::resize(f.rgb, frame.rgb, cv::Size(f.k.width / 2, f.k.height / 2));
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame = FrameOf(f);
  cv::cvtColor(f.rgb, frame.rgb, cv::COLOR_RGB2GRAY);
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame = FrameOf(f);
  f.rgb.convertTo(frame.rgb, CV_32FC3);
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame = FrameOf(f);
  frame.gravity = {0, 0, 1};  // camera looking straight down
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame.gravity = {0, std::nan(""), 0};
  EXPECT_THAT(e->PredictColumns(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame.gravity = {0, 9.81, 0};
  EXPECT_THAT(e->PredictColumns(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  frame = FrameOf(f);
  frame.intrinsics.fx = -1;
  EXPECT_THAT(e->EncodeFrame(frame), StatusIs(absl::StatusCode::kInvalidArgument));
  // Still works afterwards.
  EXPECT_THAT(e->EncodeFrame(FrameOf(f)), IsOk());
}

TEST(MonoEncoderTest, EncodeLatency) {
  const std::string dir = ModelDir();
  SKIP_WITHOUT_MODEL(dir);
  MonoRayEncoder* e = SharedEncoder();
  ASSERT_NE(e, nullptr);
  const std::vector<Fixture>& fixtures = SharedFixtures().fixtures;
  auto vga = std::find_if(fixtures.begin(), fixtures.end(),
                          [](const Fixture& f) { return f.k.width == 640 && f.k.height == 480; });
  if (vga == fixtures.end()) GTEST_SKIP() << "no 640x480 fixture";
  const EncoderFrame frame = FrameOf(*vga);
  ASSERT_THAT(e->EncodeFrame(frame), IsOk());  // warm-up
  constexpr int kRuns = 15;
  std::vector<double> total, pre, net;
  for (int i = 0; i < kRuns; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    absl::StatusOr<Rays> rays = e->EncodeFrame(frame);
    total.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    ASSERT_THAT(rays, IsOk());
    absl::StatusOr<MonoPrediction> p = e->PredictColumns(frame);
    ASSERT_THAT(p, IsOk());
    pre.push_back(p->preprocess_ms);
    net.push_back(p->inference_ms);
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::printf(
      "[ latency  ] EncodeFrame 640x480, one caller: median %.2f ms (preprocess %.2f ms, "
      "network %.2f ms; %d runs, OpenCV threads %d)\n",
      median(total), median(pre), median(net), kRuns, cv::getNumThreads());
}

// ---------------------------------------------------------------------------
// Without the model: manifests and model directories written here.

Json GoodManifestJson(const std::string& onnx_sha256) {
  Json j = testing::MonoManifestJson(onnx_sha256);
  j["training"] = {{"anything", "ignored"}};
  return j;
}

// Writes a model dir with 'manifest' and 'onnx' bytes (manifest hash as given).
void WriteModel(const ScopedTempDir& dir, const Json& manifest, const std::string& onnx) {
  ASSERT_THAT(WriteFileAtomic(dir.file("manifest.json"), manifest.dump(1)), IsOk());
  ASSERT_THAT(WriteFileAtomic(dir.file("mono.onnx"), onnx), IsOk());
}

TEST(ModelManifestTest, ReadsAValidManifest) {
  ScopedTempDir dir("floc_manifest");
  const std::string onnx = "bytes";
  WriteModel(dir, GoodManifestJson(Sha256Hex(onnx)), onnx);
  absl::StatusOr<ModelManifest> m = ReadModelManifest(dir.path().string());
  ASSERT_THAT(m, IsOk());
  EXPECT_EQ(m->kind, "mono");
  EXPECT_EQ(m->input.height, 8);
  EXPECT_EQ(m->input.width, 10);
  EXPECT_EQ(m->output.depths_m, (std::vector<double>{0.5, 1.0, 2.0}));
  EXPECT_EQ(m->onnx_path(), dir.file("mono.onnx"));
  absl::StatusOr<std::string> bytes = ReadVerifiedModelFile(*m);
  ASSERT_THAT(bytes, IsOk());
  EXPECT_EQ(*bytes, onnx);
}

TEST(ModelManifestTest, MatchingIsOptionalAndBecomesEncoderMatching) {
  ScopedTempDir dir("floc_manifest");
  Json j = GoodManifestJson(Sha256Hex("bytes"));
  WriteModel(dir, j, "bytes");
  absl::StatusOr<ModelManifest> plain = ReadModelManifest(dir.path().string());
  ASSERT_THAT(plain, IsOk());
  const EncoderMatching none = MatchingFromManifest(*plain);
  EXPECT_FALSE(none.cost.has_value());
  EXPECT_FALSE(none.scale.has_value());
  EXPECT_FALSE(none.ray_spacing_rad.has_value());
  EXPECT_FALSE(none.range_scale_samples.has_value());
  EXPECT_FALSE(none.range_scale_max.has_value());

  j["matching"] = {{"cost", "l1"},
                   {"scale", 3.0},
                   {"ray_spacing_deg", 5.0},
                   {"range_scale_samples", 5},
                   {"range_scale_max", 1.15},
                   {"calibrated_on", "x"}};
  WriteModel(dir, j, "bytes");
  absl::StatusOr<ModelManifest> m = ReadModelManifest(dir.path().string());
  ASSERT_THAT(m, IsOk());
  const EncoderMatching got = MatchingFromManifest(*m);
  EXPECT_EQ(got.cost, RobustCost::kL1);
  EXPECT_EQ(got.scale, 3.0);
  ASSERT_TRUE(got.ray_spacing_rad.has_value());
  EXPECT_NEAR(*got.ray_spacing_rad, 5.0 * kPi / 180.0, 1e-12);
  EXPECT_EQ(got.range_scale_samples, 5);
  EXPECT_EQ(got.range_scale_max, 1.15);

  // The search reaches general matching with an arithmetic cost only; a
  // session that asked for F3Loc matching or the beam model keeps it as is.
  // The client chose cost and scale itself (they stay); the search is the model's.
  const ExplicitMatching client_chose{.cost = true, .scale = true};
  double spacing = 0;
  LikelihoodOptions general;
  ApplyEncoderMatching(got, client_chose, &general, &spacing);
  EXPECT_EQ(general.range_scale_samples, 5);
  EXPECT_EQ(general.range_scale_max, 1.15);
  EXPECT_THAT(general.Validate(), IsOk());
  for (auto edit : {+[](LikelihoodOptions* o) { o->mode = MatchMode::kF3Loc; },
                    +[](LikelihoodOptions* o) { o->cost = RobustCost::kBeamMixture; }}) {
    LikelihoodOptions other;
    edit(&other);
    ApplyEncoderMatching(got, client_chose, &other, &spacing);
    EXPECT_EQ(other.range_scale_samples, 1);
    EXPECT_THAT(other.Validate(), IsOk());
  }
}

// Each edit of the good manifest must give InvalidArgument naming 'field'.
TEST(ModelManifestTest, NamesTheOffendingField) {
  struct Case {
    std::string field;
    std::function<void(Json&)> edit;
  };
  const std::vector<Case> cases = {
      {"format", [](Json& j) { j["format"] = "floc-ray-encoder-v2"; }},
      {"format", [](Json& j) { j.erase("format"); }},
      {"name", [](Json& j) { j.erase("name"); }},
      {"kind", [](Json& j) { j["kind"] = "multiview"; }},
      {"version", [](Json& j) { j["version"] = 3; }},
      {"onnx", [](Json& j) { j["onnx"] = "../mono.onnx"; }},
      {"onnx_sha256", [](Json& j) { j["onnx_sha256"] = "abc"; }},
      {"input", [](Json& j) { j.erase("input"); }},
      {"input.height", [](Json& j) { j["input"].erase("height"); }},
      {"input.height", [](Json& j) { j["input"]["height"] = 0; }},
      {"input.width", [](Json& j) { j["input"]["width"] = 4096; }},
      {"input.width", [](Json& j) { j["input"]["width"] = 10.5; }},
      {"input.rgb_mean",
       [](Json& j) {
         j["input"]["rgb_mean"] = {0.5, 0.5};
       }},
      {"input.rgb_std[2]", [](Json& j) { j["input"]["rgb_std"][2] = 0.0; }},
      {"input.rgb_std[1]", [](Json& j) { j["input"]["rgb_std"][1] = "x"; }},
      {"input.resize", [](Json& j) { j["input"]["resize"] = "linear"; }},
      {"input.channels",
       [](Json& j) {
         j["input"]["channels"] = {"r", "g", "b"};
       }},
      {"input.mask", [](Json& j) { j["input"]["mask"] = false; }},
      {"output.name", [](Json& j) { j["output"]["name"] = ""; }},
      {"output.columns", [](Json& j) { j["output"]["columns"] = 1; }},
      {"output.depths_m", [](Json& j) { j["output"]["depths_m"] = {1.0}; }},
      {"output.depths_m[1]",
       [](Json& j) {
         j["output"]["depths_m"] = {1.0, 1.0, 2.0};
       }},
      {"output.depths_m[0]",
       [](Json& j) {
         j["output"]["depths_m"] = {-1.0, 1.0, 2.0};
       }},
      {"output.depths_m", [](Json& j) { j["output"]["depths_m"] = Json::array(); }},
      {"matching", [](Json& j) { j["matching"] = "l1"; }},
      {"matching.cost",
       [](Json& j) {
         j["matching"] = {{"cost", "l2"}};
       }},
      {"matching.scale",
       [](Json& j) {
         j["matching"] = {{"scale", -3.0}};
       }},
      {"matching.scale",
       [](Json& j) {
         j["matching"] = {{"scale", "4"}};
       }},
      {"matching.ray_spacing_deg",
       [](Json& j) {
         j["matching"] = {{"ray_spacing_deg", 120.0}};
       }},
      {"matching.range_scale_samples",
       [](Json& j) {
         j["matching"] = {{"range_scale_samples", 12}};
       }},
      {"matching.range_scale_max",
       [](Json& j) {
         j["matching"] = {{"range_scale_max", 0.8}};
       }},
  };
  for (const Case& c : cases) {
    ScopedTempDir dir("floc_manifest");
    Json j = GoodManifestJson(Sha256Hex("bytes"));
    c.edit(j);
    WriteModel(dir, j, "bytes");
    absl::StatusOr<ModelManifest> m = ReadModelManifest(dir.path().string());
    EXPECT_THAT(m, StatusIs(absl::StatusCode::kInvalidArgument)) << c.field;
    EXPECT_THAT(std::string(m.status().message()), HasSubstr("'" + c.field + "'")) << c.field;
    EXPECT_THAT(std::string(m.status().message()), HasSubstr("manifest.json")) << c.field;
  }
}

TEST(ModelManifestTest, ReportsMissingAndMalformedFiles) {
  EXPECT_THAT(ReadModelManifest("/nonexistent/floc-model"), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(LoadRayEncoder("/nonexistent/floc-model"), StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(LoadRayEncoder(""), StatusIs(absl::StatusCode::kFailedPrecondition));
  ScopedTempDir empty("floc_manifest");
  absl::StatusOr<ModelManifest> m = ReadModelManifest(empty.path().string());
  EXPECT_THAT(m, StatusIs(absl::StatusCode::kNotFound));
  EXPECT_THAT(std::string(m.status().message()), HasSubstr("manifest.json"));
  ASSERT_THAT(WriteFileAtomic(empty.file("manifest.json"), "{\"format\": "), IsOk());
  EXPECT_THAT(ReadModelManifest(empty.path().string()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  ASSERT_THAT(WriteFileAtomic(empty.file("manifest.json"), "[1, 2]"), IsOk());
  EXPECT_THAT(ReadModelManifest(empty.path().string()),
              StatusIs(absl::StatusCode::kInvalidArgument));
  // A file where the directory should be.
  EXPECT_THAT(ReadModelManifest(empty.file("manifest.json")),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

TEST(ModelManifestTest, LoadChecksTheOnnxFile) {
  // Hash mismatch.
  {
    ScopedTempDir dir("floc_manifest");
    WriteModel(dir, GoodManifestJson(Sha256Hex("other bytes")), "bytes");
    absl::StatusOr<std::unique_ptr<RayEncoderInterface>> e = LoadRayEncoder(dir.path().string());
    EXPECT_THAT(e, StatusIs(absl::StatusCode::kDataLoss));
    EXPECT_THAT(std::string(e.status().message()), HasSubstr("SHA-256"));
  }
  // Missing ONNX.
  {
    ScopedTempDir dir("floc_manifest");
    WriteModel(dir, GoodManifestJson(Sha256Hex("bytes")), "bytes");
    std::filesystem::remove(dir.file("mono.onnx"));
    EXPECT_THAT(LoadRayEncoder(dir.path().string()), StatusIs(absl::StatusCode::kNotFound));
  }
  // Not an ONNX file at all, with a matching hash: OpenCV's import fails.
  {
    ScopedTempDir dir("floc_manifest");
    const std::string junk(1000, '\x7f');
    WriteModel(dir, GoodManifestJson(Sha256Hex(junk)), junk);
    absl::StatusOr<std::unique_ptr<RayEncoderInterface>> e = LoadRayEncoder(dir.path().string());
    EXPECT_THAT(e, StatusIs(absl::StatusCode::kInvalidArgument));
    EXPECT_THAT(std::string(e.status().message()), HasSubstr("mono.onnx"));
  }
  // Bad options.
  {
    MonoEncoderOptions o;
    o.uncertainty_relative_sigma = 0;
    EXPECT_THAT(MonoRayEncoder::Load("/nonexistent", o),
                StatusIs(absl::StatusCode::kInvalidArgument));
    o = {};
    o.max_networks = -1;
    EXPECT_THAT(o.Validate(), StatusIs(absl::StatusCode::kInvalidArgument));
  }
}

TEST(ModelManifestTest, LoadRejectsRealNetworksThatDisagreeWithTheManifest) {
  const std::string model = ModelDir();
  SKIP_WITHOUT_MODEL(model);
  absl::StatusOr<ModelManifest> good = ReadModelManifest(model);
  ASSERT_THAT(good, IsOk());
  absl::StatusOr<std::string> onnx = ReadVerifiedModelFile(*good);
  ASSERT_THAT(onnx, IsOk());
  absl::StatusOr<std::string> manifest_text = ReadFile(model + "/manifest.json");
  ASSERT_THAT(manifest_text, IsOk());
  const Json base = Json::parse(*manifest_text);
  // Truncated ONNX (hash updated to match, so the import itself must fail).
  {
    ScopedTempDir dir("floc_manifest");
    const std::string half = onnx->substr(0, onnx->size() / 2);
    Json j = base;
    j["onnx_sha256"] = Sha256Hex(half);
    WriteModel(dir, j, half);
    absl::StatusOr<std::unique_ptr<RayEncoderInterface>> e = LoadRayEncoder(dir.path().string());
    EXPECT_THAT(e, StatusIs(absl::StatusCode::kInvalidArgument));
  }
  // Shapes that do not match the graph.
  for (const auto& edit : std::vector<std::function<void(Json&)>>{
           [](Json& j) { j["output"]["columns"] = 39; },
           [](Json& j) { j["output"]["depths_m"].erase(0); },
           [](Json& j) { j["output"]["name"] = "no_such_output"; },
           [](Json& j) { j["input"]["width"] = 170; },
       }) {
    ScopedTempDir dir("floc_manifest");
    Json j = base;
    edit(j);
    ASSERT_THAT(WriteFileAtomic(dir.file("manifest.json"), j.dump(1)), IsOk());
    std::filesystem::create_symlink(std::filesystem::absolute(good->onnx_path()),
                                    dir.file(good->onnx));
    absl::StatusOr<std::unique_ptr<RayEncoderInterface>> e = LoadRayEncoder(dir.path().string());
    EXPECT_THAT(e, StatusIs(absl::StatusCode::kInvalidArgument)) << j["output"].dump();
  }
}

}  // namespace
}  // namespace floc::core
