// vkslam_peer_odometry_check: runs the Open3D RGB-D odometry peer (peers_odometry.h) over TUM
// folders with the colour and the hybrid term, writes TUM trajectories and prints ATE / RPE
// against groundtruth.txt and the per-pair median time. For a two-frame folder it also times the
// pair and prints the relative pose's error against the interpolated ground truth.
//
//   vkslam_peer_odometry_check [--out DIR] [--runs N] [--intrinsics FX FY CX CY] FOLDER...
//
// Not a peer library: it may use vkslam's readers and evaluation; Open3D stays behind the plain
// interface header.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "peers_common.h"
#include "peers_odometry.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/evaluation/trajectory_evaluation.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/host/io/tum_dataset.h"

namespace vkslam {
namespace bench {
namespace {

using peers::Median;

namespace fs = std::filesystem;

struct Camera {
  float fx = 517.3f, fy = 516.5f, cx = 318.6f, cy = 255.3f;  // TUM fr1 colour camera
};

// Some copies of TUM files carry a header line without '#' ("timestamp filename"), which
// vkslam's strict readers reject; these fallbacks skip any line that does not start with a
// number.
bool StartsWithNumber(const std::string& line) {
  std::istringstream in(line);
  double t = 0.0;
  return static_cast<bool>(in >> t);
}

std::vector<TumFileEntry> ReadListLenient(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::vector<TumFileEntry> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || !StartsWithNumber(line)) continue;
    std::istringstream s(line);
    TumFileEntry e;
    s >> e.timestamp_s >> e.path;
    out.push_back(e);
  }
  return out;
}

std::vector<TumFrame> ReadFrames(const std::string& folder) {
  const std::string assoc = folder + "/associations.txt";
  try {
    return ReadTumRgbdFolder(folder, fs::exists(assoc) ? assoc : "");
  } catch (const Error& e) {
    std::printf("  note: ReadTumRgbdFolder failed (%s); reading the lists leniently\n", e.what());
  }
  const std::vector<TumFileEntry> rgb = ReadListLenient(folder + "/rgb.txt");
  const std::vector<TumFileEntry> depth = ReadListLenient(folder + "/depth.txt");
  std::vector<double> rgb_t, depth_t;
  for (const TumFileEntry& e : rgb) rgb_t.push_back(e.timestamp_s);
  for (const TumFileEntry& e : depth) depth_t.push_back(e.timestamp_s);
  std::vector<TumFrame> frames;
  for (const auto& ij : AssociateTimestamps(rgb_t, depth_t, 0.02)) {
    frames.push_back({rgb[ij.first].timestamp_s, folder + "/" + rgb[ij.first].path,
                      depth[ij.second].timestamp_s, folder + "/" + depth[ij.second].path});
  }
  return frames;
}

Trajectory ReadGroundTruth(const std::string& path) {
  try {
    return ReadTumTrajectory(path);
  } catch (const Error& e) {
    std::printf("  note: ReadTumTrajectory failed (%s); reading it leniently\n", e.what());
  }
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  Trajectory out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || !StartsWithNumber(line)) continue;
    std::istringstream s(line);
    double t, x, y, z, qx, qy, qz, qw;
    if (!(s >> t >> x >> y >> z >> qx >> qy >> qz >> qw)) continue;
    StampedPose p;
    p.timestamp_s = t;
    p.T_world_camera.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
    p.T_world_camera.translation() = Eigen::Vector3d(x, y, z);
    out.push_back(p);
  }
  return out;
}

Eigen::Isometry3d ToIsometry(const PeerMatrix4& m) {
  Eigen::Matrix4d e;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) e(r, c) = m[size_t(4 * r + c)];
  }
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  // Chained products drift off SO(3) by rounding; the evaluation assumes a rotation.
  out.linear() = Eigen::Quaterniond(Eigen::Matrix3d(e.block<3, 3>(0, 0))).normalized()
                     .toRotationMatrix();
  out.translation() = e.block<3, 1>(0, 3);
  return out;
}

double AngleDeg(const Eigen::Matrix3d& r) {
  return Eigen::AngleAxisd(r).angle() * 180.0 / M_PI;
}

struct LoadedFrames {
  std::vector<RgbImage> rgb;
  std::vector<DepthImageU16> depth;
  std::vector<PeerRgbdFrame> peer;
};

LoadedFrames Load(const std::vector<TumFrame>& frames, const Camera& cam) {
  LoadedFrames out;
  for (const TumFrame& f : frames) {
    out.rgb.push_back(ReadRgbPng(f.rgb_path));
    out.depth.push_back(ReadDepthPng(f.depth_path));
  }
  for (size_t i = 0; i < frames.size(); ++i) {
    PeerRgbdFrame p;
    p.width = out.rgb[i].width;
    p.height = out.rgb[i].height;
    if (out.depth[i].width != p.width || out.depth[i].height != p.height) {
      throw std::runtime_error("colour and depth sizes differ: " + frames[i].depth_path);
    }
    p.rgb = reinterpret_cast<const uint8_t*>(out.rgb[i].data.data());
    p.depth = out.depth[i].data.data();
    p.depth_scale = 5000.f;
    p.fx = cam.fx, p.fy = cam.fy, p.cx = cam.cx, p.cy = cam.cy;
    p.timestamp_s = frames[i].rgb_timestamp_s;  // TUM tools stamp poses with the colour time
    out.peer.push_back(p);
  }
  return out;
}

const char* TermName(Open3dOdometryTerm t) {
  return t == Open3dOdometryTerm::kColor ? "color" : "hybrid";
}

void RunFolder(const std::string& folder, const Camera& cam, const std::string& out_dir,
               int runs) {
  std::printf("== %s\n", folder.c_str());
  const std::vector<TumFrame> frames = ReadFrames(folder);
  const LoadedFrames loaded = Load(frames, cam);
  const Trajectory gt = ReadGroundTruth(folder + "/groundtruth.txt");
  std::printf("  %zu frames, %zu ground-truth poses\n", frames.size(), gt.size());
  const std::string stem = fs::path(folder).filename().string();

  for (Open3dOdometryTerm term : {Open3dOdometryTerm::kColor, Open3dOdometryTerm::kHybrid}) {
    Open3dOdometryOptions options;
    options.term = term;
    const OdometrySequenceResult r = RunOpen3dRgbdOdometrySequence(loaded.peer, options);
    if (term == Open3dOdometryTerm::kColor) {
      std::printf("  %s, %d threads; settings:\n", r.version.c_str(), r.threads);
      for (const auto& kv : r.settings) {
        std::printf("    %s = %s\n", kv.first.c_str(), kv.second.c_str());
      }
    }
    Trajectory est;
    for (size_t i = 0; i < r.T_world_camera.size(); ++i) {
      est.push_back({r.timestamps_s[i], ToIsometry(r.T_world_camera[i])});
    }
    const std::string path = out_dir + "/" + stem + "_open3d_" + TermName(term) + ".txt";
    WriteTumTrajectory(path, est);
    const double min_ms =
        r.wall_ms.empty() ? 0.0 : *std::min_element(r.wall_ms.begin(), r.wall_ms.end());
    std::printf("  [%s] pairs %zu, failures %d, per pair median %.1f ms (min %.1f), "
                "frame-0 RGBDImage %.2f ms; trajectory %s\n",
                TermName(term), r.wall_ms.size(), r.failures, Median(r.wall_ms), min_ms,
                r.first_frame_ms, path.c_str());
    if (est.size() >= 3) {
      const AbsoluteTrajectoryError ate = ComputeAte(gt, est);
      TrajectoryEvaluationOptions interp;
      interp.match = GroundTruthMatch::kInterpolated;
      const AbsoluteTrajectoryError ate_i = ComputeAte(gt, est, interp);
      std::printf("  [%s] ATE RMSE %.4f m over %zu poses (GT interpolated: %.4f m)\n",
                  TermName(term), ate.translation_m.rmse, ate.translation_m.count,
                  ate_i.translation_m.rmse);
      try {
        const RelativePoseError rpe = ComputeRpe(gt, est, 1.0, DeltaUnit::kSeconds);
        std::printf("  [%s] RPE over 1 s: translation RMSE %.4f m/s, rotation RMSE %.3f deg/s "
                    "(%zu pairs)\n",
                    TermName(term), rpe.translation_m.rmse, rpe.rotation_deg.rmse,
                    rpe.translation_m.count);
      } catch (const Error& e) {
        std::printf("  [%s] RPE over 1 s: not computed (%s)\n", TermName(term), e.what());
      }
    }

    if (loaded.peer.size() == 2) {
      // Ground truth of the pair: T_0_1 = inv(T_w_0) T_w_1 at the colour timestamps, the same
      // direction as Open3D's result (source = frame 1, target = frame 0).
      Eigen::Isometry3d w0, w1;
      if (!InterpolatePose(gt, frames[0].rgb_timestamp_s, 0.02, &w0) ||
          !InterpolatePose(gt, frames[1].rgb_timestamp_s, 0.02, &w1)) {
        std::printf("  [%s] pair: no ground truth at the colour timestamps\n", TermName(term));
        continue;
      }
      const Eigen::Isometry3d gt01 = w0.inverse() * w1;
      const OdometryPairResult p =
          RunOpen3dRgbdOdometryPair(loaded.peer[0], loaded.peer[1], options, 1, runs);
      const Eigen::Isometry3d est01 = ToIsometry(p.T_target_source);
      const Eigen::Isometry3d err = gt01.inverse() * est01;
      std::printf("  [%s] pair: success %d, median %.1f ms over %d runs (1 warmup)\n",
                  TermName(term), int(p.success), Median(p.wall_ms), runs);
      std::printf("  [%s] pair: est t = (%.4f, %.4f, %.4f) m, angle %.3f deg; GT t = (%.4f, "
                  "%.4f, %.4f) m, angle %.3f deg\n",
                  TermName(term), est01.translation().x(), est01.translation().y(),
                  est01.translation().z(), AngleDeg(est01.linear()), gt01.translation().x(),
                  gt01.translation().y(), gt01.translation().z(), AngleDeg(gt01.linear()));
      std::printf("  [%s] pair error vs GT: rotation %.3f deg, translation %.2f mm\n",
                  TermName(term), AngleDeg(err.linear()), 1000.0 * err.translation().norm());
    }
  }
}

int Main(int argc, char** argv) {
  Camera cam;
  std::string out_dir = ".";
  int runs = 3;
  std::vector<std::string> folders;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) {
      out_dir = argv[++i];
    } else if (a == "--runs" && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--intrinsics" && i + 4 < argc) {
      cam.fx = std::strtof(argv[++i], nullptr);
      cam.fy = std::strtof(argv[++i], nullptr);
      cam.cx = std::strtof(argv[++i], nullptr);
      cam.cy = std::strtof(argv[++i], nullptr);
    } else if (!a.empty() && a[0] == '-') {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    } else {
      folders.push_back(a);
    }
  }
  if (folders.empty()) {
    std::fprintf(stderr, "usage: %s [--out DIR] [--runs N] [--intrinsics FX FY CX CY] "
                         "TUM_FOLDER...\n", argv[0]);
    return 2;
  }
  fs::create_directories(out_dir);
  for (const std::string& f : folders) RunFolder(f, cam, out_dir, runs);
  return 0;
}

}  // namespace
}  // namespace bench
}  // namespace vkslam

int main(int argc, char** argv) {
  try {
    return vkslam::bench::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
