add_library(ddfsam_port_posix STATIC posix_port.c)
target_include_directories(ddfsam_port_posix PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ddfsam_port_posix PUBLIC ddfsam_port)
target_compile_options(ddfsam_port_posix PRIVATE -Wall -Wextra -Werror)

# ddfsam_node reads scenario directories with the host harness's reader (ddfsam_sim_core), which
# exists when the sim, the tests or the benchmarks are built.
if(TARGET ddfsam_sim_core)
  add_executable(ddfsam_node ddfsam_node.cpp)
  target_link_libraries(ddfsam_node PRIVATE ddfsam_port_posix ddfsam_sim_core)
  target_compile_options(ddfsam_node PRIVATE -Wall -Wextra)
endif()
