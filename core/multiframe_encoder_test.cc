// Tests of the multi-frame encoder: the manifest's "multiview" section, and,
// with a fused model (FLOC_FUSED_MODEL_DIR, else the shipped
// models/floc-fused-v3; skipped when neither exists), parity with the Python
// reference on its fixtures and the session window's behaviour.
#include "core/multiframe_encoder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/file_util.h"
#include "core/model_manifest.h"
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

#ifndef FLOC_DEFAULT_FUSED_MODEL_DIR
#define FLOC_DEFAULT_FUSED_MODEL_DIR ""
#endif

std::string FusedModelDir() {
  return testing::ModelDirFromEnv("FLOC_FUSED_MODEL_DIR", FLOC_DEFAULT_FUSED_MODEL_DIR);
}

// ---------------------------------------------------------------------------
// The manifest's multiview section (no model needed).

Json SelectionLayer(int rows, int cols) {
  Json w = Json::array();
  for (int r = 0; r < rows; ++r) w.push_back(std::vector<double>(cols, 0.1));
  return {{"weight", w}, {"bias", std::vector<double>(rows, 0.0)}};
}

Json FusedManifestJson() {
  const std::string sha(64, 'a');
  Json j = testing::MonoManifestJson(sha);
  j["kind"] = "fused";
  j["multiview"] = {{"frame_onnx", "frame.onnx"},
                    {"frame_onnx_sha256", sha},
                    {"features_output", "features"},
                    {"feature_channels", 8},
                    {"cost_onnx", "cost.onnx"},
                    {"cost_onnx_sha256", sha},
                    {"cost_input", "cost"},
                    {"cost_output", "prob"},
                    {"columns", 16},
                    {"sources", 3},
                    {"selection", {SelectionLayer(4, 11), SelectionLayer(2, 4)}}};
  return j;
}

absl::StatusOr<ModelManifest> ReadJson(const Json& j) {
  ScopedTempDir dir("floc_fused_manifest");
  EXPECT_THAT(WriteFileAtomic(dir.file("manifest.json"), j.dump(1)), IsOk());
  return ReadModelManifest(dir.path().string());
}

TEST(FusedManifestTest, ReadsTheMultiViewSection) {
  absl::StatusOr<ModelManifest> m = ReadJson(FusedManifestJson());
  ASSERT_THAT(m, IsOk());
  ASSERT_TRUE(m->multiview.has_value());
  EXPECT_EQ(m->multiview->columns, 16);
  ASSERT_EQ(m->multiview->selection.size(), 2u);
  EXPECT_EQ(m->multiview->selection[0].rows, 4);
  EXPECT_EQ(m->multiview->selection[0].cols, 11);
  EXPECT_EQ(m->multiview->selection[0].weight.size(), 44u);
  EXPECT_EQ(m->multiview->hard_rule_position_variance_m2, 0.005);
  EXPECT_EQ(m->multiview->frame_mono_output, "");  // optional: a frame graph of its own
  Json shared = FusedManifestJson();
  shared["multiview"]["frame_mono_output"] = "prob";
  m = ReadJson(shared);
  ASSERT_THAT(m, IsOk());
  EXPECT_EQ(m->multiview->frame_mono_output, "prob");
}

TEST(FusedManifestTest, NamesTheOffendingField) {
  struct Case {
    std::string field;
    std::function<void(Json&)> edit;
  };
  const std::vector<Case> cases = {
      {"multiview", [](Json& j) { j.erase("multiview"); }},
      {"multiview", [](Json& j) { j["kind"] = "mono"; }},
      {"multiview.frame_onnx", [](Json& j) { j["multiview"]["frame_onnx"] = "../x.onnx"; }},
      {"multiview.cost_onnx_sha256", [](Json& j) { j["multiview"]["cost_onnx_sha256"] = "z"; }},
      {"multiview.feature_channels", [](Json& j) { j["multiview"]["feature_channels"] = 0; }},
      {"multiview.columns", [](Json& j) { j["multiview"]["columns"] = 1; }},
      {"multiview.sources", [](Json& j) { j["multiview"]["sources"] = 0; }},
      {"multiview.cost_input", [](Json& j) { j["multiview"]["cost_input"] = ""; }},
      {"multiview.frame_mono_output", [](Json& j) { j["multiview"]["frame_mono_output"] = ""; }},
      {"multiview.frame_mono_output",
       [](Json& j) { j["multiview"]["frame_mono_output"] = "features"; }},
      {"multiview.hard_rule_position_variance_m2",
       [](Json& j) { j["multiview"]["hard_rule_position_variance_m2"] = -1.0; }},
      {"multiview.selection", [](Json& j) { j["multiview"]["selection"] = Json::array(); }},
      {"multiview.selection[0].weight",
       [](Json& j) { j["multiview"]["selection"][0] = SelectionLayer(4, 9); }},
      {"multiview.selection[1].weight",
       [](Json& j) { j["multiview"]["selection"][1] = SelectionLayer(2, 5); }},
      {"multiview.selection[1].bias",
       [](Json& j) { j["multiview"]["selection"][1]["bias"] = {0.0}; }},
      {"multiview.selection[0].weight[2]",
       [](Json& j) { j["multiview"]["selection"][0]["weight"][2] = {1.0}; }},
      {"multiview.selection",
       [](Json& j) { j["multiview"]["selection"][1] = SelectionLayer(3, 4); }},
  };
  for (const Case& c : cases) {
    Json j = FusedManifestJson();
    c.edit(j);
    absl::StatusOr<ModelManifest> m = ReadJson(j);
    EXPECT_THAT(m, StatusIs(absl::StatusCode::kInvalidArgument)) << c.field;
    EXPECT_THAT(std::string(m.status().message()), HasSubstr("'" + c.field + "'")) << c.field;
  }
}

// ---------------------------------------------------------------------------
// With the fused model.

struct FixtureFrame {
  cv::Mat rgb;
  Eigen::Vector3d gravity;
  Pose2 motion;
  std::vector<double> mono, multi, fused;
  std::vector<double> weights;
};
struct Sequence {
  PinholeIntrinsics k;
  std::vector<FixtureFrame> frames;
};

std::vector<Sequence> LoadSequences(const std::string& dir, double* tol) {
  std::vector<Sequence> out;
  absl::StatusOr<std::string> text = ReadFile(dir + "/fixtures.json");
  EXPECT_TRUE(text.ok()) << text.status();
  if (!text.ok()) return out;
  const Json j = Json::parse(*text);
  *tol = j.at("tolerance_rel").get<double>();
  for (const Json& s : j.at("sequences")) {
    Sequence seq;
    const Json& k = s.at("intrinsics");
    seq.k = {k.at(0).get<double>(), k.at(1).get<double>(), k.at(2).get<double>(),
             k.at(3).get<double>(), k.at(4).get<int>(),    k.at(5).get<int>()};
    for (const Json& f : s.at("frames")) {
      FixtureFrame x;
      cv::Mat bgr = cv::imread(dir + "/" + f.at("rgb").get<std::string>(), cv::IMREAD_COLOR);
      EXPECT_FALSE(bgr.empty());
      cv::cvtColor(bgr, x.rgb, cv::COLOR_BGR2RGB);
      const Json& g = f.at("gravity");
      x.gravity = {g.at(0).get<double>(), g.at(1).get<double>(), g.at(2).get<double>()};
      const Json& m = f.at("relative_motion");
      x.motion = {m.at(0).get<double>(), m.at(1).get<double>(), m.at(2).get<double>()};
      x.mono = f.at("mono_depths").get<std::vector<double>>();
      if (f.contains("multi_depths")) {
        x.multi = f.at("multi_depths").get<std::vector<double>>();
        x.fused = f.at("fused_depths").get<std::vector<double>>();
        x.weights = f.at("selection_weights").get<std::vector<double>>();
      }
      seq.frames.push_back(std::move(x));
    }
    out.push_back(std::move(seq));
  }
  EXPECT_FALSE(out.empty());
  return out;
}

EncoderFrame FrameOf(const Sequence& s, const FixtureFrame& f) {
  EncoderFrame e;
  e.rgb = f.rgb;
  e.intrinsics = s.k;
  e.gravity = f.gravity;
  e.relative_motion = f.motion;
  return e;
}

MultiFrameRayEncoder* SharedEncoder() {
  static MultiFrameRayEncoder* encoder = [] {
    absl::StatusOr<std::unique_ptr<MultiFrameRayEncoder>> e =
        MultiFrameRayEncoder::Load(FusedModelDir());
    EXPECT_TRUE(e.ok()) << e.status();
    return e.ok() ? e->release() : nullptr;
  }();
  return encoder;
}

void ExpectClose(const std::vector<double>& got, const std::vector<double>& want, double tol,
                 const std::string& what) {
  ASSERT_EQ(got.size(), want.size()) << what;
  double worst = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    worst = std::max(worst, std::abs(got[i] - want[i]) / std::max(std::abs(want[i]), 1e-9));
  }
  EXPECT_LE(worst, tol) << what << ": worst relative difference " << worst;
}

// The tests with the fused model: each skips when there is none, else gets
// the shared encoder (loaded once per process) and the export's fixture
// sequences.
class MultiFrameEncoderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = FusedModelDir();
    if (!testing::HasModelManifest(dir_)) {
      GTEST_SKIP() << "no fused model at '" << dir_
                   << "' (set FLOC_FUSED_MODEL_DIR to an export of training/export_multiview.py)";
    }
    enc_ = SharedEncoder();
    ASSERT_NE(enc_, nullptr);
    seqs_ = LoadSequences(dir_, &tol_);
    ASSERT_FALSE(seqs_.empty());
  }

  std::string dir_;
  MultiFrameRayEncoder* enc_ = nullptr;
  double tol_ = 0;
  std::vector<Sequence> seqs_;
};

TEST_F(MultiFrameEncoderTest, MatchesThePythonReferenceFrameByFrame) {
  int full = 0;
  for (ObservationModel model : {ObservationModel::kFused, ObservationModel::kMultiView}) {
    for (const Sequence& s : seqs_) {
      std::unique_ptr<EncoderSession> session = enc_->NewSession();
      for (size_t i = 0; i < s.frames.size(); ++i) {
        const FixtureFrame& f = s.frames[i];
        absl::StatusOr<MultiFramePrediction> p = enc_->Predict(FrameOf(s, f), model, session.get());
        ASSERT_THAT(p, IsOk());
        const std::string what = ObservationModelName(model) + " frame " + std::to_string(i);
        if (p->model == ObservationModel::kMono) {
          ExpectClose(p->column_depths, f.mono, tol_, what + " mono fallback");
        } else if (!p->mono_depths.empty()) {
          ExpectClose(p->mono_depths, f.mono, tol_, what + " mono");
        }
        if (f.multi.empty()) {
          EXPECT_EQ(p->model, ObservationModel::kMono) << what;
          EXPECT_THAT(p->fallback_reason, HasSubstr("window filling")) << what;
          continue;
        }
        ++full;
        EXPECT_EQ(p->model, model) << what;
        ExpectClose(p->multi_depths, f.multi, tol_, what + " multi");
        if (model == ObservationModel::kFused) {
          ASSERT_TRUE(p->selection_weights.has_value());
          EXPECT_NEAR(p->selection_weights->first, f.weights[0], 1e-4) << what;
          EXPECT_NEAR(p->selection_weights->second, f.weights[1], 1e-4) << what;
          ExpectClose(p->column_depths, f.fused, tol_, what + " fused");
        }
      }
    }
  }
  EXPECT_GT(full, 0);
}

TEST_F(MultiFrameEncoderTest, WindowResetsOnGapsAndCameraChanges) {
  const Sequence& s = seqs_.at(0);
  ASSERT_GE(s.frames.size(), 5u);
  std::unique_ptr<EncoderSession> session = enc_->NewSession();
  const size_t empty_bytes = session->MemoryBytes();
  for (int i = 0; i < 4; ++i) {
    ASSERT_THAT(enc_->Predict(FrameOf(s, s.frames[i]), ObservationModel::kFused, session.get()),
                IsOk());
  }
  EXPECT_EQ(session->window_frames(), 3);
  EXPECT_GT(session->MemoryBytes(), empty_bytes);
  // A 5 m jump: the window restarts (mono, with the reason), then refills.
  EncoderFrame jump = FrameOf(s, s.frames[4]);
  jump.relative_motion = {5.0, 0, 0};
  absl::StatusOr<MultiFramePrediction> p =
      enc_->Predict(jump, ObservationModel::kFused, session.get());
  ASSERT_THAT(p, IsOk());
  EXPECT_EQ(p->model, ObservationModel::kMono);
  EXPECT_THAT(p->fallback_reason, HasSubstr("motion gap"));
  EXPECT_EQ(session->window_frames(), 1);
  // Another camera: reset too.
  EncoderFrame other = FrameOf(seqs_.at(1), seqs_.at(1).frames[0]);
  p = enc_->Predict(other, ObservationModel::kFused, session.get());
  ASSERT_THAT(p, IsOk());
  EXPECT_THAT(p->fallback_reason, HasSubstr("intrinsics changed"));
  // An explicit reset (the server's sequence gap) empties it.
  session->Reset();
  EXPECT_EQ(session->window_frames(), 0);
  EXPECT_EQ(session->MemoryBytes(), empty_bytes);
}

TEST_F(MultiFrameEncoderTest, TimingsNameTheStagesThatRan) {
  const Sequence& s = seqs_.at(0);
  ASSERT_GE(s.frames.size(), 4u);
  std::unique_ptr<EncoderSession> session = enc_->NewSession();
  // A shared-trunk model's frame graph gives the mono distribution: the mono
  // graph does not run for fused frames, and the mono depths are still there.
  const bool shared = !enc_->manifest().multiview->frame_mono_output.empty();
  auto expect_mono_ran = [&](const MultiFramePrediction& p) {
    if (shared) {
      EXPECT_EQ(p.timings.mono_ms, 0);
    } else {
      EXPECT_GT(p.timings.mono_ms, 0);
    }
    EXPECT_EQ(p.mono_depths.size(), static_cast<size_t>(enc_->manifest().output.columns));
  };
  for (int i = 0; i < 3; ++i) {
    absl::StatusOr<MultiFramePrediction> p =
        enc_->Predict(FrameOf(s, s.frames[i]), ObservationModel::kFused, session.get());
    ASSERT_THAT(p, IsOk());
    // Window filling: mono ran, the frame graph too (its features fill the
    // window), the sweep and cost graph did not.
    expect_mono_ran(*p);
    EXPECT_GT(p->timings.frame_ms, 0);
    EXPECT_EQ(p->timings.sweep_ms, 0);
    EXPECT_EQ(p->timings.cost_ms, 0);
  }
  absl::StatusOr<MultiFramePrediction> p =
      enc_->Predict(FrameOf(s, s.frames[3]), ObservationModel::kFused, session.get());
  ASSERT_THAT(p, IsOk());
  ASSERT_EQ(p->model, ObservationModel::kFused);
  const MultiFramePrediction::Timings& t = p->timings;
  expect_mono_ran(*p);
  for (double v : {t.prepare_ms, t.frame_ms, t.sweep_ms, t.cost_ms}) EXPECT_GT(v, 0);
  EXPECT_GE(t.total_ms, t.prepare_ms + t.mono_ms + t.frame_ms + t.sweep_ms + t.cost_ms);
  // Mono through the fused model runs the mono graph alone.
  p = enc_->Predict(FrameOf(s, s.frames[0]), ObservationModel::kMono, session.get());
  ASSERT_THAT(p, IsOk());
  EXPECT_GT(p->timings.mono_ms, 0);
  EXPECT_EQ(p->timings.frame_ms, 0);
  EXPECT_EQ(p->timings.cost_ms, 0);
}

TEST_F(MultiFrameEncoderTest, RejectsMissingOrForeignSessions) {
  const EncoderFrame f = FrameOf(seqs_[0], seqs_[0].frames[0]);
  EXPECT_THAT(enc_->Predict(f, ObservationModel::kFused, nullptr),
              StatusIs(absl::StatusCode::kInvalidArgument));
  // Mono needs no session.
  EXPECT_THAT(enc_->Predict(f, ObservationModel::kMono, nullptr), IsOk());
  absl::StatusOr<std::unique_ptr<RayEncoderInterface>> any = LoadRayEncoder(dir_);
  ASSERT_THAT(any, IsOk());
  EXPECT_EQ((*any)->default_model(), ObservationModel::kFused);
  std::unique_ptr<EncoderSession> foreign = (*any)->NewSession();
  EXPECT_THAT(enc_->Predict(f, ObservationModel::kFused, foreign.get()),
              StatusIs(absl::StatusCode::kInvalidArgument));
}

}  // namespace
}  // namespace floc::core
