cmake_minimum_required(VERSION 3.16)
project(ddfsam VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Host-only parts (tests, sim, benchmarks) default on for a native build, off when cross-compiling
# for a microcontroller, where only the library is built.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set(_ddfsam_host_default OFF)
else()
  set(_ddfsam_host_default ON)
endif()
option(DDFSAM_BUILD_TESTS "Build the Catch2 test suite" ${_ddfsam_host_default})
option(DDFSAM_BUILD_SIM "Build the host simulation (sim_host/)" ${_ddfsam_host_default})
option(DDFSAM_BUILD_BENCHMARKS "Build the benchmark programs" ${_ddfsam_host_default})
option(DDFSAM_SANITIZE "Build everything with ASan+UBSan (host only)" OFF)
option(DDFSAM_BUILD_PORT "Build port/ (POSIX node on Linux, bare-metal demo for Generic)" OFF)
# x86-64 only: a second build of the Householder kernel with AVX, chosen at run time on CPUs that
# have it (same results, bitwise). The rest of the library keeps the baseline instruction set.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_ddfsam_avx_default ON)
else()
  set(_ddfsam_avx_default OFF)
endif()
option(DDFSAM_AVX_KERNEL "x86-64: add the AVX Householder kernel, picked at run time" ${_ddfsam_avx_default})
set(DDFSAM_SCALAR "double" CACHE STRING "Floating-point type of the library: double or float")
set_property(CACHE DDFSAM_SCALAR PROPERTY STRINGS double float)
if(NOT DDFSAM_SCALAR STREQUAL "double" AND NOT DDFSAM_SCALAR STREQUAL "float")
  message(FATAL_ERROR "DDFSAM_SCALAR must be double or float, got '${DDFSAM_SCALAR}'")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Eigen: header-only. find_package is hidden by cross toolchains (FIND_ROOT_PATH_MODE_PACKAGE ONLY),
# so look for the headers directly, host path included.
find_path(DDFSAM_EIGEN_INCLUDE_DIR signature_of_eigen3_matrix_library
          PATHS /usr/include/eigen3 /usr/local/include/eigen3 NO_CMAKE_FIND_ROOT_PATH)
if(NOT DDFSAM_EIGEN_INCLUDE_DIR)
  message(FATAL_ERROR "Eigen 3 not found: apt-get install -y libeigen3-dev")
endif()

if(DDFSAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(lib)

if(DDFSAM_BUILD_SIM OR DDFSAM_BUILD_TESTS OR DDFSAM_BUILD_BENCHMARKS)
  add_subdirectory(sim_host)
endif()
# port/common (ddfsam_port: the hooks and RobotLoop) serves port/ and the host tests alike.
if(DDFSAM_BUILD_PORT OR DDFSAM_BUILD_TESTS)
  add_subdirectory(port/common)
endif()
if(DDFSAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DDFSAM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()

# port/ (port/README.md): off by default, so the builds above are unchanged without it.
if(DDFSAM_BUILD_PORT)
  add_subdirectory(port)
endif()
