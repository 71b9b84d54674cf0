# libFuzzer targets for the point-cloud readers (host/io/point_cloud_io.h): a standalone project
# that compiles only the readers and what they need, with clang and
# -fsanitize=fuzzer,address,undefined. Built and run by tools/fuzz.sh:
#   CC=clang CXX=clang++ cmake -S tests/fuzz -B build/fuzz && cmake --build build/fuzz
#   build/fuzz/fuzz_ply -max_total_time=10 <corpus copy>
cmake_minimum_required(VERSION 3.20)
project(vkslam_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz targets need clang++ (libFuzzer): apt-get install clang-14 "
                      "libclang-rt-14-dev, then configure with CXX=clang++")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)  # optimised, with line numbers in crash reports
endif()

find_package(Eigen3 3.3 NO_MODULE QUIET)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "the fuzz targets need Eigen3: apt-get install libeigen3-dev")
endif()

get_filename_component(VKSLAM_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)
# <vkslam/...> includes resolve through a link to the source root, as in the main build.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/include)
file(CREATE_LINK ${VKSLAM_SOURCE_DIR} ${CMAKE_BINARY_DIR}/include/vkslam SYMBOLIC)

set(sanitizers -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_library(vkslam_point_cloud_io STATIC
  ${VKSLAM_SOURCE_DIR}/host/io/point_cloud_io.cpp
  ${VKSLAM_SOURCE_DIR}/kernels/core/point_cloud.cpp
  ${VKSLAM_SOURCE_DIR}/engine/error.cpp)
target_include_directories(vkslam_point_cloud_io PUBLIC ${CMAKE_BINARY_DIR}/include)
target_link_libraries(vkslam_point_cloud_io PUBLIC Eigen3::Eigen)
target_compile_options(vkslam_point_cloud_io PUBLIC ${sanitizers} -fsanitize=fuzzer-no-link
                       -Wall -Wextra)
target_link_options(vkslam_point_cloud_io PUBLIC ${sanitizers})

foreach(target fuzz_ply fuzz_pcd fuzz_kitti fuzz_xyz)
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE vkslam_point_cloud_io)
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
