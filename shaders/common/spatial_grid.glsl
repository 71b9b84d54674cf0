// Cell, hash and comparison math of the spatial hash grid (kernels/search/spatial_grid.h), shared by
// the grid / search / voxel shaders and their CPU twins, so both backends put every point in the
// same cell and order candidates the same way. No swizzles (glm has none).
#ifndef VKSLAM_SPATIAL_GRID_GLSL
#define VKSLAM_SPATIAL_GRID_GLSL

#include "se3.glsl"
#include "spatial_grid_layout.h"

// Table slot that holds no cell (slot.w, the owner point index).
const int kGridNoOwner = -1;
// Voxel attributes (GridBuildPush::size.z).
const int kVoxelNormals = 1;
const int kVoxelColours = 2;
const int kVoxelIntensities = 4;
// Fixed-point step of the voxel sums: 2^-20 of the quantity's range.
const float kVoxelFixedScale = 1048576.0f;
const float kVoxelFixedStep = 0.00000095367431640625f;

// floor(x / cell) as floor(x * (1 / cell)): a correctly rounded product on every device (a
// division is not), so both backends agree on the cell of each point.
int CellCoord(float x, float inv_cell) {
  return int(clamp(floor(x * inv_cell), -kGridCellLimit, kGridCellLimit));
}

ivec3 CellOf(vec3 p, float inv_cell) {
  return ivec3(CellCoord(p.x, inv_cell), CellCoord(p.y, inv_cell), CellCoord(p.z, inv_cell));
}

// Whether a (finite) query lies where a grid's cells can be: |q| / cell < 2^25 on every axis.
bool QueryInRange(vec3 q, float inv_cell) {
  return max(max(abs(q.x), abs(q.y)), abs(q.z)) * inv_cell < kGridQueryLimit;
}

bool SameCell(ivec3 a, ivec3 b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Spreads the cell coordinates over 32 bits (large odd multipliers, then an xorshift-multiply
// finalizer); the table index is its low bits.
uint CellHash(ivec3 c) {
  uint h = (uint(c.x) * 0x8da6b343u) ^ (uint(c.y) * 0xd8163841u) ^ (uint(c.z) * 0xcb1ab31fu);
  h = h ^ (h >> 16);
  h = h * 0x7feb352du;
  h = h ^ (h >> 15);
  return h;
}

float Distance2(vec3 a, vec3 b) {
  float dx = a.x - b.x;
  float dy = a.y - b.y;
  float dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

float Dot3(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

// The search's total order on candidates: smaller key, then smaller target index.
bool Precedes(float key, int index, float best_key, int best_index) {
  return key < best_key || (key == best_key && index < best_index);
}

// A lower bound of the squared distance from q to any point of cell c (the box
// [c * cell_size, (c + 1) * cell_size) on each axis), loosened by a slack of 1e-3 cells plus
// 1e-6 |q| so that float rounding of the box (points are binned by floor(p * (1 / cell))) never
// makes it exceed a true distance: a search may skip the cell when this exceeds its current
// bound, and still finds exactly what a search of every cell finds.
float CellLowerBound2(ivec3 c, vec3 q, float cell_size) {
  float slack = 0.001f * cell_size + 0.000001f * (abs(q.x) + abs(q.y) + abs(q.z));
  float lx = float(c.x) * cell_size;
  float ly = float(c.y) * cell_size;
  float lz = float(c.z) * cell_size;
  float dx = max(max(lx - q.x, q.x - (lx + cell_size)) - slack, 0.0f);
  float dy = max(max(ly - q.y, q.y - (ly + cell_size)) - slack, 0.0f);
  float dz = max(max(lz - q.z, q.z - (lz + cell_size)) - slack, 0.0f);
  return dx * dx + dy * dy + dz * dz;
}

// Squared distance bound along one axis from a query to the cells at offset d from its own cell,
// from its gaps to the own cell's faces less the slack (below: to the cells at d < 0, above: at
// d > 0): CellLowerBound2's per-axis term, up to rounding far below the slack.
float AxisBound2(int d, float below, float above, float cell_size) {
  if (d == 0) return 0.0f;
  float gap = max((d < 0 ? below : above) + float(abs(d) - 1) * cell_size, 0.0f);
  return gap * gap;
}

// The lower bound of squared distance from q to the points inside the box lo..hi (a cell's
// points' box), each axis gap less `slack` as in CellLowerBound2.
float BoxLowerBound2(vec3 lo, vec3 hi, vec3 q, float slack) {
  float gx = max(max(lo.x - q.x, q.x - hi.x) - slack, 0.0f);
  float gy = max(max(lo.y - q.y, q.y - hi.y) - slack, 0.0f);
  float gz = max(max(lo.z - q.z, q.z - hi.z) - slack, 0.0f);
  return gx * gx + gy * gy + gz * gz;
}

// The warm search's certificate. A nearest search also leaves others2, a lower bound of the
// squared distance from its query to every target point other than its answer (to every point
// when it found none). After the query has moved by `motion`, those points are at least
// sqrt(others2) - motion away, less a margin for the float rounding of both queries. Returns
// that distance (<= 0: nothing is certain).
float CertifiedLower(float others2, float motion, vec3 q, float cell_size) {
  if (!(others2 > 0.0f)) return 0.0f;
  float margin = 0.0001f * cell_size + 0.000004f * (abs(q.x) + abs(q.y) + abs(q.z));
  return sqrt(others2) - motion - margin;
}

// Squared distance of `t` from the line through `q` along unit `n` (normal shooting).
float LineDistance2(vec3 t, vec3 q, vec3 n) {
  vec3 v = vec3(t.x - q.x, t.y - q.y, t.z - q.z);
  float along = Dot3(v, n);
  return max(Dot3(v, v) - along * along, 0.0f);
}

// kCompatible's test of a candidate (flags: SearchPush::size.w; limits: SearchPush::limits).
bool Compatible(vec3 target_normal, float target_intensity, vec3 source_normal,
                float source_intensity, int flags, vec4 limits) {
  bool ok = true;
  int normals = kSearchTargetNormals | kSearchSourceNormals;
  if ((flags & normals) == normals) {
    ok = Dot3(target_normal, source_normal) >= limits.x &&
         Dot3(target_normal, target_normal) > 0.0f && Dot3(source_normal, source_normal) > 0.0f;
  }
  int intensities = kSearchTargetIntensities | kSearchSourceIntensities;
  if ((flags & intensities) == intensities && limits.y >= 0.0f) {
    ok = ok && abs(target_intensity - source_intensity) <= limits.y;
  }
  return ok;
}

// Fixed point of a value in [0, 1] (clamped): floor(f * 2^20), exact for every float.
uint FixedUnit(float f) { return uint(clamp(floor(f * kVoxelFixedScale), 0.0f, kVoxelFixedScale)); }

// 64-bit unsigned sums as (high, low) words: sum + v.
uvec2 AddWide(uvec2 sum, uint v) {
  uint low = sum.y + v;
  return uvec2(sum.x + (low < v ? 1u : 0u), low);
}

// floor(sum / count) for count in [1, 2^24) and a quotient below 2^32 (sum.x < count): long
// division a byte at a time, so every remainder stays below 2^32.
uint MeanWide(uvec2 sum, uint count) {
  uint r = sum.x;
  uint q = 0u;
  for (int b = 3; b >= 0; --b) {
    r = (r << 8) | ((sum.y >> uint(8 * b)) & 0xffu);
    q = (q << 8) | (r / count);
    r = r % count;
  }
  return q;
}

// A point's offset from its voxel's lowest corner, in fixed point (voxel * 2^-20): the
// difference x * inv - floor(x * inv) is exact in float.
uvec3 FixedOffset(vec3 p, float inv_cell, ivec3 cell) {
  return uvec3(FixedUnit(p.x * inv_cell - float(cell.x)),
               FixedUnit(p.y * inv_cell - float(cell.y)),
               FixedUnit(p.z * inv_cell - float(cell.z)));
}

// Centroid from the mean fixed offset: (cell + mean * 2^-20) * voxel (mean * 2^-20 is exact).
float FixedToCoordinate(int cell, uint mean, float cell_size) {
  return (float(cell) + float(mean) * kVoxelFixedStep) * cell_size;
}

// Mean of values mapped to [0, 1] by (f - low) / range, back in the value's units.
float FixedToValue(uint mean, float low, float range) {
  return low + float(mean) * kVoxelFixedStep * range;
}

// The averaged normal (components stored as (n + 1) / 2), normalised; zero when the normals of
// the voxel cancel (the mean shorter than 1e-3).
vec3 MeanNormal(uint mx, uint my, uint mz) {
  float step2 = kVoxelFixedStep * 2.0f;
  vec3 n = vec3(float(mx) * step2 - 1.0f, float(my) * step2 - 1.0f, float(mz) * step2 - 1.0f);
  float len = sqrt(Dot3(n, n));
  return len > 0.001f ? vec3(n.x / len, n.y / len, n.z / len) : vec3(0.0f);
}

#endif
