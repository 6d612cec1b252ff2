# floc_server_lib (handlers, sessions, registry, metrics, options) and flocd.
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(PostgreSQL REQUIRED)  # libpq (Debian libpq-dev)

add_library(floc_server_lib
  auth.cc
  conversions.cc
  credentials.cc
  floorplan_registry.cc
  frame.cc
  malformed_request.cc
  metrics.cc
  motion_carry.cc
  options.cc
  posterior.cc
  postgres_store.cc
  registry_sync.cc
  resume_token.cc
  server.cc
  services.cc
  session.cc
  shared_store.cc
  session_manager.cc
  status_util.cc
  stream_registry.cc
  handlers/close_session_handler.cc
  handlers/create_session_handler.cc
  handlers/delete_floorplan_handler.cc
  handlers/get_floorplan_handler.cc
  handlers/get_posterior_handler.cc
  handlers/get_session_handler.cc
  handlers/handler_context.cc
  handlers/list_floorplans_handler.cc
  handlers/localize_handler.cc
  handlers/upload_floorplan_handler.cc
)
target_include_directories(floc_server_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_server_lib
  PUBLIC floc_core floc_proto gRPC::grpc++ prometheus-cpp::core prometheus-cpp::pull
         absl::synchronization absl::flat_hash_map absl::time absl::strings spdlog::spdlog
  PRIVATE gRPC::grpc++_reflection nlohmann_json::nlohmann_json opencv_imgproc
          OpenSSL::Crypto PostgreSQL::PostgreSQL)
floc_target_options(floc_server_lib)

add_executable(flocd main.cc)
target_link_libraries(flocd PRIVATE floc_server_lib CLI11::CLI11)
# The model flocd loads when model_dir is unset (if the directory exists).
target_compile_definitions(flocd PRIVATE
  FLOC_DEFAULT_MODEL_DIR="${FLOC_DEFAULT_MODEL_DIR}")
floc_target_options(flocd)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/handlers/localization_handlers_test.cc)
floc_cc_test(NAME floc_server_test
  SRCS
    options_test.cc
    conversions_test.cc
    motion_carry_test.cc
    session_id_test.cc
    resume_token_test.cc
    session_spec_test.cc
    shared_registry_test.cc
    handlers/frame_from_proto_test.cc
    handlers/localization_handlers_test.cc
    handlers/floorplan_admin_handlers_test.cc
  DEPS floc_server_lib opencv_imgcodecs opencv_imgproc PostgreSQL::PostgreSQL
  LABELS server)
endif()
