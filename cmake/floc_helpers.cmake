# Helpers shared by every directory: warning flags for floc's own code and a
# test macro (in the style of absl_cc_test) that registers each gtest case.

set(FLOC_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wno-sign-compare)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  list(APPEND FLOC_WARNING_FLAGS -Wshadow=local)  # GCC only; Clang builds: scripts/fuzz.sh
endif()
if(FLOC_WERROR)
  list(APPEND FLOC_WARNING_FLAGS -Werror)
endif()

# floc_target_options(<target>): warnings as errors for our sources only.
function(floc_target_options target)
  target_compile_options(${target} PRIVATE ${FLOC_WARNING_FLAGS})
endfunction()

# floc_cc_test(NAME <name> SRCS <files...> DEPS <targets...> [LABELS <labels...>])
function(floc_cc_test)
  cmake_parse_arguments(T "" "NAME" "SRCS;DEPS;LABELS" ${ARGN})
  if(NOT FLOC_BUILD_TESTS)
    return()
  endif()
  add_executable(${T_NAME} ${T_SRCS})
  target_link_libraries(${T_NAME} PRIVATE ${T_DEPS} GTest::gmock GTest::gtest GTest::gtest_main)
  floc_target_options(${T_NAME})
  gtest_discover_tests(${T_NAME}
    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
    PROPERTIES LABELS "${T_LABELS}"
    DISCOVERY_TIMEOUT 60)
endfunction()
