# Google Benchmark programs for the engine: ray-table build, full-map
# matching, filter steps and localizer frames on 20-200 m office grids and a
# ~200 m procedural terminal floor (sim/).
find_package(benchmark REQUIRED)
add_executable(floc_engine_bench engine_bench.cc bench_maps.cc)
target_link_libraries(floc_engine_bench PRIVATE floc_core floc_sim benchmark::benchmark)
floc_target_options(floc_engine_bench)
