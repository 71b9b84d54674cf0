// Per-point point-sampling math (kernels/points/point_sampling.h), shared by the sampling_*.comp
// shaders and kernels/points/point_sampling_cpu.cpp: a stateless integer hash (so both backends pick
// the same random points), the cube-map cell of a normal (exact on every device: comparisons of
// single float products, no division), and the LOAM smoothness formula.
#ifndef VKSLAM_POINT_SAMPLING_GLSL
#define VKSLAM_POINT_SAMPLING_GLSL

#include "point_kernels_layout.h"

// The PCG hash of Jarzynski & Olano, "Hash Functions for GPU Rendering" (JCGT 2020): one step
// of the 32-bit PCG linear congruential generator, then its RXS-M-XS output permutation.
// A bijection of 32-bit words with good avalanche; integer arithmetic, identical everywhere.
uint PcgHash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

// The sampling hash of point `index` under `seed`: uniform on [0, 2^32) per point, independent
// between points for practical purposes, a different subset for each seed.
uint PointHash(uint seed, uint index) { return PcgHash(index ^ PcgHash(seed)); }

// Cube-map cell of a direction (not necessarily unit): face f = 2 axis + (negative ? 1 : 0)
// with axis the component of largest magnitude (ties go to x, then y), then a side x side grid
// over the two other components (in axis order) divided by the major one, each in [-1, 1]:
// column c = number of k in [1, side) with s side >= (2 k - side) |major|, row likewise.
// Cell = (f side + row) side + column in [0, 6 side^2); -1 for the zero vector.
int CubeGridCoordinate(float s, float major_abs, int side) {
  int c = 0;
  for (int k = 1; k < side; ++k) c += s * float(side) >= float(2 * k - side) * major_abs ? 1 : 0;
  return c;
}

int NormalCubeCell(vec3 n, int side) {
  float ax = abs(n.x);
  float ay = abs(n.y);
  float az = abs(n.z);
  if (!(max(max(ax, ay), az) > 0.0f)) return -1;
  int axis = 2;
  float major = n.z;
  float s = n.x;
  float t = n.y;
  if (ax >= ay && ax >= az) {
    axis = 0;
    major = n.x;
    s = n.y;
    t = n.z;
  } else if (ay >= az) {
    axis = 1;
    major = n.y;
    s = n.x;
    t = n.z;
  }
  int face = 2 * axis + (major < 0.0f ? 1 : 0);
  float major_abs = abs(major);
  int column = CubeGridCoordinate(s, major_abs, side);
  int row = CubeGridCoordinate(t, major_abs, side);
  return (face * side + row) * side + column;
}

// LOAM smoothness (Zhang & Singh 2014, eq. 1) from the sum of (p_j - p_i) over the 2 m ring
// neighbours: |sum| / (2 m |p_i|); -1 where undefined (a neighbour missing or |p_i| = 0).
float LoamSmoothness(vec3 difference_sum, vec3 p, int half_window, bool complete) {
  float range = length(p);
  bool defined = complete && range > 0.0f;
  float denominator = defined ? 2.0f * float(half_window) * range : 1.0f;
  return defined ? length(difference_sum) / denominator : -1.0f;
}

#endif
