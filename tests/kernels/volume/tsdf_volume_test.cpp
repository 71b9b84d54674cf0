// TSDF fusion (kernels/volume/tsdf_volume.h): a synthetic room fused from noisy rendered depth at
// the true poses is reconstructed within millimetres and nearly completely; taking a frame out
// again equals never having fused it; extraction is deterministic; bad input is named.
#include "vkslam/kernels/volume/tsdf_volume.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vkslam/host/geometry/mesh_raycaster.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/tests/support/rgbd_sequence.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using namespace vkslam::testing;

struct RoomViews {
  std::vector<RenderedFrame> frames;
  std::vector<RgbImage> rgb;
};

// A textured room (4 x 3.4 x 2.5 m, two boxes) seen from near its middle by 12 views turning
// once around, looking a little down, QVGA, Kinect depth noise.
const RoomViews& Room() {
  static const RoomViews views = [] {
    SyntheticScene scene;
    scene.AddRoom({0, 0, 1.25}, {2.0, 1.7, 1.25});
    scene.AddBox({1.2, 0.5, 0.3}, {0.3, 0.25, 0.3});
    scene.AddBox({-1.1, -0.6, 0.45}, {0.25, 0.35, 0.45});
    RenderOptions o;
    o.width = 320;
    o.height = 240;
    o.depth_noise = DepthNoise::kKinect;
    const PinholeIntrinsics k{260.f, 260.f, 159.5f, 119.5f};
    RoomViews v;
    const int count = kSanitizerBuild ? 4 : 12;
    for (int i = 0; i < count; ++i) {
      const double a = 2.0 * M_PI * i / count;
      const Eigen::Vector3d eye(0.2 * std::cos(a), 0.2 * std::sin(a), 1.3);
      o.seed = 500u + uint32_t(i);
      v.frames.push_back(
          Render(scene, LookAt(eye, eye + Eigen::Vector3d(std::cos(a), std::sin(a), -0.4)), k, o));
      v.rgb.push_back(Grey(v.frames.back().intensity));
    }
    return v;
  }();
  return views;
}

TsdfOptions RoomOptions() {
  TsdfOptions o;  // 1 cm voxels, 4 cm truncation
  o.max_depth_m = 3.5f;
  return o;
}

TEST(TsdfVolumeTest, SyntheticRoomWithinMillimetresAndComplete) {
  const RoomViews& room = Room();
  TsdfVolume volume(SharedContext(Backend::kCpu), RoomOptions());
  for (size_t i = 0; i < room.frames.size(); ++i) {
    const RenderedFrame& f = room.frames[i];
    volume.Integrate(room.rgb[i], f.depth, f.intrinsics, f.T_world_camera);
  }
  const TsdfMesh mesh = volume.ExtractMesh();
  ASSERT_GT(mesh.triangles.size(), 1000u);
  TriangleMesh triangles;
  triangles.vertices.points = mesh.vertices;
  triangles.vertices.width = int(mesh.vertices.size());
  triangles.triangles = mesh.triangles;
  const MeshRaycaster caster(triangles);
  // Every 3rd pixel's true surface point, shot along its viewing ray onto the mesh.
  PointCloud truth;
  for (const RenderedFrame& f : room.frames) {
    const PinholeIntrinsics& k = f.intrinsics;
    for (int v = 0; v < f.depth_m_true.height; v += 3) {
      for (int u = 0; u < f.depth_m_true.width; u += 3) {
        const float z = f.depth_m_true.at(u, v);
        if (!(z > 0.3f && z < RoomOptions().max_depth_m)) continue;
        const Eigen::Vector3d ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        truth.points.push_back((f.T_world_camera * (ray * z)).cast<float>());
        truth.normals.push_back((f.T_world_camera.linear() * ray.normalized()).cast<float>());
      }
    }
  }
  truth.width = int(truth.points.size());
  MeshShootingOptions shoot;
  shoot.max_distance_m = 0.01f;  // completeness at 1 cm
  const MeshCorrespondences hits = caster.ShootNormals(truth, Eigen::Isometry3d::Identity(), shoot);
  double sum = 0, sum2 = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (hits.triangle_index[i] < 0) continue;
    sum += std::abs(hits.distance_m[i]);
    sum2 += double(hits.distance_m[i]) * hits.distance_m[i];
  }
  const double found = double(hits.found());
  const double completeness = found / double(truth.size());
  const double mean = sum / found, rms = std::sqrt(sum2 / found);
  std::printf(
      "%zu blocks (%.1f MiB), %zu vertices, %zu triangles; %zu true points: completeness "
      "%.4f at 1 cm, mean error %.2f mm, RMS %.2f mm\n",
      size_t(volume.blocks()), volume.memory_bytes() / 1048576.0, mesh.vertices.size(),
      mesh.triangles.size(), truth.size(), completeness, 1e3 * mean, 1e3 * rms);
  EXPECT_GE(completeness, 0.95);
  EXPECT_LE(mean, 0.003);
  // Normals are unit and face the free space (here: the room's inside, towards its middle).
  int facing = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    EXPECT_NEAR(mesh.normals[i].norm(), 1.0f, 1e-4f);
    const Eigen::Vector3f to_middle = Eigen::Vector3f(0, 0, 1.3f) - mesh.vertices[i];
    facing += mesh.normals[i].dot(to_middle) > 0.0f ? 1 : 0;
  }
  EXPECT_GT(double(facing) / double(mesh.vertices.size()), 0.95);
}

// A ray cast from one of the fused poses sees the true depth and normals (measured: 99.8 % of
// the pixels hit, depth median 1.2 mm off, normals median 5.4 deg off: the gradient of a TSDF
// averaged from Kinect-noise depth over 4 cm).
TEST(TsdfVolumeTest, RayCastSeesTheTrueSurface) {
  const RoomViews& room = Room();
  TsdfVolume volume(SharedContext(Backend::kCpu), RoomOptions());
  for (size_t i = 0; i < room.frames.size(); ++i) {
    const RenderedFrame& f = room.frames[i];
    volume.Integrate(room.rgb[i], f.depth, f.intrinsics, f.T_world_camera);
  }
  const RenderedFrame& f = room.frames[1];
  const TsdfRayCast cast =
      volume.RayCast(f.intrinsics, f.depth.width, f.depth.height, f.T_world_camera);
  ASSERT_EQ(cast.depth_m.size(), f.depth_m_true.data.size());
  std::vector<double> depth_errors, angles;
  int seen = 0, hit = 0;
  for (size_t i = 0; i < cast.depth_m.size(); ++i) {
    const float truth = f.depth_m_true.data[i];
    if (!(truth > 0.3f && truth < RoomOptions().max_depth_m - 0.1f)) continue;
    ++seen;
    if (cast.depth_m[i] <= 0.0f) continue;
    ++hit;
    depth_errors.push_back(std::abs(cast.depth_m[i] - truth));
    const Eigen::Vector3f n_true = f.normals_true.data[i].head<3>();
    angles.push_back(std::acos(std::clamp(double(cast.normals[i].dot(n_true)), -1.0, 1.0)) * 180.0 /
                     M_PI);
  }
  std::sort(depth_errors.begin(), depth_errors.end());
  std::sort(angles.begin(), angles.end());
  const double coverage = double(hit) / double(seen);
  std::printf(
      "ray cast: %d of %d pixels hit (%.4f); depth error median %.2f mm, 95th %.2f mm; "
      "normal median %.2f deg\n",
      hit, seen, coverage, 1e3 * depth_errors[depth_errors.size() / 2],
      1e3 * depth_errors[depth_errors.size() * 95 / 100], angles[angles.size() / 2]);
  EXPECT_GE(coverage, 0.95);
  EXPECT_LT(depth_errors[depth_errors.size() / 2], 0.003);
  EXPECT_LT(angles[angles.size() / 2], 7.0);
  ExpectError([&] { volume.RayCast(f.intrinsics, 0, 10, f.T_world_camera); },
              Error::Category::kInvalidArgument, "at least 1x1");
}

TEST(TsdfVolumeTest, TakingAFrameOutEqualsNeverFusingIt) {
  const RoomViews& room = Room();
  Context& context = SharedContext(Backend::kCpu);
  TsdfVolume all(context, RoomOptions()), fresh(context, RoomOptions());
  const size_t out = 1;  // fused, then taken out of `all`; never fused into `fresh`
  for (size_t i = 0; i < 3; ++i) {
    const RenderedFrame& f = room.frames[i];
    all.Integrate(room.rgb[i], f.depth, f.intrinsics, f.T_world_camera);
    if (i != out) fresh.Integrate(room.rgb[i], f.depth, f.intrinsics, f.T_world_camera);
  }
  const RenderedFrame& f = room.frames[out];
  all.Deintegrate(room.rgb[out], f.depth, f.intrinsics, f.T_world_camera);
  // The same surface: the voxels only the frame taken out saw are unobserved again (weight 0),
  // and the others hold the two remaining frames' means (to float rounding).
  float worst = 0.0f;
  const TsdfMesh a = all.ExtractMesh(), b = fresh.ExtractMesh();
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (size_t i = 0; i < a.vertices.size(); ++i) {
    worst = std::max(worst, (a.vertices[i] - b.vertices[i]).norm());
  }
  EXPECT_LT(worst, 1e-5f);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(TsdfVolumeTest, ExtractionIsDeterministic) {
  const RoomViews& room = Room();
  TsdfMesh meshes[2];
  for (TsdfMesh& mesh : meshes) {
    TsdfVolume volume(SharedContext(Backend::kCpu), RoomOptions());
    for (size_t i = 0; i < 2; ++i) {
      const RenderedFrame& f = room.frames[i];
      volume.Integrate(room.rgb[i], f.depth, f.intrinsics, f.T_world_camera);
    }
    mesh = volume.ExtractMesh();
  }
  EXPECT_EQ(meshes[0].vertices, meshes[1].vertices);
  EXPECT_EQ(meshes[0].colours, meshes[1].colours);
  EXPECT_EQ(meshes[0].triangles, meshes[1].triangles);
}

TEST(TsdfVolumeTest, BadInputIsANamedError) {
  Context& context = SharedContext(Backend::kCpu);
  TsdfOptions o;
  o.truncation_m = 0.001f;
  ExpectError([&] { TsdfVolume v(context, o); }, Error::Category::kInvalidArgument, "truncation_m");
  o = TsdfOptions();
  o.max_blocks = 0;
  ExpectError([&] { TsdfVolume v(context, o); }, Error::Category::kInvalidArgument, "max_blocks");
  const RoomViews& room = Room();
  const RenderedFrame& f = room.frames[0];
  TsdfVolume volume(context, RoomOptions());
  ExpectError([&] { volume.Integrate(RgbImage(64, 48), f.depth, f.intrinsics, f.T_world_camera); },
              Error::Category::kInvalidArgument, "one size");
  Eigen::Isometry3d sheared = f.T_world_camera;
  sheared.matrix()(0, 1) += 0.1;
  ExpectError([&] { volume.Integrate(room.rgb[0], f.depth, f.intrinsics, sheared); },
              Error::Category::kInvalidArgument, "T_world_camera");
  // A budget too small: a clear error, and the volume as it was.
  o = RoomOptions();
  o.max_blocks = 10;
  TsdfVolume small(context, o);
  ExpectError([&] { small.Integrate(room.rgb[0], f.depth, f.intrinsics, f.T_world_camera); },
              Error::Category::kUnsupported, "max_blocks = 10");
  EXPECT_EQ(small.blocks(), 0);
  EXPECT_TRUE(small.ExtractMesh().triangles.empty());
  if (SkipReason(Backend::kVulkan).empty()) {
    ExpectError([&] { TsdfVolume v(SharedContext(Backend::kVulkan)); },
                Error::Category::kUnsupported, "not built yet");
  }
}

}  // namespace
}  // namespace vkslam
