// A small valid model manifest (core/model_manifest.h) as JSON, for tests that
// write model directories and then break one field at a time.
#ifndef FLOC_CORE_TESTING_MANIFEST_JSON_H_
#define FLOC_CORE_TESTING_MANIFEST_JSON_H_

#include <nlohmann/json.hpp>
#include <string>

namespace floc::core::testing {

// A kind "mono" manifest: 10 x 8 input, 4 columns, 3 depths, the ONNX file
// "mono.onnx" with the given SHA-256.
inline nlohmann::json MonoManifestJson(const std::string& onnx_sha256) {
  nlohmann::json j;
  j["format"] = "floc-ray-encoder-v1";
  j["name"] = "test";
  j["kind"] = "mono";
  j["version"] = "test-000000000000";
  j["onnx"] = "mono.onnx";
  j["onnx_sha256"] = onnx_sha256;
  j["input"] = {{"height", 8},
                {"width", 10},
                {"rgb_mean", {0.5, 0.5, 0.5}},
                {"rgb_std", {0.25, 0.25, 0.25}},
                {"resize", "area"},
                {"channels", {"r", "g", "b", "x_n", "y_n"}},
                {"mask", true}};
  j["output"] = {{"name", "prob"}, {"columns", 4}, {"depths_m", {0.5, 1.0, 2.0}}};
  return j;
}

}  // namespace floc::core::testing

#endif  // FLOC_CORE_TESTING_MANIFEST_JSON_H_
