// Peer normal estimators and plane segmenters (PCL, Open3D) run on the same depth frame as
// vkslam.
//
// This header is plain C++ on purpose: no Eigen, PCL or Open3D type crosses it. The peers'
// translation units (peers_pcl.cpp, peers_open3d.cpp) are built without -march=native because
// Debian's PCL crashes when its headers are compiled with a different Eigen alignment than the
// library was; vkslam's own code may use any flags.
//
// Points are built exactly as vkslam unprojects (kernels/core/camera.h):
//   z = depth / depth_scale, x = (u - cx) z / fx, y = (v - cy) z / fy, depth 0 = invalid.
// Building the cloud happens outside the timed part; everything the peer needs per frame after
// that (PCL: setInputCloud, which builds the integral images, plus compute(); Open3D:
// EstimateNormals, which builds its k-d tree) is inside it.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace vkslam {
namespace bench {

struct PeerFrame {
  int width = 0;
  int height = 0;
  const uint16_t* depth = nullptr;  // width * height, row-major, index v * width + u
  float depth_scale = 5000.f;       // sensor units per metre
  float fx = 0.f, fy = 0.f, cx = 0.f, cy = 0.f;
};

struct PeerResult {
  std::vector<double> wall_ms;  // one per timed call
  int warmup = 0;
  int threads = 1;
  // Per pixel (index v * width + u), 3 floats (nx, ny, nz); NaN where the peer gave no normal.
  std::vector<float> normals_xyz;
  int input_points = 0;    // finite input points
  int valid_normals = 0;   // finite output normals
  double bytes_moved = 0;  // per call, see bytes_formula
  std::string bytes_formula;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on the peer
  // Organized-layout check (PCL): output is width x height, and no normal is produced at a
  // pixel whose input point is NaN. Open3D output is scattered back by index (always ok).
  bool layout_ok = true;
  std::string layout_check;
};

enum class PclMethod { kAverage3dGradient, kCovarianceMatrix };

// pcl::IntegralImageNormalEstimation<PointXYZ, Normal> on an organized cloud (NaN = invalid),
// border policy BORDER_POLICY_IGNORE (PCL's default), depth-dependent smoothing off (default).
PeerResult RunPclIntegralImageNormals(const PeerFrame& frame, PclMethod method,
                                      float max_depth_change_factor, float normal_smoothing_size,
                                      int warmup, int runs);

// open3d::geometry::PointCloud::EstimateNormals(KDTreeSearchParamKNN(knn)) on the valid points
// (legacy API, fast_normal_computation = true). Threads: Open3D's own choice
// (utility::EstimateMaxThreads), reported in PeerResult::threads.
PeerResult RunOpen3dKnnNormals(const PeerFrame& frame, int knn, int warmup, int runs);

// One plane a peer found: a x + b y + c z + d = 0 in the camera frame (the peer's own sign and
// scale: PCL and Open3D both return a unit (a, b, c)).
struct PeerPlane {
  double a = 0, b = 0, c = 0, d = 0;
  int inliers = 0;       // pixels carrying this plane's label in PeerPlaneResult::labels
  int peer_inliers = 0;  // the size of the peer's own inlier list (PCL's refine may list a
                         // pixel twice; Open3D: same as inliers)
};

struct PeerPlaneResult {
  std::vector<double> wall_ms;  // one per timed call
  int warmup = 0;
  int threads = 1;
  int input_points = 0;  // finite input points
  // Per pixel (index v * width + u): 0 = no plane, k = planes[k - 1]. Planes are in the peer's
  // own order (PCL: region order of segmentAndRefine; Open3D: the one plane).
  std::vector<uint16_t> labels;
  std::vector<PeerPlane> planes;
  std::string version;
  std::vector<std::pair<std::string, std::string>> settings;  // what was set on the peer
};

// pcl::OrganizedMultiPlaneSegmentation<PointXYZ, Normal, Label>::segmentAndRefine on normals
// from pcl::IntegralImageNormalEstimation<PointXYZ, Normal> (COVARIANCE_MATRIX, so curvature
// is filled, which the segmentation thresholds). Single-threaded, deterministic.
struct PclPlaneOptions {
  int min_inliers = 1000;               // setMinInliers (PCL default 1000)
  double angular_threshold_deg = 2.0;   // setAngularThreshold (PCL default 3 degrees)
  double distance_threshold_m = 0.02;   // setDistanceThreshold (PCL default 0.02)
  float max_depth_change_factor = 0.02f;  // normals: setMaxDepthChangeFactor
  float normal_smoothing_size = 10.0f;    // normals: setNormalSmoothingSize
};
// include_normals: the timed call is normal estimation (setInputCloud + compute) plus
// segmentation; otherwise normals are computed once, untimed, and only segmentAndRefine is
// timed. `labels` and `planes` come from the last call.
PeerPlaneResult RunPclOrganizedPlanes(const PeerFrame& frame, const PclPlaneOptions& options,
                                      bool include_normals, int warmup, int runs);

// open3d::geometry::PointCloud::SegmentPlane (RANSAC, one plane) on the valid points. Open3D's
// global random generator is seeded with `seed` before every call, so every call (and run)
// draws the same samples. Threads: Open3D's own choice.
PeerPlaneResult RunOpen3dSegmentPlane(const PeerFrame& frame, double distance_threshold_m,
                                      int ransac_n, int iterations, unsigned seed, int warmup,
                                      int runs);

}  // namespace bench
}  // namespace vkslam
