// The CPU backend gives the same bits for any thread count: its reductions run over fixed
// blocks, never over a thread's share. The thread budget (engine/cpu/) relies on it when it
// changes the count between calls, so each pipeline is run here on one and on two threads.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/vkslam.h"

namespace vkslam {
namespace {

using testing::DataPath;

Context Cpu(int threads) {
  ContextOptions o;
  o.quiet = true;
  o.cpu_threads = threads;
  return Context(Backend::kCpu, o);
}

template <typename T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

bool SameBits(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return std::memcmp(a.matrix().data(), b.matrix().data(), 16 * sizeof(double)) == 0;
}

const char* kDepth = "tum_fr1_xyz/depth/1305031102.160407.png";

TEST(CpuThreadCount, NormalsAndPlanesAreTheSameOnOneAndTwoThreads) {
  const DepthImageU16 depth = ReadDepthPng(DataPath(kDepth));
  Context one = Cpu(1), two = Cpu(2);
  for (NormalMethod method : {NormalMethod::kCrossProduct, NormalMethod::kCovariance}) {
    NormalOptions o;
    o.method = method;
    const NormalMap a = ComputeNormals(one, depth, TumFreiburg1Intrinsics(), o);
    const NormalMap b = ComputeNormals(two, depth, TumFreiburg1Intrinsics(), o);
    EXPECT_TRUE(SameBits(a.normals, b.normals)) << int(method);
    EXPECT_TRUE(SameBits(a.valid, b.valid)) << int(method);
  }
  const PlaneSegmentation a = ExtractPlanes(one, depth, TumFreiburg1Intrinsics());
  const PlaneSegmentation b = ExtractPlanes(two, depth, TumFreiburg1Intrinsics());
  EXPECT_TRUE(SameBits(a.labels.data, b.labels.data));
  ASSERT_EQ(a.planes.size(), b.planes.size());
  for (size_t i = 0; i < a.planes.size(); ++i) {
    EXPECT_EQ(a.planes[i].offset_m, b.planes[i].offset_m) << i;
    EXPECT_EQ(a.planes[i].normal, b.planes[i].normal) << i;
  }
}

TEST(CpuThreadCount, RegistrationIsTheSameOnOneAndTwoThreads) {
  const PointCloud source = ReadPointCloud(DataPath("stanford_bunny/bun045.ply"));
  const PointCloud target = ReadPointCloud(DataPath("stanford_bunny/bun000.ply"));
  const Eigen::Isometry3d T0(ReadMatrix4(DataPath("stanford_bunny/bun045_to_bun000_init.txt")));
  Context one = Cpu(1), two = Cpu(2);
  for (RegistrationMethod method : {RegistrationMethod::kPointToPoint,
                                    RegistrationMethod::kPointToPlane, RegistrationMethod::kGicp}) {
    RegistrationOptions o;
    o.method = method;
    o.scales = {{0.005f, 0.03f, 30}, {0.002f, 0.008f, 30}};
    const RegistrationResult a = Register(one, source, target, T0, o);
    const RegistrationResult b = Register(two, source, target, T0, o);
    EXPECT_TRUE(SameBits(a.T_target_source, b.T_target_source)) << EnumName(method);
    EXPECT_EQ(a.iterations, b.iterations) << EnumName(method);
  }
}

TEST(CpuThreadCount, OdometryIsTheSameOnOneAndTwoThreads) {
  const std::vector<TumFrame> frames = ReadTumRgbdFolder(DataPath("tum_fr1_xyz"));
  ASSERT_GE(frames.size(), 2u);
  Context one = Cpu(1), two = Cpu(2);
  RgbdOdometry a(one, TumFreiburg1Intrinsics()), b(two, TumFreiburg1Intrinsics());
  for (const TumFrame& f : frames) {
    const RgbImage rgb = ReadRgbPng(f.rgb_path);
    const DepthImageU16 depth = ReadDepthPng(f.depth_path);
    const OdometryFrameResult ra = a.Track(rgb, depth, f.rgb_timestamp_s);
    const OdometryFrameResult rb = b.Track(rgb, depth, f.rgb_timestamp_s);
    EXPECT_TRUE(SameBits(ra.T_world_camera, rb.T_world_camera)) << f.rgb_timestamp_s;
  }
}

}  // namespace
}  // namespace vkslam
