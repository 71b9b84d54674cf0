// Plane extraction from one depth image by clustering normals on the unit sphere.
//
// Pipeline (each pixel stage is a kernels/image/planes.h stage run on the context's backend). Steps
// 2-6 run on a depth pyramid level (cluster_level, default 2: 160x120 for VGA), step 7 and the
// statistics at full resolution:
//  1. normals (kernels/image/normals.h; default 5x5 covariance) at full resolution and on the
//     clustering level (the depth-aware pyramid averages 4x4 pixels: less noise, wider support);
//  2. vote the valid normals into an equal-area spherical histogram; seed at the local maxima
//     of the histogram smoothed over 3x3 bins and climb to the modes of the normals' density
//     by mean-shift on S^2 with a von Mises-Fisher kernel exp(kappa (m . n - 1)); modes
//     closer than mode_merge_angle merge;
//  3. assign each pixel to the nearest mode within mode_angle, vote its offset d = -m . p;
//  4. split each mode by offset: peaks of its 1-D offset histogram separated by at least twice
//     the depth tolerance; assign pixels to the nearest peak within their own tolerance
//     (DepthTolerance: k sigma(z) plus half a disparity-quantisation step, both growing with
//     z^2 on a structured-light sensor, so one far plane stays one class);
//  5. 4-connected components per (mode, offset) class, so coplanar but separate surfaces
//     stay apart;
//  6. least-squares refit of each component (centroid, covariance, smallest eigenvector),
//     reassignment of pixels to the best nearby plane by distance and normal angle, merging of
//     touching planes that one plane explains (union fit), a final refit;
//  7. every full-resolution pixel takes the best plane around its clustering cell
//     (RefinePlaneLabels: distance within the membership tolerance, normal check by the cell's
//     normal, or by the pixel's own at edges; a cell counts as an edge only if its curvature
//     also exceeds what depth noise alone gives a flat patch at its depth, so far noisy walls
//     keep no per-pixel normal holes), so borders are pixel-accurate; planes that meet
//     at full resolution merge, thin segments lying on a larger plane join it (absorb_*),
//     statistics come from the full-resolution points, and planes under min_plane_pixels /
//     min_plane_area_m2 are dropped.
//
// Output: a uint16 label image (0 = no plane; label k is planes[k - 1]; planes sorted by inlier
// count, largest first) and the plane list. Deterministic: the same input gives the same
// result run to run on one backend; the CPU and Vulkan backends agree up to pixels where
// float rounding moves a normal or a distance across a threshold (see the tests).
//
// Errors (vkslam::Error, kInvalidArgument): as ComputeNormals for the depth and intrinsics;
// options out of range (named in the message). An all-invalid image gives no planes, not an
// error.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/image/normals.h"
#include "vkslam/kernels/image/planes.h"

namespace vkslam {

struct PlaneExtractionOptions {
  PlaneExtractionOptions() {
    normals.method = NormalMethod::kCovariance;
    normals.window = 5;
    cluster_normals.method = NormalMethod::kCovariance;
    cluster_normals.window = 5;
  }
  // Full-resolution normals (default: 5x5 covariance): they decide, at each pixel, whether the
  // clustering level's normal applies there (normal_agreement_deg) and, at edges, which face a
  // pixel belongs to (edge_angle_deg). depth_scale, min/max_depth_m and max_depth_jump_ratio
  // here also apply to the clustering level.
  NormalOptions normals;
  // Normals of the clustering level (default: 5x5 covariance); depth_scale, min/max_depth_m,
  // max_depth_jump_ratio and non_finite_depth are taken from `normals`.
  NormalOptions cluster_normals;
  // Pyramid level that the clustering, offset split, components, fits, reassignment and
  // merging run on (0 = full resolution). Level l averages 2^l x 2^l pixels depth-aware
  // (kernels/image/pyramid.h): 4^l times fewer pixels, a flat surface's noise divided by about 2^l,
  // and a normal support of k 2^l pixels, as PCL's normal smoothing size. The final labels are
  // per full-resolution pixel (RefinePlaneLabels) and the plane statistics come from the
  // full-resolution points. In [0, 4]; the NormalMap overload always runs at level 0.
  int cluster_level = 2;
  SphereGrid grid;        // default 64 x 128 bins (about 2.2 degrees each)
  // von Mises-Fisher concentration of the mean-shift kernel (1 / kappa ~ angular variance in
  // rad^2; 300 ~ 3.3 degrees). In [1, 1e6].
  float kappa = 300.f;
  float mode_angle_deg = 15.f;        // pixel normal to its mode, (0, 90]
  float mode_merge_angle_deg = 4.f;   // modes closer than this are one, [0, 90]
  OffsetHistogramRange offsets;
  // Noise model that splits a normal cluster by offset and decides merges (k sigma(z) + half a
  // quantisation step, kernels/image/planes.h). Its a, b, c and step_per_z2 also give the depth
  // noise that step 7's edge test discounts (edge_min_curvature). Rules: DepthTolerance.
  DepthTolerance tolerance;
  // Distance within which a pixel may join a fitted plane (reassignment and full-resolution
  // labelling). The same curve (quantisation step included: a far plane's staircase must stay
  // inside its own band, or it comes out in stripes and holes) with a 1.5 cm floor:
  // Kinect-class sensors add a systematic depth distortion of up to about +-1.5 cm across the
  // image at 1 m on top of the axial noise, so a real desk bends by more than 3 sigma; the
  // offset split keeps the tighter curve.
  DepthTolerance membership = [] {
    DepthTolerance t;
    t.min_m = 0.015f;
    return t;
  }();
  // Reassignment checks a pixel's (clustering) normal against the plane within
  // reassign_angle_deg. At full resolution that normal is used where the pixel's own normal
  // agrees with it within normal_agreement_deg; where they disagree (edges and thin faces,
  // where the clustering normal mixes two surfaces) the pixel's own normal is checked within
  // edge_angle_deg instead, but only in clustering cells whose curvature (the coarse normal's
  // surface variation) is at least edge_min_curvature and at least the curvature that the depth
  // noise of `tolerance` (its sigma and quantisation step) gives a flat patch at the cell's depth
  // on the clustering level, i.e. that straddle an edge; in flat cells a disagreeing pixel
  // normal is noise (far pixels) and distance decides. (Level 0 runs skip the noise part.)
  float reassign_angle_deg = 45.f;    // (0, 90]
  float normal_agreement_deg = 30.f;  // (0, 90]
  float edge_angle_deg = 60.f;        // (0, 90]
  float edge_min_curvature = 0.03f;   // >= 0
  int reassign_radius = 2;          // neighbourhood searched for candidate planes, in pixels
                                    // of the clustering level, [0, 8]
  int reassign_passes = 2;          // each pass can grow a plane by reassign_radius pixels
  // Touching planes merge when their normals are within merge_angle_deg and the plane fitted
  // to their union adds at most merge_tolerance_fraction of the depth tolerance to each part's
  // RMS distance (sqrt(rms_union^2 - rms_own^2)). Runs on the clustering level and again at
  // full resolution (bridging gaps of up to 2 unlabelled pixels).
  float merge_angle_deg = 20.f;           // [0, 90]
  float merge_tolerance_fraction = 0.5f;  // >= 0
  // At full resolution a touching segment with at most absorb_max_fraction of a plane's pixels,
  // its normal within merge_angle_deg and its points within absorb_distance_m (RMS) of that
  // plane joins it: papers, mats and thin objects lying on a desk or floor (PCL's
  // OrganizedMultiPlaneSegmentation keeps them in by its 2 cm distance threshold). 0 disables.
  double absorb_distance_m = 0.015;  // >= 0
  double absorb_max_fraction = 0.5;  // [0, 1]
  int min_plane_pixels = 800;       // >= 3
  double min_plane_area_m2 = 0.0;   // >= 0

  // Empty when every field is in range, else the first broken rule naming the field (nested
  // ones as "normals.window", "tolerance.min_m", ...). cluster_normals is checked with the
  // depth fields it takes from `normals`.
  std::string Validate() const;
};

struct Plane {
  uint16_t label = 0;                               // in the label image
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, facing the camera
  double offset_m = 0.0;                            // d in n . x + d = 0 (>= 0: facing)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  int64_t inliers = 0;                              // pixels labelled with this plane
  double rms_m = 0.0;                               // RMS point-to-plane distance
  double area_m2 = 0.0;                             // sum of the pixels' footprints on the plane
  // First-order covariance of (nx, ny, nz, d) from the fit's residuals (Weingarten et al.
  // 2004): sigma^2 (e1 e1^T / l1 + e2 e2^T / l2) for n, sigma^2 / N + c^T C_n c for d.
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  int u_min = 0, v_min = 0, u_max = -1, v_max = -1;  // image bounding box, inclusive
};

struct PlaneSegmentation {
  Image<uint16_t> labels;
  std::vector<Plane> planes;
  std::vector<Eigen::Vector3f> normal_modes;            // step 2's modes
  std::vector<std::pair<std::string, double>> stage_ms;  // wall time per step
};

PlaneSegmentation ExtractPlanes(Context& context, const DepthImageU16& depth,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options = {});
PlaneSegmentation ExtractPlanes(Context& context, const DepthImageF32& depth_m,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options = {});
// From a normal map already computed (options.normals, cluster_normals and cluster_level are
// ignored: everything runs on this map).
PlaneSegmentation ExtractPlanes(Context& context, const NormalMap& normals,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options = {});

// The same pipeline for a stream of frames: keeps its full-resolution and clustering-level
// buffers between calls, so a frame allocates (and page-faults) nothing of image size. The
// recommended per-frame call; results equal ExtractPlanes'. Not thread-safe: one per thread.
class PlaneExtractor {
 public:
  // Throws as ExtractPlanes for bad options or intrinsics.
  PlaneExtractor(Context& context, const PinholeIntrinsics& intrinsics,
                 const PlaneExtractionOptions& options = {});
  void Extract(const DepthImageU16& depth, PlaneSegmentation* out);
  void Extract(const DepthImageF32& depth_m, PlaneSegmentation* out);

 private:
  // Extract on a depth image already checked (or converted from 16 bits, so it cannot hold
  // negative or non-finite values).
  void ExtractChecked(const DepthImageF32& depth_m, PlaneSegmentation* out);
  Context& context_;
  PinholeIntrinsics intrinsics_;
  PlaneExtractionOptions options_;
  DepthImageF32 depth_m_;
  std::vector<DepthImageF32> pyramid_;
  NormalMap full_, coarse_;
  NormalCellMask full_mask_;  // the coarse cells that get full-resolution normals
  ModeAssignment assigned_;
  Image<uint16_t> refined_;
};

// Step 2 alone: the modes of a spherical histogram, strongest first. The seeds climb on
// `threads` OpenMP threads; the result does not depend on their number.
std::vector<Eigen::Vector3f> FindSphereModes(const std::vector<uint32_t>& counts,
                                             const SphereGrid& grid, float kappa,
                                             float merge_angle_rad, int64_t min_support,
                                             float support_angle_rad, int threads = 1);

// Step 4's peak search for one mode's offset histogram (counts and depth sums in cm, as
// ModeAssignment): bins in decreasing count become peaks unless they lie within twice the
// depth tolerance (at the bin's mean depth) of an earlier candidate; a peak is kept, at the
// mean offset of its window, if its window holds at least min_support pixels.
std::vector<float> FindOffsetPeaks(const uint32_t* counts, const uint32_t* depth_cm,
                                   const OffsetHistogramRange& range,
                                   const DepthTolerance& tolerance, int64_t min_support);

}  // namespace vkslam
