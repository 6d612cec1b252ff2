# Integration tests against a real flocd (in-process FlocServer on
# 127.0.0.1:0, or the flocd binary for crash tests), the Python client test,
# and the service benchmark.
if(NOT TARGET floc_server_lib)
  return()
endif()

# Targets that start floc-synth or flocd, or read the source tree's models.
function(floc_uses_service_binaries target)
  target_compile_definitions(${target} PRIVATE
    FLOC_SYNTH_BIN="$<TARGET_FILE:floc-synth>"
    FLOCD_BIN="$<TARGET_FILE:flocd>"
    FLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    FLOC_DEFAULT_MODEL_DIR="${FLOC_DEFAULT_MODEL_DIR}"
    FLOC_DEFAULT_FUSED_MODEL_DIR="${FLOC_DEFAULT_FUSED_MODEL_DIR}")
  add_dependencies(${target} floc-synth flocd)
endfunction()

floc_cc_test(NAME floc_integration_test
  SRCS
    integration/service_test.cc
    integration/bad_input_test.cc
    integration/synth_determinism_test.cc
    integration/tls_test.cc
    integration/auth_test.cc
    integration/resume_test.cc
    integration/proxy_test.cc
    integration/scale_out_test.cc
    integration/cli_import_test.cc
    integration/cluster_env.cc
    integration/test_env.cc
  DEPS floc_server_lib floc_sdk floc_sim floc_cli_lib
  LABELS integration)
floc_uses_service_binaries(floc_integration_test)

# eval's gRPC backend against a real flocd (needs floc_eval_grpc).
if(TARGET floc_eval_grpc)
  floc_cc_test(NAME floc_eval_grpc_integration_test
    SRCS integration/eval_grpc_backend_test.cc integration/test_env.cc
    DEPS floc_server_lib floc_sdk floc_sim floc_eval_grpc
    LABELS integration)
  floc_uses_service_binaries(floc_eval_grpc_integration_test)
endif()

# Python client (Debian's python3-grpcio): stubs generated at build time with
# protoc + grpc_python_plugin (python3-grpc-tools in bookworm is too old).
find_package(Protobuf REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_program(FLOC_GRPC_PYTHON_PLUGIN grpc_python_plugin)
find_program(FLOC_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(FLOC_GRPC_PYTHON_PLUGIN AND FLOC_SYSTEM_PYTHON)
  set(_pyout ${CMAKE_CURRENT_BINARY_DIR}/python_stubs)
  set(_pyprotos floc/v1/types.proto floc/v1/options.proto floc/v1/floorplan_admin.proto
                floc/v1/localization.proto)
  set(_pystamp ${_pyout}/.stamp)
  add_custom_command(
    OUTPUT ${_pystamp}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${_pyout}
    COMMAND protobuf::protoc -I ${FLOC_PROTO_SOURCE_DIR}
            --python_out=${_pyout} --grpc_out=${_pyout}
            --plugin=protoc-gen-grpc=${FLOC_GRPC_PYTHON_PLUGIN}
            ${_pyprotos}
    COMMAND ${CMAKE_COMMAND} -E touch ${_pystamp}
    DEPENDS ${FLOC_PROTO_SOURCE_DIR}/floc/v1/localization.proto
            ${FLOC_PROTO_SOURCE_DIR}/floc/v1/floorplan_admin.proto
            ${FLOC_PROTO_SOURCE_DIR}/floc/v1/types.proto
            ${FLOC_PROTO_SOURCE_DIR}/floc/v1/options.proto
    COMMENT "Python stubs for floc.v1"
    VERBATIM)
  add_custom_target(floc_python_stubs ALL DEPENDS ${_pystamp})
  add_test(NAME floc_python_client_test
    COMMAND ${FLOC_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python/floc_client_test.py
            --stubs ${_pyout} --flocd $<TARGET_FILE:flocd> --synth $<TARGET_FILE:floc-synth>)
  set_tests_properties(floc_python_client_test PROPERTIES LABELS "integration;python" TIMEOUT 120)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/service_bench.cc)
add_executable(floc_service_bench bench/service_bench.cc integration/test_env.cc)
target_link_libraries(floc_service_bench PRIVATE floc_server_lib floc_sdk floc_sim CLI11::CLI11
                      opencv_imgcodecs)
target_include_directories(floc_service_bench PRIVATE ${PROJECT_SOURCE_DIR})
floc_uses_service_binaries(floc_service_bench)
floc_target_options(floc_service_bench)
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/scale_out_bench.cc)
add_executable(floc_scale_out_bench bench/scale_out_bench.cc integration/cluster_env.cc
               integration/test_env.cc)
target_link_libraries(floc_scale_out_bench PRIVATE floc_server_lib floc_sdk floc_sim CLI11::CLI11)
target_include_directories(floc_scale_out_bench PRIVATE ${PROJECT_SOURCE_DIR})
floc_uses_service_binaries(floc_scale_out_bench)
floc_target_options(floc_scale_out_bench)
endif()

# Every C++ file is clang-formatted (issue 12: the checks that keep it clean).
find_program(FLOC_CLANG_FORMAT clang-format)
if(FLOC_CLANG_FORMAT)
  add_test(NAME format_check COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_format.sh)
  set_tests_properties(format_check PROPERTIES
    ENVIRONMENT "CLANG_FORMAT=${FLOC_CLANG_FORMAT}" LABELS "lint" TIMEOUT 300)
endif()

# The Kubernetes manifests render (kubectl's built-in kustomize, offline)
# and keep session routing by x-floc-session; skipped without kubectl.
add_test(NAME k8s_manifests_check COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_k8s.sh)
set_tests_properties(k8s_manifests_check PROPERTIES LABELS "lint" TIMEOUT 120 SKIP_RETURN_CODE 77)

# Fuzz harnesses: corpus replays here, libFuzzer binaries with FLOC_FUZZ.
add_subdirectory(fuzz)
