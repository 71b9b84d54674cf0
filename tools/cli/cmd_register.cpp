// `vkslam register SOURCE TARGET --method p2p|p2l|gicp|affine --out T.txt`: ICP registration of
// two point-cloud files, with the result matrix, optional aligned cloud and JSON report.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.h"
#include "json_file.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/host/registration/mesh_registration.h"
#include "vkslam/host/io/point_cloud_io.h"

namespace vkslam {
namespace tools {
namespace {

using Json = nlohmann::ordered_json;

// A 4x4 row-major matrix: 16 numbers separated by white space (lines as the user likes).
Eigen::Matrix4d ReadMatrix(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(Error::Category::kIo, "cannot open matrix file '" + path + "'");
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    double v;
    if (!(in >> v)) {
      throw Error(Error::Category::kInvalidArgument,
                  "matrix file '" + path + "': expected 16 numbers (4x4 row-major), read " +
                      std::to_string(i));
    }
    m(i / 4, i % 4) = v;
  }
  std::string extra;
  if (in >> extra) {
    throw Error(Error::Category::kInvalidArgument,
                "matrix file '" + path + "': more than 16 numbers ('" + extra + "')");
  }
  return m;
}

std::string MatrixText(const Eigen::Matrix4d& m) {
  std::ostringstream s;
  s << std::setprecision(9);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) s << (c ? " " : "") << m(r, c);
    s << "\n";
  }
  return s.str();
}

IcpLoss ParseLoss(const std::string& text) {
  if (text == "l2") return IcpLoss::kL2;
  if (text == "huber") return IcpLoss::kHuber;
  if (text == "cauchy") return IcpLoss::kCauchy;
  if (text == "tukey") return IcpLoss::kTukey;
  throw Error(Error::Category::kInvalidArgument, "unknown loss '" + text + "'");
}

CorrespondenceMode ParseMode(const std::string& text) {
  if (text == "nearest") return CorrespondenceMode::kNearest;
  if (text == "normal-shooting") return CorrespondenceMode::kNormalShooting;
  if (text == "compatible") return CorrespondenceMode::kCompatible;
  throw Error(Error::Category::kInvalidArgument, "unknown correspondence mode '" + text + "'");
}

// A rigid transform from a matrix the user gave: the rotation block must be orthonormal.
Eigen::Isometry3d RigidFromMatrix(const Eigen::Matrix4d& m, const std::string& what) {
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if (!m.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
                            1e-5 ||
      R.determinant() <= 0 || (m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() >
                                  1e-9) {
    throw Error(Error::Category::kInvalidArgument,
                what + " is not a rigid transform (rotation block orthonormal within 1e-5, "
                       "det +1, last row 0 0 0 1)");
  }
  // Re-orthonormalise what was written with 6-9 digits.
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.translation() = m.topRightCorner<3, 1>();
  return T;
}

}  // namespace

int RunRegisterCommand(const RegisterArgs& a) {
  const PointCloud source = ReadPointCloud(a.source_path);
  PointCloud target;
  std::unique_ptr<MeshRaycaster> mesh;
  if (a.target_mesh) {
    const TriangleMesh target_mesh = ReadPlyMesh(a.target_path);
    mesh = std::make_unique<MeshRaycaster>(target_mesh);
    std::fprintf(stderr, "source %s: %zu points; target mesh %s: %zu vertices, %zu triangles\n",
                 a.source_path.c_str(), source.size(), a.target_path.c_str(),
                 target_mesh.vertices.size(), target_mesh.triangles.size());
  } else {
    target = ReadPointCloud(a.target_path);
    std::fprintf(stderr, "source %s: %zu points; target %s: %zu points\n", a.source_path.c_str(),
                 source.size(), a.target_path.c_str(), target.size());
  }
  Eigen::Isometry3d T_init = Eigen::Isometry3d::Identity();
  if (!a.init_path.empty()) T_init = RigidFromMatrix(ReadMatrix(a.init_path), "--init " + a.init_path);

  RegistrationOptions o;
  o.method = ParseRegistrationMethod(a.method);
  o.loss = ParseLoss(a.loss);
  o.loss_scale = a.loss_scale;
  o.correspondence = ParseMode(a.correspondence);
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
  const size_t scales = std::max<size_t>({size_t(1), a.voxels.size(), a.distances.size()});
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

  Context context(ParseBackend(a.backend));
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
  std::printf("method %s  backend %s\n", RegistrationMethodName(o.method),
              BackendName(context.backend()));
  std::printf("fitness %.6f  inlier RMSE %.6f m  iterations %d  time %.1f ms  %s\n", r.fitness,
              r.inlier_rmse, r.iterations, r.seconds * 1e3,
              (r.converged ? std::string("converged") : std::string(r.failed ? "FAILED: " : "stopped: ") + r.termination).c_str());
  std::printf("T_target_source\n%s", MatrixText(T).c_str());
  if (!a.reference_path.empty()) {
    const Eigen::Isometry3d ref =
        RigidFromMatrix(ReadMatrix(a.reference_path), "--reference " + a.reference_path);
    const Eigen::Isometry3d d = ref.inverse() * r.T_target_source;
    std::printf("error vs reference: rotation %.4f deg  translation %.5f m\n",
                Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI, d.translation().norm());
  }

  {
    std::ofstream out(a.out_path);
    if (!out) throw Error(Error::Category::kIo, "cannot write '" + a.out_path + "'");
    out << MatrixText(T);
    if (!out) throw Error(Error::Category::kIo, "writing '" + a.out_path + "' failed");
  }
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
    j["method"] = RegistrationMethodName(o.method);
    j["backend"] = BackendName(context.backend());
    j["device"] = context.device_name();
    std::vector<std::vector<double>> rows(4, std::vector<double>(4));
    for (int i = 0; i < 16; ++i) rows[i / 4][i % 4] = T(i / 4, i % 4);
    j["T_target_source"] = rows;
    j["fitness"] = r.fitness;
    j["inlier_rmse_m"] = r.inlier_rmse;
    j["iterations"] = r.iterations;
    j["converged"] = r.converged;
    j["termination"] = r.termination;
    j["time_ms"] = r.seconds * 1e3;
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
    WriteJsonFile(a.json_path, j);
  }
  return r.failed ? 2 : 0;
}

}  // namespace tools
}  // namespace vkslam
