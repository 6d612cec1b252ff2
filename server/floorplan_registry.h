// The floorplan registry: floorplans by id, each with a current version,
// persisted under a local data directory and reloaded on restart.
//
// On disk (all writes are temp + rename, so a killed process leaves either
// the old state or the new one, never a partial entry):
//   <data_dir>/tmp/upload-*/                 uploads in progress (dropped on start)
//   <data_dir>/floorplans/<id>/<version>/    source files + meta.json
//   <data_dir>/floorplans/<id>/CURRENT       the current version (one line)
//   <data_dir>/raytables/                    ray tables, content-addressed (RayTable::LoadOrBuild)
// An id directory without a valid CURRENT is an interrupted first upload and
// is removed on start; versions other than CURRENT are removed on start too.
// Versions are the floorplan's content hash (SHA-256, core::Floorplan).
//
// With a shared store (Options::shared, e.g. PostgreSQL) the store is the
// source of truth and data_dir is this replica's verified cache: a commit
// is published to the store before it becomes current here, and
// SyncFromShared (run by RegistrySync on every notification and
// periodically) makes the local set equal to the store's, re-verifying each
// fetched version's content hash and building its ray table locally.
//
// Entries are immutable and shared: a session keeps the shared_ptr of the
// version it was created on, so replacing or deleting an id never breaks it.
// Thread-safety: all methods are thread-safe; Upload objects are used by one
// thread at a time.
#ifndef FLOC_SERVER_FLOORPLAN_REGISTRY_H_
#define FLOC_SERVER_FLOORPLAN_REGISTRY_H_

#include <cstdint>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/status/statusor.h"
#include "absl/synchronization/mutex.h"
#include "core/floorplan.h"
#include "core/parallel.h"
#include "core/ray_caster.h"
#include "core/raymap.h"
#include "floc/v1/floorplan_admin.pb.h"
#include "floc/v1/options.pb.h"
#include "server/shared_store.h"

namespace floc::server {

struct FloorplanEntry {
  std::string id;
  std::string display_name;
  std::string version;  // SHA-256 hex of the content
  v1::FloorplanFormat format = v1::FLOORPLAN_FORMAT_UNSPECIFIED;
  std::shared_ptr<const core::Floorplan> floorplan;
  std::shared_ptr<const core::RayTable> table;
  std::shared_ptr<const core::RayCaster> caster;  // shared by the sessions (refinement)
  v1::PrecomputeInfo precompute;
  v1::FloorplanCheck check;                // plausibility warnings (every format)
  v1::DrawingImportReport drawing_import;  // DRAWING uploads only
  bool approximate = false;                // UploadMetadata.approximate
  int64_t created_unix_ms = 0;
  // The principal whose upload made this version current ("" with auth off
  // or for versions stored before ownership was recorded).
  std::string owner;
  int64_t stored_bytes = 0;  // source files + ray table (the byte quota's unit)
  // The shared store's change generation of this version (0 without one);
  // a replica never replaces a version by one of a lower generation.
  int64_t generation = 0;
};

// What one SyncFromShared did.
struct SyncReport {
  int installed = 0;  // versions fetched and made current here
  int removed = 0;    // ids the store no longer holds
  int failed = 0;     // versions that did not fetch, verify or migrate (kept as they were)
  int migrated = 0;   // local-only floorplans (from before the store) moved into it
  bool changed() const { return installed > 0 || removed > 0 || migrated > 0; }
};

// Fills everything but active_sessions.
void ToProto(const FloorplanEntry& entry, v1::FloorplanInfo* out);

// InvalidArgument unless 'id' matches [a-z0-9][a-z0-9._-]{0,63}.
absl::Status ValidateFloorplanId(const std::string& id);

class FloorplanRegistry {
 public:
  struct Options {
    std::string data_dir;
    core::RayTableOptions ray_table;
    core::FloorplanLimits limits;
    int64_t max_upload_bytes = 256ll << 20;
    // Grid cells x headings a floorplan's ray table may need, checked from
    // the image header before decoding (core::CheckRayTableCost).
    int64_t max_ray_table_cells = 200'000'000;
    // Per-owner quotas over the current versions (0 = none). See
    // LimitOptions in floc/v1/options.proto for the rules.
    int max_floorplans_per_principal = 0;
    int64_t max_bytes_per_principal = 0;
    // The source of truth shared with other replicas (not owned; outlives
    // the registry). Null = data_dir alone is the registry.
    SharedFloorplanStore* shared = nullptr;
  };

  // An upload in progress: bytes go to a temporary directory; destroying an
  // uncommitted Upload removes it.
  class Upload {
   public:
    ~Upload();
    Upload(const Upload&) = delete;
    Upload& operator=(const Upload&) = delete;
    // InvalidArgument for an unknown/unexpected part, an offset other than
    // the bytes received so far, empty data, or more bytes than declared;
    // Internal for I/O errors.
    absl::Status Append(v1::UploadPart part, int64_t offset, const std::string& data);
    const v1::UploadMetadata& metadata() const { return meta_; }

   private:
    friend class FloorplanRegistry;
    Upload(v1::UploadMetadata meta, std::string owner, std::string temp_dir);
    v1::UploadMetadata meta_;
    std::string owner_;
    std::string temp_dir_;
    std::ofstream image_, yaml_;
    int64_t image_received_ = 0, yaml_received_ = 0;
    bool committed_ = false;
  };

  // Opens (creating) the data directory, drops leftovers of interrupted
  // uploads and reloads every floorplan (ray tables from the cache); with a
  // shared store, then syncs from it (its error, e.g. Unavailable, fails
  // Open: a replica does not start on a registry it cannot read).
  // 'compute' (optional) parallelises ray-table builds.
  static absl::StatusOr<std::unique_ptr<FloorplanRegistry>> Open(const Options& options,
                                                                 core::ThreadPool* compute);

  // Validates the metadata, checks 'owner''s quotas against the declared
  // sizes (ResourceExhausted naming the limit) and creates the temporary
  // directory. 'owner' is the uploading principal ("" with auth off).
  absl::StatusOr<std::unique_ptr<Upload>> BeginUpload(const v1::UploadMetadata& meta,
                                                      const std::string& owner = "");
  // Checks sizes, parses, checks the owner's quotas with the ray table's
  // size before building it, builds (or loads) the table, re-checks the
  // quotas and publishes the new version as current, owned by the
  // uploader. Heavy: call off gRPC threads.
  // 'unchanged' (optional) reports that the content equals the current one.
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> Commit(std::unique_ptr<Upload> upload,
                                                               bool* unchanged = nullptr);

  // The current version of 'id'; NotFound if unknown.
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> Get(const std::string& id) const;
  std::vector<std::shared_ptr<const FloorplanEntry>> List() const;  // sorted by id
  // Removes the id (from the shared store first, if any) and its files.
  // NotFound if unknown.
  absl::Status Delete(const std::string& id);

  // Makes the local set equal to the shared store's current versions;
  // floorplans this data_dir held before it had a store are migrated into
  // the store instead of dropped.
  // FailedPrecondition without a store; the store's error when it cannot
  // list. A version that fails to fetch or verify is counted in 'failed'
  // and retried on the next sync. Heavy (ray tables): call off gRPC threads.
  absl::StatusOr<SyncReport> SyncFromShared();

  const Options& options() const { return options_; }
  int size() const;

 private:
  FloorplanRegistry(Options options, core::ThreadPool* compute);
  absl::Status LoadAll();
  // A floorplan version's source bytes, as uploaded (yaml empty unless
  // ROS_YAML). Read once and passed on: an upload may be 256 MB.
  struct SourceFiles {
    std::string image;
    std::string yaml;
  };
  absl::StatusOr<SourceFiles> ReadSources(v1::FloorplanFormat format, const std::string& dir) const;
  // Parses 'src' per 'meta' and prepares the ray table.
  // 'owner' (null when loading at start: stored versions are not re-judged)
  // is checked against the quotas once the ray table's size is known, before
  // it is built.
  absl::StatusOr<std::shared_ptr<FloorplanEntry>> Materialize(const v1::UploadMetadata& meta,
                                                              const SourceFiles& src,
                                                              const std::string* owner);
  // OK unless 'owner' holding 'id' at 'stored_bytes' (in place of any
  // current version of 'id') exceeds a per-principal quota.
  absl::Status CheckQuota(const std::string& owner, const std::string& id,
                          int64_t stored_bytes) const ABSL_LOCKS_EXCLUDED(mu_);
  absl::Status CheckQuotaLocked(const std::string& owner, const std::string& id,
                                int64_t stored_bytes) const ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Writes meta.json, moves 'temp_dir' into place (unless the version's
  // directory exists) and makes 'entry' current, unless the current entry
  // has a higher generation (then 'entry' is dropped and the current one
  // returned). 'moved' reports that temp_dir was consumed.
  absl::StatusOr<std::shared_ptr<const FloorplanEntry>> PublishLocally(
      std::shared_ptr<FloorplanEntry> entry, const v1::UploadMetadata& meta,
      const std::string& temp_dir, bool* moved, bool* unchanged);
  // Fetches 'id' from the shared store, verifies and publishes it here.
  absl::Status InstallFromShared(const std::string& id);
  // Publishes a floorplan that only this data_dir holds (generation 0) to
  // the shared store, then installs it back with its generation.
  absl::Status MigrateToShared(const FloorplanEntry& entry);
  void RemoveLocally(const std::string& id) ABSL_LOCKS_EXCLUDED(mu_);
  // Unpublishes 'id' (present) and removes its files.
  absl::Status RemoveLocked(const std::string& id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  std::string TempDir() const;
  OwnerQuota Quota() const {
    return {options_.max_floorplans_per_principal, options_.max_bytes_per_principal};
  }
  std::string IdDir(const std::string& id) const;

  const Options options_;
  core::ThreadPool* const compute_;
  // Held by SyncFromShared, and by Commit and Delete with a shared store,
  // around their store + local steps. Taken before mu_.
  absl::Mutex sync_mu_;
  mutable absl::Mutex mu_;
  absl::flat_hash_map<std::string, std::shared_ptr<const FloorplanEntry>> entries_
      ABSL_GUARDED_BY(mu_);
};

}  // namespace floc::server

#endif  // FLOC_SERVER_FLOORPLAN_REGISTRY_H_
