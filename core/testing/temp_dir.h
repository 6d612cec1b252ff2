// A per-test temporary directory, removed when the object dies. Named after
// the process and the running test, so parallel ctest runs never collide.
#ifndef FLOC_CORE_TESTING_TEMP_DIR_H_
#define FLOC_CORE_TESTING_TEMP_DIR_H_

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace floc::core::testing {

class ScopedTempDir {
 public:
  // 'create' = false leaves the directory absent (for code that creates it).
  explicit ScopedTempDir(const std::string& prefix, bool create = true) {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = prefix + "_" + std::to_string(::getpid());
    if (info != nullptr) name += std::string("_") + info->test_suite_name() + "_" + info->name();
    for (char& c : name) {
      if (c == '/') c = '_';
    }
    path_ = std::filesystem::temp_directory_path() / name;
    std::filesystem::remove_all(path_);
    if (create) std::filesystem::create_directories(path_);
  }
  ~ScopedTempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScopedTempDir(const ScopedTempDir&) = delete;
  ScopedTempDir& operator=(const ScopedTempDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace floc::core::testing

#endif  // FLOC_CORE_TESTING_TEMP_DIR_H_
