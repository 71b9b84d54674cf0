// Push-constant layouts of the plane-extraction shaders (planes_*.comp), shared by GLSL and C++
// (std430: vec4 / ivec4 members only, each at a 16-byte offset).
#ifndef VKSLAM_PLANES_LAYOUT_H
#define VKSLAM_PLANES_LAYOUT_H

// The equal-area grid on the unit sphere (kernels/image/planes.h, SphereGrid) and the image size.
struct SphereGridPush {
  ivec4 size_grid;  // image width, height, grid rows, grid columns
};

// Assignment of normals to the sphere's modes, and voting of plane offsets per mode.
struct ClusterPush {
  ivec4 size_modes;    // image width, height, number of modes (<= kMaxPlaneModes), offset bins
  vec4 cluster_range;  // cos(max angle to a mode), offset bin width m, lowest offset m, unused
};

// Assignment of clustered pixels to offset peaks (one class per peak).
struct OffsetClassPush {
  ivec4 size_peaks;   // image width, height, number of peaks, unused
  vec4 tolerance;     // noise a (m), b (1/m), c (m), sigma multiple k (see DepthTolerance)
  vec4 tolerance_min;  // smallest tolerance m, depth step per z^2 (1/m), unused x2
};

// Reassignment of pixels to fitted planes by distance and normal angle.
struct ReassignPush {
  ivec4 size_planes;   // image width, height, number of planes, search radius (pixels)
  vec4 tolerance;      // as OffsetClassPush
  vec4 limits;         // smallest tolerance m, cos(max normal angle), depth step per z^2
                       // (1/m), unused
};

// Full-resolution labels from the clustering level's labels (RefinePlaneLabels).
struct RefinePush {
  ivec4 size;     // full width, height, coarse width, coarse height
  ivec4 shape;    // level (a coarse pixel covers 2^level full pixels), radius (coarse pixels),
                  // number of planes, unused
  vec4 tolerance;  // as OffsetClassPush
  vec4 limits;     // smallest tolerance m, cos(max normal angle), cos(max disagreement),
                   // cos(max edge angle): see RefineNormalCheck
  vec4 edge;       // smallest coarse curvature where a pixel's own normal is checked, depth
                   // step per z^2 (1/m), unused x2
};

// Connected components of the class image (LabelConnectedComponents, planes_components.comp).
struct ComponentsPush {
  ivec4 size;  // width, height, pixels per row segment (one invocation each),
               // pass (0 init, 1 merge)
};

// Row slots of segment moments (AccumulateSegmentMoments, planes_moments.comp).
struct MomentsPush {
  ivec4 size;   // width, height, labels per dispatch (chunk), labels before the chunk (first)
  ivec4 shape;  // 1 for 32-bit labels (0: 16-bit, 2 per word), label count, unused x2
};

#endif
