// vkslam_peer_registration_check: runs the registration peers (peers_registration.h) on two real
// pairs with references and prints their accuracy, time and iterations, plus 1-NN query
// throughput and an element-wise PCL vs Open3D comparison of the 1-NN results. These numbers are
// the bar vkslam's ICP has to meet.
//
//   vkslam_peer_registration_check [--data DIR] [--runs N] [--threads N] [--nn-threads N]
//                                  [--max-iterations N] [--skip-pcl-icp]
//
// (a) Stanford bunny, source bun045 -> target bun000. Reference T_000_045 = T_000^-1 T_045 with
//     T_k = [R(q_k)^T | t_k] from bun_subset.conf (see that folder's README). Start: the
//     reference perturbed by 10 degrees about a fixed axis through the source's centroid (in the
//     target frame) and 2 cm along a fixed direction.
// (b) Velodyne pair (fast_gicp), source 251371071 -> target 251370668, reference relative.txt
//     (T_target_source, itself a registration result), start identity. Each peer voxelises both
//     scans with its own voxel filter (0.25 m) before registering.
// Clouds are read with Open3D's reader (inside the Open3D peer library).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "peers_registration.h"

namespace vkslam {
namespace bench {
namespace {

struct Args {
  std::string data = VKSLAM_BENCH_SHARED_DATA;
  int runs = 3;
  int threads = 1;     // Open3D registration
  int nn_threads = 2;  // the OpenMP 1-NN variant
  int max_iterations = 30;
  bool skip_pcl_icp = false;
};

Eigen::Matrix4d ToEigen(const PeerMatrix4& m) {
  Eigen::Matrix4d out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out(r, c) = m[size_t(4 * r + c)];
  }
  return out;
}

PeerMatrix4 ToPeer(const Eigen::Matrix4d& m) {
  PeerMatrix4 out{};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out[size_t(4 * r + c)] = m(r, c);
  }
  return out;
}

// Rotation (degrees) and translation (metres) of reference^-1 * estimate.
void PoseError(const Eigen::Matrix4d& reference, const Eigen::Matrix4d& estimate, double* rot_deg,
               double* trans_m) {
  const Eigen::Matrix4d d = reference.inverse() * estimate;
  const Eigen::Matrix3d r = d.topLeftCorner<3, 3>();
  const Eigen::Vector3d axis(r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1));
  *rot_deg = std::atan2(axis.norm(), r.trace() - 1.0) * 180.0 / M_PI;
  *trans_m = d.topRightCorner<3, 1>().norm();
}

// bmesh <file> tx ty tz qx qy qz qw -> T = [R(q)^T | t] (the file's convention, see README).
Eigen::Matrix4d BunnyPose(const std::string& conf, const std::string& file) {
  std::ifstream in(conf);
  if (!in) throw std::runtime_error("cannot open " + conf);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string tag, name;
    double tx, ty, tz, qx, qy, qz, qw;
    if (!(s >> tag >> name >> tx >> ty >> tz >> qx >> qy >> qz >> qw)) continue;
    if (tag != "bmesh" || name != file) continue;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() =
        Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix().transpose();
    T.topRightCorner<3, 1>() = Eigen::Vector3d(tx, ty, tz);
    return T;
  }
  throw std::runtime_error("no bmesh line for " + file + " in " + conf);
}

Eigen::Matrix4d ReadMatrix(const std::string& path) {
  std::ifstream in(path);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (!(in >> m(r, c))) throw std::runtime_error("cannot read a 4x4 matrix from " + path);
    }
  }
  return m;
}

Eigen::Vector3d Centroid(const std::vector<float>& xyz) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < xyz.size(); i += 3) sum += Eigen::Vector3d(xyz[i], xyz[i + 1], xyz[i + 2]);
  return sum / double(xyz.size() / 3);
}

std::vector<float> Transform(const Eigen::Matrix4d& T, const std::vector<float>& xyz) {
  std::vector<float> out(xyz.size());
  for (size_t i = 0; i < xyz.size(); i += 3) {
    const Eigen::Vector3d p =
        T.topLeftCorner<3, 3>() * Eigen::Vector3d(xyz[i], xyz[i + 1], xyz[i + 2]) +
        T.topRightCorner<3, 1>();
    for (int k = 0; k < 3; ++k) out[i + size_t(k)] = float(p(k));
  }
  return out;
}

PeerCloud View(const std::vector<float>& xyz) { return {xyz.data(), xyz.size() / 3, nullptr}; }

void PrintHeader() {
  std::printf("%-9s %-27s %7s %9s %9s %9s %5s %4s %8s %10s %10s %3s\n", "pair", "method", "dist_m",
              "rot_deg", "trans_mm", "ms", "iters", "conv", "fitness", "rmse_mm", "score_mm2",
              "thr");
}

void PrintRow(const char* pair, PeerRegistrationMethod method, double dist,
              const Eigen::Matrix4d& reference, const PeerRegistrationResult& r) {
  double rot = 0, trans = 0;
  PoseError(reference, ToEigen(r.T_target_source), &rot, &trans);
  std::printf("%-9s %-27s %7.3f %9.4f %9.3f %9.1f %5d %4s %8.4f %10.4f %10.5f %3d\n", pair,
              PeerRegistrationMethodName(method), dist, rot, 1e3 * trans, r.median_ms, r.iterations,
              r.converged ? "yes" : "no", r.fitness, 1e3 * r.inlier_rmse, 1e6 * r.fitness_score,
              r.threads);
  if (r.normals_ms > 0)
    std::printf("%-9s   (target normals, untimed above: %.1f ms)\n", "", r.normals_ms);
}

void PrintSettings(const PeerRegistrationResult& r) {
  std::printf("    %s:", r.version.c_str());
  for (const auto& [key, value] : r.settings) std::printf(" %s=%s;", key.c_str(), value.c_str());
  std::printf("\n");
}

bool IsPcl(PeerRegistrationMethod m) {
  return m == PeerRegistrationMethod::kPclIcp || m == PeerRegistrationMethod::kPclGicp;
}

PeerRegistrationResult Register(const PeerCloud& source, const PeerCloud& target,
                                const Eigen::Matrix4d& init, PeerRegistrationMethod method,
                                const PeerRegistrationOptions& o) {
  return IsPcl(method) ? RunPclRegistration(source, target, ToPeer(init), method, o)
                       : RunOpen3dRegistration(source, target, ToPeer(init), method, o);
}

// 1-NN: both peers, serial and OpenMP; then PCL vs Open3D element by element.
void NearestNeighbourChecks(const std::vector<float>& target, const std::vector<float>& queries,
                            double radius, const Args& args) {
  std::printf("\n1-NN queries: target %zu points, %zu queries, max radius %.4f m, median of %d\n",
              target.size() / 3, queries.size() / 3, radius, args.runs);
  std::printf("%-8s %-7s %3s %9s %9s %12s %7s\n", "peer", "loop", "thr", "build_ms", "query_ms",
              "queries/s", "found");
  NearestNeighbourResult pcl, o3d;
  for (PeerLoop loop : {PeerLoop::kSerial, PeerLoop::kOpenMp}) {
    for (int peer = 0; peer < 2; ++peer) {
      NearestNeighbourResult r =
          peer == 0 ? RunPclNearestNeighbours(View(target), View(queries), radius, loop,
                                              args.nn_threads, 1, args.runs)
                    : RunOpen3dNearestNeighbours(View(target), View(queries), radius, loop,
                                                 args.nn_threads, 1, args.runs);
      std::printf("%-8s %-7s %3d %9.2f %9.2f %12.0f %7d\n", peer == 0 ? "PCL" : "Open3D",
                  loop == PeerLoop::kSerial ? "serial" : "openmp", r.threads, r.median_build_ms,
                  r.median_query_ms, r.queries_per_s, r.found);
      if (loop == PeerLoop::kSerial) (peer == 0 ? pcl : o3d) = std::move(r);
    }
  }
  size_t found_differs = 0, index_differs = 0, index_differs_not_tie = 0;
  double max_d2_diff = 0;
  for (size_t i = 0; i < pcl.index.size(); ++i) {
    if ((pcl.index[i] >= 0) != (o3d.index[i] >= 0)) {
      // At the radius boundary float (PCL) and double (Open3D) distances may disagree.
      ++found_differs;
      continue;
    }
    if (pcl.index[i] < 0) continue;
    max_d2_diff =
        std::max(max_d2_diff, std::abs(pcl.squared_distance[i] - o3d.squared_distance[i]));
    if (pcl.index[i] != o3d.index[i]) {
      ++index_differs;
      if (std::abs(pcl.squared_distance[i] - o3d.squared_distance[i]) > 1e-9)
        ++index_differs_not_tie;
    }
  }
  std::printf(
      "PCL vs Open3D (serial): found differs %zu, index differs %zu (of which distance "
      "differs > 1e-9 m^2: %zu), max |d2 diff| %.3g m^2\n",
      found_differs, index_differs, index_differs_not_tie, max_d2_diff);
}

int Run(const Args& args) {
  const std::vector<PeerRegistrationMethod> methods = {
      PeerRegistrationMethod::kOpen3dPointToPoint, PeerRegistrationMethod::kOpen3dPointToPlane,
      PeerRegistrationMethod::kOpen3dGeneralized, PeerRegistrationMethod::kPclIcp,
      PeerRegistrationMethod::kPclGicp};

  // (a) Bunny.
  const std::string bunny = args.data + "/stanford_bunny_scans";
  const std::vector<float> bun000 = ReadCloudOpen3d(bunny + "/bun000.ply");
  const std::vector<float> bun045 = ReadCloudOpen3d(bunny + "/bun045.ply");
  const Eigen::Matrix4d T_000 = BunnyPose(bunny + "/bun_subset.conf", "bun000.ply");
  const Eigen::Matrix4d T_045 = BunnyPose(bunny + "/bun_subset.conf", "bun045.ply");
  const Eigen::Matrix4d bunny_ref = T_000.inverse() * T_045;
  const Eigen::Vector3d c = (bunny_ref * Centroid(bun045).homogeneous()).head<3>();
  Eigen::Matrix4d perturb = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d dR =
      Eigen::AngleAxisd(10.0 * M_PI / 180.0, Eigen::Vector3d(1, -1, 0.5).normalized()).matrix();
  perturb.topLeftCorner<3, 3>() = dR;
  perturb.topRightCorner<3, 1>() = c - dR * c + 0.02 * Eigen::Vector3d(0.6, 0.0, 0.8);
  const Eigen::Matrix4d bunny_init = perturb * bunny_ref;
  double rot0, trans0;
  PoseError(bunny_ref, bunny_init, &rot0, &trans0);
  std::printf(
      "bunny: source bun045 %zu points, target bun000 %zu points; start error %.3f deg, "
      "%.2f mm (at the origin; 20 mm at the source centroid)\n",
      bun045.size() / 3, bun000.size() / 3, rot0, 1e3 * trans0);

  NearestNeighbourChecks(bun000, Transform(bunny_ref, bun045), 0.01, args);

  std::printf("\nRegistration, median of %d runs (1 warm-up), max %d iterations\n", args.runs,
              args.max_iterations);
  PrintHeader();
  bool settings_printed[5] = {};
  for (double dist : {0.005, 0.01, 0.02, 0.05}) {
    for (PeerRegistrationMethod m : methods) {
      if (m == PeerRegistrationMethod::kPclIcp && args.skip_pcl_icp) continue;
      PeerRegistrationOptions o;
      o.max_correspondence_distance_m = dist;
      o.max_iterations = args.max_iterations;
      o.threads = args.threads;
      o.runs = args.runs;
      o.warmup = 1;
      o.normals = PeerNormals::kEstimate;
      o.normal_radius_m = 0.005;  // ~10 scanner samples (0.5 mm)
      o.normal_max_nn = 30;
      const PeerRegistrationResult r = Register(View(bun045), View(bun000), bunny_init, m, o);
      PrintRow("bunny", m, dist, bunny_ref, r);
      if (!settings_printed[int(m)]) {
        PrintSettings(r);
        settings_printed[int(m)] = true;
      }
      if (m == PeerRegistrationMethod::kPclGicp) {
        // PCL's BFGS gradient tolerances (1e-2) are scale-dependent: scaled to the bunny.
        o.gicp_translation_gradient_tolerance = 1e-6;
        o.gicp_rotation_gradient_tolerance = 1e-6;
        const PeerRegistrationResult tuned = Register(View(bun045), View(bun000), bunny_init, m, o);
        std::printf("%-9s   PCL GICP with gradient tolerances 1e-6:\n", "");
        PrintRow("bunny", m, dist, bunny_ref, tuned);
      }
    }
  }

  // (b) Velodyne.
  const std::string velo = args.data + "/fast_gicp_velodyne_pair";
  const std::vector<float> target_raw = ReadCloudOpen3d(velo + "/251370668.pcd");
  const std::vector<float> source_raw = ReadCloudOpen3d(velo + "/251371071.pcd");
  const Eigen::Matrix4d velo_ref = ReadMatrix(velo + "/relative.txt");
  const float leaf = 0.25f;
  const std::vector<float> src_pcl = VoxelDownsamplePcl(View(source_raw), leaf);
  const std::vector<float> tgt_pcl = VoxelDownsamplePcl(View(target_raw), leaf);
  const std::vector<float> src_o3d = VoxelDownsampleOpen3d(View(source_raw), leaf);
  const std::vector<float> tgt_o3d = VoxelDownsampleOpen3d(View(target_raw), leaf);
  double rot_id, trans_id;
  PoseError(velo_ref, Eigen::Matrix4d::Identity(), &rot_id, &trans_id);
  std::printf(
      "\nvelodyne: source %zu -> target %zu points raw; voxel %.2f m: PCL %zu -> %zu, "
      "Open3D %zu -> %zu; start identity (error %.3f deg, %.1f mm)\n",
      source_raw.size() / 3, target_raw.size() / 3, leaf, src_pcl.size() / 3, tgt_pcl.size() / 3,
      src_o3d.size() / 3, tgt_o3d.size() / 3, rot_id, 1e3 * trans_id);

  NearestNeighbourChecks(tgt_o3d, Transform(velo_ref, src_o3d), 1.0, args);

  std::printf("\nRegistration, median of %d runs (1 warm-up), max %d iterations\n", args.runs,
              args.max_iterations);
  PrintHeader();
  for (double dist : {0.5, 1.0, 2.0}) {
    for (PeerRegistrationMethod m : methods) {
      PeerRegistrationOptions o;
      o.max_correspondence_distance_m = dist;
      o.max_iterations = args.max_iterations;
      o.threads = args.threads;
      o.runs = args.runs;
      o.warmup = 1;
      o.normals = PeerNormals::kEstimate;
      o.normal_radius_m = 1.0;  // 4 voxels
      o.normal_max_nn = 30;
      const bool pcl = IsPcl(m);
      const PeerRegistrationResult r =
          Register(View(pcl ? src_pcl : src_o3d), View(pcl ? tgt_pcl : tgt_o3d),
                   Eigen::Matrix4d::Identity(), m, o);
      PrintRow("velodyne", m, dist, velo_ref, r);
    }
  }
  return 0;
}

}  // namespace
}  // namespace bench
}  // namespace vkslam

int main(int argc, char** argv) {
  vkslam::bench::Args args;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--data") {
      args.data = next();
    } else if (a == "--runs") {
      args.runs = std::max(1, std::atoi(next().c_str()));
    } else if (a == "--threads") {
      args.threads = std::atoi(next().c_str());
    } else if (a == "--nn-threads") {
      args.nn_threads = std::atoi(next().c_str());
    } else if (a == "--max-iterations") {
      args.max_iterations = std::max(1, std::atoi(next().c_str()));
    } else if (a == "--skip-pcl-icp") {
      args.skip_pcl_icp = true;
    } else {
      std::fprintf(stderr,
                   "usage: %s [--data DIR] [--runs N] [--threads N] [--nn-threads N] "
                   "[--max-iterations N] [--skip-pcl-icp]\n",
                   argv[0]);
      return 2;
    }
  }
  try {
    return vkslam::bench::Run(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vkslam_peer_registration_check: %s\n", e.what());
    return 1;
  }
}
