#include <algorithm>

#include "vkslam/kernels/core/dispatch_internal.h"

namespace vkslam {
namespace internal {

FoldedGroups FoldedGroupsFor(size_t items, uint32_t group_size) {
  const size_t groups = std::max<size_t>(1, (items + group_size - 1) / group_size);
  FoldedGroups g;
  g.x = uint32_t(std::min<size_t>(groups, kMaxFoldedGroupsX));
  g.y = uint32_t((groups + g.x - 1) / g.x);
  return g;
}

}  // namespace internal
}  // namespace vkslam
