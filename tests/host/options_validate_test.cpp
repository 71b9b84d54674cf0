// Validate() of the host options structs: the defaults are valid, a broken field is named as
// "Struct::field" (nested ones as "Outer::member.field"), and the calls that take the options
// throw that same message.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "vkslam/host/io/ply_io.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
const PinholeIntrinsics kK{100.f, 100.f, 32.f, 24.f};

// Expects call() to throw Error (kInvalidArgument) whose message contains `message`.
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

Context& Cpu() { return SharedContext(Backend::kCpu); }

TEST(HostOptionsValidateTest, DefaultsAreValid) {
  EXPECT_EQ(KinectNoiseModel{}.Validate(), "");
  EXPECT_EQ(RenderOptions{}.Validate(), "");
  EXPECT_EQ(RegistrationScale{}.Validate(), "");
  EXPECT_EQ(RegistrationOptions{}.Validate(), "");
  for (const RegistrationMethod m : {RegistrationMethod::kPointToPoint, RegistrationMethod::kGicp,
                                     RegistrationMethod::kAffine}) {
    RegistrationOptions o;
    o.method = m;
    EXPECT_EQ(o.Validate(), "") << EnumName(m);
  }
  EXPECT_EQ(TrajectoryEvaluationOptions{}.Validate(), "");
  EXPECT_EQ(DenseSolverOptions{}.Validate(), "");
  EXPECT_EQ(OdometrySolverDefaults().Validate(), "");
  EXPECT_EQ(MeshShootingOptions{}.Validate(), "");
  EXPECT_EQ(RgbdOdometryOptions{}.Validate(), "");
  EXPECT_EQ(PngReadOptions{}.Validate(), "");
  EXPECT_EQ(PlaneExtractionOptions{}.Validate(), "");
}

TEST(HostOptionsValidateTest, EnumTables) {
  EXPECT_STREQ(EnumName(DepthNoise::kNone), "none");
  EXPECT_STREQ(EnumName(DepthNoise::kKinect), "kinect");
  EXPECT_STREQ(EnumName(GroundTruthMatch::kNearest), "nearest");
  EXPECT_STREQ(EnumName(GroundTruthMatch::kInterpolated), "interpolated");
  EXPECT_STREQ(EnumName(DeltaUnit::kSeconds), "seconds");
  EXPECT_STREQ(EnumName(DeltaUnit::kFrames), "frames");
  EXPECT_EQ(EnumNameList<PlyEncoding>(),
            (std::vector<std::string>{"ascii", "binary-little-endian", "binary-big-endian"}));
  EXPECT_EQ(ParseEnum<PlyEncoding>("ASCII"), PlyEncoding::kAscii);
  EXPECT_EQ(ParseEnum<DeltaUnit>("frames"), DeltaUnit::kFrames);
}

TEST(HostOptionsValidateTest, RenderOptions) {
  KinectNoiseModel kinect;
  kinect.c = INFINITY;
  EXPECT_EQ(kinect.Validate(), "KinectNoiseModel::c = inf must be finite");

  RenderOptions o;
  o.width = 0;
  EXPECT_EQ(o.Validate(), "RenderOptions::width = 0 must be in [1, 16384]");
  o = {};
  o.min_depth_m = 2.0;
  o.max_depth_m = 1.0;
  EXPECT_EQ(o.Validate(), "RenderOptions::max_depth_m = 1 must be finite and > min_depth_m = 2");
  o = {};
  o.depth_noise = static_cast<DepthNoise>(7);
  EXPECT_EQ(o.Validate(), "RenderOptions::depth_noise = 7 is not a DepthNoise value");
  o = {};
  o.kinect.b = kNan;
  EXPECT_EQ(o.Validate(), "") << "the noise model is only used with DepthNoise::kKinect";
  o.depth_noise = DepthNoise::kKinect;
  EXPECT_EQ(o.Validate(), "RenderOptions::kinect.b = nan must be finite and >= 0");
  o = {};
  o.light_direction_world.setZero();
  EXPECT_EQ(o.Validate(),
            "RenderOptions::light_direction_world = (0, 0, 0) must be finite and non-zero");
  o = {};
  o.intensity_noise_sigma = -0.5;
  EXPECT_EQ(o.Validate(), "RenderOptions::intensity_noise_sigma = -0.5 must be finite and >= 0");
  ExpectThrowsProblem([&] { Render(SyntheticScene{}, Eigen::Isometry3d::Identity(), kK, o); },
                      o.Validate());
}

TEST(HostOptionsValidateTest, RegistrationOptions) {
  RegistrationScale s;
  s.max_iterations = 0;
  EXPECT_EQ(s.Validate(), "RegistrationScale::max_iterations = 0 must be >= 1");
  s = {};
  s.voxel_size_m = -1.f;
  EXPECT_EQ(s.Validate(), "RegistrationScale::voxel_size_m = -1 must be finite and >= 0");

  RegistrationOptions o;
  o.scales.clear();
  EXPECT_EQ(o.Validate(), "RegistrationOptions::scales is empty (it needs at least one scale)");
  o = {};
  o.scales.push_back(RegistrationScale{});
  o.scales[1].max_distance_m = 0.f;
  EXPECT_EQ(o.Validate(),
            "RegistrationOptions::scales[1].max_distance_m = 0 must be finite and > 0");
  const PointCloud cloud = MakePointCloud(
      {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(1, 0, 1), Eigen::Vector3f(0, 1, 1)});
  ExpectThrowsProblem([&] { Register(Cpu(), cloud, cloud, Eigen::Isometry3d::Identity(), o); },
                      o.Validate());
  o = {};
  o.method = static_cast<RegistrationMethod>(9);
  EXPECT_EQ(o.Validate(), "RegistrationOptions::method = 9 is not a RegistrationMethod value");
  o = {};
  o.loss = RobustLoss::kStudentT;
  EXPECT_EQ(o.Validate(),
            "RegistrationOptions::loss = student-t is not one ICP implements (l2, huber, cauchy "
            "or tukey)");
  o = {};
  o.loss_scale = INFINITY;
  EXPECT_EQ(o.Validate(),
            "RegistrationOptions::loss_scale = inf must be finite (<= 0: the scale's default)");
  o.loss_scale = -1.f;  // the default
  EXPECT_EQ(o.Validate(), "");
  o = {};
  o.trim_fraction = 1.f;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::trim_fraction = 1 must be in [0, 1)");
  o = {};
  o.max_normal_angle_deg = 0.f;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::max_normal_angle_deg = 0 must be in (0, 180]");
  o = {};
  o.normal_neighbours = 65;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::normal_neighbours = 65 must be in [3, 64]");
  o = {};
  o.gicp_epsilon = 0.f;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::gicp_epsilon = 0 must be in (0, 1]");
  o = {};
  o.relative_rmse = -1.0;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::relative_rmse = -1 must be >= 0");
  o = {};
  o.ceres_iterations = 0;
  EXPECT_EQ(o.Validate(), "RegistrationOptions::ceres_iterations = 0 must be >= 1");
  ExpectThrowsProblem([&] { Register(Cpu(), cloud, cloud, Eigen::Isometry3d::Identity(), o); },
                      o.Validate());
}

TEST(HostOptionsValidateTest, TrajectoryEvaluationOptions) {
  TrajectoryEvaluationOptions o;
  o.match = static_cast<GroundTruthMatch>(3);
  EXPECT_EQ(o.Validate(), "TrajectoryEvaluationOptions::match = 3 is not a GroundTruthMatch value");
  o = {};
  o.max_time_difference_s = 0.0;
  EXPECT_EQ(o.Validate(),
            "TrajectoryEvaluationOptions::max_time_difference_s = 0 must be finite and > 0");
  ExpectThrowsProblem([&] { ComputeAte(Trajectory{}, Trajectory{}, o); }, o.Validate());
  ExpectThrowsProblem([&] { ComputeRpe(Trajectory{}, Trajectory{}, 1.0, DeltaUnit::kFrames, o); },
                      o.Validate());
}

TEST(HostOptionsValidateTest, DenseSolverOptions) {
  DenseSolverOptions o;
  o.max_iterations.clear();
  EXPECT_EQ(o.Validate(),
            "DenseSolverOptions::max_iterations is empty (it needs at least level 0's count)");
  o = {};
  o.max_iterations = {3, -1};
  EXPECT_EQ(o.Validate(), "DenseSolverOptions::max_iterations[1] = -1 must be >= 0");
  o = {};
  o.max_translation_m = INFINITY;  // disables the test
  EXPECT_EQ(o.Validate(), "");
  o.max_rotation_deg = 0.0;
  EXPECT_EQ(o.Validate(),
            "DenseSolverOptions::max_rotation_deg = 0 must be > 0 (infinity disables the test)");
  o = {};
  o.min_eigenvalue_ratio = 1.0;
  EXPECT_EQ(o.Validate(), "DenseSolverOptions::min_eigenvalue_ratio = 1 must be in [0, 1)");
}

TEST(HostOptionsValidateTest, MeshShootingOptions) {
  MeshShootingOptions o;
  o.max_normal_angle_deg = 181.f;
  EXPECT_EQ(o.Validate(), "MeshShootingOptions::max_normal_angle_deg = 181 must be in [0, 180]");
  o = {};
  o.max_distance_m = INFINITY;
  EXPECT_EQ(o.Validate(), "MeshShootingOptions::max_distance_m = inf must be finite and > 0");
  TriangleMesh mesh;
  mesh.vertices = MakePointCloud(
      {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(1, 0, 1), Eigen::Vector3f(0, 1, 1)});
  mesh.triangles = {{0u, 1u, 2u}};
  const MeshRaycaster raycaster(mesh);
  PointCloud source = MakePointCloud({Eigen::Vector3f(0.2f, 0.2f, 0.f)});
  source.normals = {Eigen::Vector3f(0, 0, 1)};
  ExpectThrowsProblem([&] { raycaster.ShootNormals(source, Eigen::Isometry3d::Identity(), o); },
                      o.Validate());
}

TEST(HostOptionsValidateTest, RgbdOdometryOptions) {
  RgbdOdometryOptions o;
  o.frame.levels = 0;
  EXPECT_EQ(o.Validate(), "RgbdOdometryOptions::frame.levels = 0 must be in [1, 12]");
  o = {};
  o.alignment.photometric.sigma = 0.f;
  EXPECT_EQ(o.Validate(),
            "RgbdOdometryOptions::alignment.photometric.sigma = 0 must be finite and > 0");
  o = {};
  o.solver.min_inlier_ratio = 2.0;
  EXPECT_EQ(o.Validate(), "RgbdOdometryOptions::solver.min_inlier_ratio = 2 must be in [0, 1]");
  o = {};
  o.keyframe_max_rotation_deg = kNan;
  EXPECT_EQ(o.Validate(), "RgbdOdometryOptions::keyframe_max_rotation_deg = nan must be > 0");
  ExpectThrowsProblem([&] { RgbdOdometry odometry(Cpu(), kK, o); }, o.Validate());
  o = {};
  o.solver.max_iterations = {};
  ExpectThrowsProblem([&] { RgbdOdometry odometry(Cpu(), kK, o); },
                      "RgbdOdometryOptions::solver.max_iterations is empty");
  o = {};
  o.max_photometric_sigma = kNan;
  EXPECT_EQ(o.Validate(),
            "RgbdOdometryOptions::max_photometric_sigma = nan must be > 0 "
            "(infinity disables the check)");
  o.max_photometric_sigma = INFINITY;
  EXPECT_EQ(o.Validate(), "");
  o.min_geometric_inlier_ratio = kNan;
  EXPECT_EQ(o.Validate(),
            "RgbdOdometryOptions::min_geometric_inlier_ratio = nan must be in [0, 1]");
  ExpectThrowsProblem([&] { RgbdOdometry odometry(Cpu(), kK, o); }, o.Validate());
}

TEST(HostOptionsValidateTest, PngReadOptions) {
  PngReadOptions o;
  o.max_pixels = 0;  // every value is accepted: 0 refuses every PNG (kUnsupported)
  EXPECT_EQ(o.Validate(), "");
}

TEST(HostOptionsValidateTest, PlaneExtractionOptions) {
  PlaneExtractionOptions o;
  o.min_plane_pixels = -3;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::min_plane_pixels = -3 must be >= 3");
  ExpectThrowsProblem([&] { PlaneExtractor extractor(Cpu(), kK, o); }, o.Validate());
  ExpectThrowsProblem([&] { ExtractPlanes(Cpu(), DepthImageU16(64, 48, 5000), kK, o); },
                      o.Validate());
  o = {};
  o.kappa = 0.f;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::kappa = 0 must be in [1, 1e6]");
  o = {};
  o.normals.window = 4;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::normals.window = 4 must be 3, 5 or 7");
  o = {};
  o.cluster_normals.depth_scale = 0.f;  // taken from `normals`
  EXPECT_EQ(o.Validate(), "");
  o.cluster_normals.window = 9;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::cluster_normals.window = 9 must be 3, 5 or 7");
  o = {};
  o.grid.rows = 1;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::grid.rows = 1 must be in [2, 1024]");
  o = {};
  o.offsets.bin_m = 0.f;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::offsets.bin_m = 0 must be finite and > 0");
  o = {};
  o.membership.min_m = 0.f;
  EXPECT_EQ(o.Validate(),
            "PlaneExtractionOptions::membership.min_m = 0 must be finite and > 0 (a zero "
            "tolerance divides by zero)");
  o = {};
  o.mode_angle_deg = 91.f;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::mode_angle_deg = 91 must be in (0, 90]");
  o = {};
  o.absorb_max_fraction = 1.5;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::absorb_max_fraction = 1.5 must be in [0, 1]");
  o = {};
  o.cluster_level = 5;
  EXPECT_EQ(o.Validate(), "PlaneExtractionOptions::cluster_level = 5 must be in [0, 4]");
  NormalMap map;
  map.width = map.height = 2;
  map.points.assign(4, Eigen::Vector4f(0, 0, 1, 1));
  map.normals.assign(4, Eigen::Vector4f(0, 0, -1, 0));
  map.valid.assign(4, 1);
  ExpectThrowsProblem([&] { ExtractPlanes(Cpu(), map, kK, o); }, o.Validate());
}

}  // namespace
}  // namespace vkslam::testing
