// `vkslam register SOURCE TARGET --method p2p|p2l|gicp|affine --out T.txt`: ICP registration of
// two point-cloud files, with the result matrix, optional aligned cloud and JSON report.
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_checks.h"
#include "commands.h"
#include "json_file.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/host/registration/mesh_registration.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/matrix_io.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

std::string MatrixText(const Eigen::Matrix4d& m) {
  std::ostringstream s;
  s << std::setprecision(9);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) s << (c ? " " : "") << m(r, c);
    s << "\n";
  }
  return s.str();
}

// Largest credible inlier RMSE, as a fraction of the target's bounding-box diagonal.
constexpr double kMaxRmseOfExtent = 0.05;

double TargetExtent(const PointCloud& cloud) {
  if (cloud.empty()) return 0.0;
  Eigen::Vector3f lo = cloud.points[0], hi = cloud.points[0];
  for (const Eigen::Vector3f& p : cloud.points) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return double((hi - lo).norm());
}

// A rigid transform from a matrix the user gave: the rotation block must be orthonormal.
Eigen::Isometry3d RigidFromMatrix(const Eigen::Matrix4d& m, const std::string& what) {
  CheckRigidTransform(m, what);
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  // Re-orthonormalise what was written with 6-9 digits.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

// Flag values, checked with the flags' names before any work (the library would name its fields).
void CheckRegisterFlags(const RegisterArgs& a) {
  RequireFlag(std::isfinite(a.loss_scale) && a.loss_scale >= 0.f, "--loss-scale", a.loss_scale,
              "must be finite and >= 0 (0: auto)");
  RequireFlag(a.trim >= 0.f && a.trim < 1.f, "--trim", a.trim, "must be in [0, 1)");
  RequireFlag(std::isfinite(a.median_factor) && a.median_factor >= 0.f, "--median-factor",
              a.median_factor, "must be finite and >= 0 (0: off)");
  RequireFlag(a.max_normal_angle > 0.f && a.max_normal_angle <= 180.f, "--max-normal-angle",
              a.max_normal_angle, "must be in (0, 180] degrees");
  RequireFlag(a.max_intensity_difference >= 0.f, "--max-intensity-difference",
              a.max_intensity_difference, "must be >= 0 (inf: off)");
  RequireFlag(a.max_iterations >= 1, "--max-iterations", a.max_iterations, "must be >= 1");
  RequireFlag(std::isfinite(a.min_fitness) && a.min_fitness >= 0.f && a.min_fitness <= 1.f,
              "--min-fitness", a.min_fitness, "must be in [0, 1]");
  for (float v : a.voxels) {
    RequireFlag(std::isfinite(v) && v >= 0.f, "--voxel", v, "must be finite and >= 0 (0: keep)");
  }
  for (float d : a.distances) {
    RequireFlag(std::isfinite(d), "--max-distance", d, "must be finite");
    RequireFlag(d > 0.f, "--max-distance", d, "must be > 0 (metres)");
  }
}

// Reads a cloud and drops its non-finite points (an organized cloud's missing ones), with a note.
PointCloud ReadFinitePointCloud(const std::string& path) {
  CheckInputIsNotDirectory(path, "point cloud");
  PointCloud cloud = ReadPointCloud(path);
  const size_t dropped = RemoveNonFinitePoints(&cloud);
  if (dropped > 0) {
    std::fprintf(stderr, "dropped %zu non-finite points of %s\n", dropped, path.c_str());
  }
  return cloud;
}

}  // namespace

int RunRegisterCommand(const RegisterArgs& a) {
  CheckRegisterFlags(a);
  OutputFiles outputs({a.source_path, a.target_path, a.init_path, a.reference_path});
  outputs.Add(a.out_path, "--out");
  outputs.Add(a.aligned_path, "--aligned");
  outputs.Add(a.json_path, "--json");
  Eigen::Isometry3d T_init = Eigen::Isometry3d::Identity();
  if (!a.init_path.empty()) {
    CheckInputIsNotDirectory(a.init_path, "--init");
    T_init = RigidFromMatrix(ReadMatrix4(a.init_path), "--init " + a.init_path);
  }
  Eigen::Isometry3d T_reference = Eigen::Isometry3d::Identity();
  if (!a.reference_path.empty()) {
    CheckInputIsNotDirectory(a.reference_path, "--reference");
    T_reference = RigidFromMatrix(ReadMatrix4(a.reference_path), "--reference " + a.reference_path);
  }
  const PointCloud source = ReadFinitePointCloud(a.source_path);
  PointCloud target;
  std::unique_ptr<MeshRaycaster> mesh;
  if (a.target_mesh) {
    const TriangleMesh target_mesh = ReadPlyMesh(a.target_path);
    mesh = std::make_unique<MeshRaycaster>(target_mesh);
    std::fprintf(stderr, "source %s: %zu points; target mesh %s: %zu vertices, %zu triangles\n",
                 a.source_path.c_str(), source.size(), a.target_path.c_str(),
                 target_mesh.vertices.size(), target_mesh.triangles.size());
  } else {
    target = ReadFinitePointCloud(a.target_path);
    std::fprintf(stderr, "source %s: %zu points; target %s: %zu points\n", a.source_path.c_str(),
                 source.size(), a.target_path.c_str(), target.size());
  }

  RegistrationOptions o;
  o.method = ParseEnum<RegistrationMethod>(a.method);
  o.loss = ParseEnum<RobustLoss>(a.loss);
  o.loss_scale = a.loss_scale;
  o.correspondence = ParseEnum<CorrespondenceMode>(a.correspondence);
  if (a.target_mesh) {
    if (a.correspondence != "nearest" && a.correspondence != "normal-shooting") {
      throw Error(Error::Category::kInvalidArgument,
                  "--mesh finds pairs by normal shooting; --correspondence " + a.correspondence +
                      " does not apply");
    }
    o.correspondence = CorrespondenceMode::kNormalShooting;
  }
  o.trim_fraction = a.trim;
  o.median_factor = a.median_factor;
  o.max_normal_angle_deg = a.max_normal_angle;
  o.max_intensity_difference = a.max_intensity_difference;
  o.scales.clear();
  if (a.voxels.empty() && a.distances.empty()) {
    // No scales given: adapted to the clouds' spacing and extent (a mesh target: the source's).
    const SuggestedScales suggested = SuggestRegistrationScales(source, mesh ? source : target);
    o.scales = suggested.scales;
    std::fprintf(stderr, "scales adapted to the clouds (median spacing %.4g m, extent %.4g m):",
                 suggested.spacing_m, suggested.extent_m);
    for (RegistrationScale& s : o.scales) {
      s.max_iterations = a.max_iterations;
      std::fprintf(stderr, " voxel %.4g m / max distance %.4g m;", s.voxel_size_m,
                   s.max_distance_m);
    }
    std::fprintf(stderr, " --voxel / --max-distance override\n");
  }
  const size_t scales = o.scales.empty() ? std::max<size_t>({size_t(1), a.voxels.size(),
                                                             a.distances.size()})
                                         : 0;
  if ((!a.voxels.empty() && a.voxels.size() != scales) ||
      (!a.distances.empty() && a.distances.size() != scales)) {
    throw Error(Error::Category::kInvalidArgument,
                "--voxel and --max-distance must give the same number of scales");
  }
  for (size_t i = 0; i < scales; ++i) {
    RegistrationScale s;
    s.voxel_size_m = a.voxels.empty() ? 0.f : a.voxels[i];
    s.max_distance_m = !a.distances.empty() ? a.distances[i]
                       : s.voxel_size_m > 0.f ? 3.f * s.voxel_size_m
                                              : 0.05f;
    s.max_iterations = a.max_iterations;
    o.scales.push_back(s);
  }

  Context context(ParseEnum<Backend>(a.backend));
  const RegistrationResult r = mesh ? RegisterToMesh(context, source, *mesh, T_init, o)
                                    : Register(context, source, target, T_init, o);

  for (size_t i = 0; i < r.scales.size(); ++i) {
    const RegistrationScaleReport& s = r.scales[i];
    std::fprintf(stderr, "scale %zu (voxel %.4g m, max distance %.4g m): %zu points / %zu %s, "
                 "%d iterations, fitness %.4f, RMSE %.6f m: %s\n", i, o.scales[i].voxel_size_m,
                 o.scales[i].max_distance_m, s.source_points, s.target_points,
                 mesh ? "triangles" : "points", s.iterations,
                 s.fitness, s.inlier_rmse, s.termination.c_str());
  }
  const Eigen::Matrix4d T = r.T_target_source.matrix();
  std::printf("method %s  backend %s\n", EnumName(o.method), EnumName(context.backend()));
  std::printf("fitness %.6f  inlier RMSE %.6f m  iterations %d  time %.1f ms  %s\n", r.fitness,
              r.inlier_rmse, r.iterations, r.time_ms,
              (r.converged ? std::string("converged") : std::string(r.failed ? "FAILED: " : "stopped: ") + r.termination).c_str());
  std::printf("T_target_source\n%s", MatrixText(T).c_str());
  if (!a.reference_path.empty()) {
    const PoseError e = ComputePoseError(T_reference, r.T_target_source);
    std::printf("error vs reference: rotation %.4f deg  translation %.5f m\n", e.rotation_deg,
                e.translation_m);
  }

  if (r.failed) {  // nothing credible to write: existing files are kept
    std::fprintf(stderr, "registration failed: no output written\n");
    return 2;
  }
  // A converged run can still be wrong (stuck at a partial overlap, or pairs over a huge
  // --max-distance): a low fitness or an inlier RMSE that is a large part of the target's size
  // is reported, and exit status 3 says so; the outputs are written.
  const double extent = TargetExtent(mesh ? source : target);
  std::string doubt;
  if (r.fitness < a.min_fitness) {
    doubt = "fitness " + std::to_string(r.fitness) + " below --min-fitness " +
            std::to_string(a.min_fitness);
  } else if (r.inlier_rmse > kMaxRmseOfExtent * extent) {
    doubt = "inlier RMSE " + std::to_string(r.inlier_rmse) + " m above " +
            std::to_string(kMaxRmseOfExtent) + " x the target's extent (" +
            std::to_string(extent) + " m)";
  }
  if (!doubt.empty()) {
    std::fprintf(stderr, "vkslam register: warning: %s, but %s: the result is not credible "
                 "(exit status 3)\n", r.converged ? "converged" : "stopped", doubt.c_str());
  }
  WriteFileAtomically(a.out_path, [&](std::ostream& out) { out << MatrixText(T); });
  if (!a.aligned_path.empty()) {
    PointCloud aligned = source;
    for (Eigen::Vector3f& p : aligned.points) p = (r.T_target_source * p.cast<double>()).cast<float>();
    const Eigen::Matrix3f R = r.T_target_source.linear().cast<float>();
    for (Eigen::Vector3f& n : aligned.normals) n = R * n;
    WritePly(a.aligned_path, aligned);
  }
  if (!a.json_path.empty()) {
    Json j;
    j["source"] = a.source_path;
    j["target"] = a.target_path;
    j["target_is_mesh"] = a.target_mesh;
    j["method"] = EnumName(o.method);
    j["backend"] = EnumName(context.backend());
    j["device"] = context.device_name();
    std::vector<std::vector<double>> rows(4, std::vector<double>(4));
    for (int i = 0; i < 16; ++i) rows[i / 4][i % 4] = T(i / 4, i % 4);
    j["T_target_source"] = rows;
    j["fitness"] = r.fitness;
    j["inlier_rmse_m"] = r.inlier_rmse;
    j["iterations"] = r.iterations;
    j["converged"] = r.converged;
    j["termination"] = r.termination;
    j["time_ms"] = r.time_ms;
    Json scales_json = Json::array();
    for (size_t i = 0; i < r.scales.size(); ++i) {
      const RegistrationScaleReport& s = r.scales[i];
      scales_json.push_back({{"voxel_m", o.scales[i].voxel_size_m},
                             {"max_distance_m", o.scales[i].max_distance_m},
                             {"source_points", s.source_points},
                             {"target_points", s.target_points},
                             {"iterations", s.iterations},
                             {"fitness", s.fitness},
                             {"inlier_rmse_m", s.inlier_rmse},
                             {"termination", s.termination}});
    }
    j["scales"] = scales_json;
    j["credible"] = doubt.empty();
    if (!doubt.empty()) j["doubt"] = doubt;
    WriteJsonFile(a.json_path, j);
  }
  outputs.Commit();
  return doubt.empty() ? 0 : 3;
}

}  // namespace tools
}  // namespace vkslam
