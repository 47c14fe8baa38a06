# Benchmark programs: build in Release, run repeatedly, report medians (never timed unit tests).
add_executable(bench_local_sam bench_local_sam.cpp)
target_link_libraries(bench_local_sam PRIVATE ddfsam_sim_core)
target_compile_options(bench_local_sam PRIVATE -Wall -Wextra)

add_executable(bench_naive bench_naive.cpp)
target_link_libraries(bench_naive PRIVATE ddfsam_sim_core)
target_compile_options(bench_naive PRIVATE -Wall -Wextra)

add_executable(bench_window bench_window.cpp)
target_link_libraries(bench_window PRIVATE ddfsam_sim_core)
target_compile_options(bench_window PRIVATE -Wall -Wextra)

add_executable(bench_neighborhood bench_neighborhood.cpp)
target_link_libraries(bench_neighborhood PRIVATE ddfsam_sim_core)
target_compile_options(bench_neighborhood PRIVATE -Wall -Wextra)

add_executable(bench_team_scaling bench_team_scaling.cpp)
target_link_libraries(bench_team_scaling PRIVATE ddfsam_sim_core)
target_compile_options(bench_team_scaling PRIVATE -Wall -Wextra)
