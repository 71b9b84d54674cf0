// Subcommands of the `vkslam` command-line tool.
//
// vkslam_main.cpp declares every subcommand's options (CLI11, in that file only: its headers
// cost seconds of compile in each file that includes them) into the *Args structs below and
// calls the matching Run*Command after a successful parse. Run*Command returns the process exit
// status and throws vkslam::Error for anything the user can fix; main
// prints it as "vkslam: error: <what>" and exits 1. Diagnostics go to stderr; `devices` writes
// its listing to stdout.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include "vkslam/kernels/core/camera.h"

namespace vkslam {
namespace tools {

// "fx,fy,cx,cy", as --intrinsics takes them.
std::string IntrinsicsText(const PinholeIntrinsics& intrinsics);

// `vkslam devices`: the Vulkan devices the loader sees and what Backend::kAuto would pick.
int RunDevicesCommand();

// `vkslam normals`: depth PNG -> ComputeNormals -> colour normal-map PNG (and optional PLY).
struct NormalsArgs {
  std::string depth_path;
  std::string intrinsics;  // "fx,fy,cx,cy"; empty selects TumFreiburg1Intrinsics()
  float depth_scale = 5000.f;
  std::string method = "cross";
  int window = 5;
  float max_jump = 0.05f;
  std::string out_path = "normals.png";
  std::string ply_path;  // empty: no PLY
  std::string backend = "auto";
  int repeat = 1;
};
int RunNormalsCommand(const NormalsArgs& args);

// `vkslam planes`: depth PNG -> ExtractPlanes (host/planes/plane_extraction.h) -> 16-bit label PNG,
// colour overlay PNG and a JSON list of the planes; a table of planes and stage times on stderr.
// Each output is written only when its path is given.
struct PlanesArgs {
  std::string depth_path;
  std::string rgb_path;    // overlay background; empty: grey rendering of the depth
  std::string intrinsics;  // "fx,fy,cx,cy"; empty selects TumFreiburg1Intrinsics()
  float depth_scale = 5000.f;
  std::string backend = "auto";
  int min_plane_pixels = 800;
  std::string labels_path;   // 16-bit PNG, value = plane label, 0 = none
  std::string overlay_path;  // 8-bit RGB PNG
  std::string json_path;
};
int RunPlanesCommand(const PlanesArgs& args);

// `vkslam eval ate|rpe --gt G --est E`: TUM benchmark ATE / RPE (host/evaluation/trajectory_evaluation.h);
// a table on stdout, optionally JSON and a PNG plot.
struct EvalArgs {
  std::string metric;  // "ate" or "rpe"
  std::string ground_truth_path, estimate_path;
  std::string json_path, plot_path;
  bool interpolate = false;
  double max_time_difference_s = 0.02;
  double delta = 1.0;
  std::string delta_unit = "s";  // "s" or "f"
};
int RunEvalCommand(const EvalArgs& args);

// `vkslam odometry <tum-folder> --out traj.txt`: dense RGB-D odometry (host/odometry/rgbd_odometry.h);
// progress (frames, Hz, ETA) on stderr, a summary on stdout (ATE / RPE against the folder's
// groundtruth.txt when it has one).
struct OdometryArgs {
  std::string folder;
  std::string out_path;
  std::string mode = "hybrid";
  std::string backend = "auto";
  std::string associations_path;
  std::string intrinsics;
  float depth_scale = 5000.f;
  int levels = 4;
  int max_frames = 0;
  std::string json_path;
  bool bilateral = false;
};
int RunOdometryCommand(const OdometryArgs& args);

// `vkslam slam <tum-folder> --out traj.txt`: RGB-D SLAM (host/slam/rgbd_slam.h): odometry,
// keyframe graph, loop closure; progress (frames, Hz, loops tried / accepted) on stderr, a summary
// with ATE / RPE before and after loop closure against the folder's groundtruth.txt.
struct SlamArgs {
  std::string folder;
  std::string out_path;
  std::string graph_path;     // g2o keyframe graph; empty: not written
  std::string odometry_path;  // the odometry-only trajectory; empty: not written
  std::string json_path;
  std::string mode = "hybrid";
  std::string backend = "auto";
  std::string associations_path;
  std::string intrinsics;
  float depth_scale = 5000.f;
  int max_frames = 0;
  bool no_loop_closure = false;
  bool foreground = false;
};
int RunSlamCommand(const SlamArgs& args);

// `vkslam fuse <tum-folder> --trajectory traj.txt --mesh out.ply`: TSDF fusion
// (kernels/volume/tsdf_volume.h) at the trajectory's poses; the mesh as binary PLY and a PNG
// picture of it (--picture, default: the mesh's path with .png).
struct FuseArgs {
  std::string folder;
  std::string trajectory_path;
  std::string mesh_path;
  std::string picture_path;
  std::string backend = "auto";
  std::string associations_path;
  std::string intrinsics;
  float depth_scale = 5000.f;
  float voxel = 0.01f;
  float truncation = 0.04f;
  float max_depth = 3.0f;
  int64_t max_blocks = 40000;
  int max_frames = 0;
  int every = 1;
};
int RunFuseCommand(const FuseArgs& args);

// `vkslam register SOURCE TARGET --method p2p|p2l|gicp|affine --out T.txt`: ICP registration
// (host/registration/icp_registration.h) of two point-cloud files (PLY, PCD, KITTI .bin, XYZ). T.txt and
// --init hold the 4x4 row-major T_target_source (maps source points into the target frame).
// Exit status: 0 result written; 1 error (nothing written); 2 registration failed (nothing written,
// existing files kept); 3 a result that is not credible (fitness below --min-fitness, or inlier
// RMSE above 5% of the target's extent; outputs written, with a warning).
struct RegisterArgs {
  std::string source_path, target_path;
  std::string method = "p2l";
  std::string init_path;
  std::string reference_path;  // optional known T_target_source: the error is printed
  std::string out_path;
  std::string aligned_path;
  std::string json_path;
  std::string backend = "auto";
  std::vector<float> voxels;     // per scale, coarsest first; empty: one scale, no voxel grid
  std::vector<float> distances;  // per scale
  int max_iterations = 30;
  std::string loss = "l2";
  float loss_scale = 0.f;
  std::string correspondence = "nearest";
  float trim = 0.f;
  float median_factor = 0.f;
  float max_normal_angle = 180.f;
  float max_intensity_difference = INFINITY;
  // Below this fitness a converged result is reported as not credible (exit status 3).
  float min_fitness = 0.5f;
  // TARGET is a PLY mesh: pairs are Embree ray casts along the source normals.
  bool target_mesh = false;
};
int RunRegisterCommand(const RegisterArgs& args);

// `vkslam graph optimize IN.g2o --out OUT.g2o`: pose-graph optimisation
// (host/graph/pose_graph_optimizer.h) of a g2o file (host/graph/g2o_file.h); the costs, the
// SE-Sync objective, iterations and time per stage on stdout, optionally as JSON.
struct GraphArgs {
  std::string in_path;
  std::string out_path;  // empty: nothing written
  std::string json_path;
  std::string init = "chordal";
  std::string weighting = "full";
  std::string loop_loss = "none";
  double loop_loss_scale = 3.0;
  int max_iterations = 100;
  int threads = 2;
};
int RunGraphCommand(const GraphArgs& args);

}  // namespace tools
}  // namespace vkslam
