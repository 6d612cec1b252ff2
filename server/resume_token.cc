#include "server/resume_token.h"

#include <openssl/crypto.h>
#include <openssl/hmac.h>
#include <openssl/rand.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/strip.h"
#include "core/file_util.h"
#include "floc/v1/resume.pb.h"
#include "server/conversions.h"

namespace floc::server {
namespace {

constexpr char kFormat = 1;
constexpr size_t kTagBytes = 32;  // HMAC-SHA256
// The prior's floors: the client keeps moving while it reconnects.
constexpr double kMinSigmaM = 0.3;
constexpr double kMinSigmaRad = 0.1;

}  // namespace

ResumeState ResumeStateAfter(const std::string& id, const std::string& owner,
                             const FrameResult& frame, absl::Time now) {
  ResumeState s;
  s.session_id = id;
  s.owner = owner;
  s.floorplan_id = frame.floorplan_id;
  s.floorplan_version = frame.floorplan_version;
  s.floorplan_frame = frame.floorplan_frame;
  s.sequence = frame.sequence;
  s.issued = now;
  s.gravity = frame.gravity;
  const core::PoseEstimate& e = frame.result.estimate;
  if (e.status == core::TrackStatus::kTracking) {
    s.hint = PoseHintSpec{e.pose, std::max(e.horizontal_radius_68_m, kMinSigmaM),
                          std::max(e.heading_accuracy_68_rad, kMinSigmaRad)};
  }
  return s;
}

absl::StatusOr<std::unique_ptr<ResumeSigner>> ResumeSigner::FromKey(std::string key) {
  if (key.size() != kKeyBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("resume key must be ", kKeyBytes, " bytes, got ", key.size()));
  }
  return std::unique_ptr<ResumeSigner>(new ResumeSigner(std::move(key)));
}

absl::StatusOr<std::unique_ptr<ResumeSigner>> ResumeSigner::FromKeyFile(const std::string& path,
                                                                        bool create_if_missing) {
  std::error_code ec;
  if (create_if_missing && !std::filesystem::exists(path, ec)) {
    unsigned char raw[kKeyBytes];
    if (RAND_bytes(raw, sizeof(raw)) != 1) {
      return absl::InternalError("RAND_bytes failed: no resume key can be made");
    }
    const std::string hex =
        absl::BytesToHexString(absl::string_view(reinterpret_cast<const char*>(raw), sizeof(raw)));
    // Owner-only from its creation on: the key signs every token.
    if (absl::Status s =
            core::WriteFileAtomic(path, hex + "\n", core::Durability::kFsync, /*mode=*/0600);
        !s.ok())
      return s;
  }
  absl::StatusOr<std::string> text = core::ReadFile(path, 4096);
  if (!text.ok()) {
    return absl::Status(text.status().code(),
                        absl::StrCat("resume key file: ", text.status().message()));
  }
  const absl::string_view hex = absl::StripAsciiWhitespace(*text);
  bool is_hex = hex.size() == 2 * kKeyBytes;
  for (char c : hex) is_hex = is_hex && std::isxdigit(static_cast<unsigned char>(c));
  if (!is_hex) {
    return absl::InvalidArgumentError(absl::StrCat("resume key file ", path, " must hold ",
                                                   2 * kKeyBytes,
                                                   " hex digits (e.g. openssl rand -hex 32)"));
  }
  return FromKey(absl::HexStringToBytes(hex));
}

std::string ResumeSigner::Tag(absl::string_view signed_bytes) const {
  unsigned char tag[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  HMAC(EVP_sha256(), key_.data(), static_cast<int>(key_.size()),
       reinterpret_cast<const unsigned char*>(signed_bytes.data()), signed_bytes.size(), tag, &len);
  return std::string(reinterpret_cast<const char*>(tag), len);
}

std::string ResumeSigner::Sign(const ResumeState& s) const {
  v1::ResumeState p;
  p.set_session_id(s.session_id);
  p.set_owner(s.owner);
  p.set_floorplan_id(s.floorplan_id);
  p.set_floorplan_version(s.floorplan_version);
  if (s.floorplan_frame.has_value()) {
    p.set_floorplan_resolution_m(s.floorplan_frame->resolution_m);
    ToProto(s.floorplan_frame->world_from_map, p.mutable_floorplan_world_from_map());
  }
  if (s.hint.has_value()) {
    ToProto(s.hint->pose, p.mutable_pose());
    p.set_sigma_xy_m(s.hint->sigma_m);
    p.set_sigma_yaw_rad(s.hint->sigma_rad);
  }
  p.set_sequence(s.sequence);
  p.set_issued_unix_ms(absl::ToUnixMillis(s.issued));
  p.set_gravity_x(s.gravity.x());
  p.set_gravity_y(s.gravity.y());
  p.set_gravity_z(s.gravity.z());
  return SignSerialized(p.SerializeAsString());
}

std::string ResumeSigner::SignSerialized(const std::string& serialized_state) const {
  std::string token(1, kFormat);
  token += serialized_state;
  token += Tag(token);
  return token;
}

absl::StatusOr<ResumeState> ResumeSigner::Verify(absl::string_view token, absl::Time now,
                                                 absl::Duration max_age) const {
  if (token.size() < 1 + kTagBytes || token.size() > kMaxTokenBytes || token[0] != kFormat) {
    return absl::InvalidArgumentError("resume_token is malformed (not a token from a floc server)");
  }
  const absl::string_view body = token.substr(0, token.size() - kTagBytes);
  const std::string expected = Tag(body);
  if (CRYPTO_memcmp(expected.data(), token.data() + body.size(), kTagBytes) != 0) {
    return absl::InvalidArgumentError(
        "resume_token's signature does not verify (forged, altered, or signed with another "
        "server's resume key: replicas must share resume.key_file)");
  }
  v1::ResumeState p;
  if (!p.ParseFromArray(body.data() + 1, static_cast<int>(body.size() - 1))) {
    return absl::InvalidArgumentError("resume_token is malformed");
  }
  ResumeState s;
  s.issued = absl::FromUnixMillis(p.issued_unix_ms());
  if (s.issued > now + absl::Seconds(60)) {
    return absl::InvalidArgumentError("resume_token was issued in the future (clock skew?)");
  }
  if (now - s.issued > max_age) {
    return absl::InvalidArgumentError(
        absl::StrCat("resume_token expired: issued ", absl::ToInt64Seconds(now - s.issued),
                     " s ago, over resume.max_age_s = ", absl::ToDoubleSeconds(max_age),
                     "; create a fresh session with initial_pose = the last pose"));
  }
  s.session_id = p.session_id();
  s.owner = p.owner();
  s.floorplan_id = p.floorplan_id();
  s.floorplan_version = p.floorplan_version();
  if (p.floorplan_resolution_m() != 0) {
    absl::StatusOr<core::Pose2> origin =
        Pose2FromProto(p.floorplan_world_from_map(), "resume_token.floorplan_world_from_map");
    if (!origin.ok()) return origin.status();
    if (!(p.floorplan_resolution_m() > 0) || !std::isfinite(p.floorplan_resolution_m())) {
      return absl::InvalidArgumentError("resume_token carries an invalid floorplan resolution");
    }
    s.floorplan_frame = core::WorldFrame{p.floorplan_resolution_m(), *origin};
  }
  s.sequence = p.sequence();
  // Signed by us, so these are the values we wrote; checked anyway, as
  // every input is.
  const Eigen::Vector3d g(p.gravity_x(), p.gravity_y(), p.gravity_z());
  if (!g.allFinite() || std::abs(g.norm() - 1.0) > 1e-6) {
    return absl::InvalidArgumentError("resume_token carries an invalid gravity");
  }
  s.gravity = g;
  if (p.has_pose()) {
    absl::StatusOr<core::Pose2> pose = Pose2FromProto(p.pose(), "resume_token.pose");
    if (!pose.ok()) return pose.status();
    if (!(p.sigma_xy_m() > 0) || !(p.sigma_yaw_rad() > 0) || !std::isfinite(p.sigma_xy_m()) ||
        !std::isfinite(p.sigma_yaw_rad())) {
      return absl::InvalidArgumentError("resume_token carries an invalid pose spread");
    }
    s.hint = PoseHintSpec{*pose, p.sigma_xy_m(), p.sigma_yaw_rad()};
  }
  return s;
}

}  // namespace floc::server
