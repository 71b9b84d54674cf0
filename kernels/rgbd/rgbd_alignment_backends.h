// Internal: the two implementations behind DenseRgbdAlignment::Evaluate (inputs validated by
// kernels/rgbd/rgbd_alignment.cpp).
#pragma once

#include <vector>

#include "vkslam/kernels/core/normal_equations_internal.h"
#include "vkslam/kernels/rgbd/rgbd_alignment.h"
#include "vkslam/kernels/rgbd/rgbd_backends.h"

namespace vkslam::internal {

// What one evaluation computes, as the shaders' push constants.
struct PreparedTerm {
  bool enabled = false;
  shader::WarpPush warp{};      // pose, cameras, sizes, association limits
  shader::ReducePush reduce{};  // weighting; counts filled per backend
  bool estimate_scale = false;  // Student-t
  int scale_iterations = 0;
};
struct PreparedAlignment {
  PreparedTerm photometric;
  PreparedTerm geometric;
};

struct TermResult {
  NormalEquations equations;
  float sigma2 = 0.0f;
};

// Reused between evaluations on the CPU backend (Vulkan uses device workspaces): the accepted
// residual rows of one term, compacted per image row (see rgbd_alignment_cpu.cpp).
struct AlignmentWorkspace {
  std::vector<float> columns;        // 7 arrays of n floats: the Jacobian's 6 entries, r
  std::vector<int> row_count;        // accepted residuals per image row
  std::vector<int> row_candidates;   // candidates per image row
};

// Residuals per reduction group on the Vulkan backend, and the group size.
constexpr int kReduceGroupSize = 64;
constexpr int kResidualsPerGroup = 1024;

void EvaluateAlignmentCpu(const RgbdFrameStorage& reference, const RgbdFrameStorage& current,
                          int level, const PreparedAlignment& prepared, int threads,
                          AlignmentWorkspace* workspace, TermResult* photometric,
                          TermResult* geometric);
void EvaluateAlignmentVulkan(engine::VulkanDevice& device, const RgbdFrameStorage& reference,
                             const RgbdFrameStorage& current, int level,
                             const PreparedAlignment& prepared, TermResult* photometric,
                             TermResult* geometric);

}  // namespace vkslam::internal
