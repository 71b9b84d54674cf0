// ComputeNormals: analytic ground truth, CPU vs Vulkan parity on real TUM frames, invariants
// and bad input. Normals are compared by angle; masks exactly.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

const PinholeIntrinsics kK = TumFreiburg1Intrinsics();

NormalOptions Cross() { return NormalOptions{}; }
NormalOptions Covariance(int window) {
  NormalOptions o;
  o.method = NormalMethod::kCovariance;
  o.window = window;
  return o;
}

// Largest angle between estimated and true normals over valid pixels at least `margin` pixels
// from the image border; also counts valid pixels.
template <typename TrueNormal>
double MaxAngleDeg(const NormalMap& map, int margin, TrueNormal truth, int* valid_count) {
  double worst = 0;
  *valid_count = 0;
  for (int v = margin; v < map.height - margin; ++v) {
    for (int u = margin; u < map.width - margin; ++u) {
      const size_t i = size_t(v) * map.width + u;
      if (!map.valid[i]) continue;
      ++*valid_count;
      const Eigen::Vector3f t = truth(u, v, map.points[i]);
      worst = std::max(worst, AngleRad(map.normals[i], Eigen::Vector4f(t.x(), t.y(), t.z(), 0)));
    }
  }
  return worst * 180.0 / M_PI;
}

class NormalsTest : public BackendTest {};

// Planes at 2 m tilted 0, 30 and 60 degrees about x and y: every interior pixel valid, normal
// within 0.05 deg (float depth; what remains is float rounding of the unprojection).
TEST_P(NormalsTest, TiltedPlanesMatchTheirNormal) {
  for (float tilt_deg : {0.f, 30.f, 60.f}) {
    const float t = tilt_deg * float(M_PI) / 180.f;
    const Eigen::Vector3f n = Eigen::Vector3f(std::sin(t) * 0.6f, std::sin(t) * 0.8f, -std::cos(t)).normalized();
    // n . X = -2 cos(t) puts the plane through (0, 0, 2) and makes n face the camera.
    const DepthImageF32 depth = RenderPlane(160, 120, kK, n, -2.f * std::cos(t));
    for (const NormalOptions& o : {Cross(), Covariance(3), Covariance(5), Covariance(7)}) {
      const NormalMap map = ComputeNormals(context(), depth, kK, o);
      int valid = 0;
      const double worst = MaxAngleDeg(map, 4, [&](int, int, const Eigen::Vector4f&) { return n; }, &valid);
      EXPECT_EQ(valid, (160 - 8) * (120 - 8)) << "tilt " << tilt_deg;
      EXPECT_LT(worst, 0.05) << "tilt " << tilt_deg << " window " << o.window;
    }
  }
}

// Sphere of radius 0.5 m at 2 m: normal = (p - c) / r, within 0.5 deg (cross) and 1 deg (PCA 5,
// whose window spans ~1 deg of arc: the bound is the discretisation, not noise).
TEST_P(NormalsTest, SphereNormalsPointOutward) {
  const Eigen::Vector3f c(0.f, 0.f, 2.f);
  const DepthImageF32 depth = RenderSphere(320, 240, kK, c, 0.5f);
  auto truth = [&](int, int, const Eigen::Vector4f& p) { return Eigen::Vector3f(p.head<3>() - c).normalized(); };
  for (const auto& [o, bound] : {std::pair{Cross(), 0.5}, std::pair{Covariance(5), 1.0}}) {
    NormalMap map = ComputeNormals(context(), depth, kK, o);
    // Score only pixels whose whole window is on the sphere (silhouette pixels see grazing rays).
    int valid = 0;
    double worst = 0;
    for (int v = 4; v < map.height - 4; ++v) {
      for (int u = 4; u < map.width - 4; ++u) {
        bool inside = true;
        for (int dv = -3; dv <= 3; ++dv)
          for (int du = -3; du <= 3; ++du) inside &= depth.at(u + du, v + dv) > 0.f;
        const size_t i = size_t(v) * map.width + u;
        if (!inside || !map.valid[i]) continue;
        // Stay away from the rim, where the surface is seen at grazing angles.
        const Eigen::Vector3f t = truth(u, v, map.points[i]);
        if (-t.dot(map.points[i].head<3>().normalized()) < 0.5f) continue;
        ++valid;
        worst = std::max(worst, AngleRad(map.normals[i], Eigen::Vector4f(t.x(), t.y(), t.z(), 0)) * 180 / M_PI);
      }
    }
    EXPECT_GT(valid, 5000);
    EXPECT_LT(worst, bound) << "method window " << o.window;
  }
}

// Box corner: three orthogonal walls meeting 2 m away. Pixels farther than the window from a
// crease get their wall's exact normal; creases are where the depth test leaves it ambiguous.
TEST_P(NormalsTest, BoxCornerWallsKeepTheirNormals) {
  const int w = 200, h = 150;
  const Eigen::Vector3f walls[3] = {Eigen::Vector3f(1, 0, -1).normalized(),
                                    Eigen::Vector3f(-1, 0, -1).normalized(),
                                    Eigen::Vector3f(0, 1, -0.3f).normalized()};
  // Room corner seen from inside: each pixel takes the nearest wall (convex from the camera).
  DepthImageF32 depth(w, h, 0.f);
  Image<int> label(w, h, -1);
  const Eigen::Vector3f corner(0.f, 0.3f, 2.f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3f ray((u - kK.cx) / kK.fx, (v - kK.cy) / kK.fy, 1.f);
      float best = std::numeric_limits<float>::infinity();
      for (int k = 0; k < 3; ++k) {
        const float z = walls[k].dot(corner) / walls[k].dot(ray);
        if (z > 0 && z < best) { best = z; label.at(u, v) = k; }
      }
      depth.at(u, v) = best;
    }
  }
  for (const NormalOptions& o : {Cross(), Covariance(5)}) {
    const NormalMap map = ComputeNormals(context(), depth, kK, o);
    int scored = 0;
    double worst = 0;
    for (int v = 4; v < h - 4; ++v) {
      for (int u = 4; u < w - 4; ++u) {
        bool same = true;
        for (int dv = -3; dv <= 3; ++dv)
          for (int du = -3; du <= 3; ++du) same &= label.at(u + du, v + dv) == label.at(u, v);
        const size_t i = size_t(v) * w + u;
        if (!same) continue;
        ASSERT_TRUE(map.valid[i]) << "pixel " << u << "," << v;
        const Eigen::Vector3f t = walls[label.at(u, v)];
        worst = std::max(worst, AngleRad(map.normals[i], Eigen::Vector4f(t.x(), t.y(), t.z(), 0)) * 180 / M_PI);
        ++scored;
      }
    }
    EXPECT_GT(scored, w * h / 2);
    EXPECT_LT(worst, 0.05);
  }
}

// On every bundled TUM frame: unit normals facing the camera, exact zeros where invalid,
// points exactly where depth is valid, curvature in range.
TEST_P(NormalsTest, InvariantsOnRealFrames) {
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const DepthImageU16 depth = ReadDepthPng(path);
    for (const NormalOptions& o : {Cross(), Covariance(3), Covariance(5), Covariance(7)}) {
      const NormalMap map = ComputeNormals(context(), depth, kK, o);
      size_t valid = 0;
      for (size_t i = 0; i < depth.data.size(); ++i) {
        const bool has_depth = depth.data[i] > 0;
        ASSERT_EQ(map.points[i].w(), has_depth ? 1.f : 0.f) << path << " pixel " << i;
        if (has_depth) {
          ASSERT_FLOAT_EQ(map.points[i].z(), depth.data[i] / 5000.f);
        }
        if (!map.valid[i]) {
          ASSERT_EQ(map.normals[i], Eigen::Vector4f::Zero()) << "pixel " << i;
          continue;
        }
        ++valid;
        ASSERT_TRUE(has_depth);
        ASSERT_NEAR(map.normals[i].head<3>().norm(), 1.f, 1e-5f) << "pixel " << i;
        ASSERT_LE(map.normals[i].head<3>().dot(map.points[i].head<3>()), 0.f) << "pixel " << i;
        const float curvature = map.normals[i].w();
        ASSERT_GE(curvature, 0.f);
        if (o.method == NormalMethod::kCovariance) ASSERT_LE(curvature, 1.f / 3.f + 1e-6f);
      }
      EXPECT_GT(valid, depth.data.size() / 2) << path;  // these frames are mostly measured
    }
  }
}

TEST_P(NormalsTest, InputIsNotModifiedAndRepeatCallsAgreeExactly) {
  const DepthImageU16 depth = ReadDepthPng(BundledTumDepthFrames()[0]);
  const DepthImageU16 copy = depth;
  const NormalMap a = ComputeNormals(context(), depth, kK, Covariance(5));
  NormalMap b;
  ComputeNormals(context(), depth, kK, Covariance(5), &b);
  ComputeNormals(context(), depth, kK, Covariance(5), &b);  // reuses b's storage
  EXPECT_EQ(depth.data, copy.data);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_TRUE(std::equal(a.normals.begin(), a.normals.end(), b.normals.begin()));
}

TEST_P(NormalsTest, NonFiniteFloatDepthIsInvalidByDefaultOrAnError) {
  DepthImageF32 depth = RenderPlane(64, 48, kK, Eigen::Vector3f(0, 0, -1), -1.5f);
  depth.at(10, 10) = std::numeric_limits<float>::quiet_NaN();
  depth.at(20, 20) = std::numeric_limits<float>::infinity();
  depth.at(30, 30) = -std::numeric_limits<float>::infinity();
  const NormalMap map = ComputeNormals(context(), depth, kK, Cross());
  for (auto [u, v] : {std::pair{10, 10}, {20, 20}, {30, 30}}) {
    EXPECT_EQ(map.valid[v * 64 + u], 0);
    EXPECT_EQ(map.points[v * 64 + u], Eigen::Vector4f::Zero());
    EXPECT_EQ(map.valid[v * 64 + u + 1], 1) << "neighbour falls back to a one-sided difference";
  }
  NormalOptions strict = Cross();
  strict.non_finite_depth = NonFiniteDepth::kError;
  try {
    ComputeNormals(context(), depth, kK, strict);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument);
    EXPECT_THAT(e.what(), HasSubstr("(u=10, v=10)"));
    EXPECT_THAT(e.what(), HasSubstr("not finite"));
  }
}

TEST_P(NormalsTest, DegenerateImages) {
  // All invalid: defined result, nothing valid.
  const NormalMap none = ComputeNormals(context(), DepthImageU16(40, 30, 0), kK, Covariance(5));
  EXPECT_EQ(std::count(none.valid.begin(), none.valid.end(), 1), 0);
  // 1x1: the point exists but has no neighbours, so no normal.
  const NormalMap one = ComputeNormals(context(), DepthImageU16(1, 1, 10000), kK, Cross());
  EXPECT_EQ(one.points[0].w(), 1.f);
  EXPECT_EQ(one.valid[0], 0);
  // Depth range: everything beyond max_depth_m is invalid.
  NormalOptions near = Cross();
  near.max_depth_m = 1.f;
  const NormalMap far = ComputeNormals(context(), DepthImageU16(8, 8, 10000), kK, near);
  EXPECT_EQ(far.points[27].w(), 0.f);
}

void ExpectInvalid(const std::function<void()>& call, const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected an error containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(fragment));
  }
}

TEST_P(NormalsTest, BadInputIsRejectedWithAClearMessage) {
  Context& c = context();
  const DepthImageU16 ok(8, 8, 5000);
  ExpectInvalid([&] { ComputeNormals(c, DepthImageU16(), kK); }, "empty");
  DepthImageU16 wrong_size = ok;
  wrong_size.data.resize(10);
  ExpectInvalid([&] { ComputeNormals(c, wrong_size, kK); }, "has 10 pixels but width x height = 8x8");
  ExpectInvalid([&] { ComputeNormals(c, ok, PinholeIntrinsics{0.f, 500.f, 4.f, 4.f}); }, "fx = 0");
  ExpectInvalid([&] { ComputeNormals(c, ok, PinholeIntrinsics{500.f, -1.f, 4.f, 4.f}); }, "fy = -1");
  ExpectInvalid([&] { ComputeNormals(c, ok, PinholeIntrinsics{500.f, 500.f, NAN, 4.f}); }, "cx = nan");
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, Covariance(4)); }, "window = 4 must be 3, 5 or 7");
  NormalOptions few = Covariance(5);
  few.min_neighbours = 5;
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, few); }, "min_neighbours = 5 must be in [6, 25]");
  NormalOptions scale;
  scale.depth_scale = 0.f;
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, scale); }, "depth_scale = 0");
  NormalOptions jump;
  jump.max_depth_jump_ratio = -1.f;
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, jump); }, "max_depth_jump_ratio = -1");
  NormalOptions range;
  range.min_depth_m = 3.f;
  range.max_depth_m = 2.f;
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, range); },
                "NormalOptions::max_depth_m = 2 must be finite and > min_depth_m = 3");
  DepthImageF32 negative(8, 8, 1.f);
  negative.at(3, 5) = -0.5f;
  ExpectInvalid([&] { ComputeNormals(c, negative, kK); }, "(u=3, v=5) is -0.5: negative depth");
  ExpectInvalid([&] { ComputeNormals(c, ok, kK, {}, nullptr); }, "null");
}

// A depth image in metres cut (and tiled) from a bundled frame, from (200, 150) on so that
// small crops hold measured desk and wall.
DepthImageF32 MetresCrop(int w, int h) {
  const DepthImageU16 frame = ReadDepthPng(BundledTumDepthFrames()[1]);
  DepthImageF32 out(w, h, 0.f);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      out.at(u, v) = frame.at((u + 200) % frame.width, (v + 150) % frame.height) / 5000.f;
    }
  }
  return out;
}

// A cell mask of the pyramid size at `level` (rounded down) with a scattered pattern.
NormalCellMask PatternMask(int w, int h, int level) {
  NormalCellMask m;
  m.level = level;
  m.cells = Image<uint8_t>(std::max(1, w >> level), std::max(1, h >> level), 0);
  for (int v = 0; v < m.cells.height; ++v) {
    for (int u = 0; u < m.cells.width; ++u) m.cells.at(u, v) = (u * 7 + v * 3) % 5 < 2;
  }
  return m;
}

// With a cell mask, pixels of wanted cells get exactly the unmasked call's normal; the others a
// zero normal and valid = 0; every pixel its point (the last cell column and row take the
// pixels past cells << level).
TEST_P(NormalsTest, MaskedNormalsAreTheUnmaskedOnesInWantedCells) {
  for (auto [w, h, level] : {std::tuple{640, 480, 2}, {641, 479, 2}, {37, 23, 0}, {9, 70, 3}}) {
    const DepthImageF32 depth = MetresCrop(w, h);
    const NormalCellMask mask = PatternMask(w, h, level);
    for (const NormalOptions& o : {Cross(), Covariance(5)}) {
      const std::string what = std::to_string(w) + "x" + std::to_string(h) + " level " +
                               std::to_string(level) +
                               (o.method == NormalMethod::kCrossProduct ? " cross" : " pca5");
      const NormalMap all = ComputeNormals(context(), depth, kK, o);
      NormalMap some;
      ComputeNormals(context(), depth, kK, o, mask, &some);
      size_t wanted_valid = 0;
      for (int v = 0; v < h; ++v) {
        for (int u = 0; u < w; ++u) {
          const size_t i = size_t(v) * size_t(w) + size_t(u);
          ASSERT_EQ(some.points[i], all.points[i]) << what << " (" << u << ", " << v << ")";
          const bool wanted = mask.cells.at(std::min(u >> level, mask.cells.width - 1),
                                            std::min(v >> level, mask.cells.height - 1)) != 0;
          if (wanted) {
            ASSERT_EQ(some.valid[i], all.valid[i]) << what << " (" << u << ", " << v << ")";
            ASSERT_EQ(some.normals[i], all.normals[i]) << what << " (" << u << ", " << v << ")";
            wanted_valid += all.valid[i];
          } else {
            ASSERT_EQ(some.valid[i], 0) << what << " (" << u << ", " << v << ")";
            ASSERT_EQ(some.normals[i], Eigen::Vector4f::Zero()) << what << " (" << u << ", " << v << ")";
          }
        }
      }
      EXPECT_GT(wanted_valid, size_t(w) * size_t(h) / 10) << what << ": a test of few normals tests little";
    }
  }
  // Bad masks name the problem.
  const DepthImageF32 depth = MetresCrop(16, 8);
  NormalMap out;
  NormalCellMask m = PatternMask(16, 8, 2);
  m.level = 9;
  ExpectInvalid([&] { ComputeNormals(context(), depth, kK, {}, m, &out); }, "level = 9");
  m = PatternMask(16, 8, 2);
  m.cells = Image<uint8_t>(5, 2, 1);  // a fifth column would start at u = 16
  ExpectInvalid([&] { ComputeNormals(context(), depth, kK, {}, m, &out); }, "do not tile a 16x8 image");
  m.cells = Image<uint8_t>();
  ExpectInvalid([&] { ComputeNormals(context(), depth, kK, {}, m, &out); }, "NormalCellMask: 0x0");
  m.cells = Image<uint8_t>(4, 2, 1);
  m.cells.data.pop_back();
  ExpectInvalid([&] { ComputeNormals(context(), depth, kK, {}, m, &out); }, "(7 values)");
}

VKSLAM_INSTANTIATE_BACKENDS(NormalsTest);

// ---- CPU vs Vulkan parity -------------------------------------------------------------

struct ParityStats {
  double max_angle_rad = 0;
  double max_point_abs = 0;
  double max_curvature_abs = 0;
  size_t mask_mismatches = 0;
  size_t valid = 0;
};

ParityStats Compare(const NormalMap& a, const NormalMap& b) {
  ParityStats s;
  for (size_t i = 0; i < a.valid.size(); ++i) {
    if (a.valid[i] != b.valid[i] || a.points[i].w() != b.points[i].w()) {
      if (s.mask_mismatches++ < 5) {
        ADD_FAILURE() << "mask differs at pixel (u=" << i % a.width << ", v=" << i / a.width
                      << "): cpu " << int(a.valid[i]) << " vulkan " << int(b.valid[i]);
      }
      continue;
    }
    s.max_point_abs = std::max(s.max_point_abs, double((a.points[i] - b.points[i]).cwiseAbs().maxCoeff()));
    if (!a.valid[i]) continue;
    ++s.valid;
    s.max_angle_rad = std::max(s.max_angle_rad, AngleRad(a.normals[i], b.normals[i]));
    s.max_curvature_abs = std::max(s.max_curvature_abs, double(std::abs(a.normals[i].w() - b.normals[i].w())));
  }
  return s;
}

void ExpectParity(const ParityStats& s, const std::string& what) {
  EXPECT_EQ(s.mask_mismatches, 0u) << what;
  EXPECT_LE(s.max_angle_rad, kNormalParityMaxAngleRad) << what;
  EXPECT_LE(s.max_point_abs, kPointParityAbsM) << what;
  EXPECT_LE(s.max_curvature_abs, kCurvatureParityAbs) << what;
  std::cout << "[parity] " << what << ": valid " << s.valid << ", max angle " << s.max_angle_rad
            << " rad, max point diff " << s.max_point_abs << " m, max curvature diff "
            << s.max_curvature_abs << "\n";
}

class NormalsParityTest : public ParityTest {};

TEST_F(NormalsParityTest, RealTumFramesAllMethods) {
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const DepthImageU16 depth = ReadDepthPng(path);
    for (const NormalOptions& o : {Cross(), Covariance(3), Covariance(5), Covariance(7)}) {
      const std::string what = path.substr(path.rfind('/') + 1) + " " +
                               (o.method == NormalMethod::kCrossProduct ? "cross" : "pca" + std::to_string(o.window));
      ExpectParity(Compare(ComputeNormals(cpu(), depth, kK, o), ComputeNormals(gpu(), depth, kK, o)), what);
    }
  }
}

TEST_F(NormalsParityTest, MaskedRealFrames) {
  for (auto [w, h, level] : {std::tuple{640, 480, 2}, {641, 479, 2}, {65, 63, 1}}) {
    const DepthImageF32 depth = MetresCrop(w, h);
    const NormalCellMask mask = PatternMask(w, h, level);
    for (const NormalOptions& o : {Cross(), Covariance(5)}) {
      NormalMap a, b;
      ComputeNormals(cpu(), depth, kK, o, mask, &a);
      ComputeNormals(gpu(), depth, kK, o, mask, &b);
      ExpectParity(Compare(a, b), std::to_string(w) + "x" + std::to_string(h) + " masked " +
                                      (o.method == NormalMethod::kCrossProduct ? "cross" : "pca5"));
    }
  }
}

// Sizes around workgroup multiples and odd sizes, cut from a real frame (uint16 and float).
TEST_F(NormalsParityTest, EdgeSizes) {
  const DepthImageU16 frame = ReadDepthPng(BundledTumDepthFrames()[1]);
  for (auto [w, h] : {std::pair{1, 1}, {63, 63}, {64, 64}, {65, 65}, {641, 479}, {3, 700}}) {
    DepthImageU16 crop(w, h, 0);
    DepthImageF32 crop_m(w, h, 0.f);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        crop.at(u, v) = frame.at(u % frame.width, v % frame.height);
        crop_m.at(u, v) = crop.at(u, v) == 0 ? NAN : crop.at(u, v) / 5000.f;
      }
    }
    for (const NormalOptions& o : {Cross(), Covariance(7)}) {
      const std::string what = std::to_string(w) + "x" + std::to_string(h) +
                               (o.method == NormalMethod::kCrossProduct ? " cross" : " pca7");
      ExpectParity(Compare(ComputeNormals(cpu(), crop, kK, o), ComputeNormals(gpu(), crop, kK, o)), what);
      ExpectParity(Compare(ComputeNormals(cpu(), crop_m, kK, o), ComputeNormals(gpu(), crop_m, kK, o)), what + " float");
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
