// Fuzz target: the server's proto -> domain conversions on bytes a client
// controls. Byte 0 picks a streamed Frame (FrameFromProto), a
// CreateSessionRequest (SessionSpecFromProto), the same resumed from its
// resume_token (ResumedSessionSpec: the token's framing and tag), or a
// ResumeState signed with the fuzz key (Verify past the tag: what a
// server's own tokens may carry); the rest is the serialized message
// (unparseable bytes are what the handlers refuse first).
#include <cstddef>
#include <cstdint>
#include <string>

#include "absl/time/clock.h"
#include "floc/v1/resume.pb.h"
#include "server/handlers/create_session_handler.h"
#include "server/handlers/localize_handler.h"
#include "server/options.h"
#include "server/resume_token.h"
#include "tests/fuzz/fuzz_fixtures.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const floc::v1::ServerOptions options = floc::server::DefaultServerOptions();
  static const std::unique_ptr<floc::server::ResumeSigner> signer =
      *floc::server::ResumeSigner::FromKey(floc::fuzz::FuzzResumeKey());
  const uint8_t* body = data + 1;
  const int n = static_cast<int>(size - 1);
  switch (data[0] % 4) {
    case 0: {
      floc::v1::Frame frame;
      if (!frame.ParseFromArray(body, n)) return 0;
      std::string id;
      (void)floc::server::FrameFromProto(&frame, "", options, &id);
      break;
    }
    case 1:
    case 2: {
      floc::v1::CreateSessionRequest request;
      if (!request.ParseFromArray(body, n)) return 0;
      if (data[0] % 4 == 1) {
        (void)floc::server::SessionSpecFromProto(request, options);
      } else {
        (void)floc::server::ResumedSessionSpec(request, signer.get(), "", options,
                                               absl::FromUnixMillis(floc::fuzz::kFuzzNowUnixMs));
      }
      break;
    }
    case 3: {
      floc::v1::ResumeState state;
      if (!state.ParseFromArray(body, n)) return 0;
      // Sign the state as given (out-of-range values included) by wrapping
      // the raw bytes, as Sign() frames them, then verify.
      const std::string token = signer->SignSerialized(
          std::string(reinterpret_cast<const char*>(body), static_cast<size_t>(n)));
      (void)signer->Verify(token, absl::FromUnixMillis(state.issued_unix_ms()), absl::Seconds(600));
      break;
    }
  }
  return 0;
}
