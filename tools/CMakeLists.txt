# floc-engine: a CLI over core alone (no server): builds or loads a floorplan's
# ray table and localizes exact rays on it, for a quick check of a map.
find_package(CLI11 CONFIG REQUIRED)
add_executable(floc-engine floc_engine_main.cc)
target_link_libraries(floc-engine PRIVATE floc_core CLI11::CLI11)
floc_target_options(floc-engine)
