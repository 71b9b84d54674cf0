// The real depth frames of ../shared/data that the plane tests score against PCL (fixtures in
// tests/data/pcl_omps, written by `vkslam-bench --dump-pcl-planes`), and how to read them.
// Header-only, with no GoogleTest: bench/planes_bench.cpp (DumpPclPlanes and the coverage rows)
// includes it too, so the fixtures, the bench and the test read the same pixels with the same
// intrinsics.
//
// Sources: TUM fr1/rpy depth PNGs (depth / 5000 m, fr1 intrinsics), and the organized PCL test
// clouds (binary_compressed PCD, read by host/io's ReadPcd): their z is the depth image, and
// their intrinsics are recovered by least squares from u = fx x / z + cx, v = fy y / z + cy
// over the valid points (exact to about 0.02 px, ../shared/data/pcl_test_clouds/README.md).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/pcd_io.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam::testing {

struct SharedPlaneFrame {
  std::string sequence;        // folder under the shared data folder
  std::string file;            // path under the sequence folder
  bool organized_pcd = false;  // else a TUM depth PNG
  // Depth units per metre when the frame goes to PCL as 16-bit depth (DumpPclPlanes): TUM's
  // 5000, the grabber clouds' millimetres (their z is mm / 1000 exactly), 0.1 mm for the
  // stereo cloud (below a thousandth of its noise).
  float depth_scale = 5000.f;
  // The fixture's stem in tests/data/pcl_omps: <sequence>_<file's stem>_pcl_omps.
  std::string FixtureStem() const {
    const size_t slash = file.find_last_of('/');
    const std::string name = slash == std::string::npos ? file : file.substr(slash + 1);
    return sequence + "_" + name.substr(0, name.find_last_of('.')) + "_pcl_omps";
  }
};

// Every depth frame of the shared TUM folders (both fr1/rpy parts and the fr1/xyz pair, sorted
// by name) and the organized PCL clouds (the textured-stereo table top and the three grabber
// frames of an office, Kinect-class noise); empty when `shared_dir` is not there.
inline std::vector<SharedPlaneFrame> SharedPlaneFrames(const std::string& shared_dir) {
  namespace fs = std::filesystem;
  std::vector<SharedPlaneFrame> frames;
  for (const char* sequence : {"tum_fr1_rpy_seg_a", "tum_fr1_rpy_mid_15hz", "tum_fr1_xyz_pair"}) {
    const fs::path depth_dir = fs::path(shared_dir) / sequence / "depth";
    if (!fs::is_directory(depth_dir)) continue;
    std::vector<std::string> files;
    for (const fs::directory_entry& entry : fs::directory_iterator(depth_dir)) {
      if (entry.path().extension() == ".png") files.push_back(entry.path().filename().string());
    }
    std::sort(files.begin(), files.end());
    for (const std::string& file : files)
      frames.push_back({sequence, "depth/" + file, false, 5000.f});
  }
  const SharedPlaneFrame clouds[] = {
      {"pcl_test_clouds", "table_scene_mug_stereo_textured.pcd", true, 10000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142255.814212.pcd", true, 1000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142256.068683.pcd", true, 1000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142256.332395.pcd", true, 1000.f},
  };
  for (const SharedPlaneFrame& cloud : clouds) {
    if (fs::exists(fs::path(shared_dir) / cloud.sequence / cloud.file)) frames.push_back(cloud);
  }
  return frames;
}

// The shared frames the plane test asserts the coverage bar on (the bench reports it over all of
// SharedPlaneFrames): spread over the two fr1/rpy parts, with the frames whose depth has the most
// pixels at 3-4 m (a far wall: .865542, .134711, .537650, .743958), and the PCL clouds.
inline const std::vector<SharedPlaneFrame>& AssertedSharedPlaneFrames() {
  static const std::vector<SharedPlaneFrame> frames = {
      {"tum_fr1_rpy_seg_a", "depth/1305031229.796923.png", false, 5000.f},
      {"tum_fr1_rpy_seg_a", "depth/1305031230.598843.png", false, 5000.f},
      {"tum_fr1_rpy_seg_a", "depth/1305031230.865542.png", false, 5000.f},
      {"tum_fr1_rpy_seg_a", "depth/1305031231.134711.png", false, 5000.f},
      {"tum_fr1_rpy_mid_15hz", "depth/1305031233.268468.png", false, 5000.f},
      {"tum_fr1_rpy_mid_15hz", "depth/1305031235.406016.png", false, 5000.f},
      {"tum_fr1_rpy_mid_15hz", "depth/1305031237.537650.png", false, 5000.f},
      {"tum_fr1_rpy_mid_15hz", "depth/1305031240.743958.png", false, 5000.f},
      {"pcl_test_clouds", "table_scene_mug_stereo_textured.pcd", true, 10000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142255.814212.pcd", true, 1000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142256.068683.pcd", true, 1000.f},
      {"pcl_test_clouds", "grabber_sequences/frame_20121214T142256.332395.pcd", true, 1000.f},
  };
  return frames;
}

struct LoadedDepthFrame {
  DepthImageF32 depth_m;  // 0 where there is no measurement
  PinholeIntrinsics intrinsics;
};

// An organized PCD whose points are in the camera frame (as PCL's grabbers and test clouds write
// them; binary_compressed included): z as depth (NaN -> 0), intrinsics fitted to the points.
inline LoadedDepthFrame ReadOrganizedPcdDepth(const std::string& path) {
  const PointCloud cloud = ReadPcd(path);
  if (cloud.height <= 1) throw std::runtime_error("'" + path + "' is not an organized cloud");
  const int width = cloud.width, height = cloud.height;
  LoadedDepthFrame out;
  out.depth_m = DepthImageF32(width, height, 0.f);
  // Least squares u = fx (x / z) + cx and v = fy (y / z) + cy, in double.
  double su[5] = {0, 0, 0, 0, 0}, sv[5] = {0, 0, 0, 0, 0};  // n, sum a, sum a^2, sum t, sum a t
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const size_t i = size_t(v) * width + u;
      const Eigen::Vector3f& p = cloud.points[i];
      if (!(p.allFinite() && p.z() > 0.f)) continue;
      out.depth_m.data[i] = p.z();
      const double a = double(p.x()) / p.z(), b = double(p.y()) / p.z();
      const double s[2][3] = {{a, double(u), 0}, {b, double(v), 0}};
      double* acc[2] = {su, sv};
      for (int k = 0; k < 2; ++k) {
        acc[k][0] += 1;
        acc[k][1] += s[k][0];
        acc[k][2] += s[k][0] * s[k][0];
        acc[k][3] += s[k][1];
        acc[k][4] += s[k][0] * s[k][1];
      }
    }
  }
  auto fit = [&](const double* s, float* f, float* c) {
    const double det = s[0] * s[2] - s[1] * s[1];
    if (!(det > 0)) throw std::runtime_error("'" + path + "': cannot fit intrinsics");
    *f = float((s[0] * s[4] - s[1] * s[3]) / det);
    *c = float((s[3] - double(*f) * s[1]) / s[0]);
  };
  fit(su, &out.intrinsics.fx, &out.intrinsics.cx);
  fit(sv, &out.intrinsics.fy, &out.intrinsics.cy);
  return out;
}

inline LoadedDepthFrame LoadSharedPlaneFrame(const std::string& shared_dir,
                                             const SharedPlaneFrame& frame) {
  const std::string path = shared_dir + "/" + frame.sequence + "/" + frame.file;
  if (frame.organized_pcd) return ReadOrganizedPcdDepth(path);
  const DepthImageU16 raw = ReadDepthPng(path);
  LoadedDepthFrame out;
  out.depth_m = DepthImageF32(raw.width, raw.height, 0.f);
  for (size_t i = 0; i < raw.data.size(); ++i)
    out.depth_m.data[i] = float(raw.data[i]) * (1.f / 5000.f);  // as ExtractPlanes does
  out.intrinsics = TumFreiburg1Intrinsics();
  return out;
}

}  // namespace vkslam::testing
