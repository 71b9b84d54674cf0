cmake_minimum_required(VERSION 3.20)
project(vkslam VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(VKSLAM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(VKSLAM_BUILD_TOOLS "Build the vkslam command-line tool" ON)
option(VKSLAM_BUILD_BENCH "Build vkslam-bench" ON)
option(VKSLAM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Each dependency names the Debian package that provides it.
macro(vkslam_require package debian)
  find_package(${package} ${ARGN} QUIET)
  if(NOT ${package}_FOUND)
    message(FATAL_ERROR "vkslam needs ${package}: apt-get install ${debian}")
  endif()
endmacro()
find_package(Threads REQUIRED)
vkslam_require(Vulkan libvulkan-dev)  # headers only: the loader is opened at run time
vkslam_require(Eigen3 libeigen3-dev 3.3 NO_MODULE)
vkslam_require(OpenMP libgomp1)
vkslam_require(PNG libpng-dev)
vkslam_require(liblzf liblzf-dev CONFIG)  # PCD binary_compressed, as PCL writes it
vkslam_require(glm libglm-dev CONFIG)
vkslam_require(embree libembree-dev 3)
vkslam_require(Ceres libceres-dev 2.1)
find_program(GLSLANG_VALIDATOR glslangValidator)
if(NOT GLSLANG_VALIDATOR)
  message(FATAL_ERROR "vkslam needs glslangValidator: apt-get install glslang-tools")
endif()

if(VKSLAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# Layers, each an object library built from every .cpp below its folder (no source lists), and
# each seeing only its own headers and those of the layers below it: a kernels file that
# includes a host header does not compile. Include roots in the build tree hold one link per
# layer, so every header is spelled <vkslam/<layer>/...> exactly as in an installed tree.
#   engine  <- shaders  <- kernels  <- host  <- tools
# The layers above the kernels see only the engine's application API (engine/*.h, probe/), never
# its Vulkan internals (engine/vulkan/).
set(VKSLAM_INCLUDE_ROOT ${CMAKE_BINARY_DIR}/include)
foreach(layer engine shaders kernels host tools tests bench)
  file(MAKE_DIRECTORY ${VKSLAM_INCLUDE_ROOT}/${layer}/vkslam)
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/${layer} ${VKSLAM_INCLUDE_ROOT}/${layer}/vkslam/${layer} SYMBOLIC)
endforeach()
file(MAKE_DIRECTORY ${VKSLAM_INCLUDE_ROOT}/engine_api/vkslam/engine
                    ${VKSLAM_INCLUDE_ROOT}/umbrella/vkslam)
file(GLOB engine_api_headers CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/engine/*.h)
foreach(header ${engine_api_headers})
  get_filename_component(name ${header} NAME)
  file(CREATE_LINK ${header} ${VKSLAM_INCLUDE_ROOT}/engine_api/vkslam/engine/${name} SYMBOLIC)
endforeach()
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/engine/probe ${VKSLAM_INCLUDE_ROOT}/engine_api/vkslam/engine/probe
     SYMBOLIC)
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/vkslam.h ${VKSLAM_INCLUDE_ROOT}/umbrella/vkslam/vkslam.h SYMBOLIC)

# vkslam_add_layer(NAME SEES <include roots> LINKS <targets>): the object library vkslam_<NAME>
# of every .cpp under the calling folder. LINKS gives compile-time usage requirements only: the
# one library, vkslam, links them.
function(vkslam_add_layer name)
  cmake_parse_arguments(LAYER "" "" "SEES;LINKS" ${ARGN})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  add_library(vkslam_${name} OBJECT ${sources})
  set_target_properties(vkslam_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  foreach(root ${name} ${LAYER_SEES})
    target_include_directories(vkslam_${name} PRIVATE ${VKSLAM_INCLUDE_ROOT}/${root})
  endforeach()
  target_link_libraries(vkslam_${name} PRIVATE Eigen3::Eigen ${LAYER_LINKS})
  target_compile_options(vkslam_${name} PRIVATE -Wall -Wextra)
  # Most library files parse Eigen: parsed once per layer into a precompiled header, which takes
  # about a fifth off each such file's compile.
  target_precompile_headers(vkslam_${name} PRIVATE <Eigen/Core> <Eigen/Geometry> <algorithm>
                            <cstdint> <memory> <string> <vector>)
endfunction()

add_subdirectory(shaders)  # vkslam_embedded_shaders (object library) and VKSLAM_SHADER_SPV
add_subdirectory(engine)   # vkslam_engine
add_subdirectory(kernels)  # vkslam_kernels
add_subdirectory(host)     # vkslam_host

add_library(vkslam
  $<TARGET_OBJECTS:vkslam_engine> $<TARGET_OBJECTS:vkslam_kernels> $<TARGET_OBJECTS:vkslam_host>
  $<TARGET_OBJECTS:vkslam_embedded_shaders>)
add_library(vkslam::vkslam ALIAS vkslam)
set_target_properties(vkslam PROPERTIES POSITION_INDEPENDENT_CODE ON VERSION ${PROJECT_VERSION})
# Applications (tools, tests, bench, installed consumers) see every layer's headers; the public
# ones are installed.
target_include_directories(vkslam PUBLIC
  $<BUILD_INTERFACE:${VKSLAM_INCLUDE_ROOT}/umbrella>
  $<BUILD_INTERFACE:${VKSLAM_INCLUDE_ROOT}/engine>
  $<BUILD_INTERFACE:${VKSLAM_INCLUDE_ROOT}/kernels>
  $<BUILD_INTERFACE:${VKSLAM_INCLUDE_ROOT}/host>
  $<BUILD_INTERFACE:${VKSLAM_SHADER_ID_ROOT}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Public headers use std::optional and std::variant: consumers compile as C++17 too.
target_compile_features(vkslam PUBLIC cxx_std_17)
target_link_libraries(vkslam
  PUBLIC Eigen3::Eigen
  PRIVATE OpenMP::OpenMP_CXX PNG::PNG liblzf::liblzf embree Ceres::ceres Threads::Threads ${CMAKE_DL_LIBS})

if(VKSLAM_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(VKSLAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(VKSLAM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Install: library, public headers, CMake package (find_package(vkslam) -> vkslam::vkslam).
install(TARGETS vkslam EXPORT vkslamTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES vkslam.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vkslam)
# Public headers by pattern: every .h of engine, kernels and host except the layers' internals
# (engine/vulkan/, *_backends.h, *_internal.h). Shared GLSL/C++ math is not part of the API.
install(DIRECTORY engine kernels host DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vkslam
  FILES_MATCHING PATTERN "*.h"
  PATTERN "vulkan" EXCLUDE PATTERN "*_backends.h" EXCLUDE PATTERN "*_internal.h" EXCLUDE)
install(EXPORT vkslamTargets NAMESPACE vkslam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
configure_package_config_file(vkslamConfig.cmake.in ${CMAKE_BINARY_DIR}/vkslamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/vkslamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/vkslamConfig.cmake ${CMAKE_BINARY_DIR}/vkslamConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
# pkg-config for builds without CMake: `pkg-config --cflags --libs vkslam`. The library is
# static unless BUILD_SHARED_LIBS, so Libs carries what it links privately.
if(BUILD_SHARED_LIBS)
  set(VKSLAM_PC_LIBS "")
else()
  set(VKSLAM_PC_LIBS "-lceres -lembree3 -lpng16 -fopenmp -lpthread -ldl")
endif()
# Relocatable: the prefix is found from the .pc file's own folder.
file(RELATIVE_PATH VKSLAM_PC_TO_PREFIX /prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig /prefix)
configure_file(vkslam.pc.in ${CMAKE_BINARY_DIR}/vkslam.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/vkslam.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
