# port/: what differs between a PC, a Linux ARM board and a microcontroller (port/README.md).
# Added by the top-level CMakeLists.txt only with -DDDFSAM_BUILD_PORT=ON.
#   common/              ddfsam_port: the hook struct (port.h) and RobotLoop: target-agnostic, heap-free
#   posix/               (Linux, host or ARM) clock, UDP, stderr log; ddfsam_node (needs the sim core)
#   baremetal/           (CMAKE_SYSTEM_NAME Generic, cortex-m7.cmake) startup, linker script,
#                        DWT clock, semihosting; ddfsam_m7_demo
# (ddfsam_port is defined in common/CMakeLists.txt, which the top level adds before this file:
# the host tests link it too, without DDFSAM_BUILD_PORT.)

if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_subdirectory(baremetal)
elseif(UNIX)
  add_subdirectory(posix)
endif()
