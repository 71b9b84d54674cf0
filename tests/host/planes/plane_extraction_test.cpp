// ExtractPlanes end to end: synthetic ground truth (Embree scenes with Kinect noise), CPU vs
// Vulkan agreement of whole segmentations, bad input and degenerate frames.
#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "vkslam/host/io/image_io.h"
#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using testing::BackendTest;
using testing::ParityTest;

constexpr double kRadToDeg = 180.0 / M_PI;

// A room corner with objects, everything planar 1.5-2.8 m from the camera, each ground-truth
// plane seen as one connected region.
SyntheticScene CornerScene() {
  SyntheticScene scene;
  scene.AddRoom({0, 0, 1.25}, {1.6, 1.6, 1.25});
  scene.AddBox({0.6, 0.9, 0.25}, {0.3, 0.25, 0.25});
  scene.AddTiltedSlab({-0.3, 0.9, 0.7}, {0.35, 0.25, 0.02}, 0.35, 0.2);
  scene.AddStaircase(Eigen::Isometry3d(Eigen::Translation3d(-1.2, -0.6, 0.0)), 3, 0.18, 0.3, 0.8);
  return scene;
}

RenderedFrame RenderCorner(DepthNoise noise) {
  RenderOptions o;
  o.depth_noise = noise;
  return Render(CornerScene(), LookAt({-0.6, -1.2, 1.5}, {0.6, 1.0, 0.5}), TumFreiburg1Intrinsics(),
                o);
}

struct PlaneScore {
  uint16_t gt = 0;
  int64_t gt_pixels = 0;
  double iou = 0;
  double normal_error_deg = 180;
  double distance_m = 0;  // from the camera to the plane
};

// For each ground-truth plane with at least min_pixels measured pixels: the best IoU of one
// predicted label and that label's normal error against the true camera-frame normal.
std::vector<PlaneScore> ScorePlanes(const RenderedFrame& f, const PlaneSegmentation& s,
                                    int64_t min_pixels) {
  std::map<int, int64_t> gt, pred;
  std::map<std::pair<int, int>, int64_t> both;
  std::map<int, Eigen::Vector3d> gt_normal;
  std::map<int, double> gt_distance;
  for (size_t i = 0; i < f.plane_id.data.size(); ++i) {
    const int g = f.depth.data[i] != 0 ? f.plane_id.data[i] : 0;
    const int p = s.labels.data[i];
    if (g != 0) {
      ++gt[g];
      gt_normal[g] = f.normals_true.data[i].head<3>().cast<double>();
    }
    if (p != 0) ++pred[p];
    if (g != 0 && p != 0) ++both[{g, p}];
  }
  const SyntheticScene scene = CornerScene();
  std::vector<PlaneScore> out;
  for (const auto& [g, count] : gt) {
    if (count < min_pixels) continue;
    PlaneScore score;
    score.gt = uint16_t(g);
    score.gt_pixels = count;
    int best_label = 0;
    for (const auto& [key, n] : both) {
      if (key.first != g) continue;
      const double iou = double(n) / double(count + pred[key.second] - n);
      if (iou > score.iou) score.iou = iou, best_label = key.second;
    }
    if (best_label != 0) {
      const Eigen::Vector3d n = s.planes[best_label - 1].normal;
      score.normal_error_deg = std::acos(std::min(1.0, std::abs(n.dot(gt_normal[g])))) * kRadToDeg;
    }
    // Camera-frame distance to the ground-truth plane: |n_c . 0 + d_c|.
    const GroundTruthPlane& plane = scene.plane(uint16_t(g));
    score.distance_m = std::abs(plane.normal.dot(f.T_world_camera.translation()) + plane.offset);
    out.push_back(score);
  }
  return out;
}

class PlaneExtractionTest : public BackendTest {};

TEST_P(PlaneExtractionTest, SyntheticCornerWithKinectNoise) {
  const RenderedFrame f = RenderCorner(DepthNoise::kKinect);
  const PlaneSegmentation s = ExtractPlanes(context(), f.depth, f.intrinsics);
  const std::vector<PlaneScore> scores = ScorePlanes(f, s, 3000);
  ASSERT_GE(scores.size(), 6u) << "the scene shows at least six planes of >= 3000 pixels";
  for (const PlaneScore& p : scores) {
    std::cout << "[planes] gt " << p.gt << " (" << p.gt_pixels << " px, " << p.distance_m
              << " m): IoU " << p.iou << ", normal error " << p.normal_error_deg << " deg\n";
    // The bar: IoU >= 0.95 for every plane, small faces (box sides, the slab) included.
    EXPECT_GE(p.iou, 0.95) << "ground-truth plane " << p.gt;
    EXPECT_LE(p.normal_error_deg, 1.0) << "ground-truth plane " << p.gt;
  }
  for (const Plane& p : s.planes) {
    EXPECT_NEAR(p.normal.norm(), 1.0, 1e-9);
    EXPECT_LE(p.normal.dot(p.centroid), 0.0) << "normals face the camera";
    EXPECT_NEAR(p.offset_m, -p.normal.dot(p.centroid), 1e-9);
    EXPECT_GE(p.inliers, PlaneExtractionOptions().min_plane_pixels);
    EXPECT_GT(p.area_m2, 0.0);
    EXPECT_LE(p.u_min, p.u_max);
    EXPECT_TRUE(p.covariance.allFinite());
    EXPECT_GE(p.covariance(3, 3), 0.0);
  }
}

TEST_P(PlaneExtractionTest, LabelsMatchThePlaneList) {
  const RenderedFrame f = RenderCorner(DepthNoise::kNone);
  const PlaneSegmentation s = ExtractPlanes(context(), f.depth, f.intrinsics);
  ASSERT_FALSE(s.planes.empty());
  for (const Plane& p : s.planes) {
    std::cout << "[planes] " << p.label << ": n " << p.normal.transpose() << " d " << p.offset_m
              << " inliers " << p.inliers << " rms " << p.rms_m << " bbox " << p.u_min << ","
              << p.v_min << "-" << p.u_max << "," << p.v_max << "\n";
  }
  std::vector<int64_t> counts(s.planes.size() + 1, 0);
  for (uint16_t l : s.labels.data) {
    ASSERT_LE(l, s.planes.size());
    ++counts[l];
  }
  for (size_t k = 0; k < s.planes.size(); ++k) {
    EXPECT_EQ(s.planes[k].label, k + 1);
    EXPECT_EQ(s.planes[k].inliers, counts[k + 1]);
    if (k > 0) EXPECT_GE(s.planes[k - 1].inliers, s.planes[k].inliers) << "largest first";
    // Noiseless planes fit to quantisation; the slab's top also takes a strip of its 2 cm
    // thick sides (measured rms 2.8 mm), hence the bound.
    EXPECT_LT(s.planes[k].rms_m, 0.004);
  }
}

TEST_P(PlaneExtractionTest, DegenerateFrames) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  // All invalid: no planes, all labels 0.
  const PlaneSegmentation none = ExtractPlanes(context(), DepthImageU16(640, 480, 0), k);
  EXPECT_TRUE(none.planes.empty());
  for (uint16_t l : none.labels.data) ASSERT_EQ(l, 0);
  // One plane filling the image: one plane, every pixel with depth in it.
  const DepthImageF32 wall = testing::RenderPlane(640, 480, k, Eigen::Vector3f(-0.2f, 0.1f, 1.f).normalized(), 1.8f);
  const PlaneSegmentation one = ExtractPlanes(context(), wall, k);
  ASSERT_EQ(one.planes.size(), 1u);
  EXPECT_GE(one.planes[0].inliers, int64_t(0.96 * 640 * 480));
  // A sphere only: within the sensor tolerance (about 1 cm at 1.2 m) a cap of a big sphere is
  // a plane, so small planes appear; none may take a large part of the sphere.
  const DepthImageF32 ball = testing::RenderSphere(640, 480, k, Eigen::Vector3f(0, 0, 2.f), 0.8f);
  int64_t ball_pixels = 0;
  for (float z : ball.data) ball_pixels += z > 0.f;
  for (const Plane& p : ExtractPlanes(context(), ball, k).planes) {
    std::cout << "[planes] sphere patch: " << p.inliers << " of " << ball_pixels << " px\n";
    EXPECT_LT(p.inliers, ball_pixels / 10);
  }
  // 1x1 and tiny images: defined, empty results.
  EXPECT_TRUE(ExtractPlanes(context(), DepthImageU16(1, 1, 5000), k).planes.empty());
  EXPECT_TRUE(ExtractPlanes(context(), DepthImageU16(3, 2, 5000), k).planes.empty());
}

TEST_P(PlaneExtractionTest, ExtractorReusedAcrossFramesMatchesOneShotCalls) {
  // A PlaneExtractor keeps its buffers between frames; frames of other sizes and a repeated
  // frame must give exactly what a fresh ExtractPlanes call gives.
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const std::vector<std::string> paths = testing::BundledTumDepthFrames();
  ASSERT_GE(paths.size(), 2u);
  const DepthImageU16 a = ReadDepthPng(paths[0]), b = ReadDepthPng(paths[1]);
  DepthImageU16 small(320, 240, 0);  // the top-left quarter of a
  for (int v = 0; v < 240; ++v) {
    for (int u = 0; u < 320; ++u) small.data[size_t(v) * 320 + u] = a.data[size_t(v) * 640 + u];
  }
  PlaneExtractor extractor(context(), k);
  PlaneSegmentation out;
  for (const DepthImageU16* frame : std::vector<const DepthImageU16*>{&a, &b, &small, &a}) {
    extractor.Extract(*frame, &out);
    const PlaneSegmentation fresh = ExtractPlanes(context(), *frame, k);
    ASSERT_EQ(out.labels.width, frame->width);
    EXPECT_EQ(out.labels.data, fresh.labels.data);
    ASSERT_EQ(out.planes.size(), fresh.planes.size());
    for (size_t i = 0; i < out.planes.size(); ++i) {
      EXPECT_EQ(out.planes[i].inliers, fresh.planes[i].inliers);
      EXPECT_EQ(out.planes[i].normal, fresh.planes[i].normal);
    }
  }
}

TEST(PlaneSphereModes, FindsTheClustersAndIgnoresTheThreadCount) {
  // Three clusters of normals (two strong, one below the support bar) voted into the grid: the
  // two strong ones come back, strongest first, within a bin of their true direction, and the
  // answer is the same on 1 and 2 threads.
  const SphereGrid grid;
  std::vector<uint32_t> counts(size_t(grid.bins()), 0u);
  const Eigen::Vector3f a = Eigen::Vector3f(0.f, -1.f, -0.3f).normalized();  // a floor
  const Eigen::Vector3f b = Eigen::Vector3f(0.7f, 0.f, -1.f).normalized();   // a wall
  const Eigen::Vector3f c = Eigen::Vector3f(-0.5f, 0.5f, -1.f).normalized(); // too few votes
  uint32_t state = 12345;
  auto jitter = [&] {  // a small deterministic perturbation (LCG), about +-2 degrees
    state = state * 1664525u + 1013904223u;
    return (float(state >> 8) / float(1u << 24) - 0.5f) * 0.07f;
  };
  for (const auto& [n, votes] : {std::pair<Eigen::Vector3f, int>{a, 6000}, {b, 3000}, {c, 20}}) {
    for (int i = 0; i < votes; ++i) {
      const Eigen::Vector3f v = (n + Eigen::Vector3f(jitter(), jitter(), jitter())).normalized();
      ++counts[size_t(SphereBinOf(grid, v))];
    }
  }
  const float deg = float(M_PI / 180.0);
  const std::vector<Eigen::Vector3f> one = FindSphereModes(counts, grid, 300.f, 4 * deg, 100, 15 * deg, 1);
  const std::vector<Eigen::Vector3f> two = FindSphereModes(counts, grid, 300.f, 4 * deg, 100, 15 * deg, 2);
  ASSERT_EQ(one.size(), 2u);
  EXPECT_EQ(one, two);
  EXPECT_GT(one[0].dot(a), std::cos(2.5f * deg));
  EXPECT_GT(one[1].dot(b), std::cos(2.5f * deg));
  EXPECT_THROW(FindSphereModes(std::vector<uint32_t>(10, 0u), grid, 300.f, 0.1f, 10, 0.2f), Error);
}

TEST_P(PlaneExtractionTest, BadInputIsRefused) {
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const DepthImageU16 depth(64, 48, 5000);
  auto expect_invalid = [&](const PlaneExtractionOptions& o, const char* what) {
    try {
      ExtractPlanes(context(), depth, k, o);
      ADD_FAILURE() << "no error for " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << what;
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  PlaneExtractionOptions o;
  o.kappa = 0;
  expect_invalid(o, "kappa");
  o = {};
  o.kappa = 1e9f;
  expect_invalid(o, "kappa");
  o = {};
  o.mode_angle_deg = 0;
  expect_invalid(o, "mode_angle_deg");
  o = {};
  o.min_plane_pixels = 0;
  expect_invalid(o, "min_plane_pixels");
  o = {};
  o.cluster_level = 7;
  expect_invalid(o, "cluster_level");
  o = {};
  o.tolerance.min_m = 0.f;
  o.tolerance.k_sigma = 0.f;
  expect_invalid(o, "tolerance");
  o = {};
  o.tolerance.b = std::nanf("");
  expect_invalid(o, "PlaneExtractionOptions::tolerance.b = nan");
  o = {};
  o.membership.min_m = 0.f;
  expect_invalid(o, "membership");
  o = {};
  o.merge_angle_deg = 91.f;
  expect_invalid(o, "merge_angle_deg");
  o = {};
  o.merge_tolerance_fraction = -1.f;
  expect_invalid(o, "merge_tolerance_fraction");
  o = {};
  o.absorb_distance_m = std::nan("");
  expect_invalid(o, "absorb_distance_m");
  o = {};
  o.absorb_max_fraction = 2.0;
  expect_invalid(o, "absorb_max_fraction");
  o = {};
  o.edge_angle_deg = 0.f;
  expect_invalid(o, "edge_angle_deg");
  o = {};
  o.edge_min_curvature = -0.1f;
  expect_invalid(o, "edge_min_curvature");
  o = {};
  o.normals.depth_scale = 0.f;
  expect_invalid(o, "depth_scale");
  EXPECT_THROW(ExtractPlanes(context(), DepthImageU16(), k), Error);
  // The per-frame extractor refuses the same options at construction.
  o = {};
  o.kappa = 0;
  EXPECT_THROW(PlaneExtractor(context(), k, o), Error);
  PinholeIntrinsics bad = k;
  bad.fx = 0;
  EXPECT_THROW(ExtractPlanes(context(), depth, bad), Error);
  // Nothing the caller passed is modified (const inputs, but check the data too).
  const DepthImageU16 copy = depth;
  ExtractPlanes(context(), depth, k);
  EXPECT_EQ(copy.data, depth.data);
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneExtractionTest);

// Whole segmentations on both backends: the same planes (normal within 0.5 degrees, offset
// within 5 mm) and labels equal up to permutation except a small fraction of pixels where
// rounding moves a normal or a distance across a threshold.
class PlaneExtractionParity : public ParityTest {};

TEST_F(PlaneExtractionParity, SameSegmentationOnBothBackends) {
  std::vector<std::pair<std::string, DepthImageU16>> frames;
  frames.emplace_back("synthetic corner", RenderCorner(DepthNoise::kKinect).depth);
  for (const std::string& path : testing::TumDepthFramesForThisBuild()) {
    frames.emplace_back(path, ReadDepthPng(path));
  }
  for (const auto& [what, depth] : frames) {
    const PinholeIntrinsics k = TumFreiburg1Intrinsics();
    const PlaneSegmentation a = ExtractPlanes(cpu(), depth, k);
    const PlaneSegmentation b = ExtractPlanes(gpu(), depth, k);
    // Match each CPU plane to the Vulkan plane it shares most pixels with, among those with
    // agreeing parameters (coplanar but separate planes share parameters, not pixels).
    std::map<std::pair<int, int>, int64_t> overlap;
    for (size_t i = 0; i < a.labels.data.size(); ++i) {
      if (a.labels.data[i] != 0 && b.labels.data[i] != 0) ++overlap[{a.labels.data[i], b.labels.data[i]}];
    }
    size_t matched = 0;
    std::map<int, int> label_map;  // cpu label -> vulkan label
    for (const Plane& p : a.planes) {
      int64_t best = 0;
      for (const Plane& q : b.planes) {
        const double angle = std::acos(std::min(1.0, p.normal.dot(q.normal))) * kRadToDeg;
        const int64_t shared = overlap[{p.label, q.label}];
        if (angle <= 0.5 && std::abs(p.offset_m - q.offset_m) <= 0.005 && shared > best) {
          best = shared;
          label_map[p.label] = q.label;
        }
      }
      matched += best > 0;
    }
    EXPECT_EQ(a.planes.size(), b.planes.size()) << what;
    EXPECT_EQ(matched, a.planes.size()) << what << ": every CPU plane has a Vulkan twin";
    size_t differ = 0;
    for (size_t i = 0; i < a.labels.data.size(); ++i) {
      const int la = a.labels.data[i], lb = b.labels.data[i];
      const int expected = la == 0 ? 0 : (label_map.count(la) ? label_map[la] : -1);
      differ += expected != lb;
    }
    const double fraction = double(differ) / double(a.labels.data.size());
    std::cout << "[parity] planes " << what << ": " << a.planes.size() << " / " << b.planes.size()
              << " planes, " << matched << " matched, labels differ at " << differ << " px ("
              << fraction << ")\n";
    EXPECT_LE(fraction, 0.002) << what;
  }
}

}  // namespace
}  // namespace vkslam
