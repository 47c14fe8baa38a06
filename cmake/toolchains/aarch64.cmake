# Linux on 64-bit ARM: Cortex-A53 (e.g. Raspberry Pi 3/4 in 64-bit mode, i.MX8M).
# Needs: apt-get install crossbuild-essential-arm64 qemu-user
# Built programs run under qemu-user through CMAKE_CROSSCOMPILING_EMULATOR (ctest does this).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)

set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

set(_ddfsam_arch_flags "-mcpu=cortex-a53 -Wno-psabi")
set(CMAKE_C_FLAGS_INIT "${_ddfsam_arch_flags}")
set(CMAKE_CXX_FLAGS_INIT "${_ddfsam_arch_flags}")

set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L /usr/aarch64-linux-gnu)
