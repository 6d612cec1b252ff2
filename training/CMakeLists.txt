# training/ is Python (Debian's python3-torch); CMake only registers its tests
# with ctest. They need floc-synth (data) and /usr/bin/python3 with torch,
# torchvision, onnx and OpenCV (scripts/setup.sh installs them).
find_program(FLOC_TRAIN_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT FLOC_TRAIN_PYTHON OR NOT TARGET floc-synth)
  return()
endif()
# FLOC_CORE_TEST: the C++ encoder tests, which a Python test runs on a model it
# has just exported (the shared-trunk fused model: parity across the languages).
set(_floc_core_test_env "")
if(TARGET floc_core_test)
  set(_floc_core_test_env FLOC_CORE_TEST=$<TARGET_FILE:floc_core_test>)
endif()
add_test(NAME training_python_test
  COMMAND ${CMAKE_COMMAND} -E env FLOC_SYNTH=$<TARGET_FILE:floc-synth> ${_floc_core_test_env}
          OMP_WAIT_POLICY=PASSIVE
          ${FLOC_TRAIN_PYTHON} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/tests -v)
set_tests_properties(training_python_test PROPERTIES LABELS "python;training" TIMEOUT 300)
