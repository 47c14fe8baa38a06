# port/: what differs between a PC, a Linux ARM board and a microcontroller (port/README.md).
# Added by the top-level CMakeLists.txt only with -DDDFSAM_BUILD_PORT=ON.
#   ddfsam_port          the hook struct (port.h) and RobotLoop: target-agnostic, heap-free
#   posix/               (Linux, host or ARM) clock, UDP, stderr log; ddfsam_node (needs the sim core)
#   baremetal/           (CMAKE_SYSTEM_NAME Generic, cortex-m7.cmake) startup, linker script,
#                        DWT clock, semihosting; ddfsam_m7_demo
add_library(ddfsam_port STATIC common/robot_loop.cpp)
target_include_directories(ddfsam_port PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(ddfsam_port PUBLIC ddfsam)
target_compile_options(ddfsam_port PRIVATE -Wall -Wextra -Werror -fno-exceptions -fno-rtti)

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_subdirectory(baremetal)
elseif(UNIX)
  add_subdirectory(posix)
endif()
