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
  if (kind != "mono") {
    return FieldError(
        "kind",
        absl::StrCat("must be \"mono\" (the only kind this build runs), got \"", kind, "\""));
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
  const std::string path = manifest.onnx_path();
  absl::StatusOr<std::string> bytes = ReadFile(path, kMaxOnnxBytes);
  if (!bytes.ok()) {
    return absl::Status(bytes.status().code(), absl::StrCat("model file (manifest field 'onnx'): ",
                                                            bytes.status().message()));
  }
  const std::string actual = Sha256Hex(*bytes);
  if (actual != absl::AsciiStrToLower(manifest.onnx_sha256)) {
    return absl::DataLossError(
        absl::StrCat(path, ": SHA-256 is ", actual, " but the manifest's onnx_sha256 is ",
                     manifest.onnx_sha256, " (a corrupt, truncated or mismatched file)"));
  }
  return bytes;
}

}  // namespace floc::core
