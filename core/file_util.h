// Small file helpers with the guarantees floc relies on: whole-file reads
// with a size limit, atomic writes (a reader sees the old file or the new
// one, never a torn one, even if the process dies mid-write), and SHA-256.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_CORE_FILE_UTIL_H_
#define FLOC_CORE_FILE_UTIL_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"

namespace floc::core {

// NotFound when missing, InvalidArgument when larger than 'max_bytes'.
absl::StatusOr<std::string> ReadFile(const std::string& path, int64_t max_bytes = int64_t{1} << 32);
// A PEM file (certificate, key, CA bundle) of at most 1 MiB holding at least
// one PEM block. InvalidArgument "<what> '<path>' ..." otherwise, so the
// message names the setting that pointed at it.
absl::StatusOr<std::string> ReadPemFile(const std::string& path, const std::string& what);

// Writes to a temporary file beside 'path' (unique per call, so concurrent
// writers of one path never share it), fsyncs it unless 'durability' is
// kNoSync, and renames it over 'path': readers see the old file or the new
// one, never a torn one. kNoSync skips the fsync (the data may be lost on
// power failure): for regenerable bulk output such as floc-synth datasets,
// where an fsync per frame would dominate. The temporary is removed on
// failure. 'mode' is the file's permission bits (before the umask), set when
// the temporary is created, so a secret written with 0600 is never readable
// by others, not even briefly.
enum class Durability { kFsync, kNoSync };
absl::Status WriteFileAtomic(const std::string& path, std::string_view contents,
                             Durability durability = Durability::kFsync, unsigned mode = 0644);

// A whole file mapped read-only and shared (MAP_SHARED): its pages live in
// the page cache, so every process and every object mapping the same file
// shares one copy, and a restart maps what is already cached. Writers must
// replace the file (WriteFileAtomic's rename), never modify it in place.
// Thread-safety: immutable; safe for concurrent reads.
class MappedFile {
 public:
  // NotFound when missing; InvalidArgument when empty or not a regular file.
  static absl::StatusOr<std::shared_ptr<const MappedFile>> Open(const std::string& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::string_view bytes() const { return {static_cast<const char*>(data_), size_}; }

 private:
  MappedFile(void* data, size_t size) : data_(data), size_(size) {}
  void* data_;
  size_t size_;
};

// Lower-case hex SHA-256 of 'data'.
std::string Sha256Hex(std::string_view data);

}  // namespace floc::core

#endif  // FLOC_CORE_FILE_UTIL_H_
