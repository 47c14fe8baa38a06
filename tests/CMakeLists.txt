find_path(DDFSAM_CATCH2_INCLUDE_DIR catch2/catch.hpp PATHS /usr/include NO_CMAKE_FIND_ROOT_PATH)
if(NOT DDFSAM_CATCH2_INCLUDE_DIR)
  message(FATAL_ERROR "Catch2 v2 not found: apt-get install -y catch2")
endif()

file(GLOB_RECURSE DDFSAM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/*.cpp)
# libFuzzer targets (tests/fuzz/) have their own main: built by tests/fuzz/run_fuzzers.sh only.
list(FILTER DDFSAM_TEST_SOURCES EXCLUDE REGEX "/fuzz/")
add_executable(ddfsam_tests test_main.cpp ${DDFSAM_TEST_SOURCES})
target_include_directories(ddfsam_tests SYSTEM PRIVATE ${DDFSAM_CATCH2_INCLUDE_DIR})
target_include_directories(ddfsam_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ddfsam_tests PRIVATE ddfsam ddfsam_sim_core ddfsam_port)  # ddfsam_port: tests/port/
target_compile_options(ddfsam_tests PRIVATE -Wall -Wextra)

# One CTest entry per Catch2 test case, so one failure cannot hide another (and, under qemu with
# exceptions disabled, an aborting REQUIRE only takes its own case down).
find_file(DDFSAM_CATCH2_CMAKE Catch.cmake PATHS /usr/lib/cmake/Catch2 /usr/share/cmake/Catch2
          NO_CMAKE_FIND_ROOT_PATH)
include(${DDFSAM_CATCH2_CMAKE})
catch_discover_tests(ddfsam_tests)

# --- the library's no-heap/no-throw promise, checked on the built archive (cmake/check_no_heap.sh)
add_test(NAME no_heap_no_throw COMMAND ${CMAKE_SOURCE_DIR}/cmake/check_no_heap.sh $<TARGET_FILE:ddfsam> ${CMAKE_NM})
# ... and proof that the check can fail: it must reject a canary archive that calls malloc, new,
# delete and __cxa_throw, and accept a clean one. Both canaries are tiny and never linked.
add_library(ddfsam_heap_canary_bad STATIC ${CMAKE_SOURCE_DIR}/cmake/no_heap_canary/bad.cpp)
add_library(ddfsam_heap_canary_good STATIC ${CMAKE_SOURCE_DIR}/cmake/no_heap_canary/good.cpp)
add_test(NAME no_heap_no_throw_selftest
         COMMAND ${CMAKE_SOURCE_DIR}/cmake/check_no_heap_selftest.sh
                 $<TARGET_FILE:ddfsam_heap_canary_bad> $<TARGET_FILE:ddfsam_heap_canary_good> ${CMAKE_NM})

# --- the ddfsam_sim command line, end to end (tests/cli/cli_end_to_end.sh)
if(TARGET ddfsam_sim)
  add_test(NAME cli_end_to_end
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/cli_end_to_end.sh ${CMAKE_CROSSCOMPILING_EMULATOR} $<TARGET_FILE:ddfsam_sim>)
endif()
