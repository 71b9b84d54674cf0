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

# The build tree sees the sources as <vkslam/...>, exactly as an installed tree does.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/include)
file(CREATE_LINK ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/include/vkslam SYMBOLIC)

add_subdirectory(shaders)  # defines vkslam_embedded_shaders (object library) and VKSLAM_SHADER_SPV

add_library(vkslam
  engine/error.cpp
  engine/context.cpp
  engine/diagnostics.cpp
  engine/vulkan_api.cpp
  engine/vulkan_device.cpp
  engine/compute_kernel.cpp
  engine/device_buffer.cpp
  engine/command_stream.cpp
  engine/spirv_reflect.cpp
  kernels/camera.cpp
  kernels/normals.cpp
  kernels/normals_cpu.cpp
  kernels/normals_vk.cpp
  kernels/pyramid.cpp
  kernels/pyramid_cpu.cpp
  kernels/pyramid_vk.cpp
  kernels/planes.cpp
  kernels/planes_cpu.cpp
  kernels/planes_vk.cpp
  kernels/rgbd_frame.cpp
  kernels/rgbd_frame_cpu.cpp
  kernels/rgbd_frame_vk.cpp
  kernels/rgbd_alignment.cpp
  kernels/rgbd_alignment_cpu.cpp
  kernels/rgbd_alignment_vk.cpp
  host/image_io.cpp
  host/ply_writer.cpp
  host/synthetic_scene.cpp
  host/plane_extraction.cpp
  host/trajectory.cpp
  host/tum_dataset.cpp
  host/trajectory_evaluation.cpp
  host/se3_manifold.cpp
  host/compressed_dense_cost.cpp
  host/dense_pose_solver.cpp
  host/rgbd_odometry.cpp
  # point clouds and ICP registration (issue 5)
  kernels/point_cloud.cpp
  host/point_cloud_io.cpp
  host/closed_form_registration.cpp
  kernels/spatial_grid.cpp
  kernels/spatial_grid_cpu.cpp
  kernels/spatial_grid_vk.cpp
  kernels/voxel_downsample.cpp
  kernels/voxel_downsample_cpu.cpp
  kernels/voxel_downsample_vk.cpp
  kernels/correspondences.cpp
  kernels/correspondences_cpu.cpp
  kernels/point_tree_cpu.cpp
  kernels/correspondences_vk.cpp
  kernels/point_normals.cpp
  kernels/point_normals_cpu.cpp
  kernels/point_normals_vk.cpp
  kernels/point_sampling.cpp
  kernels/point_sampling_cpu.cpp
  kernels/point_sampling_vk.cpp
  kernels/icp_terms.cpp
  kernels/icp_terms_cpu.cpp
  kernels/icp_terms_vk.cpp
  host/icp_registration.cpp
  host/triangle_mesh.cpp
  host/embree_triangles.cpp
  host/mesh_raycaster.cpp
  host/mesh_registration.cpp
  $<TARGET_OBJECTS:vkslam_embedded_shaders>
)
add_library(vkslam::vkslam ALIAS vkslam)
set_target_properties(vkslam PROPERTIES POSITION_INDEPENDENT_CODE ON VERSION ${PROJECT_VERSION})
target_include_directories(vkslam PUBLIC
  $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(vkslam
  PUBLIC Eigen3::Eigen
  PRIVATE $<BUILD_INTERFACE:Vulkan::Headers> $<BUILD_INTERFACE:glm::glm>  # header-only
          OpenMP::OpenMP_CXX PNG::PNG embree Ceres::ceres Threads::Threads ${CMAKE_DL_LIBS})
target_compile_options(vkslam PRIVATE -Wall -Wextra)
# The CPU twins must round like the shaders: no fused multiply-add contraction. They are built
# at -O3 (vectorized), except under the sanitizers, where -O3 makes a single file take minutes.
if(VKSLAM_SANITIZE)
  set(VKSLAM_TWIN_OPT -O1)
else()
  set(VKSLAM_TWIN_OPT -O3)
endif()
set_source_files_properties(kernels/normals_cpu.cpp kernels/pyramid_cpu.cpp kernels/planes_cpu.cpp
  kernels/rgbd_frame_cpu.cpp kernels/rgbd_alignment_cpu.cpp
  kernels/spatial_grid_cpu.cpp kernels/voxel_downsample_cpu.cpp kernels/correspondences_cpu.cpp
  kernels/point_tree_cpu.cpp
  kernels/point_normals_cpu.cpp kernels/point_sampling_cpu.cpp kernels/icp_terms_cpu.cpp
  PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno;-fno-trapping-math;-fno-tree-pre;${VKSLAM_TWIN_OPT};-Wno-unused-function;-Wno-psabi"
             SKIP_PRECOMPILE_HEADERS ON)  # their own floating-point flags: parsed with them
# Most library files parse Eigen (51 of 62): parsed once into a precompiled header instead, which
# takes about a fifth off each such file's compile.
target_precompile_headers(vkslam PRIVATE <Eigen/Core> <Eigen/Geometry> <algorithm> <cstdint>
                          <memory> <string> <vector>)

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
install(FILES engine/context.h engine/error.h engine/diagnostics.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vkslam/engine)
install(FILES kernels/camera.h kernels/image.h kernels/normals.h kernels/pyramid.h kernels/planes.h
  kernels/normal_equations.h kernels/rgbd_frame.h kernels/rgbd_alignment.h
  kernels/point_cloud.h kernels/spatial_grid.h kernels/voxel_downsample.h kernels/correspondences.h
  kernels/point_normals.h kernels/point_sampling.h kernels/icp_terms.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vkslam/kernels)
install(FILES host/image_io.h host/ply_writer.h host/synthetic_scene.h host/plane_extraction.h
  host/trajectory.h host/trajectory_evaluation.h host/tum_dataset.h host/dense_pose_solver.h
  host/rgbd_odometry.h host/point_cloud_io.h host/closed_form_registration.h host/icp_registration.h
  host/triangle_mesh.h host/mesh_raycaster.h host/mesh_registration.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/vkslam/host)
install(EXPORT vkslamTargets NAMESPACE vkslam:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
configure_package_config_file(vkslamConfig.cmake.in ${CMAKE_BINARY_DIR}/vkslamConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/vkslamConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/vkslamConfig.cmake ${CMAKE_BINARY_DIR}/vkslamConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/vkslam)
