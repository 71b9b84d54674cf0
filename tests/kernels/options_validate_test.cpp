// Validate() of the engine's and kernels' options structs: the defaults are valid, a broken
// field is named as "Struct::field" (nested ones as "Outer::member.field"), and the calls that
// take the options throw that same message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

constexpr float kNan = NAN;

// Expects call() to throw Error (kInvalidArgument) whose message is exactly `message`.
void ExpectThrowsProblem(const std::function<void()>& call, const std::string& message) {
  ASSERT_FALSE(message.empty());
  try {
    call();
    ADD_FAILURE() << "no error; expected: " << message;
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
    EXPECT_THAT(e.what(), HasSubstr(message));
  }
}

TEST(OptionsValidateTest, DefaultsAreValid) {
  EXPECT_EQ(ContextOptions{}.Validate(), "");
  EXPECT_EQ(PointGridOptions{}.Validate(), "");
  EXPECT_EQ(PyramidOptions{}.Validate(), "");
  EXPECT_EQ(NormalOptions{}.Validate(), "");
  NormalOptions covariance;
  covariance.method = NormalMethod::kCovariance;
  EXPECT_EQ(covariance.Validate(), "");
  EXPECT_EQ(NormalSpaceOptions{}.Validate(), "");
  EXPECT_EQ(LoamOptions{}.Validate(), "");
  EXPECT_EQ(PointNormalOptions{}.Validate(), "");
  EXPECT_EQ(BilateralOptions{}.Validate(), "");
  BilateralOptions bilateral;
  bilateral.enabled = true;
  EXPECT_EQ(bilateral.Validate(), "");
  EXPECT_EQ(RgbdFrameOptions{}.Validate(), "");
  EXPECT_EQ(SphereGrid{}.Validate(), "");
  EXPECT_EQ(OffsetHistogramRange{}.Validate(), "");
  EXPECT_EQ(DepthTolerance{}.Validate(), "");
  EXPECT_EQ(RefineParams{}.Validate(), "");
}

TEST(OptionsValidateTest, ContextOptions) {
  ContextOptions o;
  o.cpu_threads = -1;
  EXPECT_EQ(o.Validate(), "ContextOptions::cpu_threads = -1 must be >= 0");
  o = {};
  o.device_index = -2;
  EXPECT_EQ(o.Validate(),
            "ContextOptions::device_index = -2 must be -1 (choose by type) or a device index");
  o.quiet = true;
  ExpectThrowsProblem([&] { Context c(Backend::kCpu, o); }, o.Validate());
}

TEST(OptionsValidateTest, PointGridOptions) {
  EXPECT_EQ(PointGridOptions{0.f}.Validate(),
            "PointGridOptions::cell_size_m = 0 must be finite and > 0");
  EXPECT_EQ(PointGridOptions{kNan}.Validate(),
            "PointGridOptions::cell_size_m = nan must be finite and > 0");
  const PointCloud cloud = MakePointCloud({Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(1, 0, 1)});
  ExpectThrowsProblem([&] { PointGrid grid(SharedContext(Backend::kCpu), cloud, {-1.f}); },
                      "PointGridOptions::cell_size_m = -1 must be finite and > 0");
}

TEST(OptionsValidateTest, PyramidOptions) {
  PyramidOptions o;
  o.levels = 0;
  EXPECT_EQ(o.Validate(), "PyramidOptions::levels = 0 must be in [1, 16]");
  o = {};
  o.max_depth_jump_ratio = 1.f;
  EXPECT_EQ(o.Validate(), "PyramidOptions::max_depth_jump_ratio = 1 must be in (0, 1)");
  o = {};
  o.levels = 17;
  ExpectThrowsProblem(
      [&] { BuildDepthPyramid(SharedContext(Backend::kCpu), DepthImageF32(8, 8, 1.f), o); },
      "PyramidOptions::levels = 17 must be in [1, 16]");
}

TEST(OptionsValidateTest, NormalOptions) {
  EXPECT_STREQ(EnumName(NormalMethod::kCrossProduct), "cross-product");
  EXPECT_STREQ(EnumName(NormalMethod::kCovariance), "covariance");
  EXPECT_STREQ(EnumName(NonFiniteDepth::kTreatAsInvalid), "invalid");
  EXPECT_STREQ(EnumName(NonFiniteDepth::kError), "error");
  EXPECT_EQ(ParseEnum<NormalMethod>("Covariance"), NormalMethod::kCovariance);

  NormalOptions o;
  o.method = static_cast<NormalMethod>(5);
  EXPECT_EQ(o.Validate(), "NormalOptions::method = 5 is not a NormalMethod value");
  o = {};
  o.method = NormalMethod::kCovariance;
  o.window = 4;
  EXPECT_EQ(o.Validate(), "NormalOptions::window = 4 must be 3, 5 or 7");
  o.window = 3;
  o.min_neighbours = 10;
  EXPECT_EQ(o.Validate(),
            "NormalOptions::min_neighbours = 10 must be in [4, 9] for a 3x3 window (or 0 for the "
            "default)");
  o = {};
  o.window = 4;  // only the covariance method has a window
  EXPECT_EQ(o.Validate(), "");
  o = {};
  o.depth_scale = kNan;
  EXPECT_EQ(o.Validate(), "NormalOptions::depth_scale = nan must be finite and > 0");
  o = {};
  o.min_depth_m = -1.f;
  EXPECT_EQ(o.Validate(), "NormalOptions::min_depth_m = -1 must be >= 0");
  o = {};
  o.max_depth_m = INFINITY;
  EXPECT_EQ(o.Validate(), "NormalOptions::max_depth_m = inf must be finite and > min_depth_m = 0");
  o = {};
  o.non_finite_depth = static_cast<NonFiniteDepth>(2);
  EXPECT_EQ(o.Validate(), "NormalOptions::non_finite_depth = 2 is not a NonFiniteDepth value");
  o = {};
  o.max_depth_jump_ratio = 0.f;
  ExpectThrowsProblem(
      [&] {
        ComputeNormals(SharedContext(Backend::kCpu), DepthImageF32(8, 8, 1.f),
                       PinholeIntrinsics{100.f, 100.f, 4.f, 4.f}, o);
      },
      "NormalOptions::max_depth_jump_ratio = 0 must be in (0, 1)");
}

TEST(OptionsValidateTest, NormalSpaceAndLoamOptions) {
  NormalSpaceOptions n;
  n.cells_per_face_side = 0;
  EXPECT_EQ(n.Validate(), "NormalSpaceOptions::cells_per_face_side = 0 must be in [1, 16]");

  LoamOptions o;
  o.half_window = 0;
  EXPECT_EQ(o.Validate(), "LoamOptions::half_window = 0 must be >= 1");
  o = {};
  o.segments = -3;
  EXPECT_EQ(o.Validate(), "LoamOptions::segments = -3 must be >= 1");
  o = {};
  o.max_planar_per_segment = -1;
  EXPECT_EQ(o.Validate(), "LoamOptions::max_planar_per_segment = -1 must be >= 0");
  o = {};
  o.edge_threshold = kNan;
  EXPECT_EQ(o.Validate(), "LoamOptions::edge_threshold = nan must be finite");
  ExpectThrowsProblem([&] { SelectLoamFeatures(SharedContext(Backend::kCpu), PointCloud{}, o); },
                      o.Validate());
}

TEST(OptionsValidateTest, PointNormalOptions) {
  PointNormalOptions o;
  o.min_neighbours = 2;
  EXPECT_EQ(o.Validate(),
            "PointNormalOptions::min_neighbours = 2 must be >= 3 (and at most the neighbour "
            "lists' k)");
  o = {};
  o.viewpoint.y() = kNan;
  EXPECT_THAT(o.Validate(),
              HasSubstr("PointNormalOptions::viewpoint = (0, nan, 0) must be finite"));
}

TEST(OptionsValidateTest, RgbdFrameOptions) {
  BilateralOptions b;
  b.radius = 8;
  EXPECT_EQ(b.Validate(), "") << "a disabled filter's fields are not used";
  b.enabled = true;
  EXPECT_EQ(b.Validate(), "BilateralOptions::radius = 8 must be in [1, 7]");
  b = {};
  b.enabled = true;
  b.sigma_depth_m = 0.f;
  EXPECT_EQ(b.Validate(), "BilateralOptions::sigma_depth_m = 0 must be finite and > 0");

  RgbdFrameOptions o;
  o.levels = 13;
  EXPECT_EQ(o.Validate(), "RgbdFrameOptions::levels = 13 must be in [1, 12]");
  o = {};
  o.min_depth_m = 2.f;
  o.max_depth_m = 1.f;
  EXPECT_EQ(o.Validate(), "RgbdFrameOptions::max_depth_m = 1 must be finite and > min_depth_m = 2");
  o = {};
  o.bilateral = b;
  EXPECT_EQ(o.Validate(), "RgbdFrameOptions::bilateral.sigma_depth_m = 0 must be finite and > 0");
  ExpectThrowsProblem(
      [&] {
        RgbdFrame frame(SharedContext(Backend::kCpu), RgbImage(64, 48), DepthImageU16(64, 48),
                        PinholeIntrinsics{50.f, 50.f, 32.f, 24.f}, o);
      },
      o.Validate());
}

TEST(OptionsValidateTest, PlaneStageStructs) {
  EXPECT_EQ((SphereGrid{64, 4096}).Validate(), "SphereGrid::cols = 4096 must be in [2, 2048]");
  EXPECT_EQ((OffsetHistogramRange{kNan, 0.005f, 16}).Validate(),
            "OffsetHistogramRange::lowest_m = nan must be finite");
  EXPECT_EQ((OffsetHistogramRange{0.f, 0.5f, 0}).Validate(),
            "OffsetHistogramRange::bins = 0 must be in [1, 65536]");
  DepthTolerance t;
  t.c = INFINITY;
  EXPECT_EQ(t.Validate(), "DepthTolerance::c = inf must be finite");
  t = {};
  t.min_m = 0.f;
  EXPECT_EQ(t.Validate(),
            "DepthTolerance::min_m = 0 must be finite and > 0 (a zero tolerance divides by zero)");

  RefineParams p;
  p.tolerance.a = -1.f;
  EXPECT_EQ(p.Validate(), "RefineParams::tolerance.a = -1 must be finite and >= 0");
  p = {};
  p.max_edge_angle_rad = 4.f;
  EXPECT_EQ(p.Validate(), "RefineParams::max_edge_angle_rad = 4 must be in [0, pi] rad");
  p = {};
  p.radius = 5;
  EXPECT_EQ(p.Validate(), "RefineParams::radius = 5 must be in [0, 4]");
  p = {};
  p.edge_min_curvature = kNan;
  EXPECT_EQ(p.Validate(), "RefineParams::edge_min_curvature = nan must be >= 0");

  NormalMap map;
  map.width = 2;
  map.height = 2;
  map.points.assign(4, Eigen::Vector4f(0, 0, 1, 1));
  map.normals.assign(4, Eigen::Vector4f(0, 0, -1, 0));
  map.valid.assign(4, 1);
  ExpectThrowsProblem(
      [&] {
        VoteNormalSphere(SharedContext(Backend::kCpu), map, SphereGrid{1, 2});
      },
      "SphereGrid::rows = 1 must be in [2, 1024]");
}

}  // namespace
}  // namespace vkslam::testing
