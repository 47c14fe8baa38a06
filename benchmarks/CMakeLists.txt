# Benchmark programs: build in Release, run repeatedly, report medians (never timed unit tests).
# Each is one source file benchmarks/<name>.cpp on the host harness (benchmarks/README.md).
foreach(name bench_local_sam bench_naive bench_window bench_neighborhood bench_team_scaling bench_precision bench_bytes bench_footprint)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ddfsam_sim_core)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
endforeach()
