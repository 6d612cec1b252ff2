# Fuzz targets. Every build makes floc_fuzz_<t>_replay (the harness plus
# replay_main.cc) and a ctest that runs it over the checked-in corpus
# (corpus/<t>/: the seeds from floc_fuzz_seeds and every crash kept as a
# regression input). With FLOC_FUZZ=ON (clang; scripts/fuzz.sh) each harness
# is also a libFuzzer binary floc_fuzz_<t>.
set(FLOC_FUZZ_TARGETS floorplan ray_table frame_decode proto)
foreach(t IN LISTS FLOC_FUZZ_TARGETS)
  set(deps floc_core opencv_imgcodecs)
  if(t STREQUAL "proto" OR t STREQUAL "frame_decode")
    set(deps floc_server_lib)
  endif()
  add_executable(floc_fuzz_${t}_replay fuzz_${t}.cc replay_main.cc)
  target_link_libraries(floc_fuzz_${t}_replay PRIVATE ${deps})
  floc_target_options(floc_fuzz_${t}_replay)
  add_test(NAME fuzz_replay_${t}
           COMMAND floc_fuzz_${t}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz_replay_${t} PROPERTIES LABELS fuzz TIMEOUT 120)
  if(FLOC_FUZZ)
    add_executable(floc_fuzz_${t} fuzz_${t}.cc)
    target_link_libraries(floc_fuzz_${t} PRIVATE ${deps})
    target_compile_options(floc_fuzz_${t} PRIVATE -fsanitize=fuzzer)
    target_link_options(floc_fuzz_${t} PRIVATE -fsanitize=fuzzer)
  endif()
endforeach()

add_executable(floc_fuzz_seeds make_seeds.cc)
target_link_libraries(floc_fuzz_seeds PRIVATE floc_core floc_proto floc_server_lib opencv_imgcodecs
                                              opencv_imgproc)
floc_target_options(floc_fuzz_seeds)
