// An RGB session's matching: the model's calibration applies where nobody set
// the value explicitly; a client's or operator's likelihood scale wins.
#include <gtest/gtest.h>

#include "core/geometry.h"
#include "core/localizer.h"
#include "server/handlers/create_session_handler.h"
#include "server/options.h"
#include "server/session.h"

namespace floc::server {
namespace {

v1::CreateSessionRequest RgbRequest() {
  v1::CreateSessionRequest r;
  r.set_floorplan_id("plan");
  r.set_observation_kind(v1::OBSERVATION_KIND_RGB);
  v1::CameraIntrinsics* k = r.mutable_intrinsics();
  k->set_fx(240);
  k->set_fy(240);
  k->set_cx(320);
  k->set_cy(240);
  k->set_width(640);
  k->set_height(480);
  return r;
}

core::EncoderMatching Calibrated() {
  core::EncoderMatching m;
  m.cost = core::RobustCost::kL1;
  m.scale = 4.0;
  m.ray_spacing_rad = 5.0 * core::kPi / 180.0;
  return m;
}

TEST(SessionSpecTest, ModelMatchingReplacesTheDefaults) {
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(RgbRequest(), DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_FALSE(spec->likelihood_scale_set);
  const SessionSpec s = WithEncoderMatching(*spec, Calibrated());
  EXPECT_EQ(s.localizer.likelihood.cost, core::RobustCost::kL1);
  EXPECT_EQ(s.localizer.likelihood.scale, 4.0);
  ASSERT_TRUE(s.ray_spacing_rad.has_value());
  EXPECT_DOUBLE_EQ(*s.ray_spacing_rad, 5.0 * core::kPi / 180.0);
}

TEST(SessionSpecTest, AnExplicitScaleWinsOverTheModels) {
  v1::CreateSessionRequest r = RgbRequest();
  r.mutable_filter()->set_likelihood_scale(9.0);
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(r, DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_TRUE(spec->likelihood_scale_set);
  EXPECT_EQ(WithEncoderMatching(*spec, Calibrated()).localizer.likelihood.scale, 9.0);

  v1::ServerOptions operator_defaults = DefaultServerOptions();
  operator_defaults.mutable_default_filter()->set_likelihood_scale(7.0);
  spec = SessionSpecFromProto(RgbRequest(), operator_defaults);
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_EQ(WithEncoderMatching(*spec, Calibrated()).localizer.likelihood.scale, 7.0);
}

TEST(SessionSpecTest, AnExplicitCostWinsOverTheModelsAndBadOnesAreRefused) {
  v1::CreateSessionRequest r = RgbRequest();
  r.mutable_filter()->set_cost(v1::ROBUST_COST_TRUNCATED_L1);
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(r, DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_TRUE(spec->likelihood_cost_set);
  EXPECT_EQ(WithEncoderMatching(*spec, Calibrated()).localizer.likelihood.cost,
            core::RobustCost::kTruncatedL1);
  // Unset, the model's calibrated cost applies.
  spec = SessionSpecFromProto(RgbRequest(), DefaultServerOptions());
  ASSERT_TRUE(spec.ok());
  EXPECT_EQ(WithEncoderMatching(*spec, Calibrated()).localizer.likelihood.cost,
            core::RobustCost::kL1);
  r.mutable_filter()->set_cost(static_cast<v1::RobustCost>(42));
  spec = SessionSpecFromProto(r, DefaultServerOptions());
  ASSERT_FALSE(spec.ok());
  EXPECT_NE(spec.status().message().find("cost"), std::string::npos);
}

// An approximate floorplan's sessions: the plan-tolerant preset replaces the
// defaults and the model's calibration, but nothing set explicitly.
TEST(SessionSpecTest, PlanToleranceReplacesTheModelsMatchingButNotExplicitValues) {
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(RgbRequest(), DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_FALSE(spec->plan_tolerant);
  SessionSpec s = WithPlanTolerance(WithEncoderMatching(*spec, Calibrated()));
  EXPECT_TRUE(s.plan_tolerant);
  EXPECT_EQ(s.localizer.likelihood.cost, core::RobustCost::kTruncatedL1);
  EXPECT_EQ(s.localizer.likelihood.scale, core::PlanTolerantPreset::kLikelihoodScale);
  EXPECT_EQ(s.localizer.likelihood.truncation_m, core::PlanTolerantPreset::kTruncationM);
  EXPECT_EQ(s.localizer.filter.wall_crossing.crossing_probability,
            core::PlanTolerantPreset::kWallCrossingProbability);
  EXPECT_EQ(s.localizer.likelihood.pass_through_penalty_m,
            core::PlanTolerantPreset::kPassThroughPenaltyM);
  EXPECT_EQ(spec->localizer.likelihood.pass_through_penalty_m, 0);  // only the preset's
  ASSERT_TRUE(s.ray_spacing_rad.has_value());  // the model's fan is not the preset's business
  EXPECT_DOUBLE_EQ(*s.ray_spacing_rad, 5.0 * core::kPi / 180.0);

  v1::CreateSessionRequest r = RgbRequest();
  r.mutable_filter()->set_likelihood_scale(9.0);
  r.mutable_filter()->set_truncation_m(2.0);
  v1::ServerOptions operator_defaults = DefaultServerOptions();
  operator_defaults.mutable_default_filter()->set_cost(v1::ROBUST_COST_ASYMMETRIC);
  operator_defaults.mutable_default_filter()->set_wall_crossing_probability(0.1);
  spec = SessionSpecFromProto(r, operator_defaults);
  ASSERT_TRUE(spec.ok()) << spec.status();
  s = WithPlanTolerance(WithEncoderMatching(*spec, Calibrated()));
  EXPECT_EQ(s.localizer.likelihood.scale, 9.0);
  EXPECT_EQ(s.localizer.likelihood.truncation_m, 2.0);
  EXPECT_EQ(s.localizer.likelihood.cost, core::RobustCost::kAsymmetric);
  EXPECT_EQ(s.localizer.filter.wall_crossing.crossing_probability, 0.1);
}

TEST(SessionSpecTest, AModelWithoutCalibrationChangesNothing) {
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(RgbRequest(), DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  const SessionSpec s = WithEncoderMatching(*spec, core::EncoderMatching{});
  EXPECT_EQ(s.localizer.likelihood.cost, spec->localizer.likelihood.cost);
  EXPECT_EQ(s.localizer.likelihood.scale, spec->localizer.likelihood.scale);
  EXPECT_FALSE(s.ray_spacing_rad.has_value());
}

TEST(SessionSpecTest, ObservationModelIsForRgbSessionsOnly) {
  v1::CreateSessionRequest r = RgbRequest();
  absl::StatusOr<SessionSpec> spec = SessionSpecFromProto(r, DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_FALSE(spec->observation_model.has_value());  // the encoder's default
  r.set_observation_model(v1::OBSERVATION_MODEL_MULTI);
  spec = SessionSpecFromProto(r, DefaultServerOptions());
  ASSERT_TRUE(spec.ok()) << spec.status();
  EXPECT_EQ(spec->observation_model, core::ObservationModel::kMultiView);
  r.set_observation_model(static_cast<v1::ObservationModel>(9));
  EXPECT_EQ(SessionSpecFromProto(r, DefaultServerOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  r.set_observation_model(v1::OBSERVATION_MODEL_FUSED);
  r.set_observation_kind(v1::OBSERVATION_KIND_DEPTH);
  absl::StatusOr<SessionSpec> depth = SessionSpecFromProto(r, DefaultServerOptions());
  EXPECT_EQ(depth.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(depth.status().message().find("RGB sessions only"), std::string::npos);
}

}  // namespace
}  // namespace floc::server
