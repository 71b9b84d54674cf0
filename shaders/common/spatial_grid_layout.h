// Push-constant layouts of the spatial hash grid shaders (grid_*.comp, scan_*.comp,
// voxel_*.comp, correspondence_*.comp), shared by GLSL and C++ (std430: vec4 / ivec4 members
// only, each at a 16-byte offset; static_asserts in kernels/search/spatial_grid_backends.h).
#ifndef VKSLAM_SPATIAL_GRID_LAYOUT_H
#define VKSLAM_SPATIAL_GRID_LAYOUT_H

#include "se3_layout.h"

// Cell coordinates are clamped to +-2^30 so a query far from every grid still gets a valid
// (empty) cell. PointGrid refuses targets with |p| / cell >= 2^24 (kGridTargetLimit); queries
// beyond 2^25 cells (kGridQueryLimit) find nothing, so float spacing never widens a search.
const float kGridCellLimit = 1073741824.0f;
const float kGridTargetLimit = 16777216.0f;
const float kGridQueryLimit = 33554432.0f;
// Phases of the nearest search (NearestPush::size.z); correspondence_nearest_certify.comp
// queues the queries that kNearestSearchQueued searches.
const int kNearestSearchQueued = 1;  // search the queued queries, warm-started
const int kNearestSearchAll = 2;     // search every query, cold

// Grid build (grid_clear, grid_insert, grid_scatter).
struct GridBuildPush {
  ivec4 size;  // points, table slots S (a power of two), unused x2
  vec4 cell;   // 1 / cell size (1/m), cell size (m), unused x2
};

// Voxel downsampling (voxel_flags, voxel_reduce).
struct VoxelPush {
  ivec4 size;       // points, table slots S, attribute flags (kVoxel* bits), unused
  vec4 cell;        // 1 / voxel size (1/m), voxel size (m), unused x2
  vec4 intensity;   // lowest intensity, intensity range (> 0), 1 / range, unused
};

// One level of the multi-block exclusive prefix scan (scan_blocks, scan_add) over uint words
// of one buffer: `count` words from word `data`, block totals to word `sums`.
struct ScanPush {
  ivec4 range;  // count, data offset (words), sums offset (words), unused
};

// SearchPush::size.z of correspondence_search, the mode (CorrespondenceMode's order;
// static_asserts in spatial_grid_backends.h).
const int kSearchNearest = 0;
const int kSearchNormalShooting = 1;
const int kSearchCompatible = 2;

// Search flags (SearchPush::size.w).
const int kSearchTargetNormals = 1;
const int kSearchTargetIntensities = 2;
const int kSearchSourceNormals = 4;
const int kSearchSourceIntensities = 8;

// Correspondence and k-nearest searches (correspondence_search, correspondence_knn).
struct SearchPush {
  Se3Rows T_target_source;
  ivec4 size;   // queries, table slots S, mode (kSearchNearest, ...; knn: k), flags
                // (kSearch* bits above)
  vec4 cell;    // 1 / cell size (1/m), cell size (m), search radius (m), radius^2 (m^2)
  vec4 limits;  // cos(max normal angle), max intensity difference (< 0: no limit), unused x2
};

// Leaf size of the tree a CPU device's nearest search walks (correspondence_nearest_tree.comp;
// the CPU backend's own tree has kPointTreeLeaf). On lavapipe, leaves of 32 / 48 / 64 / 80 / 96
// points: bunny pair 184 / 185 / 175-184 / 196 / 192-206 ms, TUM pair 196 / 180 / 181-184 /
// 193 / 197-210 ms (2 threads, noisy).
const int kDeviceTreeLeaf = 64;

// The warm nearest search of ICP (correspondence_nearest*): 128 bytes, the push-constant size
// every device offers.
struct NearestPush {
  Se3Rows T_target_source;
  Se3Rows motion;  // T_target_source - the last search's T: a query's motion is these rows
                   // times (p, 1)
  ivec4 size;    // queries, table slots S (the tree's inner nodes), phase (kNearest*), unused
  vec4 cell;     // 1 / cell size (1/m), cell size (m), search radius (m), radius^2 (m^2)
};

// nearest_queue_groups.comp: the queued search's workgroups from the queue's counts.
struct QueueGroupsPush {
  ivec4 size;  // queries n (the counts go to queue[n + 2 ..]), workgroup size, most groups in x,
               // unused
};

#endif
