// Where tests and benchmarks find a learned model: one rule for all of them.
// Header-only and free of gtest, so benchmark programs (built without the
// tests) use it too. No units: these are paths.
#ifndef FLOC_CORE_TESTING_MODEL_DIRS_H_
#define FLOC_CORE_TESTING_MODEL_DIRS_H_

#include <cstdlib>
#include <filesystem>
#include <string>

namespace floc::core::testing {

// The model directory named by the environment variable 'env_var' when it is
// set and non-empty (FLOC_MODEL_DIR, FLOC_FUSED_MODEL_DIR), else 'fallback'
// (the caller's compiled-in default, usually the shipped models/<name>).
inline std::string ModelDirFromEnv(const char* env_var, const std::string& fallback) {
  const char* env = std::getenv(env_var);
  return (env != nullptr && *env != '\0') ? std::string(env) : fallback;
}

// True when 'dir' looks like a model directory (it has a manifest.json); the
// tests that need a model skip, naming the directory, when it does not.
inline bool HasModelManifest(const std::string& dir) {
  std::error_code ec;
  return !dir.empty() && std::filesystem::exists(std::filesystem::path(dir) / "manifest.json", ec);
}

}  // namespace floc::core::testing

#endif  // FLOC_CORE_TESTING_MODEL_DIRS_H_
