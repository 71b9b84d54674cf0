// Push-constant layout of normals_cross.comp and normals_covariance.comp, shared by GLSL and
// C++ (std430: vec4 members first, each at a 16-byte offset).
#ifndef VKSLAM_NORMALS_LAYOUT_H
#define VKSLAM_NORMALS_LAYOUT_H

#include "camera_layout.h"

struct NormalsPush {
  CameraLayout camera;
  vec4 depth_range;      // min depth m, max depth m, unused x2
  ivec4 size_window;     // width, height, window radius r (k = 2 r + 1), min_neighbours
  vec4 depth_format;     // max_depth_jump_ratio, metres per uint16 unit, input is float (1) or
                         // packed uint16 pairs (0), unused
};

// Follows NormalsPush in the push block: ComputeNormals with a NormalCellMask (normals.h).
struct NormalsCellPush {
  ivec4 cells;  // 1 = normals only in the cells set in the mask (binding 3), 0 = everywhere;
                // cell level (a cell is 2^level x 2^level pixels); cells wide; cells high
};

#endif
