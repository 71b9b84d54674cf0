// Organized normal estimation from a depth image.
//
// Input: a depth image (uint16 sensor units or float metres) and pinhole intrinsics.
// Output (NormalMap), one entry per pixel:
//   points[i]  = (x, y, z, 1) camera-frame point in metres where the depth is valid
//                (min_depth_m <= z <= max_depth_m, finite); (0, 0, 0, 0) elsewhere.
//   normals[i] = (nx, ny, nz, curvature): unit normal oriented toward the camera
//                (dot(n, p) <= 0), where the pixel's normal is valid; (0, 0, 0, 0) elsewhere.
//   valid[i]   = 1 exactly where normals[i] is a valid normal, 0 elsewhere.
//
// Methods
//  kCrossProduct: n = normalize(dv x du) from central differences of the 4-neighbourhood
//    (one-sided where one side is missing). A neighbour is used only if its depth differs from
//    the centre by at most max_depth_jump_ratio * z_centre (depth discontinuity test, relative
//    to depth because structured-light noise grows with depth). Invalid unless at least one
//    horizontal and one vertical neighbour pass. curvature = |n . (l + r + u + d - 4 c)| /
//    (|r - l| + |d - u|): a dimensionless second difference along the normal, 0 on a plane,
//    computed only when all four neighbours pass (else 0).
//  kCovariance: k x k window (k = window = 3, 5 or 7) centred on the pixel; neighbours that
//    pass the same discontinuity test enter the covariance of their positions (centred on the
//    pixel's own point for float precision). The normal is the eigenvector of the smallest
//    eigenvalue (closed-form 3x3 symmetric solver: Newton on the characteristic cubic, no
//    transcendental functions, see shaders/common/normals.glsl); curvature =
//    lambda0 / (lambda0 + lambda1 + lambda2) in [0, 1/3] (Pauly's surface variation, as PCL).
//    Invalid unless at least min_neighbours pixels (centre included) pass; min_neighbours > k
//    guarantees the points are not collinear, so the covariance always has rank >= 2.
//
// Backends and parity: both backends run the same per-pixel math
// (shaders/common/normals.glsl). Valid masks are identical; normals agree within
// kNormalParityMaxAngleRad, curvature within kCurvatureParityAbs.
//
// Errors (vkslam::Error, kInvalidArgument): empty image, data size != width * height, bad
// intrinsics, window not 3/5/7, min_neighbours out of range, non-positive depth_scale,
// min/max depth not 0 <= min < max, negative float depth, and non-finite float depth when
// non_finite_depth == kError. The first offending pixel is named. Images larger than the
// device's storage buffer range are refused with kUnsupported.
#pragma once

#include <limits>
#include <string>

#include "vkslam/engine/context.h"
#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

enum class NormalMethod { kCrossProduct, kCovariance };
template <>
struct EnumNames<NormalMethod> {
  static constexpr const char* kWhat = "normal method";
  static constexpr NamedValue<NormalMethod> kTable[] = {
      {NormalMethod::kCrossProduct, "cross-product"}, {NormalMethod::kCovariance, "covariance"}};
};

enum class NonFiniteDepth { kTreatAsInvalid, kError };
template <>
struct EnumNames<NonFiniteDepth> {
  static constexpr const char* kWhat = "non-finite depth policy";
  static constexpr NamedValue<NonFiniteDepth> kTable[] = {
      {NonFiniteDepth::kTreatAsInvalid, "invalid"}, {NonFiniteDepth::kError, "error"}};
};

struct NormalOptions {
  NormalMethod method = NormalMethod::kCrossProduct;
  // Window side k for kCovariance: 3, 5 or 7.
  int window = 5;
  // kCovariance: minimum number of window pixels (centre included) that must pass the
  // discontinuity test; 0 means the default (k * k + 1) / 2. Must be in [k + 1, k * k].
  int min_neighbours = 0;
  // A neighbour is rejected when |z_n - z_c| > max_depth_jump_ratio * z_c; in (0, 1).
  float max_depth_jump_ratio = 0.05f;
  // uint16 input only: sensor units per metre (TUM / Kinect: 5000; many others: 1000).
  float depth_scale = 5000.f;
  // Depths outside [min_depth_m, max_depth_m] are treated as invalid.
  float min_depth_m = 0.f;
  float max_depth_m = 1000.f;
  // Float input only: what a NaN / +-inf pixel means.
  NonFiniteDepth non_finite_depth = NonFiniteDepth::kTreatAsInvalid;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct NormalMap {
  int width = 0;
  int height = 0;
  std::vector<Eigen::Vector4f> points;
  std::vector<Eigen::Vector4f> normals;
  std::vector<uint8_t> valid;
};

// Parity tolerances between the CPU and Vulkan backends (see tests/kernels/image/normals_test.cpp).
constexpr double kNormalParityMaxAngleRad = 1e-3;
constexpr double kCurvatureParityAbs = 1e-4;
constexpr double kPointParityAbsM = 1e-6;

NormalMap ComputeNormals(Context& context, const DepthImageU16& depth,
                         const PinholeIntrinsics& intrinsics, const NormalOptions& options = {});
NormalMap ComputeNormals(Context& context, const DepthImageF32& depth_m,
                         const PinholeIntrinsics& intrinsics, const NormalOptions& options = {});

// Same, writing into *out and reusing its storage when the size is unchanged. Use this in a
// per-frame loop: a VGA NormalMap is 11 MB, and writing freshly allocated pages can cost more
// than the kernel (measured here: 0.5 ms into a kept map, 14 ms into a new one; see
// bench/README.md). *out is resized; on error its contents are unspecified.
void ComputeNormals(Context& context, const DepthImageU16& depth,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    NormalMap* out);
void ComputeNormals(Context& context, const DepthImageF32& depth_m,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    NormalMap* out);

// Throws kInvalidArgument as ComputeNormals(context, depth_m, ...) would for this image (empty,
// wrong size, negative depth, or non-finite depth under NonFiniteDepth::kError), for callers
// that check up front and compute later.
// threads: how many count (large images).
void CheckDepthImage(const DepthImageF32& depth_m, NonFiniteDepth non_finite, int threads = 1);

// Normals only where a coarse cell mask asks for them, points everywhere: pixel (u, v) lies in
// cell (min(u >> level, cells.width - 1), min(v >> level, cells.height - 1)) (the last cells
// take the pixels past cells << level, as pyramid level `level` rounds down); pixels of cells
// that are 0 get their point, a zero normal and valid = 0; the others exactly what the unmasked
// call gives them. For pipelines that need full-resolution normals only in some places (plane
// extraction needs them near edges). Every cell must hold at least one pixel.
struct NormalCellMask {
  int level = 0;          // a cell is 2^level x 2^level pixels, [0, 8]
  Image<uint8_t> cells;   // raster order, non-zero = compute normals there
};
void ComputeNormals(Context& context, const DepthImageF32& depth_m,
                    const PinholeIntrinsics& intrinsics, const NormalOptions& options,
                    const NormalCellMask& mask, NormalMap* out);

}  // namespace vkslam
