// Fuzz target: loading a ray-table cache file (header, checksum, the
// expected floorplan hash and options, the mapped body). The input is
// written to a per-process temporary file and loaded against the tiny
// floorplan the seed corpus was saved from.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <system_error>

#include "core/file_util.h"
#include "tests/fuzz/fuzz_fixtures.h"

namespace {

// The per-process input file, removed when the process exits (a fuzz run
// or a corpus replay would otherwise leave one in /tmp per run).
struct TempFile {
  std::string path;
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string hash = floc::fuzz::TinyFloorplan().content_hash();
  static const TempFile file{
      (std::filesystem::temp_directory_path() / ("floc-fuzz-table-" + std::to_string(getpid())))
          .string()};
  const std::string& path = file.path;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  if (!floc::core::WriteFileAtomic(path, bytes, floc::core::Durability::kNoSync).ok()) return 0;
  absl::StatusOr<floc::core::RayTable> table =
      floc::core::RayTable::Load(path, hash, floc::fuzz::TinyTableOptions());
  if (table.ok()) {
    // A table that loads must be usable: touch every cell's ranges.
    volatile double sum = 0;
    for (int iy = 0; iy < table->height(); ++iy) {
      for (int ix = 0; ix < table->width(); ++ix) {
        for (int o = 0; o < table->num_headings(); ++o) sum = sum + table->distance(ix, iy, o);
      }
    }
  }
  return 0;
}
