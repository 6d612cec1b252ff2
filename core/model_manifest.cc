#include "core/model_manifest.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "absl/status/status.h"
#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "core/file_util.h"

namespace floc::core {
namespace {

using Json = nlohmann::json;

constexpr int64_t kMaxManifestBytes = int64_t{1} << 20;
constexpr int64_t kMaxOnnxBytes = int64_t{1} << 30;
const char* const kChannels[] = {"r", "g", "b", "x_n", "y_n"};

absl::Status FieldError(const std::string& field, const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("field '", field, "' ", what));
}

std::string Join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : absl::StrCat(prefix, ".", key);
}

// Typed access to one member of a JSON object; errors name the field by its
// JSON path. Only the types listed are accepted (no conversions: "128" is not
// an integer, 128.0 is not an integer either).
absl::StatusOr<const Json*> Member(const Json& obj, const std::string& prefix,
                                   const std::string& key) {
  auto it = obj.find(key);
  if (it == obj.end()) return FieldError(Join(prefix, key), "is missing");
  return &*it;
}

absl::StatusOr<std::string> GetString(const Json& obj, const std::string& prefix,
                                      const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (!(*v)->is_string()) return FieldError(Join(prefix, key), "must be a string");
  return (*v)->get<std::string>();
}

absl::StatusOr<int> GetInt(const Json& obj, const std::string& prefix, const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (!(*v)->is_number_integer()) return FieldError(Join(prefix, key), "must be an integer");
  const int64_t i = (*v)->get<int64_t>();
  if (i < -(int64_t{1} << 30) || i > (int64_t{1} << 30)) {
    return FieldError(Join(prefix, key), absl::StrCat("is out of range (", i, ")"));
  }
  return static_cast<int>(i);
}

absl::StatusOr<double> GetDouble(const Json& obj, const std::string& prefix,
                                 const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (!(*v)->is_number()) return FieldError(Join(prefix, key), "must be a number");
  return (*v)->get<double>();
}

absl::StatusOr<bool> GetBool(const Json& obj, const std::string& prefix, const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (!(*v)->is_boolean()) return FieldError(Join(prefix, key), "must be true or false");
  return (*v)->get<bool>();
}

absl::StatusOr<const Json*> GetObject(const Json& obj, const std::string& prefix,
                                      const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (!(*v)->is_object()) return FieldError(Join(prefix, key), "must be an object");
  return *v;
}

absl::StatusOr<std::vector<double>> GetNumbers(const Json& obj, const std::string& prefix,
                                               const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  const std::string field = Join(prefix, key);
  if (!(*v)->is_array()) return FieldError(field, "must be an array of numbers");
  std::vector<double> out;
  out.reserve((*v)->size());
  for (size_t i = 0; i < (*v)->size(); ++i) {
    const Json& e = (**v)[i];
    if (!e.is_number()) return FieldError(absl::StrCat(field, "[", i, "]"), "must be a number");
    out.push_back(e.get<double>());
  }
  return out;
}

absl::StatusOr<std::vector<std::string>> GetStrings(const Json& obj, const std::string& prefix,
                                                    const std::string& key) {
  absl::StatusOr<const Json*> v = Member(obj, prefix, key);
  if (!v.ok()) return v.status();
  const std::string field = Join(prefix, key);
  if (!(*v)->is_array()) return FieldError(field, "must be an array of strings");
  std::vector<std::string> out;
  for (size_t i = 0; i < (*v)->size(); ++i) {
    const Json& e = (**v)[i];
    if (!e.is_string()) return FieldError(absl::StrCat(field, "[", i, "]"), "must be a string");
    out.push_back(e.get<std::string>());
  }
  return out;
}

absl::StatusOr<std::array<double, 3>> GetTriple(const Json& obj, const std::string& prefix,
                                                const std::string& key) {
  absl::StatusOr<std::vector<double>> v = GetNumbers(obj, prefix, key);
  if (!v.ok()) return v.status();
  if (v->size() != 3) {
    return FieldError(Join(prefix, key),
                      absl::StrCat("must have 3 values (R, G, B), got ", v->size()));
  }
  return std::array<double, 3>{(*v)[0], (*v)[1], (*v)[2]};
}

// Parses the fields into 'm' (types only; values are checked by Validate).
#define FLOC_ASSIGN_OR_RETURN_FIELD(lhs, expr) \
  do {                                         \
    auto _v = (expr);                          \
    if (!_v.ok()) return _v.status();          \
    lhs = std::move(*_v);                      \
  } while (0)

absl::Status ParseLayer(const Json& j, const std::string& field,
                        ModelManifest::MultiView::Layer* l) {
  if (!j.is_object()) return FieldError(field, "must be an object with weight and bias");
  FLOC_ASSIGN_OR_RETURN_FIELD(l->bias, GetNumbers(j, field, "bias"));
  const Json* w = nullptr;
  FLOC_ASSIGN_OR_RETURN_FIELD(w, Member(j, field, "weight"));
  const std::string wf = Join(field, "weight");
  if (!w->is_array() || w->empty()) return FieldError(wf, "must be a non-empty array of rows");
  l->rows = static_cast<int>(w->size());
  for (size_t r = 0; r < w->size(); ++r) {
    std::vector<double> row;
    FLOC_ASSIGN_OR_RETURN_FIELD(row, GetNumbers(Json{{"row", (*w)[r]}}, "", "row"));
    if (r == 0) l->cols = static_cast<int>(row.size());
    if (static_cast<int>(row.size()) != l->cols || row.empty()) {
      return FieldError(absl::StrCat(wf, "[", r, "]"),
                        absl::StrCat("must have ", l->cols, " numbers, got ", row.size()));
    }
    l->weight.insert(l->weight.end(), row.begin(), row.end());
  }
  return absl::OkStatus();
}

absl::Status ParseMultiView(const Json& j, ModelManifest::MultiView* mv) {
  const std::string p = "multiview";
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->frame_onnx, GetString(j, p, "frame_onnx"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->frame_onnx_sha256, GetString(j, p, "frame_onnx_sha256"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->features_output, GetString(j, p, "features_output"));
  if (j.contains("frame_mono_output")) {
    FLOC_ASSIGN_OR_RETURN_FIELD(mv->frame_mono_output, GetString(j, p, "frame_mono_output"));
    if (mv->frame_mono_output.empty()) {
      return FieldError("multiview.frame_mono_output",
                        "must not be empty (leave it out for a frame graph without the mono "
                        "output)");
    }
  }
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->feature_channels, GetInt(j, p, "feature_channels"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->cost_onnx, GetString(j, p, "cost_onnx"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->cost_onnx_sha256, GetString(j, p, "cost_onnx_sha256"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->cost_input, GetString(j, p, "cost_input"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->cost_output, GetString(j, p, "cost_output"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->columns, GetInt(j, p, "columns"));
  FLOC_ASSIGN_OR_RETURN_FIELD(mv->sources, GetInt(j, p, "sources"));
  if (j.contains("hard_rule_position_variance_m2")) {
    FLOC_ASSIGN_OR_RETURN_FIELD(mv->hard_rule_position_variance_m2,
                                GetDouble(j, p, "hard_rule_position_variance_m2"));
  }
  const Json* sel = nullptr;
  FLOC_ASSIGN_OR_RETURN_FIELD(sel, Member(j, p, "selection"));
  if (!sel->is_array() || sel->empty()) {
    return FieldError("multiview.selection", "must be a non-empty array of layers");
  }
  for (size_t i = 0; i < sel->size(); ++i) {
    ModelManifest::MultiView::Layer l;
    if (absl::Status s = ParseLayer((*sel)[i], absl::StrCat("multiview.selection[", i, "]"), &l);
        !s.ok()) {
      return s;
    }
    mv->selection.push_back(std::move(l));
  }
  return absl::OkStatus();
}

absl::Status ParseManifest(const Json& j, ModelManifest* m) {
  if (!j.is_object()) return absl::InvalidArgumentError("the manifest must be a JSON object");
  // The format first: a file of another format should be reported as such,
  // not as a list of missing fields.
  FLOC_ASSIGN_OR_RETURN_FIELD(m->format, GetString(j, "", "format"));
  if (m->format != kRayEncoderFormat) {
    return FieldError("format",
                      absl::StrCat("must be \"", kRayEncoderFormat, "\", got \"", m->format, "\""));
  }
  FLOC_ASSIGN_OR_RETURN_FIELD(m->name, GetString(j, "", "name"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->kind, GetString(j, "", "kind"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->version, GetString(j, "", "version"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->onnx, GetString(j, "", "onnx"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->onnx_sha256, GetString(j, "", "onnx_sha256"));
  if (j.contains("trunk")) FLOC_ASSIGN_OR_RETURN_FIELD(m->trunk, GetString(j, "", "trunk"));

  const Json* in = nullptr;
  FLOC_ASSIGN_OR_RETURN_FIELD(in, GetObject(j, "", "input"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.height, GetInt(*in, "input", "height"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.width, GetInt(*in, "input", "width"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.rgb_mean, GetTriple(*in, "input", "rgb_mean"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.rgb_std, GetTriple(*in, "input", "rgb_std"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.resize, GetString(*in, "input", "resize"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.channels, GetStrings(*in, "input", "channels"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->input.mask, GetBool(*in, "input", "mask"));

  const Json* out = nullptr;
  FLOC_ASSIGN_OR_RETURN_FIELD(out, GetObject(j, "", "output"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->output.name, GetString(*out, "output", "name"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->output.columns, GetInt(*out, "output", "columns"));
  FLOC_ASSIGN_OR_RETURN_FIELD(m->output.depths_m, GetNumbers(*out, "output", "depths_m"));
  if (j.contains("matching")) {
    const Json* mt = nullptr;
    FLOC_ASSIGN_OR_RETURN_FIELD(mt, GetObject(j, "", "matching"));
    if (mt->contains("cost")) {
      FLOC_ASSIGN_OR_RETURN_FIELD(m->matching.cost, GetString(*mt, "matching", "cost"));
    }
    if (mt->contains("scale")) {
      FLOC_ASSIGN_OR_RETURN_FIELD(m->matching.scale, GetDouble(*mt, "matching", "scale"));
    }
    if (mt->contains("ray_spacing_deg")) {
      FLOC_ASSIGN_OR_RETURN_FIELD(m->matching.ray_spacing_deg,
                                  GetDouble(*mt, "matching", "ray_spacing_deg"));
    }
    if (mt->contains("range_scale_samples")) {
      FLOC_ASSIGN_OR_RETURN_FIELD(m->matching.range_scale_samples,
                                  GetInt(*mt, "matching", "range_scale_samples"));
    }
    if (mt->contains("range_scale_max")) {
      FLOC_ASSIGN_OR_RETURN_FIELD(m->matching.range_scale_max,
                                  GetDouble(*mt, "matching", "range_scale_max"));
    }
  }
  if (j.contains("multiview")) {
    const Json* mv = nullptr;
    FLOC_ASSIGN_OR_RETURN_FIELD(mv, GetObject(j, "", "multiview"));
    m->multiview = ModelManifest::MultiView{};
    if (absl::Status s = ParseMultiView(*mv, &*m->multiview); !s.ok()) return s;
  }
  // "training" and any other members are informational and ignored.
  return absl::OkStatus();
}

#undef FLOC_ASSIGN_OR_RETURN_FIELD

bool IsLowerHex(const std::string& s) {
  for (char c : s) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

absl::Status ValidateFileName(const std::string& field, const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos || name == "." || name == "..") {
    return FieldError(
        field, absl::StrCat("must be a file name inside the model directory, got \"", name, "\""));
  }
  return absl::OkStatus();
}

absl::Status ValidateSha(const std::string& field, const std::string& sha) {
  if (sha.size() != 64 || !IsLowerHex(sha))
    return FieldError(field, "must be 64 lower-case hex digits");
  return absl::OkStatus();
}

absl::Status ValidateMultiView(const ModelManifest::MultiView& mv) {
  using MV = ModelManifest::MultiView;
  for (const auto& [field, name] : {std::pair{"multiview.frame_onnx", &mv.frame_onnx},
                                    std::pair{"multiview.cost_onnx", &mv.cost_onnx}}) {
    if (absl::Status s = ValidateFileName(field, *name); !s.ok()) return s;
  }
  for (const auto& [field, sha] : {std::pair{"multiview.frame_onnx_sha256", &mv.frame_onnx_sha256},
                                   std::pair{"multiview.cost_onnx_sha256", &mv.cost_onnx_sha256}}) {
    if (absl::Status s = ValidateSha(field, *sha); !s.ok()) return s;
  }
  for (const auto& [field, name] : {std::pair{"multiview.features_output", &mv.features_output},
                                    std::pair{"multiview.cost_input", &mv.cost_input},
                                    std::pair{"multiview.cost_output", &mv.cost_output}}) {
    if (name->empty()) return FieldError(field, "must not be empty");
  }
  if (!mv.frame_mono_output.empty() && mv.frame_mono_output == mv.features_output) {
    return FieldError("multiview.frame_mono_output",
                      "must differ from multiview.features_output (two outputs of frame_onnx)");
  }
  if (mv.feature_channels < 1 || mv.feature_channels > MV::kMaxChannels) {
    return FieldError(
        "multiview.feature_channels",
        absl::StrCat("must be in [1, ", MV::kMaxChannels, "], got ", mv.feature_channels));
  }
  if (mv.columns < 2 || mv.columns > ModelManifest::kMaxColumns) {
    return FieldError(
        "multiview.columns",
        absl::StrCat("must be in [2, ", ModelManifest::kMaxColumns, "], got ", mv.columns));
  }
  if (mv.sources < 1 || mv.sources > MV::kMaxSources) {
    return FieldError("multiview.sources",
                      absl::StrCat("must be in [1, ", MV::kMaxSources, "], got ", mv.sources));
  }
  if (!std::isfinite(mv.hard_rule_position_variance_m2) || mv.hard_rule_position_variance_m2 < 0) {
    return FieldError("multiview.hard_rule_position_variance_m2", "must be finite and >= 0");
  }
  int expect_cols = 3 * mv.sources + 2;
  for (size_t i = 0; i < mv.selection.size(); ++i) {
    const MV::Layer& l = mv.selection[i];
    const std::string f = absl::StrCat("multiview.selection[", i, "]");
    if (l.cols != expect_cols) {
      return FieldError(f + ".weight", absl::StrCat("must have ", expect_cols,
                                                    " columns (the previous layer's outputs, or 3 "
                                                    "* sources + 2 inputs), got ",
                                                    l.cols));
    }
    if (l.rows < 1 || l.rows > 4096) return FieldError(f + ".weight", "must have 1..4096 rows");
    if (static_cast<int>(l.bias.size()) != l.rows) {
      return FieldError(f + ".bias",
                        absl::StrCat("must have ", l.rows, " values, got ", l.bias.size()));
    }
    for (double v : l.weight) {
      if (!std::isfinite(v)) return FieldError(f + ".weight", "must be finite");
    }
    for (double v : l.bias) {
      if (!std::isfinite(v)) return FieldError(f + ".bias", "must be finite");
    }
    expect_cols = l.rows;
  }
  if (expect_cols != 2) {
    return FieldError("multiview.selection",
                      absl::StrCat("must end in 2 outputs (w_mono, w_mv), got ", expect_cols));
  }
  return absl::OkStatus();
}

}  // namespace

std::string ModelManifest::onnx_path() const {
  return (std::filesystem::path(dir) / onnx).string();
}

absl::Status ModelManifest::Validate() const {
  if (format != kRayEncoderFormat) {
    return FieldError("format",
                      absl::StrCat("must be \"", kRayEncoderFormat, "\", got \"", format, "\""));
  }
  if (name.empty()) return FieldError("name", "must not be empty");
  if (kind != "mono" && kind != "fused") {
    return FieldError("kind", absl::StrCat("must be \"mono\" or \"fused\" (the kinds this "
                                           "build runs), got \"",
                                           kind, "\""));
  }
  if ((kind == "fused") != multiview.has_value()) {
    return FieldError("multiview", kind == "fused" ? "is required for kind \"fused\""
                                                   : "is only allowed for kind \"fused\"");
  }
  if (version.empty()) return FieldError("version", "must not be empty");
  if (onnx.empty() || onnx.find('/') != std::string::npos || onnx == "." || onnx == "..") {
    return FieldError(
        "onnx", absl::StrCat("must be a file name inside the model directory, got \"", onnx, "\""));
  }
  if (onnx_sha256.size() != 64 || !IsLowerHex(onnx_sha256)) {
    return FieldError("onnx_sha256", "must be 64 lower-case hex digits");
  }
  if (input.height < 1 || input.height > kMaxInputSide) {
    return FieldError("input.height",
                      absl::StrCat("must be in [1, ", kMaxInputSide, "], got ", input.height));
  }
  if (input.width < 1 || input.width > kMaxInputSide) {
    return FieldError("input.width",
                      absl::StrCat("must be in [1, ", kMaxInputSide, "], got ", input.width));
  }
  for (int c = 0; c < 3; ++c) {
    if (!std::isfinite(input.rgb_mean[c])) {
      return FieldError(absl::StrCat("input.rgb_mean[", c, "]"), "must be finite");
    }
    if (!std::isfinite(input.rgb_std[c]) || !(input.rgb_std[c] > 0)) {
      return FieldError(absl::StrCat("input.rgb_std[", c, "]"), "must be finite and > 0");
    }
  }
  if (input.resize != "area") {
    return FieldError(
        "input.resize",
        absl::StrCat("must be \"area\" (the only resize supported), got \"", input.resize, "\""));
  }
  const std::vector<std::string> expected(std::begin(kChannels), std::end(kChannels));
  if (input.channels != expected) {
    return FieldError("input.channels",
                      absl::StrCat("must be [", absl::StrJoin(expected, ", "), "], got [",
                                   absl::StrJoin(input.channels, ", "), "]"));
  }
  if (!input.mask) return FieldError("input.mask", "must be true (mono models take a mask input)");
  if (output.name.empty()) return FieldError("output.name", "must not be empty");
  if (output.columns < 2 || output.columns > kMaxColumns) {
    return FieldError("output.columns",
                      absl::StrCat("must be in [2, ", kMaxColumns, "], got ", output.columns));
  }
  const int n = static_cast<int>(output.depths_m.size());
  if (n < kMinDepths || n > kMaxDepths) {
    return FieldError("output.depths_m", absl::StrCat("must have between ", kMinDepths, " and ",
                                                      kMaxDepths, " values, got ", n));
  }
  for (int i = 0; i < n; ++i) {
    const double d = output.depths_m[i];
    if (!std::isfinite(d) || !(d > 0)) {
      return FieldError(absl::StrCat("output.depths_m[", i, "]"),
                        absl::StrCat("must be finite and > 0 metres, got ", d));
    }
    if (i > 0 && !(d > output.depths_m[i - 1])) {
      return FieldError(absl::StrCat("output.depths_m[", i, "]"),
                        absl::StrCat("must be greater than the previous value (", d,
                                     " <= ", output.depths_m[i - 1], ")"));
    }
  }
  static const char* const kCosts[] = {"", "l1", "truncated_l1", "asymmetric", "beam_mixture"};
  if (std::find(std::begin(kCosts), std::end(kCosts), matching.cost) == std::end(kCosts)) {
    return FieldError("matching.cost",
                      absl::StrCat("must be l1, truncated_l1, asymmetric or beam_mixture, got \"",
                                   matching.cost, "\""));
  }
  if (!std::isfinite(matching.scale) || matching.scale < 0 || matching.scale > 1000) {
    return FieldError("matching.scale",
                      absl::StrCat("must be in (0, 1000] per metre, got ", matching.scale));
  }
  if (!std::isfinite(matching.ray_spacing_deg) || matching.ray_spacing_deg < 0 ||
      matching.ray_spacing_deg > 90) {
    return FieldError("matching.ray_spacing_deg",
                      absl::StrCat("must be in (0, 90] degrees, got ", matching.ray_spacing_deg));
  }
  if (matching.range_scale_samples < 0 || matching.range_scale_samples > 9) {
    return FieldError("matching.range_scale_samples",
                      absl::StrCat("must be in [1, 9], got ", matching.range_scale_samples));
  }
  if (!std::isfinite(matching.range_scale_max) ||
      (matching.range_scale_max != 0 &&
       (matching.range_scale_max < 1 || matching.range_scale_max > 2))) {
    return FieldError("matching.range_scale_max",
                      absl::StrCat("must be in [1, 2], got ", matching.range_scale_max));
  }
  if (multiview.has_value()) {
    if (absl::Status st = ValidateMultiView(*multiview); !st.ok()) return st;
  }
  return absl::OkStatus();
}

absl::StatusOr<ModelManifest> ReadModelManifest(const std::string& model_dir) {
  std::error_code ec;
  if (model_dir.empty()) return absl::InvalidArgumentError("model directory path is empty");
  if (!std::filesystem::exists(model_dir, ec)) {
    return absl::NotFoundError(absl::StrCat("model directory '", model_dir, "' does not exist"));
  }
  if (!std::filesystem::is_directory(model_dir, ec)) {
    return absl::InvalidArgumentError(
        absl::StrCat("model directory '", model_dir, "' is not a directory"));
  }
  const std::string path = (std::filesystem::path(model_dir) / "manifest.json").string();
  if (!std::filesystem::exists(path, ec)) {
    return absl::NotFoundError(
        absl::StrCat("model directory '", model_dir, "' has no manifest.json (not a floc model?)"));
  }
  absl::StatusOr<std::string> text = ReadFile(path, kMaxManifestBytes);
  if (!text.ok()) {
    return absl::Status(text.status().code(), absl::StrCat(path, ": ", text.status().message()));
  }
  // nlohmann-json, as the server and eval use for their JSON; parsed without
  // exceptions so that a malformed file is a status, never a throw.
  const Json j = Json::parse(*text, /*cb=*/nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return absl::InvalidArgumentError(absl::StrCat(path, ": not valid JSON"));
  ModelManifest m;
  m.dir = model_dir;
  absl::Status s = ParseManifest(j, &m);
  if (s.ok()) s = m.Validate();
  if (!s.ok()) return absl::InvalidArgumentError(absl::StrCat(path, ": ", s.message()));
  return m;
}

absl::StatusOr<std::string> ReadVerifiedModelFile(const ModelManifest& manifest) {
  return ReadVerifiedModelFile(manifest, manifest.onnx, manifest.onnx_sha256, "onnx");
}

absl::StatusOr<std::string> ReadVerifiedModelFile(const ModelManifest& manifest,
                                                  const std::string& file,
                                                  const std::string& sha256,
                                                  const std::string& field) {
  const std::string path = (std::filesystem::path(manifest.dir) / file).string();
  absl::StatusOr<std::string> bytes = ReadFile(path, kMaxOnnxBytes);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(), absl::StrCat("model file (manifest field '", field,
                                                            "'): ", bytes.status().message()));
  }
  const std::string actual = Sha256Hex(*bytes);
  if (actual != absl::AsciiStrToLower(sha256)) {
    return absl::DataLossError(absl::StrCat(path, ": SHA-256 is ", actual, " but the manifest's ",
                                            field, "_sha256 is ", sha256,
                                            " (a corrupt, truncated or mismatched file)"));
  }
  return bytes;
}

}  // namespace floc::core
