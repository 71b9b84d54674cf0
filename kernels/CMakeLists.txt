# The kernels layer: one operation per header, each with a CPU (OpenMP) twin and a Vulkan path.
#   core/    camera, images, point clouds, normal equations
#   image/   organized normals, depth pyramid, plane-extraction stages
#   rgbd/    RGB-D frames and dense alignment terms
#   points/  voxel downsampling, k-NN normals and covariances, sampling
#   search/  spatial grid, point tree, correspondence and k-NN search
#   icp/     one ICP evaluation (search, weights, reduction)
vkslam_add_layer(kernels SEES engine shaders shader_id
                 LINKS Vulkan::Headers glm::glm OpenMP::OpenMP_CXX)

# The CPU twins (every *_cpu.cpp) must round like the shaders: no fused multiply-add
# contraction. They are built at -O3 (vectorized), except under the sanitizers, where -O3 makes a
# single file take minutes.
if(VKSLAM_SANITIZE)
  set(twin_opt -O1)
else()
  set(twin_opt -O3)
endif()
file(GLOB_RECURSE cpu_twins CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_cpu.cpp)
set_source_files_properties(${cpu_twins} TARGET_DIRECTORY vkslam_kernels PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno;-fno-trapping-math;-fno-tree-pre;${twin_opt};-Wno-unused-function;-Wno-psabi"
  SKIP_PRECOMPILE_HEADERS ON)  # their own floating-point flags: parsed with them
