# Host-side support shared by the CLI, the tests and the benchmarks (may use the heap freely).
add_library(ddfsam_sim_core STATIC src/circle_scenario.cpp src/load_local_map.cpp src/team_scenario.cpp src/naive.cpp src/metrics.cpp)
target_include_directories(ddfsam_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ddfsam_sim_core PUBLIC ddfsam)
target_compile_options(ddfsam_sim_core PRIVATE -Wall -Wextra)

if(DDFSAM_BUILD_SIM)
  add_executable(ddfsam_sim src/main.cpp)
  target_link_libraries(ddfsam_sim PRIVATE ddfsam_sim_core)
  target_compile_options(ddfsam_sim PRIVATE -Wall -Wextra)
endif()
