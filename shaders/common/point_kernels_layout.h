// Push-constant layouts of the k-NN normal / GICP covariance shader (point_normals.comp) and the
// point sampling shaders (sampling_*.comp), shared by GLSL and C++ (std430: vec4 / ivec4
// members only, each at a 16-byte offset; the C++ static_asserts live in
// kernels/points/point_kernels_backends.h).
#ifndef VKSLAM_POINT_KERNELS_LAYOUT_H
#define VKSLAM_POINT_KERNELS_LAYOUT_H

// Output selection bits of PointNormalsPush::size.w.
#define VKSLAM_POINT_NORMALS_WRITE_NORMALS 1
#define VKSLAM_POINT_NORMALS_WRITE_COVARIANCES 2

struct PointNormalsPush {
  ivec4 size;              // points N, neighbours per point k, min_neighbours, output bits
  vec4 viewpoint_epsilon;  // orientation viewpoint x y z (same frame as the points), GICP
                           // epsilon (the regularised covariance's smallest eigenvalue)
};

// One push block for every sampling shader; each says which members it reads.
struct SamplingPush {
  ivec4 size;    // points N, seed (uint bits), cube cells per face side, ring width (LOAM)
  ivec4 params;  // random: keep limit L (uint bits: keep when hash <= L); LOAM: half window m
  vec4 values;   // curvature: threshold
};

#endif
