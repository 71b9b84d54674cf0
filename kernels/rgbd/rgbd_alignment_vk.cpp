// Vulkan path of DenseRgbdAlignment::Evaluate: per term, the residual kernel, the Student-t
// scale steps and the two-pass reduction, every term in one submit; only the packed sums (and
// the scale) come back.
#include <cstring>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/kernels/rgbd/rgbd_alignment_backends.h"

namespace vkslam::internal {
namespace {

constexpr size_t kSumsBytes = sizeof(shader::NormalSums);

struct TermBuffers {
  engine::DeviceBuffer* rows_a;
  engine::DeviceBuffer* rows_b;
  engine::DeviceBuffer* residuals;
  engine::DeviceBuffer* scale_partials;
  engine::DeviceBuffer* scale;
  engine::DeviceBuffer* partials;
  engine::DeviceBuffer* result;
};

TermBuffers Workspaces(engine::VulkanDevice& device, const std::string& term, size_t n,
                       size_t groups) {
  const std::string prefix = "alignment." + term + ".";
  return {&device.Workspace(prefix + "rows_a", n * 16),
          &device.Workspace(prefix + "rows_b", n * 16),
          &device.Workspace(prefix + "residuals", n * 8),
          &device.Workspace(prefix + "scale_partials", groups * 16),
          &device.Workspace(prefix + "scale", 16),
          &device.Workspace(prefix + "partials", groups * kSumsBytes),
          &device.Workspace(prefix + "result", kSumsBytes)};
}

// Records one term; the downloads fill *result after the submit.
void RecordTerm(engine::VulkanDevice& device, engine::CommandStream& stream,
                const RgbdLevelDevice& ref, const RgbdLevelDevice& cur, size_t n,
                const PreparedTerm& term, bool photometric, float* sums, float* scale) {
  using engine::Access;
  const engine::Workgroup image_wg = device.ImageWorkgroup();
  const engine::Workgroup reduce_wg{uint32_t(kReduceGroupSize), 1, 1};
  const size_t groups = (n + kResidualsPerGroup - 1) / kResidualsPerGroup;
  const TermBuffers b = Workspaces(device, photometric ? "photometric" : "geometric", n, groups);
  const engine::ComputeKernel& residual_kernel =
      device.Kernel(photometric ? engine::ShaderId::kRgbdPhotometric : engine::ShaderId::kRgbdGeometric, 7,
                    sizeof(shader::WarpPush), image_wg);
  const uint32_t gx = engine::GroupsFor(uint32_t(term.warp.sizes.x), image_wg.x);
  const uint32_t gy = engine::GroupsFor(uint32_t(term.warp.sizes.y), image_wg.y);
  if (photometric) {
    stream.Dispatch(residual_kernel,
                    {{ref.points.get(), Access::kRead},
                     {ref.intensity.get(), Access::kRead},
                     {cur.intensity.get(), Access::kRead},
                     {cur.gradient.get(), Access::kRead},
                     {b.rows_a, Access::kWrite},
                     {b.rows_b, Access::kWrite},
                     {b.residuals, Access::kWrite}},
                    term.warp, gx, gy);
  } else {
    stream.Dispatch(residual_kernel,
                    {{ref.points.get(), Access::kRead},
                     {ref.normals.get(), Access::kRead},
                     {cur.points.get(), Access::kRead},
                     {cur.normals.get(), Access::kRead},
                     {b.rows_a, Access::kWrite},
                     {b.rows_b, Access::kWrite},
                     {b.residuals, Access::kWrite}},
                    term.warp, gx, gy);
  }
  shader::ReducePush reduce = term.reduce;
  reduce.counts = shader::ivec4(int(n), kResidualsPerGroup, int(groups), 0);
  if (term.estimate_scale) {
    const engine::ComputeKernel& partials =
        device.Kernel(engine::ShaderId::kRobustScalePartials, 3, sizeof(shader::ReducePush), reduce_wg);
    const engine::ComputeKernel& finish =
        device.Kernel(engine::ShaderId::kRobustScaleFinish, 2, sizeof(shader::ReducePush), reduce_wg);
    for (int pass = 0; pass <= term.scale_iterations; ++pass) {
      reduce.counts.w = pass == 0 ? 0 : 1;  // the mean of r^2 first, then fixed-point steps
      stream.Dispatch(partials,
                      {{b.residuals, Access::kRead},
                       {b.scale, Access::kRead},
                       {b.scale_partials, Access::kWrite}},
                      reduce, uint32_t(groups));
      stream.Dispatch(finish, {{b.scale_partials, Access::kRead}, {b.scale, Access::kWrite}},
                      reduce, 1);
    }
    reduce.counts.w = 1;
  } else {
    reduce.counts.w = 0;  // the fixed sigma^2 of the push constants
  }
  const engine::ComputeKernel& partials =
      device.Kernel(engine::ShaderId::kNormalEquationsPartials, 4, sizeof(shader::ReducePush), reduce_wg);
  const engine::ComputeKernel& finish =
      device.Kernel(engine::ShaderId::kNormalEquationsFinish, 2, sizeof(shader::ReduceCountsPush),
                    reduce_wg);
  stream.Dispatch(partials,
                  {{b.rows_a, Access::kRead},
                   {b.rows_b, Access::kRead},
                   {b.scale, Access::kRead},
                   {b.partials, Access::kWrite}},
                  reduce, uint32_t(groups));
  shader::ReduceCountsPush finish_push{};
  finish_push.counts = reduce.counts;
  stream.Dispatch(finish, {{b.partials, Access::kRead}, {b.result, Access::kWrite}}, finish_push,
                  1);
  stream.Download(*b.result, sums, kSumsBytes);
  if (term.estimate_scale) {
    stream.Download(*b.scale, scale, sizeof(float));
  } else {
    *scale = term.reduce.weighting.w;
  }
}

void Unpack(const float* sums, float sigma2, TermResult* result) {
  result->equations = UnpackNormalSums(sums);
  result->sigma2 = sigma2;
}

}  // namespace

void EvaluateAlignmentVulkan(engine::VulkanDevice& device, const RgbdFrameStorage& reference,
                             const RgbdFrameStorage& current, int level,
                             const PreparedAlignment& prepared, TermResult* photometric,
                             TermResult* geometric) {
  const size_t n = reference.pixels(level);
  const RgbdLevelDevice& ref = reference.levels[level];
  const RgbdLevelDevice& cur = current.levels[level];
  float photometric_sums[32] = {}, geometric_sums[32] = {};
  float photometric_scale = 0.0f, geometric_scale = 0.0f;
  engine::CommandStream stream(device);
  if (prepared.photometric.enabled) {
    RecordTerm(device, stream, ref, cur, n, prepared.photometric, true, photometric_sums,
               &photometric_scale);
  }
  if (prepared.geometric.enabled) {
    RecordTerm(device, stream, ref, cur, n, prepared.geometric, false, geometric_sums,
               &geometric_scale);
  }
  stream.Submit();
  if (prepared.photometric.enabled) Unpack(photometric_sums, photometric_scale, photometric);
  if (prepared.geometric.enabled) Unpack(geometric_sums, geometric_scale, geometric);
}

}  // namespace vkslam::internal
