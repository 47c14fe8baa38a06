# Linux on 32-bit ARM: Cortex-A7 with NEON, hard-float ABI (e.g. Raspberry Pi 2, i.MX7, STM32MP1).
# Needs: apt-get install crossbuild-essential-armhf qemu-user
# Built programs run under qemu-user through CMAKE_CROSSCOMPILING_EMULATOR (ctest does this).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-linux-gnueabihf-gcc)
set(CMAKE_CXX_COMPILER arm-linux-gnueabihf-g++)

# -Wno-psabi: GCC notes an ABI change for Eigen's aligned types passed by value; not a problem
# as long as everything is built with the same compiler.
set(_ddfsam_arch_flags "-mcpu=cortex-a7 -mfpu=neon-vfpv4 -mfloat-abi=hard -Wno-psabi")
set(CMAKE_C_FLAGS_INIT "${_ddfsam_arch_flags}")
set(CMAKE_CXX_FLAGS_INIT "${_ddfsam_arch_flags}")

set(CMAKE_FIND_ROOT_PATH /usr/arm-linux-gnueabihf)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(CMAKE_CROSSCOMPILING_EMULATOR qemu-arm -L /usr/arm-linux-gnueabihf)
