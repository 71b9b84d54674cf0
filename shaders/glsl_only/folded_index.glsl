// The flat index of a 1-D dispatch folded into rows of gl_NumWorkGroups.x groups
// (FoldedGroupsFor in kernels/core/dispatch_internal.h). GLSL only: built-in variables.
#ifndef VKSLAM_FOLDED_INDEX_GLSL
#define VKSLAM_FOLDED_INDEX_GLSL

// The invocation's index; callers skip indices past their item count.
uint FoldedIndex() {
  return gl_GlobalInvocationID.y * gl_NumWorkGroups.x * gl_WorkGroupSize.x +
         gl_GlobalInvocationID.x;
}

// The workgroup's index (one item per group).
uint FoldedGroupIndex() { return gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x; }

#endif
