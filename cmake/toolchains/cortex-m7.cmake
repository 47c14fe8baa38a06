# Bare-metal Cortex-M7 with double-precision FPU (e.g. STM32F7/H7, i.MX RT; QEMU board mps2-an500).
# Needs: apt-get install gcc-arm-none-eabi libstdc++-arm-none-eabi-newlib libnewlib-arm-none-eabi
#        binutils-arm-none-eabi
# CMAKE_SYSTEM_NAME Generic turns DDFSAM_BUILD_TESTS/SIM/BENCHMARKS off by default: only the
# static library `ddfsam` is built. An application links it with its own startup and linker script
# (link with -Wl,--gc-sections, the default for executables configured with this file; the objects
# are built with -ffunction-sections/-fdata-sections so unused functions drop out).
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# CMake derives ar, ranlib, nm, objcopy, ... from the compiler's prefix (CMAKE_NM = arm-none-eabi-nm).

# No OS to link a test program against: compiler checks build a static library instead.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

set(_ddfsam_arch_flags "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard -specs=nano.specs")
set(_ddfsam_embedded_flags "-ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${_ddfsam_arch_flags} ${_ddfsam_embedded_flags}")
set(CMAKE_CXX_FLAGS_INIT
    "${_ddfsam_arch_flags} ${_ddfsam_embedded_flags} -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_ASM_FLAGS_INIT "${_ddfsam_arch_flags}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "-Wl,--gc-sections")

# Programs come from the host; libraries and headers only from the toolchain's sysroot.
# (Eigen is found by the top-level CMakeLists.txt with NO_CMAKE_FIND_ROOT_PATH.)
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
