# Bare-metal Cortex-M7 (cmake/toolchains/cortex-m7.cmake): startup, linker script for QEMU's
# mps2-an500, semihosting, cycle clock, and the demo ddfsam_m7_demo. Run it with run_qemu.sh.
enable_language(C)
add_library(ddfsam_port_baremetal STATIC startup.c baremetal_port.c)
# Plain C: only port.h from ddfsam_port (the library's C++-only flags must not reach it).
target_include_directories(ddfsam_port_baremetal PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/../include)
target_compile_options(ddfsam_port_baremetal PRIVATE -Wall -Wextra -Werror -fno-math-errno)

set(DDFSAM_BM_LINKER_SCRIPT ${CMAKE_CURRENT_SOURCE_DIR}/mps2_an500.ld)
add_executable(ddfsam_m7_demo m7_demo.cpp)
set_target_properties(ddfsam_m7_demo PROPERTIES SUFFIX ".elf" LINK_DEPENDS ${DDFSAM_BM_LINKER_SCRIPT})
target_compile_options(ddfsam_m7_demo PRIVATE -Wall -Wextra -Werror -fno-math-errno -fstack-usage)
# -specs=nano.specs comes from the toolchain flags (newlib-nano: libc and libm only, no stdio used).
# The startup objects come from an archive: --whole-archive keeps the vector table and the
# newlib hooks (abort, _exit, ...) in, ahead of libc's own.
target_link_libraries(ddfsam_m7_demo PRIVATE
  -Wl,--whole-archive ddfsam_port_baremetal -Wl,--no-whole-archive ddfsam_port ddfsam)
target_link_options(ddfsam_m7_demo PRIVATE
  -nostartfiles -T${DDFSAM_BM_LINKER_SCRIPT}
  -Wl,--gc-sections -Wl,-Map=$<TARGET_FILE_DIR:ddfsam_m7_demo>/ddfsam_m7_demo.map -Wl,--print-memory-usage)
# arm-none-eabi-size, next to the toolchain's nm.
string(REGEX REPLACE "nm$" "size" DDFSAM_SIZE_TOOL "${CMAKE_NM}")
add_custom_command(TARGET ddfsam_m7_demo POST_BUILD COMMAND ${DDFSAM_SIZE_TOOL} $<TARGET_FILE:ddfsam_m7_demo> VERBATIM)
