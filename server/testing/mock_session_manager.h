// gMock SessionManagerInterface for handler tests.
// Thread-safety: as gMock mocks (expectations set before use).
#ifndef FLOC_SERVER_TESTING_MOCK_SESSION_MANAGER_H_
#define FLOC_SERVER_TESTING_MOCK_SESSION_MANAGER_H_

#include <gmock/gmock.h>

#include "server/session_manager.h"

namespace floc::server {

class MockSessionManager : public SessionManagerInterface {
 public:
  MOCK_METHOD(absl::StatusOr<SessionSnapshot>, CreateSession, (const SessionSpec& spec),
              (override));
  MOCK_METHOD(absl::StatusOr<FrameResult>, ProcessFrame,
              (const std::string& session_id, const FrameInput& frame), (override));
  MOCK_METHOD(absl::StatusOr<SessionSnapshot>, GetSession, (const std::string& session_id),
              (override));
  MOCK_METHOD(absl::StatusOr<SessionSnapshot>, CloseSession, (const std::string& session_id),
              (override));
  MOCK_METHOD(absl::StatusOr<PosteriorImage>, RenderPosterior,
              (const std::string& session_id, int max_side_px), (override));
  MOCK_METHOD(absl::Status, CheckOwner,
              (const std::string& session_id, const std::string& principal), (override));
  MOCK_METHOD(int, CountSessionsUsing, (const std::string& floorplan_id), (override));
  MOCK_METHOD(int, CloseSessionsUsing, (const std::string& floorplan_id), (override));
  MOCK_METHOD(int, num_sessions, (), (override));
};

}  // namespace floc::server

#endif  // FLOC_SERVER_TESTING_MOCK_SESSION_MANAGER_H_
