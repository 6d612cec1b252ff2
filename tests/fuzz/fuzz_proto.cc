// Fuzz target: the server's proto -> domain conversions on bytes a client
// controls. Byte 0 picks a streamed Frame (FrameFromProto) or a
// CreateSessionRequest (SessionSpecFromProto); the rest is the serialized
// message (unparseable bytes are what the handlers refuse first).
#include <cstddef>
#include <cstdint>
#include <string>

#include "server/handlers/create_session_handler.h"
#include "server/handlers/localize_handler.h"
#include "server/options.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const floc::v1::ServerOptions options = floc::server::DefaultServerOptions();
  const uint8_t* body = data + 1;
  const int n = static_cast<int>(size - 1);
  if (data[0] % 2 == 0) {
    floc::v1::Frame frame;
    if (!frame.ParseFromArray(body, n)) return 0;
    std::string id;
    (void)floc::server::FrameFromProto(&frame, "", options, &id);
  } else {
    floc::v1::CreateSessionRequest request;
    if (!request.ParseFromArray(body, n)) return 0;
    (void)floc::server::SessionSpecFromProto(request, options);
  }
  return 0;
}
