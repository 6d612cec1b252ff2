# The `floc` CLI: its subcommands (commands.h, floorplan import, trajectory
# PNG) in floc_cli_lib and main.cc wiring them; the
# client library it talks to flocd with lives in sdk/.
find_package(CLI11 CONFIG REQUIRED)

add_library(floc_cli_lib
  commands.h floorplan_commands.cc floorplan_import.cc localize_command.cc session_commands.cc
  trajectory_png.cc)
target_include_directories(floc_cli_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_cli_lib
  PUBLIC floc_sdk floc_proto floc_core absl::strings CLI11::CLI11
  PRIVATE opencv_imgproc)
floc_target_options(floc_cli_lib)

add_executable(floc main.cc)
target_link_libraries(floc PRIVATE floc_cli_lib floc_sdk floc_eval_cli CLI11::CLI11)
floc_target_options(floc)

floc_cc_test(NAME floc_client_test
  SRCS session_commands_test.cc
  DEPS floc_cli_lib floc_core_testing)
