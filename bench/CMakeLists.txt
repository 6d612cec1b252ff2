# Google Benchmark programs: the engine (ray-table build, full-map
# matching, filter steps and localizer frames on 20-200 m office grids and a
# ~200 m procedural terminal floor (sim/)) and the learned encoders.
find_package(benchmark REQUIRED)
add_executable(floc_engine_bench engine_bench.cc bench_maps.cc)
target_link_libraries(floc_engine_bench PRIVATE floc_core floc_sim benchmark::benchmark)
floc_target_options(floc_engine_bench)

# The learned observation models, stage by stage, on the shipped models.
add_executable(floc_encoder_bench encoder_bench.cc)
target_link_libraries(floc_encoder_bench PRIVATE floc_core benchmark::benchmark)
target_compile_definitions(floc_encoder_bench PRIVATE
  FLOC_BENCH_MODEL_DIR="${FLOC_DEFAULT_MODEL_DIR}"
  FLOC_BENCH_FUSED_DIR="${FLOC_DEFAULT_FUSED_MODEL_DIR}")
floc_target_options(floc_encoder_bench)
