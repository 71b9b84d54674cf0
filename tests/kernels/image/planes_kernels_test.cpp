// Plane-extraction pixel stages (kernels/image/planes.h): analytic ground truth on synthetic normal
// maps (both backends), CPU vs Vulkan parity on real TUM frames with stated tolerances and
// printed mismatch counts, the sphere grid's round trip, connected components (numbering, a
// flood-fill reference on adversarial shapes, parity on real frames' classes), and bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <numeric>
#include <random>

#include <Eigen/Eigenvalues>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/kernels/image/planes.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

const PinholeIntrinsics kK = TumFreiburg1Intrinsics();

// Parity tolerances, CPU vs Vulkan, as fractions of the pixels concerned. Both backends run the
// same float functions of shaders/common/planes.glsl on identical inputs; what may differ is a
// device's atan / division / floor in the last bit, which moves a pixel only when it sits on a
// bin edge or a score tie. Measured on lavapipe, per VGA frame (~229k normals): 2-3 sphere votes
// in the neighbouring column (atan at a column edge, ~1e-5), 0 elsewhere. 1e-4 leaves a GPU
// with less exact transcendentals ~25 such pixels per frame.
constexpr double kHistogramMovedFraction = 1e-4;  // votes in another bin / votes cast
constexpr double kLabelMismatchFraction = 1e-4;   // pixels labelled differently / pixels

NormalOptions Covariance5() {
  NormalOptions o;
  o.method = NormalMethod::kCovariance;
  o.window = 5;
  return o;
}

float Rad(float deg) { return deg * float(M_PI) / 180.f; }

// ---- synthetic normal maps ------------------------------------------------------------

// Two planes seen by kK: the left half of the image on z = 1.5025 m (normal (0, 0, -1)), the
// right half on a plane tilted 45 degrees about y with offset 1.2025 m. The offsets sit in the
// middle of 5 mm bins of the default OffsetHistogramRange, far from any bin edge. Every 7th
// pixel has no normal and every 11th no point either.
struct TwoPlanes {
  NormalMap map;
  Eigen::Vector3f n_left{0.f, 0.f, -1.f};
  Eigen::Vector3f n_right = Eigen::Vector3f(1.f, 0.f, -1.f).normalized();
  float d_left = 1.5025f, d_right = 1.2025f;
  int valid = 0;
  int valid_left = 0;
};

TwoPlanes MakeTwoPlanes(int w, int h) {
  TwoPlanes s;
  NormalMap& m = s.map;
  m.width = w;
  m.height = h;
  m.points.assign(size_t(w) * h, Eigen::Vector4f::Zero());
  m.normals.assign(size_t(w) * h, Eigen::Vector4f::Zero());
  m.valid.assign(size_t(w) * h, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const size_t i = size_t(v) * w + u;
      if (i % 11 == 5) continue;  // no depth
      const bool left = u < w / 2;
      const Eigen::Vector3f n = left ? s.n_left : s.n_right;
      const float d = left ? s.d_left : s.d_right;
      const Eigen::Vector3f ray((u - kK.cx) / kK.fx, (v - kK.cy) / kK.fy, 1.f);
      const Eigen::Vector3f p = ray * (d / -n.dot(ray));  // n . p + d = 0
      m.points[i] << p, 1.f;
      if (i % 7 == 3) continue;  // a point without a normal
      m.normals[i] << n, 0.f;
      m.valid[i] = 1;
      ++s.valid;
      s.valid_left += left;
    }
  }
  return s;
}

int OffsetBinOf(float d, const OffsetHistogramRange& r) {
  return std::clamp(int(std::floor((d - r.lowest_m) / r.bin_m)), 0, r.bins - 1);
}

uint64_t Sum(const std::vector<uint32_t>& v) {
  return std::accumulate(v.begin(), v.end(), uint64_t(0));
}

class PlaneStagesTest : public BackendTest {};

TEST_P(PlaneStagesTest, TwoPlanesVoteIntoTheirBins) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);  // odd width: packed rows straddle words
  const SphereGrid grid;
  const std::vector<uint32_t> counts = VoteNormalSphere(context(), s.map, grid);
  ASSERT_EQ(counts.size(), size_t(grid.bins()));
  EXPECT_EQ(Sum(counts), uint64_t(s.valid)) << "every valid normal votes once";
  const int left = SphereBinOf(grid, s.n_left), right = SphereBinOf(grid, s.n_right);
  ASSERT_NE(left, right);
  EXPECT_EQ(counts[left], uint32_t(s.valid_left));
  EXPECT_EQ(counts[right], uint32_t(s.valid - s.valid_left));
}

TEST_P(PlaneStagesTest, TwoPlanesEveryPixelGetsItsMode) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);
  const OffsetHistogramRange range;
  // A third mode far from both (90 degrees) must win nothing; the order is deliberate: the
  // right plane's mode comes first, so mode ids are not simply "left = 1".
  const std::vector<Eigen::Vector3f> modes = {s.n_right, s.n_left, Eigen::Vector3f(0, 1, 0)};
  const ModeAssignment a = AssignNormalModes(context(), s.map, modes, Rad(10), range);
  ASSERT_EQ(a.mode.width, 67);
  ASSERT_EQ(a.mode.height, 45);
  ASSERT_EQ(a.offset_counts.size(), modes.size() * size_t(range.bins));
  for (int v = 0; v < 45; ++v) {
    for (int u = 0; u < 67; ++u) {
      const size_t i = size_t(v) * 67 + u;
      const int expected = !s.map.valid[i] ? 0 : (u < 67 / 2 ? 2 : 1);
      ASSERT_EQ(int(a.mode.data[i]), expected) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(Sum(a.offset_counts), uint64_t(s.valid)) << "every assigned pixel votes once";
  const size_t bins = size_t(range.bins);
  EXPECT_EQ(a.offset_counts[0 * bins + OffsetBinOf(s.d_right, range)],
            uint32_t(s.valid - s.valid_left));
  EXPECT_EQ(a.offset_counts[1 * bins + OffsetBinOf(s.d_left, range)], uint32_t(s.valid_left));
  // With a 10 degree limit and no mode near either plane, nothing is assigned.
  const ModeAssignment none =
      AssignNormalModes(context(), s.map, {Eigen::Vector3f(0, 1, 0)}, Rad(10), range);
  EXPECT_EQ(std::count(none.mode.data.begin(), none.mode.data.end(), 0), 67 * 45);
  EXPECT_EQ(Sum(none.offset_counts), 0u);
}

TEST_P(PlaneStagesTest, TwoPlanesOffsetClassesFollowThePeaks) {
  const TwoPlanes s = MakeTwoPlanes(67, 45);
  const std::vector<Eigen::Vector3f> modes = {s.n_left, s.n_right};
  const ModeAssignment a = AssignNormalModes(context(), s.map, modes, Rad(10), {});
  // Peaks: a decoy 0.3 m behind the left plane first, then the true offsets (class 2 and 3).
  const std::vector<OffsetPeak> peaks = {{1, s.d_left + 0.3f}, {1, s.d_left}, {2, s.d_right}};
  const Image<uint16_t> classes =
      AssignOffsetClasses(context(), s.map, a.mode, modes, peaks, DepthTolerance{});
  for (size_t i = 0; i < classes.data.size(); ++i) {
    const int expected = a.mode.data[i] == 0 ? 0 : (a.mode.data[i] == 1 ? 2 : 3);
    ASSERT_EQ(int(classes.data[i]), expected) << "pixel " << i;
  }
  // A peak 5 cm off is beyond the tolerance at ~1.5 m (3 sigma ~ 1.8 cm): no class.
  const Image<uint16_t> far = AssignOffsetClasses(context(), s.map, a.mode, modes,
                                                  {{1, s.d_left + 0.05f}}, DepthTolerance{});
  EXPECT_EQ(std::count(far.data.begin(), far.data.end(), 0), 67 * 45);
}

// Two parallel fronto-parallel planes 3 mm apart (labels 1 and 2, split at column 8) and a
// duplicate of plane 2 (label 3); all pixels' points lie 0.5 mm in front of plane 2.
TEST_P(PlaneStagesTest, ReassignPicksTheNearerPlaneInTheNeighbourhood) {
  const int w = 16, h = 3, radius = 2;
  const float z = 2.0025f;
  NormalMap m;
  m.width = w;
  m.height = h;
  m.points.assign(w * h, Eigen::Vector4f::Zero());
  m.normals.assign(w * h, Eigen::Vector4f(0, 0, -1, 0));
  m.valid.assign(w * h, 1);
  Image<uint16_t> labels(w, h, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      m.points[v * w + u] << (u - kK.cx) / kK.fx * z, (v - kK.cy) / kK.fy * z, z, 1.f;
      labels.at(u, v) = u < 8 ? 1 : (u < 14 ? 2 : 3);
    }
  }
  // (u=1, v=1): no point -> 0. (u=4, v=1): normal along +x, facing neither plane -> 0.
  // (u=5, v=1): the same normal but flagged invalid: placed by distance alone.
  m.points[1 * w + 1] = Eigen::Vector4f::Zero();
  m.normals[1 * w + 1] = Eigen::Vector4f::Zero();
  m.valid[1 * w + 1] = 0;
  m.normals[1 * w + 4] = Eigen::Vector4f(1, 0, 0, 0);
  m.normals[1 * w + 5] = Eigen::Vector4f::Zero();
  m.valid[1 * w + 5] = 0;
  const std::vector<Eigen::Vector4f> planes = {
      {0, 0, -1, 2.0f}, {0, 0, -1, 2.003f}, {0, 0, -1, 2.003f}};
  const Image<uint16_t> out =
      ReassignToPlanes(context(), m, labels, planes, DepthTolerance{}, Rad(20), radius);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      // Within 2 columns of a label-2 pixel the nearer plane 2 wins; columns 0..5 see only
      // label 1, which is within tolerance, so they keep it. Labels 2 and 3 are the same plane:
      // the tie goes to the lower label, so no pixel becomes 3.
      int expected = u + radius >= 8 ? 2 : 1;
      if (v == 1 && u == 1) expected = 0;
      if (v == 1 && u == 4) expected = 0;
      ASSERT_EQ(int(out.at(u, v)), expected) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(out.at(5, 1), 1) << "a pixel without a normal is placed by distance alone";
}

// A crease seen at level 2: full 34x16 pixels (coarse 8x4; columns 32 and 33 fall into the
// last cell by the clamp), f = 500 px, principal point (16, 8). Plane A (label 1) is z = 1.5 m
// left of column 13.5, plane B (label 2) turns away 45 degrees about y from there. The coarse
// cells 0..3 carry label 1 and A's normal, so cell 3 (columns 12..15) straddles the crease; it
// alone is curved (curvature 0.05, the others 0).
struct Crease {
  NormalMap full, coarse;
  Image<uint16_t> coarse_labels;
  std::vector<Eigen::Vector4f> planes;
  Eigen::Vector3f n_a{0.f, 0.f, -1.f};
  Eigen::Vector3f n_b = Eigen::Vector3f(1.f, 0.f, -1.f).normalized();
};

constexpr int kCreaseW = 34, kCreaseH = 16, kCreaseLevel = 2;

Crease MakeCrease() {
  const PinholeIntrinsics k{500.f, 500.f, 16.f, 8.f};
  Crease s;
  const float z_a = 1.5f, x_crease = (13.5f - k.cx) / k.fx * z_a;
  const float d_a = z_a, d_b = -s.n_b.dot(Eigen::Vector3f(x_crease, 0.f, z_a));
  s.planes = {{s.n_a.x(), s.n_a.y(), s.n_a.z(), d_a}, {s.n_b.x(), s.n_b.y(), s.n_b.z(), d_b}};
  auto resize = [](NormalMap* m, int w, int h) {
    m->width = w;
    m->height = h;
    m->points.assign(size_t(w) * h, Eigen::Vector4f::Zero());
    m->normals.assign(size_t(w) * h, Eigen::Vector4f::Zero());
    m->valid.assign(size_t(w) * h, 1);
  };
  resize(&s.full, kCreaseW, kCreaseH);
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < kCreaseW; ++u) {
      const bool on_a = u < 14;
      const Eigen::Vector3f n = on_a ? s.n_a : s.n_b;
      const float d = on_a ? d_a : d_b;
      const Eigen::Vector3f ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.f);
      const size_t i = size_t(v) * kCreaseW + u;
      s.full.points[i] << ray * (d / -n.dot(ray)), 1.f;
      s.full.normals[i] << n, 0.f;
    }
  }
  const int cw = kCreaseW >> kCreaseLevel, ch = kCreaseH >> kCreaseLevel;
  resize(&s.coarse, cw, ch);
  s.coarse_labels = Image<uint16_t>(cw, ch, 0);
  for (int cv = 0; cv < ch; ++cv) {
    for (int cu = 0; cu < cw; ++cu) {
      const size_t c = size_t(cv) * cw + cu;
      const size_t centre = size_t(cv * 4 + 2) * kCreaseW + size_t(cu * 4 + 2);
      s.coarse.points[c] = s.full.points[centre];
      s.coarse.normals[c] << (cu < 4 ? s.n_a : s.n_b), (cu == 3 ? 0.05f : 0.f);
      s.coarse_labels.at(cu, cv) = cu < 4 ? 1 : 2;
    }
  }
  return s;
}

TEST_P(PlaneStagesTest, RefineGivesCreasePixelsToTheNearerPlane) {
  Crease s = MakeCrease();
  const int w = kCreaseW;
  auto at = [&](int u, int v) { return size_t(v) * w + u; };
  // (u=5, v=2): 10 cm behind A along its ray, off both planes -> 0. (u=6, v=2): no point -> 0.
  s.full.points[at(5, 2)].head<3>() *= (1.6f / 1.5f);
  s.full.points[at(6, 2)] = Eigen::Vector4f::Zero();
  s.full.normals[at(6, 2)] = Eigen::Vector4f::Zero();
  s.full.valid[at(6, 2)] = 0;
  // (u=14, v=5) and (u=15, v=5) lie on B but carry A's normal, agreeing with their coarse cell:
  // the coarse normal (A's) is then checked and rules B out, and A is within the depth tolerance
  // (0.5 and 1.5 px from the crease: ~1.5 and ~4.5 mm; the tolerance is ~1.05 cm at 1.5 m).
  s.full.normals[at(14, 5)] << s.n_a, 0.f;
  s.full.normals[at(15, 5)] << s.n_a, 0.f;
  // (u=14, v=9): B's normal but flagged invalid: never checked, distance alone.
  s.full.normals[at(14, 9)] = Eigen::Vector4f::Zero();
  s.full.valid[at(14, 9)] = 0;
  // (u=15, v=11): a point on A (3.2 mm from B) with B's normal, disagreeing with its cell.
  {
    const Eigen::Vector3f ray((15 - 16.f) / 500.f, (11 - 8.f) / 500.f, 1.f);
    s.full.points[at(15, 11)] << ray * 1.5f, 1.f;
  }
  const DepthTolerance tol;
  const float a20 = Rad(20);
  // edge_min_curvature = 1 (above any cell's): a pixel whose normal disagrees with its cell's
  // is placed by distance alone.
  const Image<uint16_t> out =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 1.f, 1});
  ASSERT_EQ(out.width, w);
  ASSERT_EQ(out.height, kCreaseH);
  auto expected_at = [](int u, int v) {
    // Columns 0..13 (A) keep label 1. Columns 12..15 see both labels; in 14 and 15 the pixel's
    // normal (B's) disagrees with its cell's (A's) by 45 degrees, so distance alone decides and
    // the nearer plane B wins. From column 16 on the cells' normal is B's, which rules A out
    // even where A's label is in the window (cell 4 sees cell 3).
    int expected = u < 14 ? 1 : 2;
    if (v == 2 && (u == 5 || u == 6)) expected = 0;
    if (v == 5 && (u == 14 || u == 15)) expected = 1;
    if (v == 11 && u == 15) expected = 1;  // nearer to A; its normal is not checked
    return expected;
  };
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < w; ++u) {
      ASSERT_EQ(int(out.at(u, v)), expected_at(u, v)) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  // The same into a kept output image of another size and content.
  Image<uint16_t> kept(3, 2, 7);
  RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                    RefineParams{tol, a20, a20, a20, 1.f, 1}, &kept);
  EXPECT_EQ(kept.width, w);
  EXPECT_EQ(kept.height, kCreaseH);
  EXPECT_EQ(kept.data, out.data);
  // With edge_min_curvature 0.01 the disagreeing pixels of the curved cell 3 are checked with
  // their own normal within the edge angle: (15, 11)'s normal (B's) rules A out, and B is
  // within the tolerance; the other disagreeing pixels lie on B and keep it. A looser edge
  // angle (50 degrees > 45) lets A back in, nearer; a threshold above the cell's curvature
  // (0.1 > 0.05) leaves it to distance alone.
  const Image<uint16_t> edge =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 0.01f, 1});
  const Image<uint16_t> loose =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, Rad(50), 0.01f, 1});
  const Image<uint16_t> flat =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 0.1f, 1});
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < w; ++u) {
      const int expected = (u == 15 && v == 11) ? 2 : expected_at(u, v);
      ASSERT_EQ(int(edge.at(u, v)), expected) << "edge check, pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(int(loose.at(15, 11)), 1);
  EXPECT_EQ(flat.data, out.data);
  // Radius 0: a pixel sees only its own cell's label, so cell 3's B pixels stay with A (within
  // the tolerance, normal unchecked). With max_disagreement pi every valid normal agrees, the
  // coarse normal (A's) is checked in all of cell 3, and its valid pixels get A as well.
  const Image<uint16_t> r0 =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 1.f, 0});
  const Image<uint16_t> agree =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, float(M_PI), a20, 0.01f, 1});
  for (int v : {0, 9, 15}) {
    for (int u : {14, 15}) {
      EXPECT_EQ(int(r0.at(u, v)), 1) << "radius 0, pixel (u=" << u << ", v=" << v << ")";
      if (v != 9 || u != 14) {
        EXPECT_EQ(int(agree.at(u, v)), 1) << "all agree, pixel (u=" << u << ", v=" << v << ")";
      }
    }
    EXPECT_EQ(int(r0.at(16, v)), 2);
  }
  EXPECT_EQ(int(agree.at(14, 9)), 2) << "an invalid normal never counts as agreeing";
}

// ---- backend-free pieces ---------------------------------------------------------------

TEST(PlaneSphereGrid, BinOfBinCentreIsTheBin) {
  for (const SphereGrid grid : {SphereGrid{}, SphereGrid{2, 2}, SphereGrid{7, 13}}) {
    for (int b = 0; b < grid.bins(); ++b) {
      const Eigen::Vector3f c = SphereBinCentre(grid, b);
      ASSERT_NEAR(c.norm(), 1.f, 1e-6f);
      ASSERT_EQ(SphereBinOf(grid, c), b)
          << grid.rows << "x" << grid.cols << " centre " << c.transpose();
    }
  }
}

// The CPU vote bins most normals with an approximate atan2 and the exact one where a column
// border is within reach: the counts must equal SphereBinOf's (the shared function) for
// normals on and a hair either side of every column border, near the azimuth's cut at +-pi,
// at the poles, and random ones.
TEST(PlaneSphereGrid, CpuVotesEqualSphereBinOfEvenAtColumnBorders) {
  ContextOptions quiet;
  quiet.quiet = true;
  Context cpu(Backend::kCpu, quiet);
  const Eigen::Vector3f pole = SphereGridPole();
  // The grid's azimuth axes (planes.glsl): a = n . axis_a, b = n . axis_b, azimuth atan2(b, a).
  const Eigen::Vector3f axis_a(0.70710678f, -0.70710678f, 0.0f);
  const Eigen::Vector3f axis_b(0.40824829f, 0.40824829f, -0.81649658f);
  for (const SphereGrid grid : {SphereGrid{}, SphereGrid{7, 13}, SphereGrid{64, 2048}}) {
    std::vector<Eigen::Vector3f> normals = {pole, -pole, -axis_a, axis_a, axis_b, -axis_b};
    for (int c = 0; c <= grid.cols; ++c) {
      const double border = 2.0 * M_PI * c / grid.cols - M_PI;
      for (double offset : {0.0, 1e-7, -1e-7, 1e-6, -1e-6, 2e-5, -2e-5, 3e-5, -3e-5}) {
        for (double t : {-0.9, 0.0, 0.37, 0.99}) {
          const double az = border + offset, r = std::sqrt(1.0 - t * t);
          const Eigen::Vector3d n = r * (std::cos(az) * axis_a.cast<double>() + std::sin(az) * axis_b.cast<double>()) +
                                    t * pole.cast<double>();
          normals.push_back(n.normalized().cast<float>());
        }
      }
    }
    std::mt19937 rng(7);
    std::normal_distribution<float> g(0.f, 1.f);
    for (int k = 0; k < 20000; ++k) normals.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
    NormalMap map;
    map.width = int(normals.size());
    map.height = 1;
    std::vector<uint32_t> expected(size_t(grid.bins()), 0u);
    for (const Eigen::Vector3f& n : normals) {
      map.points.emplace_back(0.f, 0.f, 1.f, 1.f);
      map.normals.emplace_back(n.x(), n.y(), n.z(), 0.f);
      map.valid.push_back(1);
      ++expected[size_t(SphereBinOf(grid, n))];
    }
    EXPECT_EQ(VoteNormalSphere(cpu, map, grid), expected) << grid.rows << "x" << grid.cols;
  }
}

// ---- bad input -------------------------------------------------------------------------

void ExpectInvalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected an error containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(fragment));
  }
}

TEST_P(PlaneStagesTest, MomentsEqualABruteForceSum) {
  // Labels in runs, gaps (0) and pixels without a point, which must not count; the sums are
  // compared with a plain double loop (the CPU adds runs first, so only rounding differs; the
  // device sums each row in float about the row's first point, good to about 1e-7).
  const double rel = GetParam() == Backend::kCpu ? 1e-9 : 1e-7;
  const TwoPlanes s = MakeTwoPlanes(37, 23);
  Image<uint16_t> labels(37, 23, 0);
  for (size_t i = 0; i < labels.data.size(); ++i) labels.data[i] = uint16_t((i / 5) % 4);  // 0..3
  const std::vector<SegmentMoments> m = AccumulateSegmentMoments(context(), s.map, labels, 3);
  ASSERT_EQ(m.size(), 4u);
  EXPECT_EQ(m[0].count, 0) << "label 0 is ignored";
  for (int k = 1; k <= 3; ++k) {
    SegmentMoments e;
    for (int v = 0; v < 23; ++v) {
      for (int u = 0; u < 37; ++u) {
        const size_t i = size_t(v) * 37 + u;
        if (labels.data[i] != k || s.map.points[i].w() == 0.f) continue;
        const Eigen::Vector3d p = s.map.points[i].head<3>().cast<double>();
        if (e.count == 0) e.u_min = e.u_max = u, e.v_min = e.v_max = v;
        e.u_min = std::min(e.u_min, u), e.u_max = std::max(e.u_max, u);
        e.v_min = std::min(e.v_min, v), e.v_max = std::max(e.v_max, v);
        ++e.count;
        e.sum += p;
        e.sum_outer += p * p.transpose();
        e.sum_z_cubed += p.z() * p.z() * p.z();
      }
    }
    EXPECT_EQ(m[k].count, e.count) << k;
    EXPECT_LT((m[k].sum - e.sum).norm(), rel * e.sum.norm()) << k;
    EXPECT_LT((m[k].sum_outer - e.sum_outer).norm(), rel * e.sum_outer.norm()) << k;
    EXPECT_NEAR(m[k].sum_z_cubed, e.sum_z_cubed, rel * e.sum_z_cubed) << k;
    EXPECT_EQ(m[k].u_min, e.u_min);
    EXPECT_EQ(m[k].u_max, e.u_max);
    EXPECT_EQ(m[k].v_min, e.v_min);
    EXPECT_EQ(m[k].v_max, e.v_max);
  }
  EXPECT_THROW(AccumulateSegmentMoments(context(), s.map, labels, 2), Error) << "label 3 > count";
}

TEST_P(PlaneStagesTest, BadInputIsRejectedWithAClearMessage) {
  Context& c = context();
  const TwoPlanes s = MakeTwoPlanes(8, 6);
  const std::vector<Eigen::Vector3f> modes = {s.n_left, s.n_right};
  const Image<uint8_t> mode(8, 6, 1);
  const DepthTolerance tol;
  ExpectInvalid([&] { VoteNormalSphere(c, NormalMap{}, {}); }, "normal map is empty (0x0)");
  NormalMap short_map = s.map;
  short_map.normals.resize(10);
  ExpectInvalid([&] { VoteNormalSphere(c, short_map, {}); }, "holds 48 points, 10 normals");
  ExpectInvalid([&] { VoteNormalSphere(c, s.map, SphereGrid{1, 128}); },
                "rows must be in [2, 1024]");
  ExpectInvalid([&] { AssignNormalModes(c, s.map, {Eigen::Vector3f(1, 1, 0)}, 0.1f, {}); },
                "mode 0 (1 1 0) is not a finite unit vector");
  ExpectInvalid(
      [&] { AssignNormalModes(c, s.map, std::vector<Eigen::Vector3f>(256, s.n_left), 0.1f, {}); },
      "256 modes, at most 255");
  ExpectInvalid([&] { AssignNormalModes(c, s.map, modes, 4.f, {}); }, "max_angle_rad = 4");
  ExpectInvalid([&] { AssignNormalModes(c, s.map, modes, 0.1f, {0.f, 0.f, 16}); }, "bin_m > 0");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, Image<uint8_t>(8, 5, 1), modes, {}, tol); },
                "mode image is 8x5 (40 pixels) but the normal map is 8x6");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, Image<uint8_t>(8, 6, 3), modes, {}, tol); },
                "mode image holds mode 3 but only 2 modes");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {{3, 1.f}}, tol); },
                "peak 0 has mode 3 (1..2)");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {{1, NAN}}, tol); },
                "non-finite offset");
  DepthTolerance negative;
  negative.k_sigma = -1.f;
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {}, negative); },
                "must be >= 0 and min_m");
  const std::vector<Eigen::Vector4f> planes = {{0, 0, -1, 1.5f}, {0, 0, -1, 2.f}};
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 5), planes, tol, 0.3f, 1); },
                "label image holds label 5 but only 2 planes");
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(6, 8, 0), planes, tol, 0.3f, 1); },
                "label image is 6x8");
  ExpectInvalid(
      [&] {
        ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 0), {{0, 0, -2, 1.f}}, tol, 0.3f, 1);
      },
      "plane 0 is not finite with a unit normal");
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 0), planes, tol, 0.3f, 9); },
                "radius 9 not in [0, 8]");
  ExpectInvalid([&] { LabelConnectedComponents(c, Image<uint16_t>()); }, "class image 0x0");
  Image<uint16_t> short_classes(3, 2, 1);
  short_classes.data.pop_back();
  ExpectInvalid([&] { LabelConnectedComponents(c, short_classes); },
                "class image 3x2 with 5 pixels");
}

// Stage 7's checks, through both overloads; a rejected call leaves *out as it was.
TEST_P(PlaneStagesTest, RefineBadInputIsRejectedWithAClearMessage) {
  Context& c = context();
  const Crease s = MakeCrease();  // 34x16 full, 8x4 coarse, level 2, labels 1 and 2
  const DepthTolerance tol;
  struct Case {
    std::string what;
    NormalMap coarse;
    Image<uint16_t> labels;
    int level = kCreaseLevel;
    std::vector<Eigen::Vector4f> planes;
    float max_angle = 0.3f, max_disagreement = 0.5f, max_edge_angle = 1.f;
    float edge_min_curvature = 0.03f;
    int radius = 1;
    std::string fragment;
  };
  auto base = [&](const std::string& what, const std::string& fragment) {
    Case k;
    k.what = what;
    k.coarse = s.coarse;
    k.labels = s.coarse_labels;
    k.planes = s.planes;
    k.fragment = fragment;
    return k;
  };
  std::vector<Case> cases;
  {
    Case k = base("coarse of level 1", "coarse map 8x4 is not level 1 of 34x16");
    k.level = 1;
    cases.push_back(k);
  }
  {
    // A 9x4 map is level 2 of 34 columns (ceil 34 / 4 = 9) but then its labels must match it.
    Case k = base("labels of another size",
                  "coarse label image is 8x4 (32 pixels) but the normal map is 9x4");
    k.coarse.width = 9;
    k.coarse.points.resize(36);
    k.coarse.normals.resize(36);
    k.coarse.valid.resize(36);
    cases.push_back(k);
  }
  {
    Case k = base("coarse too small", "coarse map 7x4 is not level 2 of 34x16");
    k.coarse.width = 7;
    k.coarse.points.resize(28);
    k.coarse.normals.resize(28);
    k.coarse.valid.resize(28);
    k.labels = Image<uint16_t>(7, 4, 1);
    cases.push_back(k);
  }
  {
    Case k = base("empty coarse", "normal map is empty (0x0)");
    k.coarse = NormalMap{};
    cases.push_back(k);
  }
  for (int level : {-1, 5}) {
    Case k = base("level", "level " + std::to_string(level) + " not in [0, 4]");
    k.level = level;
    cases.push_back(k);
  }
  for (int radius : {-1, 5}) {
    Case k = base("radius", "radius " + std::to_string(radius) + " not in [0, 4]");
    k.radius = radius;
    cases.push_back(k);
  }
  {
    Case k = base("missing plane", "label image holds label 3 but only 2 planes");
    k.labels.at(2, 1) = 3;
    cases.push_back(k);
  }
  {
    Case k = base("no planes", "label image holds label 1 but only 0 planes");
    k.planes.clear();
    cases.push_back(k);
  }
  {
    Case k = base("non-unit normal", "plane 1 is not finite with a unit normal");
    k.planes[1].head<3>() *= 1.01f;
    cases.push_back(k);
  }
  {
    Case k = base("non-finite plane", "plane 0 is not finite with a unit normal");
    k.planes[0].w() = NAN;
    cases.push_back(k);
  }
  {
    Case k = base("negative angle", "RefinePlaneLabels: max_angle_rad = -0.1");
    k.max_angle = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("negative disagreement", "RefinePlaneLabels: max_disagreement_rad = -0.1");
    k.max_disagreement = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("NaN disagreement", "max_disagreement_rad = nan");
    k.max_disagreement = NAN;
    cases.push_back(k);
  }
  {
    Case k = base("negative edge angle", "RefinePlaneLabels: max_edge_angle_rad = -0.1");
    k.max_edge_angle = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("edge angle over pi", "RefinePlaneLabels: max_edge_angle_rad = 4");
    k.max_edge_angle = 4.f;
    cases.push_back(k);
  }
  for (float curvature : {-1.f, float(NAN)}) {
    Case k = base("edge curvature", "RefinePlaneLabels: edge_min_curvature = ");
    k.edge_min_curvature = curvature;
    cases.push_back(k);
  }
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    ExpectInvalid(
        [&] {
          RefinePlaneLabels(c, s.full, k.coarse, k.labels, k.level, k.planes,
                            RefineParams{tol, k.max_angle, k.max_disagreement, k.max_edge_angle,
                                         k.edge_min_curvature, k.radius});
        },
        k.fragment);
    Image<uint16_t> kept(2, 3, 5);
    ExpectInvalid(
        [&] {
          RefinePlaneLabels(c, s.full, k.coarse, k.labels, k.level, k.planes,
                            RefineParams{tol, k.max_angle, k.max_disagreement, k.max_edge_angle,
                                         k.edge_min_curvature, k.radius},
                            &kept);
        },
        k.fragment);
    EXPECT_EQ(kept.width, 2);
    EXPECT_EQ(kept.data, std::vector<uint16_t>(6, 5)) << "a rejected call wrote *out";
  }
  // The full map is checked too, and the tolerance.
  NormalMap short_full = s.full;
  short_full.valid.resize(3);
  ExpectInvalid(
      [&] {
        RefinePlaneLabels(c, short_full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1});
      },
      "holds 544 points, 544 normals, 3 valid flags");
  DepthTolerance zero_min;
  zero_min.min_m = 0.f;
  ExpectInvalid(
      [&] {
        RefinePlaneLabels(c, s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                          RefineParams{zero_min, 0.3f, 0.5f, 1.f, 0.03f, 1});
      },
      "RefinePlaneLabels: DepthTolerance");
  // RefineNormalCells takes the same coarse inputs.
  Image<uint8_t> cells(1, 1, 7);
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 5}, &cells);
      },
      "RefineNormalCells: radius 5 not in [0, 4]");
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, NAN, 0.5f, 1.f, 0.03f, 1}, &cells);
      },
      "RefineNormalCells: max_angle_rad");
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, -1.f, 1}, &cells);
      },
      "edge_min_curvature = -1");
  const std::vector<Eigen::Vector4f> one_plane(s.planes.begin(), s.planes.begin() + 1);
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, one_plane,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1}, &cells);
      },
      "only 1 planes were given");
  EXPECT_EQ(cells.data, std::vector<uint8_t>(1, 7)) << "a rejected call wrote *cells";
  // RefinePlaneLabelsFromDepth checks its depth, mask and coarse inputs.
  DepthImageF32 depth(kCreaseW, kCreaseH, 1.5f);
  NormalCellMask mask;
  mask.level = kCreaseLevel;
  mask.cells = Image<uint8_t>(s.coarse.width, s.coarse.height, 1);
  Image<uint16_t> labels_out;
  auto from_depth = [&](const DepthImageF32& d, const NormalCellMask& m) {
    RefinePlaneLabelsFromDepth(c, d, kK, NormalOptions{}, m, s.coarse, s.coarse_labels,
                               kCreaseLevel, s.planes, RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1},
                               &labels_out, nullptr);
  };
  DepthImageF32 nan_depth = depth;
  nan_depth.at(3, 4) = -1.f;
  ExpectInvalid([&] { from_depth(nan_depth, mask); }, "(u=3, v=4) is -1: negative depth");
  NormalCellMask bad_mask = mask;
  bad_mask.cells = Image<uint8_t>(20, 2, 1);
  ExpectInvalid([&] { from_depth(depth, bad_mask); }, "do not tile a 34x16 image");
  ExpectInvalid([&] { from_depth(DepthImageF32(68, 16, 1.f), mask); }, "is not level 2 of 68x16");
  from_depth(depth, mask);
  EXPECT_EQ(labels_out.width, kCreaseW);
  RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                    RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1}, &cells);
  EXPECT_EQ(cells.width, s.coarse.width);
  EXPECT_EQ(cells.height, s.coarse.height);
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneStagesTest);

// ---- CPU vs Vulkan parity on real frames -------------------------------------------------

// Inputs for the later stages derived from the CPU results, so both backends see exactly the
// same modes, peaks and labels and each stage is compared on its own.
std::vector<Eigen::Vector3f> ModesFrom(const std::vector<uint32_t>& counts, const SphereGrid& grid,
                                       int max_modes) {
  const uint32_t min_count = std::max<uint32_t>(20, uint32_t(Sum(counts) / 500));
  std::vector<int> order(counts.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return counts[a] > counts[b]; });
  std::vector<Eigen::Vector3f> modes;
  for (int b : order) {
    if (int(modes.size()) == max_modes || counts[b] < min_count) break;
    const Eigen::Vector3f c = SphereBinCentre(grid, b);
    bool separate = true;
    for (const auto& m : modes) separate &= m.dot(c) < std::cos(Rad(20));
    if (separate) modes.push_back(c);
  }
  return modes;
}

std::vector<OffsetPeak> PeaksFrom(const ModeAssignment& a, const OffsetHistogramRange& range) {
  std::vector<OffsetPeak> peaks;
  const uint32_t min_count = std::max<uint32_t>(10, uint32_t(Sum(a.offset_counts) / 2000));
  const int modes = int(a.offset_counts.size() / size_t(range.bins));
  for (int m = 0; m < modes; ++m) {
    const uint32_t* h = a.offset_counts.data() + size_t(m) * range.bins;
    for (int b = 1; b + 1 < range.bins; ++b) {
      if (h[b] >= min_count && h[b] >= h[b - 1] && h[b] > h[b + 1]) {
        peaks.push_back({m + 1, range.lowest_m + (b + 0.5f) * range.bin_m});
      }
    }
  }
  return peaks;
}

// Votes in another bin (half the L1 distance of two histograms with the same total); prints
// the first differing bins as (row, column) of a `cols`-wide histogram.
uint64_t MovedVotes(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b, int cols,
                    const std::string& what) {
  uint64_t l1 = 0;
  int shown = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i] == b[i]) continue;
    l1 += a[i] > b[i] ? a[i] - b[i] : b[i] - a[i];
    if (shown++ < 4) {
      std::cout << "[parity] " << what << ": bin (row " << i / cols << ", col " << i % cols
                << ") cpu " << a[i] << " vulkan " << b[i] << "\n";
    }
  }
  return l1 / 2;
}

template <typename T>
size_t Mismatches(const Image<T>& a, const Image<T>& b, const std::string& what) {
  size_t count = 0;
  for (size_t i = 0; i < a.data.size(); ++i) {
    if (a.data[i] == b.data[i]) continue;
    if (count++ < 3) {
      std::cout << "[parity] " << what << ": first mismatches at (u=" << i % a.width
                << ", v=" << i / a.width << "): cpu " << int(a.data[i]) << " vulkan "
                << int(b.data[i]) << "\n";
    }
  }
  return count;
}

// ---- connected components on both backends ---------------------------------------------

TEST_P(PlaneStagesTest, ComponentsNumberedInRasterOrderOfFirstPixel) {
  Image<uint16_t> classes(5, 4, 0);
  classes.data = {1, 1, 0, 2, 2,  //
                  0, 1, 0, 2, 0,  //
                  3, 0, 0, 0, 2,  //
                  3, 3, 1, 1, 0};
  Context& c = context();
  const ComponentLabels l = LabelConnectedComponents(c, classes);
  EXPECT_EQ(l.count, 5);
  const std::vector<uint32_t> expected = {1, 1, 0, 2, 2,  //
                                          0, 1, 0, 2, 0,  //
                                          3, 0, 0, 0, 4,  //
                                          3, 3, 5, 5, 0};
  EXPECT_EQ(l.labels.data, expected);
  // A U whose arms join only in the last row is one component; diagonal contact is not 4-connected;
  // equal class is required.
  Image<uint16_t> u(4, 3, 0);
  u.data = {7, 0, 7, 9,  //
            7, 0, 7, 0,  //
            7, 7, 7, 8};
  const ComponentLabels lu = LabelConnectedComponents(c, u);
  EXPECT_EQ(lu.count, 3);
  EXPECT_EQ(lu.labels.data, (std::vector<uint32_t>{1, 0, 1, 2, 1, 0, 1, 0, 1, 1, 1, 3}));
}

// Reference labelling by breadth-first flood fill from each unlabelled pixel in raster order
// (so components are numbered by their first pixel, as kernels/image/planes.h specifies).
ComponentLabels FloodFillComponents(const Image<uint16_t>& classes) {
  const int w = classes.width, h = classes.height;
  ComponentLabels out;
  out.labels = Image<uint32_t>(w, h, 0u);
  std::vector<size_t> queue;
  for (size_t start = 0; start < classes.data.size(); ++start) {
    if (classes.data[start] == 0 || out.labels.data[start] != 0) continue;
    const uint32_t label = uint32_t(++out.count);
    const uint16_t c = classes.data[start];
    queue.assign(1, start);
    out.labels.data[start] = label;
    while (!queue.empty()) {
      const size_t i = queue.back();
      queue.pop_back();
      const int u = int(i % size_t(w)), v = int(i / size_t(w));
      const int du[] = {-1, 1, 0, 0}, dv[] = {0, 0, -1, 1};
      for (int k = 0; k < 4; ++k) {
        const int x = u + du[k], y = v + dv[k];
        if (x < 0 || x >= w || y < 0 || y >= h) continue;
        const size_t j = size_t(y) * size_t(w) + size_t(x);
        if (classes.data[j] != c || out.labels.data[j] != 0) continue;
        out.labels.data[j] = label;
        queue.push_back(j);
      }
    }
  }
  return out;
}

// Class images that are hard for a parallel labelling: long thin paths (deep trees, many
// hooks), one pixel per component, one component everywhere, degenerate shapes.
std::vector<std::pair<std::string, Image<uint16_t>>> AdversarialClassImages() {
  std::vector<std::pair<std::string, Image<uint16_t>>> images;
  auto add = [&](const std::string& name, Image<uint16_t> image) {
    images.emplace_back(name, std::move(image));
  };
  {
    // A square spiral one pixel wide (class 3) with one-pixel gaps (class 0) between its
    // turns: walk, and turn right where the next pixel or the one after it is taken or outside.
    const int w = 101, h = 97;
    Image<uint16_t> s(w, h, 0);
    auto inside = [&](int u, int v) { return u >= 0 && u < w && v >= 0 && v < h; };
    auto free_ahead = [&](int u, int v, int du, int dv) {
      const int u1 = u + du, v1 = v + dv, u2 = u1 + du, v2 = v1 + dv;
      return inside(u1, v1) && s.at(u1, v1) == 0 && !(inside(u2, v2) && s.at(u2, v2) != 0);
    };
    int u = 0, v = 0, du = 1, dv = 0;
    s.at(0, 0) = 3;
    for (;;) {
      if (!free_ahead(u, v, du, dv)) {
        const int t = du;
        du = -dv;
        dv = t;
        if (!free_ahead(u, v, du, dv)) break;
      }
      u += du;
      v += dv;
      s.at(u, v) = 3;
    }
    add("spiral 101x97", std::move(s));
  }
  {
    // A snake: rows of class 1 joined alternately at the right and left ends, separated by rows
    // of class 2 (themselves one comb-shaped component per gap); the snake's first pixel is 0.
    const int w = 160, h = 120;
    Image<uint16_t> s(w, h, 2);
    for (int v = 0; v < h; v += 2) {
      for (int u = 0; u < w; ++u) s.at(u, v) = 1;
      if (v + 1 < h) s.at((v / 2) % 2 == 0 ? w - 1 : 0, v + 1) = 1;
    }
    // The same turned by 90 degrees: columns joined at the bottom and top.
    Image<uint16_t> t(h, w, 0);
    for (int v = 0; v < w; ++v) {
      for (int u = 0; u < h; ++u) t.at(u, v) = s.at(v, u);
    }
    add("snake 160x120", std::move(s));
    add("snake 120x160 (columns)", std::move(t));
  }
  {
    // A comb: teeth (class 5) joined only in the last row, so every tooth is its own tree until
    // the bottom row links them all; and its mirror image, joined in the first row.
    const int w = 129, h = 64;
    Image<uint16_t> comb(w, h, 0), mirror(w, h, 0);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; u += 2) comb.at(u, v) = mirror.at(u, v) = 5;
    }
    for (int u = 0; u < w; ++u) comb.at(u, h - 1) = mirror.at(u, 0) = 5;
    add("comb 129x64", std::move(comb));
    add("comb mirrored 129x64", std::move(mirror));
  }
  {
    Image<uint16_t> checker(64, 65, 0), blocks(65, 63, 0), diagonal(33, 33, 0);
    for (int v = 0; v < checker.height; ++v) {
      for (int u = 0; u < checker.width; ++u) checker.at(u, v) = uint16_t(1 + (u + v) % 2);
    }
    for (int v = 0; v < blocks.height; ++v) {
      for (int u = 0; u < blocks.width; ++u) {
        blocks.at(u, v) = ((u / 2 + v / 2) % 2) ? uint16_t(65535) : uint16_t(0);
      }
    }
    // Stairs of one class touching only at corners: not 4-connected.
    for (int v = 0; v < diagonal.height; ++v) diagonal.at(v, v) = 7;
    add("checkerboard of classes 1 and 2, 64x65", std::move(checker));
    add("2x2 checkerboard of class 65535 and 0, 65x63", std::move(blocks));
    add("diagonal 33x33", std::move(diagonal));
  }
  add("one class 640x480", Image<uint16_t>(640, 480, 9));
  add("all zero 160x120", Image<uint16_t>(160, 120, 0));
  add("1x1", Image<uint16_t>(1, 1, 4));
  {
    Image<uint16_t> row(1000, 1, 1), column(1, 999, 1);
    for (int u = 0; u < 1000; ++u) row.at(u, 0) = uint16_t(u % 7 == 6 ? 0 : 1 + (u / 97) % 2);
    for (int v = 0; v < 999; ++v) column.at(0, v) = uint16_t(v % 5 == 4 ? 2 : 1);
    add("1000x1", std::move(row));
    add("1x999", std::move(column));
    add("1x65 one class", Image<uint16_t>(1, 65, 3));
    add("65x1 one class", Image<uint16_t>(65, 1, 3));
  }
  {
    // Random classes 0..3 (fixed seed): many small components of every shape, odd sizes.
    uint32_t state = 12345;
    auto next = [&] {
      state = state * 1664525u + 1013904223u;
      return state >> 16;
    };
    for (auto [w, h] : {std::pair{641, 479}, {63, 64}, {33, 1}}) {
      Image<uint16_t> r(w, h, 0);
      for (uint16_t& c : r.data) c = uint16_t(next() % 4);
      add("random 0..3 " + std::to_string(w) + "x" + std::to_string(h), std::move(r));
    }
    // Random but mostly one class: large components with ragged borders and holes.
    Image<uint16_t> ragged(640, 480, 0);
    for (uint16_t& c : ragged.data) c = next() % 8 == 0 ? uint16_t(next() % 3) : uint16_t(1);
    add("ragged 640x480", std::move(ragged));
  }
  return images;
}

TEST_P(PlaneStagesTest, ComponentsMatchAFloodFill) {
  for (const auto& [name, classes] : AdversarialClassImages()) {
    const ComponentLabels expected = FloodFillComponents(classes);
    const ComponentLabels got = LabelConnectedComponents(context(), classes);
    ASSERT_EQ(got.labels.width, classes.width) << name;
    ASSERT_EQ(got.labels.height, classes.height) << name;
    EXPECT_EQ(got.count, expected.count) << name;
    EXPECT_EQ(Mismatches(expected.labels, got.labels, name + " (flood fill vs this backend)"), 0u)
        << name;
  }
  // The spiral and the snake are one component each, the checkerboard has one per pixel.
  for (const auto& [name, classes] : AdversarialClassImages()) {
    const int count = LabelConnectedComponents(context(), classes).count;
    if (name.rfind("spiral", 0) == 0 || name.rfind("one class", 0) == 0) {
      EXPECT_EQ(count, 1) << name;
    }
    if (name.rfind("snake", 0) == 0) EXPECT_EQ(count, 1 + 60) << name;  // + the 60 gap rows
    if (name.rfind("checkerboard of classes", 0) == 0) EXPECT_EQ(count, 64 * 65) << name;
    if (name.rfind("all zero", 0) == 0) EXPECT_EQ(count, 0) << name;
  }
}

class PlaneStagesParityTest : public ParityTest {
 protected:
  // A bundled frame's normal map at pyramid `level` and its offset classes (stages 1-3 on the
  // CPU), as the plane pipeline clusters.
  struct LevelClasses {
    NormalMap map;
    Image<uint16_t> classes;
  };
  LevelClasses ClassesAtLevel(const std::string& path, int level) {
    const SphereGrid grid;
    const OffsetHistogramRange range;
    const DepthImageU16 raw = ReadDepthPng(path);
    DepthImageF32 depth_m(raw.width, raw.height, 0.f);
    for (size_t i = 0; i < raw.data.size(); ++i) depth_m.data[i] = raw.data[i] / 5000.f;
    const std::vector<DepthImageF32> pyramid = BuildDepthPyramid(cpu(), depth_m, {3, 0.05f});
    LevelClasses out;
    out.map = ComputeNormals(cpu(), pyramid[size_t(level)], kK.AtLevel(level), Covariance5());
    std::vector<Eigen::Vector3f> modes = ModesFrom(VoteNormalSphere(cpu(), out.map, grid), grid, 8);
    EXPECT_FALSE(modes.empty()) << path;
    if (modes.empty()) modes.push_back(Eigen::Vector3f(0, 0, -1));
    const ModeAssignment a = AssignNormalModes(cpu(), out.map, modes, Rad(15), range);
    out.classes =
        AssignOffsetClasses(cpu(), out.map, a.mode, modes, PeaksFrom(a, range), DepthTolerance{});
    return out;
  }

  // All four stages on `map`, CPU vs Vulkan, each from the same (CPU-derived) inputs.
  void CompareStages(const NormalMap& map, const std::string& what) {
    const SphereGrid grid;
    const OffsetHistogramRange range;
    const DepthTolerance tol;
    const size_t pixels = map.valid.size();
    const uint64_t valid = std::count(map.valid.begin(), map.valid.end(), 1);

    const std::vector<uint32_t> sphere_cpu = VoteNormalSphere(cpu(), map, grid);
    const std::vector<uint32_t> sphere_gpu = VoteNormalSphere(gpu(), map, grid);
    EXPECT_EQ(Sum(sphere_cpu), valid) << what;
    EXPECT_EQ(Sum(sphere_gpu), valid) << what;
    const uint64_t sphere_moved = MovedVotes(sphere_cpu, sphere_gpu, grid.cols, what + " sphere");
    EXPECT_LE(double(sphere_moved), kHistogramMovedFraction * double(valid)) << what;

    std::vector<Eigen::Vector3f> modes = ModesFrom(sphere_cpu, grid, 8);
    if (modes.empty()) modes.push_back(Eigen::Vector3f(0, 0, -1));
    const ModeAssignment modes_cpu = AssignNormalModes(cpu(), map, modes, Rad(15), range);
    const ModeAssignment modes_gpu = AssignNormalModes(gpu(), map, modes, Rad(15), range);
    const size_t mode_mismatch = Mismatches(modes_cpu.mode, modes_gpu.mode, what + " modes");
    const uint64_t assigned = Sum(modes_cpu.offset_counts);
    const uint64_t assigned_gpu =
        pixels - std::count(modes_gpu.mode.data.begin(), modes_gpu.mode.data.end(), 0);
    EXPECT_EQ(Sum(modes_gpu.offset_counts), assigned_gpu)
        << what << ": one vote per assigned pixel";
    const uint64_t offset_moved =
        MovedVotes(modes_cpu.offset_counts, modes_gpu.offset_counts, range.bins, what + " offsets");
    EXPECT_LE(double(mode_mismatch), kLabelMismatchFraction * double(pixels)) << what;
    EXPECT_LE(double(offset_moved),
              kHistogramMovedFraction * double(std::max<uint64_t>(assigned, 1)))
        << what;

    // Depth sums (whole cm per pixel): equal up to pixels that moved or rounded z * 100 + 0.5
    // across an integer (at most 1 cm each).
    const double cm_cpu = double(Sum(modes_cpu.offset_depth_cm));
    const double cm_gpu = double(Sum(modes_gpu.offset_depth_cm));
    EXPECT_LE(std::abs(cm_cpu - cm_gpu), 1e-4 * std::max(cm_cpu, 1.0)) << what << ": depth sums";

    const std::vector<OffsetPeak> peaks = PeaksFrom(modes_cpu, range);
    const Image<uint16_t> classes_cpu =
        AssignOffsetClasses(cpu(), map, modes_cpu.mode, modes, peaks, tol);
    const Image<uint16_t> classes_gpu =
        AssignOffsetClasses(gpu(), map, modes_cpu.mode, modes, peaks, tol);
    const size_t class_mismatch = Mismatches(classes_cpu, classes_gpu, what + " classes");
    EXPECT_LE(double(class_mismatch), kLabelMismatchFraction * double(pixels)) << what;

    // Components of the same classes: integers, equal element by element.
    const ComponentLabels components_cpu = LabelConnectedComponents(cpu(), classes_cpu);
    const ComponentLabels components_gpu = LabelConnectedComponents(gpu(), classes_cpu);
    EXPECT_EQ(components_gpu.count, components_cpu.count) << what;
    const size_t component_mismatch =
        Mismatches(components_cpu.labels, components_gpu.labels, what + " components");
    EXPECT_EQ(component_mismatch, 0u) << what;

    // One plane per peak (the mode's normal and the peak's offset); the classes are its labels.
    std::vector<Eigen::Vector4f> planes;
    for (const OffsetPeak& p : peaks) {
      const Eigen::Vector3f& n = modes[p.mode - 1];
      planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
    }
    const Image<uint16_t> re_cpu =
        ReassignToPlanes(cpu(), map, classes_cpu, planes, tol, Rad(20), 2);
    const Image<uint16_t> re_gpu =
        ReassignToPlanes(gpu(), map, classes_cpu, planes, tol, Rad(20), 2);
    const size_t re_mismatch = Mismatches(re_cpu, re_gpu, what + " reassign");
    EXPECT_LE(double(re_mismatch), kLabelMismatchFraction * double(pixels)) << what;

    const auto nonzero = [](const Image<uint16_t>& im) {
      return im.data.size() - std::count(im.data.begin(), im.data.end(), 0);
    };
    std::cout << "[parity] " << what << ": " << pixels << " px, " << valid << " normals, "
              << modes.size() << " modes, " << peaks.size() << " peaks, " << nonzero(classes_cpu)
              << " classed, " << nonzero(re_cpu) << " reassigned | sphere votes moved "
              << sphere_moved << ", mode mismatches " << mode_mismatch << ", offset votes moved "
              << offset_moved << ", class mismatches " << class_mismatch
              << ", component mismatches " << component_mismatch << ", reassign mismatches "
              << re_mismatch << "\n";
  }
};

TEST_F(PlaneStagesParityTest, RealTumFrames) {
  for (const std::string& path : BundledTumDepthFrames()) {
    if (path.find("tum_fr1_xyz") == std::string::npos) continue;
    const NormalMap map = ComputeNormals(cpu(), ReadDepthPng(path), kK, Covariance5());
    CompareStages(map, path.substr(path.rfind('/') + 1));
  }
}

// Reassignment keeps a window's labels as a bit set of one, two or four 64-bit words, or, past
// 255 labels, as a list that slides with the window: the same labels moved up by 0, 70, 200 or
// 400 (unused planes in front) must give the same labels, moved up, on every path and backend.
TEST_F(PlaneStagesParityTest, ReassignIsTheSameForAnyNumberOfLabels) {
  const LevelClasses level = ClassesAtLevel(BundledTumDepthFrames()[0], 2);
  const DepthTolerance tol;
  uint16_t classes = 0;
  for (uint16_t c : level.classes.data) classes = std::max(classes, c);
  ASSERT_GE(classes, 2);
  // One plane per class: the least-squares plane of its pixels, so most pixels qualify for one
  // and pixels near borders choose between several.
  const std::vector<SegmentMoments> moments =
      AccumulateSegmentMoments(cpu(), level.map, level.classes, classes);
  std::vector<Eigen::Vector4f> planes;
  for (size_t k = 1; k < moments.size(); ++k) {
    const SegmentMoments& m = moments[k];
    Eigen::Vector4f plane(0, 0, -1, 100.f);  // far away: a class too small to fit
    if (m.count >= 3) {
      const Eigen::Vector3d c = m.sum / double(m.count);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(m.sum_outer / double(m.count) - c * c.transpose());
      Eigen::Vector3d n = e.eigenvectors().col(0);
      if (n.dot(c) > 0) n = -n;
      plane << float(n.x()), float(n.y()), float(n.z()), float(-n.dot(c));
    }
    planes.push_back(plane);
  }
  const Image<uint16_t> base = ReassignToPlanes(cpu(), level.map, level.classes, planes, tol, Rad(20), 2);
  size_t labelled = 0, changed = 0;
  for (size_t i = 0; i < base.data.size(); ++i) {
    labelled += base.data[i] != 0;
    changed += base.data[i] != level.classes.data[i];
  }
  EXPECT_GT(labelled, base.data.size() / 4);
  EXPECT_GT(changed, 0u) << "the test should exercise windows with several labels";
  for (int shift : {70, 200, 400}) {
    Image<uint16_t> moved = level.classes;
    for (uint16_t& c : moved.data) c = c == 0 ? 0 : uint16_t(c + shift);
    std::vector<Eigen::Vector4f> padded(size_t(shift), Eigen::Vector4f(0, 0, -1, 100.f));
    padded.insert(padded.end(), planes.begin(), planes.end());
    Image<uint16_t> expected = base;
    for (uint16_t& c : expected.data) c = c == 0 ? 0 : uint16_t(c + shift);
    const std::string what = std::to_string(classes + shift) + " labels";
    EXPECT_EQ(ReassignToPlanes(cpu(), level.map, moved, padded, tol, Rad(20), 2).data, expected.data) << what;
    EXPECT_EQ(Mismatches(ReassignToPlanes(gpu(), level.map, moved, padded, tol, Rad(20), 2), expected,
                         what + " reassign"),
              0u)
        << what;
  }
  std::cout << "[reassign] " << int(classes) << " classes, " << labelled << " px labelled, "
            << changed << " changed\n";
}

// Stage 7 on real frames: the coarse labels come from the CPU stages 1-3 and 6 run on pyramid
// level `level` of the frame (as host/planes/plane_extraction.cpp does, with one plane per offset
// peak), so both backends refine the same coarse labels. Tolerance: kLabelMismatchFraction of
// the full-resolution pixels, as the other label stages (a distance within a last bit of the
// depth tolerance, or a score tie decided by a last-bit difference, moves a pixel; measured on
// lavapipe: 0 on all four frames, levels 1 and 2, radius 1 and 2).
TEST_F(PlaneStagesParityTest, RefineOnRealTumFrames) {
  const SphereGrid grid;
  const OffsetHistogramRange range;
  const DepthTolerance tol;
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const DepthImageU16 raw = ReadDepthPng(path);
    DepthImageF32 depth_m(raw.width, raw.height, 0.f);
    for (size_t i = 0; i < raw.data.size(); ++i) depth_m.data[i] = raw.data[i] / 5000.f;
    const NormalMap full = ComputeNormals(cpu(), depth_m, kK, Covariance5());
    const std::vector<DepthImageF32> pyramid = BuildDepthPyramid(cpu(), depth_m, {3, 0.05f});
    for (int level : {1, 2}) {
      NormalOptions coarse_options;
      coarse_options.method = NormalMethod::kCovariance;
      coarse_options.window = 3;
      const NormalMap coarse =
          ComputeNormals(cpu(), pyramid[size_t(level)], kK.AtLevel(level), coarse_options);
      const std::vector<Eigen::Vector3f> modes =
          ModesFrom(VoteNormalSphere(cpu(), coarse, grid), grid, 8);
      ASSERT_FALSE(modes.empty()) << path;
      const ModeAssignment a = AssignNormalModes(cpu(), coarse, modes, Rad(15), range);
      const std::vector<OffsetPeak> peaks = PeaksFrom(a, range);
      ASSERT_FALSE(peaks.empty()) << path;
      std::vector<Eigen::Vector4f> planes;
      for (const OffsetPeak& p : peaks) {
        const Eigen::Vector3f& n = modes[p.mode - 1];
        planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
      }
      const Image<uint16_t> classes = AssignOffsetClasses(cpu(), coarse, a.mode, modes, peaks, tol);
      const Image<uint16_t> labels =
          ReassignToPlanes(cpu(), coarse, classes, planes, tol, Rad(20), 2);
      for (int radius : {1, 2}) {
        const std::string what = path.substr(path.rfind('/') + 1) + " level " +
                                 std::to_string(level) + " radius " + std::to_string(radius);
        // host/planes/plane_extraction.h's defaults (45, 30, 60 degrees, edge cells from curvature
        // 0.03): all three normal checks of RefineNormalCheck occur on these frames.
        auto refine = [&](Context& c, Image<uint16_t>* out) {
          RefinePlaneLabels(c, full, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, out);
        };
        // The reusing overload, the Vulkan one from an image of the wrong size.
        Image<uint16_t> ref_cpu, ref_gpu(1, 1, 9);
        refine(cpu(), &ref_cpu);
        refine(gpu(), &ref_gpu);
        ASSERT_EQ(ref_gpu.width, full.width) << what;
        ASSERT_EQ(ref_gpu.height, full.height) << what;
        const size_t mismatch = Mismatches(ref_cpu, ref_gpu, what + " refine");
        const size_t labelled =
            ref_cpu.data.size() - std::count(ref_cpu.data.begin(), ref_cpu.data.end(), 0);
        EXPECT_GT(labelled, ref_cpu.data.size() / 4)
            << what << ": a test that labels little tests little";
        EXPECT_LE(double(mismatch), kLabelMismatchFraction * double(ref_cpu.data.size())) << what;
        EXPECT_EQ(RefinePlaneLabels(gpu(), full, coarse, labels, level, planes,
                                    RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius})
                      .data,
                  ref_gpu.data)
            << what << ": value-returning overload (Vulkan)";
        EXPECT_EQ(RefinePlaneLabels(cpu(), full, coarse, labels, level, planes,
                                    RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius})
                      .data,
                  ref_cpu.data)
            << what << ": value-returning overload (CPU)";
        {
          // Past 63 labels the CPU lists a cell's candidates by search instead of as a bit
          // set: the same coarse labels moved up by 70 (unused planes in front) give the same
          // labels, moved up.
          Image<uint16_t> moved = labels, expected = ref_cpu, shifted;
          for (uint16_t& c : moved.data) c = c == 0 ? 0 : uint16_t(c + 70);
          for (uint16_t& c : expected.data) c = c == 0 ? 0 : uint16_t(c + 70);
          std::vector<Eigen::Vector4f> padded(70, Eigen::Vector4f(0, 0, -1, 100.f));
          padded.insert(padded.end(), planes.begin(), planes.end());
          RefinePlaneLabels(cpu(), full, coarse, moved, level, padded,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &shifted);
          EXPECT_EQ(shifted.data, expected.data) << what << ": labels moved past 63";
        }
        // Labels and their moments from one pass: the labels as before, the moments those of
        // AccumulateSegmentMoments on the same backend, bit for bit.
        for (Context* c : {&cpu(), &gpu()}) {
          const Image<uint16_t>& ref = c == &cpu() ? ref_cpu : ref_gpu;
          const char* name = c == &cpu() ? "cpu" : "vulkan";
          Image<uint16_t> fused;
          std::vector<SegmentMoments> moments;
          RefinePlaneLabels(*c, full, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &fused,
                            &moments);
          EXPECT_EQ(fused.data, ref.data) << what << ": labels with moments on " << name;
          const std::vector<SegmentMoments> separate =
              AccumulateSegmentMoments(*c, full, ref, int(planes.size()));
          ASSERT_EQ(moments.size(), separate.size()) << what << " " << name;
          for (size_t k = 0; k < moments.size(); ++k) {
            EXPECT_EQ(moments[k].count, separate[k].count) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum, separate[k].sum) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum_outer, separate[k].sum_outer)
                << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum_z_cubed, separate[k].sum_z_cubed)
                << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].u_min, separate[k].u_min) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].v_max, separate[k].v_max) << what << " " << name << " label " << k;
          }
        }
        // Full-resolution normals only in the cells RefineNormalCells names (each backend
        // computing its own): the same labels, exactly.
        NormalCellMask mask;
        mask.level = level;
        RefineNormalCells(coarse, labels, planes,
                          RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &mask.cells);
        const size_t needed = size_t(std::count(mask.cells.data.begin(), mask.cells.data.end(), 1));
        EXPECT_GT(needed, 0u) << what;
        EXPECT_LT(needed, mask.cells.data.size() / 2) << what << ": most cells need no normal";
        for (Context* c : {&cpu(), &gpu()}) {
          NormalMap masked;
          ComputeNormals(*c, depth_m, kK, Covariance5(), mask, &masked);
          Image<uint16_t> from_masked;
          RefinePlaneLabels(*c, masked, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius},
                            &from_masked);
          EXPECT_EQ(from_masked.data, (c == &cpu() ? ref_cpu : ref_gpu).data)
              << what << ": refine from masked normals on " << (c == &cpu() ? "cpu" : "vulkan");
          // From the depth image directly (no normal map: on the CPU row by row, on the device
          // one submit): the same labels and moments as the two calls.
          Image<uint16_t> from_depth;
          std::vector<SegmentMoments> depth_moments;
          RefinePlaneLabelsFromDepth(*c, depth_m, kK, Covariance5(), mask, coarse, labels, level,
                                     planes,
                                     RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius},
                                     &from_depth, &depth_moments);
          EXPECT_EQ(from_depth.data, from_masked.data) << what << ": from depth";
          const std::vector<SegmentMoments> expected =
              AccumulateSegmentMoments(*c, masked, from_masked, int(planes.size()));
          ASSERT_EQ(depth_moments.size(), expected.size()) << what;
          for (size_t k = 0; k < expected.size(); ++k) {
            EXPECT_EQ(depth_moments[k].count, expected[k].count) << what << " label " << k;
            EXPECT_EQ(depth_moments[k].sum_outer, expected[k].sum_outer) << what << " label " << k;
          }
        }
        std::cout << "[parity] " << what << ": " << planes.size() << " planes, " << labelled
                  << " of " << ref_cpu.data.size() << " px labelled, refine mismatches "
                  << mismatch << "; normals needed in " << needed << " of "
                  << mask.cells.data.size() << " cells\n";
      }
    }
  }
}

// Stage 4 on class images of real frames (stages 1-3 on the CPU, at full resolution and at
// pyramid level 2 as the plane pipeline clusters): integer labels, so no tolerance: labels
// and counts must be equal element by element.
TEST_F(PlaneStagesParityTest, ComponentsOnRealTumFrames) {
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    for (int level : {0, 2}) {
      const Image<uint16_t> classes = ClassesAtLevel(path, level).classes;
      const std::string what = path.substr(path.rfind('/') + 1) + " level " + std::to_string(level);
      const ComponentLabels c = LabelConnectedComponents(cpu(), classes);
      const ComponentLabels g = LabelConnectedComponents(gpu(), classes);
      EXPECT_GT(c.count, 10) << what << ": a test with few components tests little";
      EXPECT_EQ(g.count, c.count) << what;
      const size_t mismatch = Mismatches(c.labels, g.labels, what + " components");
      EXPECT_EQ(mismatch, 0u) << what;
      EXPECT_EQ(LabelConnectedComponents(gpu(), classes).labels.data, g.labels.data)
          << what << ": second call, kept workspaces";
      std::cout << "[parity] " << what << ": " << classes.width << "x" << classes.height << ", "
                << c.count << " components, label mismatches " << mismatch << "\n";
    }
  }
}

// Stage 5 on real frames: the device's float row slots against the CPU's double sums, on the
// components of a real frame (uint32 labels, many small segments), at full resolution and at
// level 2, and on a 16-bit image of 3000 labels that makes the device loop over label chunks.
// Counts and bounding boxes are integers and must be equal; sums agree to 1e-6 relative; the
// fitted normal of every segment of >= 100 pixels to 1e-3 rad and its RMS to 1 %.
TEST_F(PlaneStagesParityTest, MomentsOnRealTumFrames) {
  auto compare = [](const std::vector<SegmentMoments>& c, const std::vector<SegmentMoments>& g,
                    const std::string& what) {
    ASSERT_EQ(c.size(), g.size()) << what;
    double worst_sum = 0, worst_outer = 0, worst_z3 = 0, worst_angle = 0, worst_rms = 0;
    size_t fitted = 0;
    for (size_t k = 0; k < c.size(); ++k) {
      ASSERT_EQ(g[k].count, c[k].count) << what << " label " << k;
      if (c[k].count == 0) continue;
      EXPECT_EQ(g[k].u_min, c[k].u_min) << what << " label " << k;
      EXPECT_EQ(g[k].u_max, c[k].u_max) << what << " label " << k;
      EXPECT_EQ(g[k].v_min, c[k].v_min) << what << " label " << k;
      EXPECT_EQ(g[k].v_max, c[k].v_max) << what << " label " << k;
      worst_sum = std::max(worst_sum, (g[k].sum - c[k].sum).norm() / c[k].sum.norm());
      worst_outer =
          std::max(worst_outer, (g[k].sum_outer - c[k].sum_outer).norm() / c[k].sum_outer.norm());
      worst_z3 =
          std::max(worst_z3, std::abs(g[k].sum_z_cubed - c[k].sum_z_cubed) / c[k].sum_z_cubed);
      if (c[k].count < 100) continue;
      auto fit = [](const SegmentMoments& m) {
        const Eigen::Vector3d mean = m.sum / double(m.count);
        const Eigen::Matrix3d scatter = m.sum_outer / double(m.count) - mean * mean.transpose();
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(scatter);
        return std::make_pair(Eigen::Vector3d(e.eigenvectors().col(0)),
                              std::sqrt(std::max(e.eigenvalues()(0), 0.0)));
      };
      const auto [nc, rc] = fit(c[k]);
      const auto [ng, rg] = fit(g[k]);
      worst_angle = std::max(worst_angle, std::acos(std::min(1.0, std::abs(nc.dot(ng)))));
      if (rc > 1e-4) worst_rms = std::max(worst_rms, std::abs(rg - rc) / rc);
      ++fitted;
    }
    EXPECT_LE(worst_sum, 1e-6) << what;
    EXPECT_LE(worst_outer, 1e-6) << what;
    EXPECT_LE(worst_z3, 1e-6) << what;
    EXPECT_LE(worst_angle, 1e-3) << what;
    EXPECT_LE(worst_rms, 1e-2) << what;
    std::cout << "[parity] moments " << what << ": " << c.size() - 1 << " labels, " << fitted
              << " fitted | worst relative sum " << worst_sum << ", outer " << worst_outer
              << ", z^3 " << worst_z3 << "; normal " << worst_angle << " rad, rms " << worst_rms
              << "\n";
  };
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const std::string name = path.substr(path.rfind('/') + 1);
    for (int level : {0, 2}) {
      const LevelClasses at = ClassesAtLevel(path, level);
      const NormalMap& map = at.map;
      const ComponentLabels comps = LabelConnectedComponents(cpu(), at.classes);
      compare(AccumulateSegmentMoments(cpu(), map, comps.labels, comps.count),
              AccumulateSegmentMoments(gpu(), map, comps.labels, comps.count),
              name + " components level " + std::to_string(level));
      if (level != 0) continue;
      Image<uint16_t> many(map.width, map.height, 0);
      for (size_t i = 0; i < many.data.size(); ++i) many.data[i] = uint16_t(1 + (i / 7) % 3000);
      compare(AccumulateSegmentMoments(cpu(), map, many, 3000),
              AccumulateSegmentMoments(gpu(), map, many, 3000), name + " 3000 labels");
      EXPECT_THROW(AccumulateSegmentMoments(gpu(), map, many, 2999), Error) << "label 3000 > count";
    }
  }
}

// Sizes that leave partial words (4 uint8 or 2 uint16 pixels per word) and partial groups,
// cut from a real frame's normal map.
TEST_F(PlaneStagesParityTest, EdgeSizes) {
  const NormalMap full =
      ComputeNormals(cpu(), ReadDepthPng(BundledTumDepthFrames()[0]), kK, Covariance5());
  for (auto [w, h] : {std::pair{1, 1}, {3, 1}, {63, 63}, {65, 65}, {641, 479}}) {
    NormalMap crop;
    crop.width = w;
    crop.height = h;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        // Offset into the frame so that the 1x1 and 3x1 crops hold valid normals.
        const size_t i =
            size_t((v + 200) % full.height) * full.width + size_t((u + 300) % full.width);
        crop.points.push_back(full.points[i]);
        crop.normals.push_back(full.normals[i]);
        crop.valid.push_back(full.valid[i]);
      }
    }
    CompareStages(crop, std::to_string(w) + "x" + std::to_string(h));
  }
}

// The discrete-GPU data path (device-local buffers, staging copies both ways) and repeated
// calls into the kept workspaces (histograms re-zeroed, images fully rewritten) give results
// identical to one call on the mapped path.
TEST_F(PlaneStagesParityTest, StagingPathAndRepeatCallsAgreeExactly) {
  ContextOptions o;
  o.quiet = true;
  o.enable_validation = true;
  o.force_staging_buffers = true;
  Context staged(Backend::kVulkan, o);
  const NormalMap map =
      ComputeNormals(cpu(), ReadDepthPng(BundledTumDepthFrames()[1]), kK, Covariance5());
  const SphereGrid grid;
  const OffsetHistogramRange range;
  const DepthTolerance tol;
  const std::vector<uint32_t> sphere = VoteNormalSphere(gpu(), map, grid);
  EXPECT_EQ(VoteNormalSphere(gpu(), map, grid), sphere) << "second call, kept workspace";
  EXPECT_EQ(VoteNormalSphere(staged, map, grid), sphere) << "staging path";
  const std::vector<Eigen::Vector3f> modes = ModesFrom(sphere, grid, 8);
  ASSERT_FALSE(modes.empty());
  const ModeAssignment a = AssignNormalModes(gpu(), map, modes, Rad(15), range);
  for (Context* c : {&gpu(), &staged}) {
    const ModeAssignment b = AssignNormalModes(*c, map, modes, Rad(15), range);
    EXPECT_EQ(a.mode.data, b.mode.data);
    EXPECT_EQ(a.offset_counts, b.offset_counts);
  }
  const std::vector<OffsetPeak> peaks = PeaksFrom(a, range);
  ASSERT_FALSE(peaks.empty());
  const Image<uint16_t> classes = AssignOffsetClasses(gpu(), map, a.mode, modes, peaks, tol);
  EXPECT_EQ(AssignOffsetClasses(staged, map, a.mode, modes, peaks, tol).data, classes.data);
  std::vector<Eigen::Vector4f> planes;
  for (const OffsetPeak& p : peaks) {
    const Eigen::Vector3f& n = modes[p.mode - 1];
    planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
  }
  const Image<uint16_t> re = ReassignToPlanes(gpu(), map, classes, planes, tol, Rad(20), 2);
  EXPECT_EQ(ReassignToPlanes(staged, map, classes, planes, tol, Rad(20), 2).data, re.data);
  const ComponentLabels components = LabelConnectedComponents(gpu(), classes);
  const ComponentLabels components_staged = LabelConnectedComponents(staged, classes);
  EXPECT_EQ(components_staged.count, components.count);
  EXPECT_EQ(components_staged.labels.data, components.labels.data);
  for (const std::string& m : staged.validation_messages()) ADD_FAILURE() << m;
}

}  // namespace
}  // namespace vkslam::testing
