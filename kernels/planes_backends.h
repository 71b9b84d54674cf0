// Internal: the implementations behind kernels/planes.h, called by kernels/planes.cpp after it
// validated the inputs. Modes, peaks and planes arrive as the shaders' vec4 arrays.
#pragma once

#include <vector>

#include "vkslam/engine/vulkan_device.h"
#include "vkslam/kernels/planes.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/planes_layout.h"
}  // namespace shader

void VoteNormalSphereCpu(const NormalMap& normals, const shader::SphereGridPush& push,
                         int threads, std::vector<uint32_t>* counts);
void AssignNormalModesCpu(const NormalMap& normals, const std::vector<shader::vec4>& modes,
                          const shader::ClusterPush& push, int threads, ModeAssignment* out);
void AssignOffsetClassesCpu(const NormalMap& normals, const Image<uint8_t>& mode,
                            const std::vector<shader::vec4>& modes,
                            const std::vector<shader::vec4>& peaks,
                            const shader::OffsetClassPush& push, int threads,
                            Image<uint16_t>* classes);
void ReassignToPlanesCpu(const NormalMap& normals, const Image<uint16_t>& labels,
                         const std::vector<shader::vec4>& planes,
                         const shader::ReassignPush& push, int threads, Image<uint16_t>* out);
void RefinePlaneLabelsCpu(const NormalMap& full, const NormalMap& coarse,
                          const Image<uint16_t>& coarse_labels,
                          const std::vector<shader::vec4>& planes, const shader::RefinePush& push,
                          int threads, Image<uint16_t>* out);
// One (row, label) slot of AccumulateSegmentMoments: s as planes.glsl's MomentSlot* lay out.
struct MomentRowSlot {
  int v = 0;
  int label = 0;
  shader::vec4 s[4];
};

void VoteNormalSphereVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const shader::SphereGridPush& push, std::vector<uint32_t>* counts);
void AssignNormalModesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                             const std::vector<shader::vec4>& modes,
                             const shader::ClusterPush& push, ModeAssignment* out);
void AssignOffsetClassesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                               const Image<uint8_t>& mode, const std::vector<shader::vec4>& modes,
                               const std::vector<shader::vec4>& peaks,
                               const shader::OffsetClassPush& push, Image<uint16_t>* classes);
void ReassignToPlanesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const Image<uint16_t>& labels,
                            const std::vector<shader::vec4>& planes,
                            const shader::ReassignPush& push, Image<uint16_t>* out);

void RefinePlaneLabelsVulkan(engine::VulkanDevice& device, const NormalMap& full,
                             const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                             const std::vector<shader::vec4>& planes,
                             const shader::RefinePush& push, Image<uint16_t>* out);
// Row slots of AccumulateSegmentMoments in label chunks, each chunk's in row order (so each
// label's in row order); only slots with points. *bad_label: a pixel with a point has a label
// above count.
template <typename Label>
void AccumulateMomentRowsVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                                const Image<Label>& labels, int count,
                                std::vector<MomentRowSlot>* slots, bool* bad_label);
// Components as kernels/planes.h specifies them (numbered on the host from the device's forest).
void LabelConnectedComponentsVulkan(engine::VulkanDevice& device, const Image<uint16_t>& classes,
                                    ComponentLabels* out);

}  // namespace vkslam

namespace vkslam::shader {
static_assert(sizeof(SphereGridPush) == 16);
static_assert(sizeof(ComponentsPush) == 16);
static_assert(sizeof(MomentsPush) == 32);
static_assert(sizeof(ClusterPush) == 32 && offsetof(ClusterPush, cluster_range) == 16);
static_assert(sizeof(OffsetClassPush) == 48 && offsetof(OffsetClassPush, tolerance_min) == 32);
static_assert(sizeof(ReassignPush) == 48 && offsetof(ReassignPush, limits) == 32);
static_assert(sizeof(RefinePush) == 80 && offsetof(RefinePush, edge) == 64);
}  // namespace vkslam::shader
