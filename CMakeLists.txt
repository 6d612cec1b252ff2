# floc: visual floorplan localization as a service.
# Layering (enforced by target dependencies): core <- sim <- {server, client, eval, bench}.
cmake_minimum_required(VERSION 3.22)
project(floc VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FLOC_BUILD_TESTS "Build unit and integration tests" ON)
option(FLOC_BUILD_BENCHMARKS "Build Google Benchmark targets" ON)
option(FLOC_BUILD_SERVER "Build the gRPC server and CLI client" ON)
option(FLOC_WERROR "Treat warnings in floc's own code as errors" ON)
option(FLOC_FUZZ "Also build the libFuzzer targets in tests/fuzz (clang; scripts/fuzz.sh)" OFF)

# The shipped models (models/<name>/): the mono model flocd, the demo, the tests
# and the benchmarks load by default, and the fused (mono + multi-view) model.
# One place, so that switching the default model is one line.
set(FLOC_DEFAULT_MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models/floc-mono-3d-u24k")
set(FLOC_DEFAULT_FUSED_MODEL_DIR "${CMAKE_CURRENT_SOURCE_DIR}/models/floc-fused-v3")

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(floc_helpers)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs dnn)  # imgcodecs: tests and tools only
find_package(PNG REQUIRED)   # libpng-dev: floc's own image decoding (core/image_codecs.cc)
find_package(JPEG REQUIRED)  # libjpeg62-turbo-dev
find_package(absl REQUIRED)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenSSL REQUIRED)

if(FLOC_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

add_subdirectory(core)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt)
  add_subdirectory(sim)
endif()
if(FLOC_BUILD_SERVER AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/proto/CMakeLists.txt)
  add_subdirectory(proto)
  add_subdirectory(server)
  add_subdirectory(sdk)
  add_subdirectory(client)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/eval/CMakeLists.txt)
  add_subdirectory(eval)
endif()
add_subdirectory(tools)
if(FLOC_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(FLOC_BUILD_TESTS AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/CMakeLists.txt)
  add_subdirectory(tests)
endif()
if(FLOC_BUILD_TESTS)
  add_subdirectory(training)
endif()
