# ddfsam_port: the hook struct (port.h) and RobotLoop, target-agnostic and heap-free. Added by the
# top-level CMakeLists.txt for port/ (DDFSAM_BUILD_PORT=ON) and for the host tests
# (tests/port/test_robot_loop.cpp), whichever is on.
add_library(ddfsam_port STATIC robot_loop.cpp)
target_include_directories(ddfsam_port PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_link_libraries(ddfsam_port PUBLIC ddfsam)
target_compile_options(ddfsam_port PRIVATE -Wall -Wextra -Werror -fno-exceptions -fno-rtti)
