#version 450
// Voxel downsampling, step 2: the invocation of each voxel's owner point sums its voxel's
// points in fixed point (64-bit sums as uint pairs, one serial loop per voxel, no atomics) and
// writes the averages at the voxel's number (the scanned flags). Bindings: 0 slots (ivec4),
// 1 grid scan words (starts), 2 order (uint), 3 sorted points (vec4), 4 point slots (uvec2),
// 5 voxel numbers (uint), 6 normals, 7 colours (vec4), 8 intensities (float), 9 out points,
// 10 out normals, 11 out colours (vec4), 12 out intensities (float). Push: VoxelPush.
// Dispatch: one invocation per point, 1-D folded into rows.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
#include "glsl_only/folded_index.glsl"
#include "common/spatial_grid.glsl"
layout(std430, binding = 0) readonly buffer Slots { ivec4 slots[]; };
layout(std430, binding = 1) readonly buffer Scan { uint starts[]; };
layout(std430, binding = 2) readonly buffer Order { uint order[]; };
layout(std430, binding = 3) readonly buffer Sorted { vec4 sorted_points[]; };
layout(std430, binding = 4) readonly buffer PointSlots { uvec2 point_slots[]; };
layout(std430, binding = 5) readonly buffer Numbers { uint numbers[]; };
layout(std430, binding = 6) readonly buffer Normals { vec4 normals[]; };
layout(std430, binding = 7) readonly buffer Colours { vec4 colours[]; };
layout(std430, binding = 8) readonly buffer Intensities { float intensities[]; };
layout(std430, binding = 9) writeonly buffer OutPoints { vec4 out_points[]; };
layout(std430, binding = 10) writeonly buffer OutNormals { vec4 out_normals[]; };
layout(std430, binding = 11) writeonly buffer OutColours { vec4 out_colours[]; };
layout(std430, binding = 12) writeonly buffer OutIntensities { float out_intensities[]; };
layout(push_constant) uniform Push { VoxelPush p; };

void main() {
  int i = int(FoldedIndex());
  if (i >= p.size.x) return;
  uint slot = point_slots[i].x;
  ivec4 s = slots[slot];
  if (s.w != i) return;
  int attributes = p.size.z;
  float inv_cell = p.cell.x;
  ivec3 cell = s.xyz;
  uint begin = starts[slot];
  uint end = starts[slot + 1u];
  uint count = end - begin;
  uvec2 sum[10];
  for (int c = 0; c < 10; ++c) sum[c] = uvec2(0u);
  for (uint k = begin; k < end; ++k) {
    uvec3 offset = FixedOffset(sorted_points[k].xyz, inv_cell, cell);
    sum[0] = AddWide(sum[0], offset.x);
    sum[1] = AddWide(sum[1], offset.y);
    sum[2] = AddWide(sum[2], offset.z);
    uint j = order[k];
    if ((attributes & kVoxelNormals) != 0) {
      vec4 n = normals[j];
      sum[3] = AddWide(sum[3], FixedUnit((n.x + 1.0f) * 0.5f));
      sum[4] = AddWide(sum[4], FixedUnit((n.y + 1.0f) * 0.5f));
      sum[5] = AddWide(sum[5], FixedUnit((n.z + 1.0f) * 0.5f));
    }
    if ((attributes & kVoxelColours) != 0) {
      vec4 c = colours[j];
      sum[6] = AddWide(sum[6], FixedUnit(c.x));
      sum[7] = AddWide(sum[7], FixedUnit(c.y));
      sum[8] = AddWide(sum[8], FixedUnit(c.z));
    }
    if ((attributes & kVoxelIntensities) != 0) {
      sum[9] = AddWide(sum[9], FixedUnit((intensities[j] - p.intensity.x) * p.intensity.z));
    }
  }
  uint out_i = numbers[i];
  float cell_size = p.cell.y;
  out_points[out_i] = vec4(FixedToCoordinate(cell.x, MeanWide(sum[0], count), cell_size),
                           FixedToCoordinate(cell.y, MeanWide(sum[1], count), cell_size),
                           FixedToCoordinate(cell.z, MeanWide(sum[2], count), cell_size), 1.0f);
  if ((attributes & kVoxelNormals) != 0) {
    out_normals[out_i] = vec4(MeanNormal(MeanWide(sum[3], count), MeanWide(sum[4], count),
                                         MeanWide(sum[5], count)), 0.0f);
  }
  if ((attributes & kVoxelColours) != 0) {
    out_colours[out_i] = vec4(float(MeanWide(sum[6], count)) * kVoxelFixedStep,
                              float(MeanWide(sum[7], count)) * kVoxelFixedStep,
                              float(MeanWide(sum[8], count)) * kVoxelFixedStep, 0.0f);
  }
  if ((attributes & kVoxelIntensities) != 0) {
    out_intensities[out_i] = FixedToValue(MeanWide(sum[9], count), p.intensity.x, p.intensity.y);
  }
}
