// flocd's configuration: the built-in defaults, strict loading of a
// textproto (*.textproto, *.txtpb, *.pbtxt) or JSON (*.json) file whose fields
// override the defaults (unknown fields are errors), semantic validation that
// names the offending field, and conversion to core's option structs.
// Units are documented per field in proto/floc/v1/options.proto.
// Thread-safety: free functions, reentrant.
#ifndef FLOC_SERVER_OPTIONS_H_
#define FLOC_SERVER_OPTIONS_H_

#include <string>

#include "absl/status/statusor.h"
#include "core/localizer.h"
#include "core/raymap.h"
#include "floc/v1/options.pb.h"

namespace floc::server {

// The built-in defaults; deploy/config/flocd.textproto spells out the same
// values (a test checks that they agree).
v1::ServerOptions DefaultServerOptions();

// Parses 'text' as textproto (json = false) or JSON into a ServerOptions that
// starts from DefaultServerOptions() (set fields override). InvalidArgument
// with line/column for syntax errors and unknown fields.
absl::StatusOr<v1::ServerOptions> ParseServerOptions(const std::string& text, bool json);
// Reads and parses a file; the format follows the extension (.json = JSON).
absl::StatusOr<v1::ServerOptions> LoadServerOptionsFile(const std::string& path);

// ServerOptions.model_dir value that disables the learned encoder.
inline constexpr char kNoModelDir[] = "none";

// The model directory flocd loads for 'configured' (ServerOptions.model_dir):
// "" (none) for "none"; for "" (unset), 'shipped_default' when it names an
// existing directory, else ""; any other value unchanged (it must load).
std::string ResolveModelDir(const std::string& configured, const std::string& shipped_default);

// InvalidArgument naming the field and the constraint it breaks.
absl::Status ValidateServerOptions(const v1::ServerOptions& options);
// Validates per-session overrides (unset fields are fine).
absl::Status ValidateFilterOptions(const v1::FilterOptions& options, const std::string& prefix);

core::RayTableOptions ToCoreRayTableOptions(const v1::RayTableOptions& options);
void ToProto(const core::RayTableOptions& options, v1::RayTableOptions* out);
// core defaults, then 'base' (server defaults), then 'overrides' (session);
// unset (zero) fields keep the previous layer's value. Validated.
absl::StatusOr<core::LocalizerOptions> ToCoreLocalizerOptions(const v1::FilterOptions& base,
                                                              const v1::FilterOptions& overrides);

}  // namespace floc::server

#endif  // FLOC_SERVER_OPTIONS_H_
