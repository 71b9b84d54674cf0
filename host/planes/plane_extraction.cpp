// The plane-extraction pipeline of plane_extraction.h: kernels/image/planes.h stages for the pixel
// work and the small host steps between them, chained here. Those steps live beside it: the mode
// and offset-peak searches in plane_modes.cpp, the plane fits and merging in plane_fitting.cpp.
#include "vkslam/host/planes/plane_extraction.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/planes/plane_fitting_internal.h"
#include "vkslam/kernels/image/pyramid.h"

namespace vkslam {
namespace {

using internal::Fit;
using internal::FitCache;
using internal::kDegToRad;
using internal::KeepFits;
using internal::MergePlanes;
using internal::PlaneVectors;
using internal::Relabel;

// Step 7 picks each full-resolution pixel's plane among those of the 3x3 coarse cells around it.
constexpr int kRefineRadius = 1;

class StageClock {
 public:
  explicit StageClock(PlaneSegmentation* out) : out_(out), start_(Now()) {}
  void Lap(const char* name) {
    const double now = Now();
    out_->stage_ms.emplace_back(name, now - start_);
    start_ = now;
  }

 private:
  static double Now() {
    return std::chrono::duration<double, std::milli>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  PlaneSegmentation* out_;
  double start_;
};

// Step 7 and the full-resolution moments, asked for once the coarse labels and their planes are
// known (so that full-resolution normals need only be computed where step 7 reads them): the
// full-resolution labels into *labels, their moments into *moments.
using RefineStep = std::function<void(
    const Image<uint16_t>& coarse_labels, const std::vector<Eigen::Vector4f>& planes,
    Image<uint16_t>* labels, std::vector<SegmentMoments>* moments)>;

// The pipeline after step 1, for a width x height frame. Steps 2-6 run on `coarse`, the points
// and normals of pyramid level `level` (16x fewer pixels at level 2, and normals averaged over a
// wider support); step 7 (`refine`) labels the full-resolution pixels from them, and the
// statistics come from the full-resolution points. With level 0, coarse is the full map.
// `assigned` is kept between frames by a PlaneExtractor.
void Extract(Context& context, int width, int height, const RefineStep& refine,
             const NormalMap& coarse, int level, const PinholeIntrinsics& intrinsics,
             const PlaneExtractionOptions& o, ModeAssignment* assigned_scratch,
             Image<uint16_t>* refined, PlaneSegmentation* result) {
  PlaneSegmentation& out = *result;
  StageClock clock(&out);
  out.labels.width = width;
  out.labels.height = height;
  out.labels.data.resize(size_t(width) * size_t(height));  // all written at the end
  // Pixel counts at the clustering level: a coarse pixel stands for 4^level full ones.
  const int64_t per_coarse = int64_t(1) << (2 * level);
  const int64_t min_coarse = std::max<int64_t>(3, o.min_plane_pixels / per_coarse);

  const std::vector<uint32_t> votes = VoteNormalSphere(context, coarse, o.grid);
  const float mode_angle = float(o.mode_angle_deg * kDegToRad);
  out.normal_modes =
      FindSphereModes(votes, o.grid, o.kappa, float(o.mode_merge_angle_deg * kDegToRad), min_coarse,
                      mode_angle, context.cpu_threads());
  clock.Lap("sphere modes");
  if (out.normal_modes.empty()) {
    std::fill(out.labels.data.begin(), out.labels.data.end(), uint16_t(0));
    return;
  }

  AssignNormalModes(context, coarse, out.normal_modes, mode_angle, o.offsets, assigned_scratch);
  const ModeAssignment& assigned = *assigned_scratch;
  std::vector<OffsetPeak> peaks;
  for (size_t k = 0; k < out.normal_modes.size(); ++k) {
    const size_t first = k * size_t(o.offsets.bins);
    for (float d : FindOffsetPeaks(assigned.offset_counts.data() + first,
                                   assigned.offset_depth_cm.data() + first, o.offsets,
                                   o.tolerance, std::max<int64_t>(3, min_coarse / 2))) {
      if (peaks.size() < size_t(kMaxOffsetPeaks)) peaks.push_back({int(k) + 1, d});
    }
  }
  clock.Lap("offset peaks");
  const Image<uint16_t> classes =
      AssignOffsetClasses(context, coarse, assigned.mode, out.normal_modes, peaks, o.tolerance);
  const ComponentLabels components = LabelConnectedComponents(context, classes);
  clock.Lap("components");

  // Fit every component big enough to carry a plane estimate; small pieces are left to the
  // reassignment, which gives their pixels to a neighbouring plane or to none.
  std::vector<uint16_t> relabel;
  std::vector<Fit> fits = KeepFits(
      AccumulateSegmentMoments(context, coarse, components.labels, components.count),
      std::max<int64_t>(4, o.min_plane_pixels / 8 / per_coarse), &relabel);
  Image<uint16_t> labels = Relabel(components.labels, relabel);
  clock.Lap("fit");
  const float reassign_angle = float(o.reassign_angle_deg * kDegToRad);
  // Reassignment passes, then the planes refitted and those left without pixels dropped;
  // returns the kept planes' moments by their (new) label.
  auto reassign = [&](int passes) {
    for (int pass = 0; pass < passes; ++pass) {
      labels = ReassignToPlanes(context, coarse, labels, PlaneVectors(fits), o.membership,
                                reassign_angle, o.reassign_radius);
    }
    std::vector<SegmentMoments> kept;
    fits = KeepFits(AccumulateSegmentMoments(context, coarse, labels, int(fits.size())), 3,
                    &relabel, nullptr, &kept);
    labels = Relabel(labels, relabel);
    return kept;
  };
  std::vector<SegmentMoments> coarse_moments = reassign(o.reassign_passes);
  clock.Lap("fit and reassign");

  // Merge touching planes that are one, refit the unions, claim pixels once more.
  FitCache coarse_fits(coarse_moments.size());
  for (size_t k = 1; k <= fits.size(); ++k) coarse_fits.Set(k, fits[k - 1]);
  labels = Relabel(labels, MergePlanes(labels, 1, false, o, 1, &coarse_moments, &coarse_fits));
  fits = KeepFits(coarse_moments, 3, &relabel, &coarse_fits);
  labels = Relabel(labels, relabel);
  reassign(1);
  clock.Lap("merge");

  // Step 7: every full-resolution pixel picks among the planes around its coarse cell; the
  // full-resolution moments come from the same pass (and, on the device, the same submit).
  std::vector<SegmentMoments> moments;
  refine(labels, PlaneVectors(fits), refined, &moments);
  const Image<uint16_t>& full_labels = *refined;
  clock.Lap("refine");

  // Final statistics from the full-resolution points; drop small planes; number by size,
  // largest first.
  // Planes that only meet at full resolution (across a coarse cell), or whose full-resolution
  // fits agree better than their coarse ones, merge here; the unions' moments are sums.
  FitCache full_fits(moments.size());
  const std::vector<uint16_t> full_merge =
      MergePlanes(full_labels, 2, true, o, context.cpu_threads(), &moments, &full_fits);
  std::vector<Fit> final_fits(fits.size() + 1);
  for (size_t k = 1; k <= fits.size(); ++k) final_fits[k] = full_fits.Of(moments, k);
  // A pixel's footprint on its plane is z^3 / (fx fy d) (solid angle times range^2 over the
  // cosine of the incidence angle), summed as SegmentMoments::sum_z_cubed.
  std::vector<double> area(fits.size() + 1, 0.0);
  const double inv_fxfy = 1.0 / (double(intrinsics.fx) * double(intrinsics.fy));
  for (size_t k = 1; k <= fits.size(); ++k) {
    area[k] = moments[k].sum_z_cubed * inv_fxfy / std::max(final_fits[k].offset, 1e-3);
  }
  std::vector<uint16_t> order;
  for (size_t k = 1; k <= fits.size(); ++k) {
    if (final_fits[k].count >= o.min_plane_pixels && area[k] >= o.min_plane_area_m2) {
      order.push_back(uint16_t(k));
    }
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint16_t a, uint16_t b) { return moments[a].count > moments[b].count; });
  std::vector<uint16_t> final_label(fits.size() + 1, 0);
  for (size_t r = 0; r < order.size(); ++r) {
    const uint16_t k = order[r];
    final_label[k] = uint16_t(r + 1);
    const Fit& f = final_fits[k];
    Plane p;
    p.label = uint16_t(r + 1);
    p.normal = f.normal;
    p.offset_m = f.offset;
    p.centroid = f.centroid;
    p.inliers = moments[k].count;
    p.rms_m = f.rms;
    p.area_m2 = area[k];
    p.covariance = f.covariance;
    p.u_min = moments[k].u_min, p.v_min = moments[k].v_min;
    p.u_max = moments[k].u_max, p.v_max = moments[k].v_max;
    out.planes.push_back(p);
  }
  // One table from refined label to final label, applied on all threads.
  std::vector<uint16_t> to_final(full_merge.size());
  for (size_t k = 0; k < full_merge.size(); ++k) to_final[k] = final_label[full_merge[k]];
  const int64_t pixels = int64_t(full_labels.data.size());
#pragma omp parallel for num_threads(context.cpu_threads()) schedule(static)
  for (int64_t i = 0; i < pixels; ++i) {
    out.labels.data[size_t(i)] = to_final[full_labels.data[size_t(i)]];
  }
  clock.Lap("statistics");
}

// The curvature (surface variation l0 / (l0 + l1 + l2) of the covariance window) that depth noise
// alone gives a flat patch on the clustering level at depth z: the normal-direction variance
// s_n^2 over the in-plane spread of a k x k window of pixel spacing p = 2^level z / f, each axis
// p^2 (k^2 - 1) / 12, so about 6 s_n^2 / (p^2 (k^2 - 1)). s_n^2 = sigma(z)^2 / 4^level (the
// pyramid averages the noise) + step(z)^2 / 12 (a quantisation staircase is spatially
// correlated: averaging does not remove it). Far and quantised (Kinect v1 past ~4 m: 0.09 at
// 5 m), it exceeds edge_min_curvature on flat walls, which then look like edges.
//
// Step 7's edge test asks whether a clustering cell's curvature (at least edge_min_curvature)
// says it straddles an edge; a curvature below the noise's says nothing of the kind, so it is
// set to 0: a flat far wall keeps its cells' normal check (or none) instead of its noisy
// per-pixel normals, which left it full of holes. Where the noise's curvature is below
// edge_min_curvature (near range) nothing changes. Runs after steps 2-6, which read the
// curvature as it was; step 7 only compares it. One serial pass without divisions
// (w z^2 < K (...)): 19200 cells at level 2 for VGA, less than a thread team's start-up.
void DiscountNoiseCurvature(const PlaneExtractionOptions& o, const PinholeIntrinsics& k, int level,
                            NormalMap* coarse) {
  const DepthTolerance& t = o.tolerance;
  const float focal = 0.5f * (k.fx + k.fy);
  const int window = o.cluster_normals.window;
  const float inv_cells = 1.f / float(1 << (2 * level));  // 1 / 4^level
  const float scale = 6.f * focal * focal * inv_cells / float(window * window - 1);
  const float step2_12 = t.step_per_z2 * t.step_per_z2 / 12.f;
  for (size_t i = 0; i < coarse->normals.size(); ++i) {
    float& w = coarse->normals[i].w();
    if (!coarse->valid[i] || w == 0.f) continue;
    const float z = coarse->points[i].z(), z2 = z * z, dz = z - t.c;
    const float sigma = t.a + t.b * dz * dz;
    const float var_n = sigma * sigma * inv_cells + step2_12 * z2 * z2;
    if (w * z2 < scale * var_n) w = 0.f;
  }
}

// Step 7's thresholds from the pipeline's options.
RefineParams RefineParamsOf(const PlaneExtractionOptions& o) {
  RefineParams p;
  p.tolerance = o.membership;
  p.max_angle_rad = float(o.reassign_angle_deg * kDegToRad);
  p.max_disagreement_rad = float(o.normal_agreement_deg * kDegToRad);
  p.max_edge_angle_rad = float(o.edge_angle_deg * kDegToRad);
  p.edge_min_curvature = o.edge_min_curvature;
  p.radius = kRefineRadius;
  return p;
}

// Step 7 on a full-resolution map that is also the clustering map (level 0).
RefineStep RefineOn(Context& context, const NormalMap& map, const PlaneExtractionOptions& o) {
  return [&context, &map, &o](const Image<uint16_t>& coarse_labels,
                              const std::vector<Eigen::Vector4f>& planes, Image<uint16_t>* labels,
                              std::vector<SegmentMoments>* moments) {
    RefinePlaneLabels(context, map, map, coarse_labels, 0, planes, RefineParamsOf(o), labels,
                      moments);
  };
}

}  // namespace

std::string PlaneExtractionOptions::Validate() const {
  // The clustering level's normals take their depth fields from `normals` (ExtractChecked).
  NormalOptions coarse = cluster_normals;
  coarse.depth_scale = normals.depth_scale;
  coarse.min_depth_m = normals.min_depth_m;
  coarse.max_depth_m = normals.max_depth_m;
  coarse.max_depth_jump_ratio = normals.max_depth_jump_ratio;
  coarse.non_finite_depth = NonFiniteDepth::kTreatAsInvalid;
  return FieldCheck("PlaneExtractionOptions")
      .Nested("normals", normals.Validate())
      .Nested("cluster_normals", coarse.Validate())
      .InRange("cluster_level", cluster_level, 0, 4)
      .Nested("grid", grid.Validate())
      .Rule(kappa >= 1.f && kappa <= 1e6f, "kappa", kappa, "must be in [1, 1e6]")
      .InHalfOpenAbove("mode_angle_deg", mode_angle_deg, 0.0, 90.0)
      .InClosed("mode_merge_angle_deg", mode_merge_angle_deg, 0.0, 90.0)
      .Nested("offsets", offsets.Validate())
      .Nested("tolerance", tolerance.Validate())
      .Nested("membership", membership.Validate())
      .InHalfOpenAbove("reassign_angle_deg", reassign_angle_deg, 0.0, 90.0)
      .InHalfOpenAbove("normal_agreement_deg", normal_agreement_deg, 0.0, 90.0)
      .InHalfOpenAbove("edge_angle_deg", edge_angle_deg, 0.0, 90.0)
      .Rule(edge_min_curvature >= 0.f, "edge_min_curvature", edge_min_curvature, "must be >= 0")
      .InRange("reassign_radius", reassign_radius, 0, 8)
      .InRange("reassign_passes", reassign_passes, 0, 16)
      .InClosed("merge_angle_deg", merge_angle_deg, 0.0, 90.0)
      .NonNegative("merge_tolerance_fraction", merge_tolerance_fraction)
      .NonNegative("absorb_distance_m", absorb_distance_m)
      .InClosed("absorb_max_fraction", absorb_max_fraction, 0.0, 1.0)
      .Rule(min_plane_pixels >= 3, "min_plane_pixels", std::to_string(min_plane_pixels),
            "must be >= 3")
      .NonNegative("min_plane_area_m2", min_plane_area_m2)
      .problem();
}

PlaneSegmentation ExtractPlanes(Context& context, const NormalMap& normals,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  ThrowIfInvalid(options.Validate());
  intrinsics.Validate();
  PlaneSegmentation out;
  ModeAssignment assigned;
  Image<uint16_t> refined;
  Extract(context, normals.width, normals.height, RefineOn(context, normals, options), normals,
          0, intrinsics, options, &assigned, &refined, &out);
  return out;
}

PlaneExtractor::PlaneExtractor(Context& context, const PinholeIntrinsics& intrinsics,
                               const PlaneExtractionOptions& options)
    : context_(context), intrinsics_(intrinsics), options_(options) {
  ThrowIfInvalid(options_.Validate());
  intrinsics_.Validate();
}

void PlaneExtractor::Extract(const DepthImageF32& depth_m, PlaneSegmentation* out) {
  CheckDepthImage(depth_m, options_.normals.non_finite_depth,
                  context_.backend() == Backend::kCpu ? context_.cpu_threads() : 1);
  ExtractChecked(depth_m, out);
}

void PlaneExtractor::ExtractChecked(const DepthImageF32& depth_m, PlaneSegmentation* out) {
  out->planes.clear();
  out->normal_modes.clear();
  out->stage_ms.clear();
  StageClock clock(out);
  // Tiny images get fewer levels (a level is at least 2x2 pixels here).
  int level = options_.cluster_level;
  while (level > 0 && std::min(depth_m.width, depth_m.height) < (2 << level)) --level;
  if (level == 0) {
    ComputeNormals(context_, depth_m, intrinsics_, options_.normals, &full_);
    clock.Lap("normals");
    vkslam::Extract(context_, depth_m.width, depth_m.height, RefineOn(context_, full_, options_),
                    full_, 0, intrinsics_, options_, &assigned_, &refined_, out);
    return;
  }
  NormalOptions coarse_options = options_.cluster_normals;
  coarse_options.depth_scale = options_.normals.depth_scale;
  coarse_options.min_depth_m = options_.normals.min_depth_m;
  coarse_options.max_depth_m = options_.normals.max_depth_m;
  coarse_options.max_depth_jump_ratio = options_.normals.max_depth_jump_ratio;
  coarse_options.non_finite_depth = NonFiniteDepth::kTreatAsInvalid;  // checked above
  BuildDepthPyramid(context_, depth_m, {level + 1, options_.normals.max_depth_jump_ratio},
                    &pyramid_);
  ComputeNormals(context_, pyramid_.back(), intrinsics_.AtLevel(level), coarse_options, &coarse_);
  clock.Lap("cluster normals");
  // Full-resolution normals only in the coarse cells where step 7 reads them (about a sixth of
  // a TUM frame's); the other pixels get their points. The labels are the same as with
  // normals everywhere (kernels/image/planes.h, RefineNormalCells). No full-resolution normal map
  // is kept: RefinePlaneLabelsFromDepth refines each row as its normals are computed (on the
  // device: in one submit).
  const RefineStep from_depth = [&](const Image<uint16_t>& coarse_labels,
                                    const std::vector<Eigen::Vector4f>& planes,
                                    Image<uint16_t>* labels, std::vector<SegmentMoments>* moments) {
    const RefineParams params = RefineParamsOf(options_);
    DiscountNoiseCurvature(options_, intrinsics_, level, &coarse_);
    full_mask_.level = level;
    RefineNormalCells(coarse_, coarse_labels, planes, params, &full_mask_.cells,
                      context_.cpu_threads());
    RefinePlaneLabelsFromDepth(context_, depth_m, intrinsics_, options_.normals, full_mask_,
                               coarse_, coarse_labels, level, planes, params, labels, moments);
  };
  vkslam::Extract(context_, depth_m.width, depth_m.height, from_depth, coarse_, level,
                  intrinsics_, options_, &assigned_, &refined_, out);
}

void PlaneExtractor::Extract(const DepthImageU16& depth, PlaneSegmentation* out) {
  if (depth.width <= 0 || depth.height <= 0 ||
      depth.data.size() != size_t(depth.width) * size_t(depth.height)) {
    ThrowInvalidArgument("ExtractPlanes: depth image " + std::to_string(depth.width) + "x" +
                         std::to_string(depth.height) + " with " +
                         std::to_string(depth.data.size()) + " pixels");
  }
  depth_m_.width = depth.width;
  depth_m_.height = depth.height;
  depth_m_.data.resize(depth.data.size());
  const float inv_scale = 1.f / options_.normals.depth_scale;
  const int64_t n = int64_t(depth.data.size());
#pragma omp parallel for num_threads(context_.cpu_threads()) schedule(static)
  for (int64_t i = 0; i < n; ++i)
    depth_m_.data[size_t(i)] = float(depth.data[size_t(i)]) * inv_scale;
  // 16-bit depths times a finite scale are finite and not negative: nothing to check.
  if (std::isfinite(65535.f * inv_scale)) {
    ExtractChecked(depth_m_, out);
  } else {
    Extract(depth_m_, out);
  }
}

PlaneSegmentation ExtractPlanes(Context& context, const DepthImageF32& depth_m,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  PlaneSegmentation out;
  PlaneExtractor(context, intrinsics, options).Extract(depth_m, &out);
  return out;
}

PlaneSegmentation ExtractPlanes(Context& context, const DepthImageU16& depth,
                                const PinholeIntrinsics& intrinsics,
                                const PlaneExtractionOptions& options) {
  PlaneSegmentation out;
  PlaneExtractor(context, intrinsics, options).Extract(depth, &out);
  return out;
}

}  // namespace vkslam
