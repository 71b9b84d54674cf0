// Stages of plane extraction from an organized normal map (host/planes/plane_extraction.h runs them in
// order; each is usable alone). Normals are points on the unit sphere S^2; planes are clusters
// there (modes of the normals' density), then split by plane offset and by image connectivity.
//
// Conventions (as kernels/image/normals.h): camera frame x right, y down, z forward; a plane is
// n . x + d = 0 with unit n facing the camera, so d = -n . p >= 0 is its distance from the
// camera centre. Label images are row-major width x height, 0 = "none".
//
// Backends: every stage takes the Context; pixel stages have a CPU (OpenMP) implementation
// that shares its per-pixel math with the shaders (shaders/common/planes.glsl). Histograms are
// integer counts and labels are integers, so a stage gives the same result run to run.
//
// Errors (vkslam::Error, kInvalidArgument): images of different sizes, empty images, grid or
// histogram sizes out of range, more than kMaxPlaneModes modes or kMaxOffsetPeaks peaks,
// non-unit or non-finite mode normals, non-finite or negative tolerances.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/image/normals.h"

namespace vkslam {

constexpr int kMaxPlaneModes = 255;    // normal clusters per frame (mode ids fit a uint8)
constexpr int kMaxOffsetPeaks = 65535;  // (mode, offset) classes per frame (uint16 labels)

// Equal-area grid on S^2 (Lambert cylindrical: rows uniform in t = n . pole, columns uniform in
// azimuth; every bin covers 4 pi / (rows cols) sr). The pole is (1, 1, 1) / sqrt(3) in the
// camera frame, away from the normals of floors, walls and table tops.
struct SphereGrid {
  int rows = 64;   // 2..1024
  int cols = 128;  // 2..2048
  int bins() const { return rows * cols; }

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// Unit vector at the centre of a bin (row-major bin index), and the bin of a unit vector.
Eigen::Vector3f SphereBinCentre(const SphereGrid& grid, int bin);
int SphereBinOf(const SphereGrid& grid, const Eigen::Vector3f& unit_normal);
// The grid's pole: a bin's row is set by t = n . pole alone (rows uniform in t).
Eigen::Vector3f SphereGridPole();

// Stage 1. counts[bin] = number of pixels with a valid normal in the bin (size grid.bins()).
std::vector<uint32_t> VoteNormalSphere(Context& context, const NormalMap& normals,
                                       const SphereGrid& grid);

// The 1-D histogram range of plane offsets d = -mode . p per mode.
struct OffsetHistogramRange {
  float lowest_m = -0.25f;  // left edge of bin 0
  float bin_m = 0.005f;     // > 0
  int bins = 2048;          // 1..65536; offsets outside the range count in the end bins

  // Empty when every field is in range (lowest_m finite too), else the first broken rule
  // naming the field.
  std::string Validate() const;
};

struct ModeAssignment {
  // 1 + index of the mode nearest in angle among those within max_angle of the pixel's normal;
  // 0 where the normal is invalid or no mode is close enough.
  Image<uint8_t> mode;
  // modes.size() x range.bins counts (row-major by mode) of the offsets d = -mode . p of the
  // pixels assigned to each mode.
  std::vector<uint32_t> offset_counts;
  // Same layout: the sum of those pixels' depths in whole centimetres (DepthCentimetres), so
  // a peak's typical depth, and with it its noise, is known (exact integer sums: 307200
  // pixels of up to 65 m fit in 32 bits).
  std::vector<uint32_t> offset_depth_cm;
};

// Stage 2. Assigns each pixel to a normal mode and votes its offset. modes: unit vectors,
// at most kMaxPlaneModes; max_angle_rad in [0, pi].
ModeAssignment AssignNormalModes(Context& context, const NormalMap& normals,
                                 const std::vector<Eigen::Vector3f>& modes, float max_angle_rad,
                                 const OffsetHistogramRange& range);
// The same into *out, reusing its memory (per-frame use).
void AssignNormalModes(Context& context, const NormalMap& normals,
                       const std::vector<Eigen::Vector3f>& modes, float max_angle_rad,
                       const OffsetHistogramRange& range, ModeAssignment* out);

// Point-to-plane tolerance at depth z:
//   max(min_m, k_sigma (a + b (z - c)^2) + step_per_z2 z^2 / 2).
// The first term is Kinect v1's axial noise (Nguyen, Izadi, Lovell, 3DIMPVT 2012, eq. 6); the
// second half a depth-quantisation step: a structured-light sensor measures disparity in
// 1/8 pixel units, so depth comes in steps of z^2 / (8 f b) (Kinect v1: f ~ 580 px, b ~
// 7.5 cm: 2.87e-3 z^2 m, 3.5 cm at 3.5 m), and a far oblique plane is a staircase whose points
// lie up to half a step off the plane before any noise. Set a, b, c, step_per_z2 for another
// sensor (0: no quantisation, e.g. float depth from stereo). All finite, a, b, k_sigma,
// step_per_z2 >= 0, min_m > 0.
struct DepthTolerance {
  float a = 0.0012f;   // m
  float b = 0.0019f;   // 1 / m
  float c = 0.4f;      // m
  float k_sigma = 3.0f;
  float min_m = 0.004f;
  float step_per_z2 = 0.00285f;  // depth step / z^2, 1 / m
  // The tolerance at depth z_m (metres): shaders/common/planes.glsl, DepthToleranceM, the
  // function the pixel stages call.
  float AtDepth(float z_m) const;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// One offset class: the pixels of mode `mode` (1-based, as ModeAssignment::mode) whose offset
// lies near offset_m.
struct OffsetPeak {
  int mode = 0;
  float offset_m = 0.f;
};

// Stage 3. class = 1 + index of the peak of the pixel's mode whose offset is nearest in units
// of the pixel's tolerance (|(-mode . p) - offset| <= tolerance.AtDepth(z)); 0 if none.
Image<uint16_t> AssignOffsetClasses(Context& context, const NormalMap& normals,
                                    const Image<uint8_t>& mode,
                                    const std::vector<Eigen::Vector3f>& modes,
                                    const std::vector<OffsetPeak>& peaks,
                                    const DepthTolerance& tolerance);

// Stage 4. 4-connected components of equal non-zero class. labels[i] in 1..count, numbered in
// raster order of each component's first pixel (so the result is unique and the backends agree
// exactly); 0 where class is 0. CPU: sequential union-find. Vulkan: a union-find forest built on
// the device (shaders/image/planes_components.comp; each tree's root is its component's first pixel),
// numbered on the host in one pass. Images of 2^32 - 1 pixels or more: kUnsupported.
struct ComponentLabels {
  Image<uint32_t> labels;
  int count = 0;
};
ComponentLabels LabelConnectedComponents(Context& context, const Image<uint16_t>& classes);

// Stage 5. Moments of the points of each label (labels 1..count; 0 is ignored). The CPU sums in
// double. The device sums each row's pixels of a label in float about that row's first point
// of it (so float keeps a plane's small spread along its normal), and the host adds the rows in
// double: the two agree to about 1e-7 relative (tests/kernels/image/planes_moments_test.cpp).
struct SegmentMoments {
  int64_t count = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();  // sum of p p^T
  double sum_z_cubed = 0.0;  // sum of z^3: a pixel's footprint on a plane at distance d is
                             // z^3 / (fx fy d), so this gives the plane's area
  int u_min = 0, v_min = 0, u_max = -1, v_max = -1;      // image bounding box (inclusive)
  void Add(const SegmentMoments& other);
};
template <typename Label>
std::vector<SegmentMoments> AccumulateSegmentMoments(Context& context, const NormalMap& normals,
                                                     const Image<Label>& labels, int count);

// Stage 6. For each pixel with a point, the plane (1-based index into planes, each (n, d) with
// unit n facing the camera) that scores best among the labels found in its
// (2 radius + 1)^2 neighbourhood of `labels` (its own included): |n . p + d| <=
// tolerance.AtDepth(z) and, where the pixel has a valid normal, normal within max_angle_rad;
// the nearest in units of the tolerance wins (ties: the lower index). 0 where none qualifies.
Image<uint16_t> ReassignToPlanes(Context& context, const NormalMap& normals,
                                 const Image<uint16_t>& labels,
                                 const std::vector<Eigen::Vector4f>& planes,
                                 const DepthTolerance& tolerance, float max_angle_rad,
                                 int radius);

// Stage 7. Full-resolution labels from labels computed at pyramid level `level` (coarse: the
// NormalMap of that level, coarse_labels its size; full pixel (u, v) lies in coarse cell
// (min(u >> level, cw - 1), min(v >> level, ch - 1))). Each full-resolution pixel with a point
// takes the plane that scores best among the labels of the (2 radius + 1)^2 coarse cells around
// its cell, as ReassignToPlanes, with its normal check chosen per pixel: the coarse cell's
// normal within max_angle_rad where the pixel's own normal agrees with it within
// max_disagreement_rad; the pixel's own normal within max_edge_angle_rad where they disagree
// (edges, thin faces) and the coarse cell's curvature (normal w) is at least
// edge_min_curvature; none elsewhere (shaders/common/planes.glsl, RefineNormalCheck).
// Pixel-accurate borders for the cost of one full-resolution pass. level in [0, 4], radius in
// [0, 4], angles in [0, pi], edge_min_curvature >= 0: the fields of RefineParams, whose
// defaults are host/planes/plane_extraction.h's.
struct RefineParams {
  DepthTolerance tolerance;             // a pixel's distance to a candidate plane
  float max_angle_rad = 0.7853982f;     // the checked normal vs a candidate plane (45 deg)
  float max_disagreement_rad = 0.5235988f;  // pixel vs cell normal beyond which it is its own (30)
  float max_edge_angle_rad = 1.0471976f;    // the pixel's own normal vs a plane at edges (60)
  float edge_min_curvature = 0.03f;     // a cell at least this curved straddles an edge
  int radius = 1;                       // coarse cells around a pixel's own that give candidates

  // Empty when every field is in range, else the first broken rule naming the field. The
  // level, a separate argument, is checked by the stage.
  std::string Validate() const;
};

Image<uint16_t> RefinePlaneLabels(Context& context, const NormalMap& full, const NormalMap& coarse,
                                  const Image<uint16_t>& coarse_labels, int level,
                                  const std::vector<Eigen::Vector4f>& planes,
                                  const RefineParams& params);
// The same into *out, reusing its memory (per-frame use); with moments, also the moments of
// the labels it writes (labels 1..planes.size()), equal to AccumulateSegmentMoments(context,
// full, *out, planes.size()) on the same backend, from the same pass over the pixels (on the
// device: the same submit, the labels never leave it).
void RefinePlaneLabels(Context& context, const NormalMap& full, const NormalMap& coarse,
                       const Image<uint16_t>& coarse_labels, int level,
                       const std::vector<Eigen::Vector4f>& planes, const RefineParams& params,
                       Image<uint16_t>* out, std::vector<SegmentMoments>* moments = nullptr);

// Stage 7 from the depth image: full-resolution normals (normal_options) only in `cells`, then
// RefinePlaneLabels with its moments; the same labels and moments as ComputeNormals(...,
// cells, &full) followed by RefinePlaneLabels(..., full, ..., out, moments) on the same
// backend, without the full-resolution normal map: on the CPU each row of normals goes
// straight into the refinement; on the device it is one submit (the depth goes up, the labels
// and moments come back). moments may be null.
void RefinePlaneLabelsFromDepth(Context& context, const DepthImageF32& depth_m,
                                const PinholeIntrinsics& intrinsics,
                                const NormalOptions& normal_options, const NormalCellMask& cells,
                                const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                                int level, const std::vector<Eigen::Vector4f>& planes,
                                const RefineParams& params, Image<uint16_t>* out,
                                std::vector<SegmentMoments>* moments);

// The coarse cells where stage 7 (same coarse map, labels, planes and params) can need a
// full-resolution pixel's own normal: cells with a valid normal, some candidate label, and
// either a curvature of at least edge_min_curvature or a candidate plane that the cell's
// normal does not face within max_angle_rad. Elsewhere a
// pixel's normal cannot change its label (RefineNormalCheck: either no check, or the cell's
// normal, which faces every candidate, so distance alone decides both ways), so normals
// computed only in these cells (ComputeNormals with this as the NormalCellMask) give stage 7
// the same labels for a fraction of the cost. *cells: 1 = needed, coarse size. threads: how many
// CPU threads share the cells.
void RefineNormalCells(const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                       const std::vector<Eigen::Vector4f>& planes, const RefineParams& params,
                       Image<uint8_t>* cells, int threads = 1);

}  // namespace vkslam
