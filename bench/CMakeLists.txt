# Google Benchmark programs for the engine: ray-table build, full-map
# matching and filter steps on 20 m and 50 m floorplans.
find_package(benchmark REQUIRED)
add_executable(floc_engine_bench engine_bench.cc bench_maps.cc)
target_link_libraries(floc_engine_bench PRIVATE floc_core benchmark::benchmark)
floc_target_options(floc_engine_bench)
