# floc_core: the numeric engine. Depends on Eigen, OpenCV, abseil, spdlog and
# yaml-cpp only; never on gRPC or protobuf (checked below).
add_library(floc_core
  floorplan.cc
  parallel.cc
  raymap.cc
  ray_caster.cc
  observation.cc
  likelihood.cc
  filter.cc
  gravity.cc
  ray_encoder.cc
  localizer.cc
  file_util.cc
  image_io.cc
)
target_include_directories(floc_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_core
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc absl::status absl::statusor absl::strings
  PRIVATE opencv_imgcodecs yaml-cpp spdlog::spdlog Threads::Threads OpenSSL::Crypto)
floc_target_options(floc_core)
# Hot kernels: target_clones (see simd.h) adds AVX2/FMA and AVX-512 versions.
# -fassociative-math (with its prerequisites) lets float sums and maxima be
# vectorised; infinities and NaN keep their meaning (no -ffinite-math-only),
# which the -inf log-likelihood of walls relies on.
target_compile_options(floc_core PRIVATE -O3 -fno-math-errno -fassociative-math -fno-signed-zeros
                                         -fno-trapping-math)

get_target_property(_floc_core_links floc_core LINK_LIBRARIES)
foreach(_lib IN LISTS _floc_core_links)
  if(_lib MATCHES "grpc|protobuf")
    message(FATAL_ERROR "floc_core must not depend on gRPC/protobuf (found ${_lib})")
  endif()
endforeach()

# Test-only helpers shared by every module's tests.
if(FLOC_BUILD_TESTS)
  add_library(floc_core_testing testing/test_maps.cc)
  target_link_libraries(floc_core_testing PUBLIC floc_core GTest::gmock)
  floc_target_options(floc_core_testing)
endif()

floc_cc_test(NAME floc_core_test
  SRCS
    floorplan_test.cc
    raymap_test.cc
    observation_test.cc
    likelihood_test.cc
    filter_test.cc
    gravity_test.cc
    localizer_test.cc
    parallel_test.cc
    file_util_test.cc
    robustness_test.cc
  DEPS floc_core floc_core_testing opencv_imgcodecs
  LABELS core)
