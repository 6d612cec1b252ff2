# floc_eval: the evaluation harness (metrics, observation sources, runners,
# reports). Engine-only: links floc_core and floc_sim, never gRPC; a gRPC
# LocalizationBackendInterface lives in its own target.
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)

add_library(floc_eval
  metrics.cc
  scene.cc
  sources.cc
  backend.cc
  runner.cc
  config.cc
  report.cc
  plots.cc
  synth_scene.cc
  f3loc_scene.cc
)
target_include_directories(floc_eval PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_eval
  PUBLIC floc_core floc_sim opencv_core absl::status absl::statusor
  PRIVATE opencv_imgproc nlohmann_json::nlohmann_json absl::strings
          absl::str_format Threads::Threads)
floc_target_options(floc_eval)

get_target_property(_floc_eval_links floc_eval LINK_LIBRARIES)
foreach(_lib IN LISTS _floc_eval_links)
  if(_lib MATCHES "grpc|protobuf")
    message(FATAL_ERROR "floc_eval must not depend on gRPC/protobuf (found ${_lib})")
  endif()
endforeach()

# The gRPC backend (a running flocd) in its own library, only when the
# server and client are part of the build.
if(TARGET floc_sdk)
  add_library(floc_eval_grpc grpc_backend.cc)
  target_link_libraries(floc_eval_grpc PUBLIC floc_eval floc_sdk PRIVATE absl::strings)
  floc_target_options(floc_eval_grpc)
  floc_cc_test(NAME floc_eval_grpc_test
    SRCS grpc_backend_test.cc
    DEPS floc_eval_grpc
    LABELS eval)
endif()

# The command itself, shared by floc-eval and `floc eval` (client/).
add_library(floc_eval_cli eval_cli.cc)
target_link_libraries(floc_eval_cli PUBLIC floc_eval CLI11::CLI11 PRIVATE absl::strings)
if(TARGET floc_eval_grpc)
  target_link_libraries(floc_eval_cli PRIVATE floc_eval_grpc)
  target_compile_definitions(floc_eval_cli PRIVATE FLOC_EVAL_WITH_GRPC=1)
endif()
floc_target_options(floc_eval_cli)

add_executable(floc-eval floc_eval_main.cc)
target_link_libraries(floc-eval PRIVATE floc_eval_cli)
floc_target_options(floc-eval)

floc_cc_test(NAME floc_eval_test
  SRCS
    metrics_test.cc
    config_test.cc
    report_test.cc
    runner_test.cc
  DEPS floc_eval nlohmann_json::nlohmann_json opencv_imgcodecs
  LABELS eval)

# A small end-to-end evaluation (procedural building, oracle rays) for CI.
floc_cc_test(NAME eval_e2e_test
  SRCS eval_e2e_test.cc
  DEPS floc_eval nlohmann_json::nlohmann_json
  LABELS eval e2e)

# Plan versus reality (issue 13): perturbed plans, raw drawings, scale calibration.
add_executable(floc-plan-bench plan_bench_main.cc)
target_link_libraries(floc-plan-bench PRIVATE floc_eval floc_sim floc_core CLI11::CLI11
                                              nlohmann_json::nlohmann_json absl::str_format)
floc_target_options(floc-plan-bench)

# The results document's plan-versus-reality section (Python, no torch).
find_program(FLOC_EVAL_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(FLOC_EVAL_PYTHON)
  add_test(NAME eval_results_doc_test
    COMMAND ${FLOC_EVAL_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/results_doc_test.py)
  set_tests_properties(eval_results_doc_test PROPERTIES LABELS "python" TIMEOUT 60)
endif()
