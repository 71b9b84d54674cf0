// Internal: the shape of a 1-D dispatch. Vulkan guarantees only 65535 workgroups per dimension
// (maxComputeWorkGroupCount; lavapipe does not enforce it), so `items` invocations are folded
// into rows of at most kMaxFoldedGroupsX groups along x, the rest along y; the shaders rebuild
// the flat index with FoldedIndex / FoldedGroupIndex (shaders/glsl_only/folded_index.glsl) and
// skip indices >= items.
#pragma once

#include <cstddef>
#include <cstdint>

namespace vkslam {
namespace internal {

constexpr uint32_t kMaxFoldedGroupsX = 65535;

struct FoldedGroups {
  uint32_t x = 1, y = 1;
};

// Groups of `group_size` invocations covering `items` (at least one group, also for 0 items).
FoldedGroups FoldedGroupsFor(size_t items, uint32_t group_size);

}  // namespace internal
}  // namespace vkslam
