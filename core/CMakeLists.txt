# floc_core: the numeric engine. Depends on Eigen, OpenCV (dnn for the learned
# encoder), abseil, spdlog, yaml-cpp, nlohmann-json (model manifests),
# OpenSSL and poppler-cpp (PDF drawing sheets, drawing_sheet.cc) only; never
# on gRPC or protobuf (checked below).
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(POPPLER_CPP REQUIRED IMPORTED_TARGET poppler-cpp)
add_library(floc_core
  floorplan.cc
  parallel.cc
  raymap.cc
  ray_caster.cc
  observation.cc
  likelihood.cc
  ray_cost.cc
  pose_score.cc
  filter.cc
  filter_estimate.cc
  wall_crossing.cc
  track_status.cc
  gravity.cc
  ray_encoder.cc
  model_manifest.cc
  dnn_pool.cc
  encoder_input.cc
  mono_encoder.cc
  plane_sweep.cc
  multiframe_encoder.cc
  localizer.cc
  file_util.cc
  image_io.cc
  image_codecs.cc
  plan_canvas.cc
  drawing_import.cc
  drawing_sheet.cc
  floorplan_checks.cc
  scale_calibration.cc
)
target_include_directories(floc_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(floc_core
  PUBLIC Eigen3::Eigen opencv_core opencv_imgproc absl::status absl::statusor absl::strings
         absl::synchronization
  PRIVATE absl::str_format absl::inlined_vector opencv_dnn PNG::PNG JPEG::JPEG yaml-cpp spdlog::spdlog Threads::Threads OpenSSL::Crypto
          nlohmann_json::nlohmann_json PkgConfig::POPPLER_CPP)
floc_target_options(floc_core)
# Hot kernels: target_clones (see simd.h) adds AVX2/FMA and AVX-512 versions.
# -fassociative-math (with its prerequisites) lets float sums and maxima be
# vectorised; infinities and NaN keep their meaning (no -ffinite-math-only),
# which the -inf log-likelihood of walls relies on.
target_compile_options(floc_core PRIVATE -O3 -fno-math-errno -fassociative-math -fno-signed-zeros
                                         -fno-trapping-math)
# The encoders' preprocessing, plane sweep and fusion reproduce the Python
# reference's float32 arithmetic operation by operation; no reassociation there.
set_source_files_properties(encoder_input.cc mono_encoder.cc plane_sweep.cc multiframe_encoder.cc
                            PROPERTIES COMPILE_OPTIONS -fno-associative-math)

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
    ray_caster_test.cc
    filter_test.cc
    filter_window_test.cc
    wall_crossing_test.cc
    track_status_test.cc
    gravity_test.cc
    plan_canvas_test.cc
    localizer_test.cc
    parallel_test.cc
    file_util_test.cc
    robustness_test.cc
    mono_encoder_test.cc
    plane_sweep_test.cc
    scratch_pool_test.cc
    multiframe_encoder_test.cc
    drawing_import_test.cc
    drawing_sheet_test.cc
    scale_calibration_test.cc
    floorplan_checks_test.cc
    image_io_test.cc
  DEPS floc_core floc_core_testing opencv_imgcodecs nlohmann_json::nlohmann_json
  LABELS core)
# The shipped model, used by mono_encoder_test when FLOC_MODEL_DIR is unset
# (the tests skip when neither directory exists).
if(TARGET floc_core_test)
  target_compile_definitions(floc_core_test PRIVATE
    FLOC_DEFAULT_MODEL_DIR="${FLOC_DEFAULT_MODEL_DIR}"
    FLOC_DEFAULT_FUSED_MODEL_DIR="${FLOC_DEFAULT_FUSED_MODEL_DIR}")
endif()
