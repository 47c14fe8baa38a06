file(GLOB_RECURSE DDFSAM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(ddfsam STATIC ${DDFSAM_SOURCES})
add_library(ddfsam::ddfsam ALIAS ddfsam)
target_include_directories(ddfsam PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(ddfsam SYSTEM PUBLIC ${DDFSAM_EIGEN_INCLUDE_DIR})
if(DDFSAM_SCALAR STREQUAL "float")
  target_compile_definitions(ddfsam PUBLIC DDFSAM_SCALAR_FLOAT=1)
endif()
# Eigen is used only for fixed-size blocks; no OpenMP, no threads.
target_compile_definitions(ddfsam PUBLIC EIGEN_DONT_PARALLELIZE)
target_compile_options(ddfsam PRIVATE -Wall -Wextra -Werror -fno-exceptions -fno-rtti
                                      -fno-math-errno -ffunction-sections -fdata-sections)
target_compile_options(ddfsam PUBLIC $<$<STREQUAL:${CMAKE_SYSTEM_NAME},Generic>:-fno-threadsafe-statics -fno-use-cxa-atexit>)
