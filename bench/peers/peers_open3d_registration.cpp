// Open3D peer: legacy geometry::KDTreeFlann 1-NN queries and pipelines::registration ICP / GICP
// (peers_registration.h). Built without -march=native into vkslam_bench_open3d.
#include <omp.h>
#include <open3d/Open3DConfig.h>
#include <open3d/geometry/KDTreeFlann.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/io/PointCloudIO.h>
#include <open3d/pipelines/registration/GeneralizedICP.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>
#include <open3d/utility/Logging.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "peer_matrix.h"
#include "peers_common.h"
#include "peers_registration.h"

namespace vkslam {
namespace bench {
namespace {

using peers::CheckCloud;
using peers::Clock;
using peers::FromRowMajor;
using peers::Median;
using peers::Ms;
using peers::ToRowMajor;
namespace reg = open3d::pipelines::registration;

// The copy into Open3D's double points is outside every timed part (see the header).
open3d::geometry::PointCloud ToOpen3d(const PeerCloud& c, bool with_normals) {
  open3d::geometry::PointCloud out;
  out.points_.resize(c.count);
  for (size_t i = 0; i < c.count; ++i) {
    out.points_[i] = Eigen::Vector3d(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
  }
  if (with_normals && c.normals != nullptr) {
    out.normals_.resize(c.count);
    for (size_t i = 0; i < c.count; ++i) {
      out.normals_[i] =
          Eigen::Vector3d(c.normals[3 * i], c.normals[3 * i + 1], c.normals[3 * i + 2]);
    }
  }
  return out;
}

std::vector<float> ToFloats(const open3d::geometry::PointCloud& c) {
  std::vector<float> out;
  out.reserve(3 * c.points_.size());
  for (const Eigen::Vector3d& p : c.points_) {
    out.push_back(float(p.x()));
    out.push_back(float(p.y()));
    out.push_back(float(p.z()));
  }
  return out;
}

// Sets OpenMP's thread count for the scope (threads <= 0: unchanged), restores it after.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) : previous_(omp_get_max_threads()) {
    if (threads > 0) omp_set_num_threads(threads);
  }
  ~ScopedThreads() { omp_set_num_threads(previous_); }
  int threads() const { return omp_get_max_threads(); }

 private:
  int previous_;
};

// Runs `call` once with Open3D's logger at debug level and counts its per-iteration lines
// ("ICP Iteration #k: ..."); the print function and level are restored afterwards.
template <typename Call>
int CountLoggedIterations(const Call& call) {
  open3d::utility::Logger& logger = open3d::utility::Logger::GetInstance();
  const open3d::utility::VerbosityLevel level = logger.GetVerbosityLevel();
  int count = 0;
  logger.SetPrintFunction([&count](const std::string& line) {
    if (line.find("Iteration #") != std::string::npos) ++count;
  });
  logger.SetVerbosityLevel(open3d::utility::VerbosityLevel::Debug);
  try {
    call();
  } catch (...) {
    logger.SetVerbosityLevel(level);
    logger.ResetPrintFunction();
    throw;
  }
  logger.SetVerbosityLevel(level);
  logger.ResetPrintFunction();
  return count;
}

}  // namespace

NearestNeighbourResult RunOpen3dNearestNeighbours(const PeerCloud& target, const PeerCloud& queries,
                                                  double max_radius_m, PeerLoop loop, int threads,
                                                  int warmup, int runs) {
  CheckCloud(target, "Open3D 1-NN: target", true);
  CheckCloud(queries, "Open3D 1-NN: queries", false);
  const ScopedThreads scoped(loop == PeerLoop::kOpenMp ? threads : 0);
  NearestNeighbourResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  result.warmup = warmup;
  result.threads = loop == PeerLoop::kOpenMp ? scoped.threads() : 1;
  result.settings = {
      {"tree", "geometry::KDTreeFlann(PointCloud) (nanoflann, double points)"},
      {"query", "SearchHybrid(q, " + std::to_string(max_radius_m) + ", max_nn = 1)"},
      {"loop", loop == PeerLoop::kOpenMp ? "omp parallel for schedule(static)" : "serial"},
  };

  const open3d::geometry::PointCloud cloud = ToOpen3d(target, false);
  std::vector<Eigen::Vector3d> q(queries.count);
  for (size_t i = 0; i < queries.count; ++i) {
    q[i] = Eigen::Vector3d(queries.xyz[3 * i], queries.xyz[3 * i + 1], queries.xyz[3 * i + 2]);
  }
  const int n = static_cast<int>(q.size());
  result.index.assign(q.size(), -1);
  result.squared_distance.assign(q.size(), std::numeric_limits<double>::infinity());

  for (int run = 0; run < warmup + runs; ++run) {
    const Clock::time_point t0 = Clock::now();
    const open3d::geometry::KDTreeFlann tree(cloud);
    const Clock::time_point t1 = Clock::now();
    int* index = result.index.data();
    double* sq = result.squared_distance.data();
    if (loop == PeerLoop::kOpenMp) {
#pragma omp parallel
      {
        std::vector<int> idx;
        std::vector<double> d2;
#pragma omp for schedule(static)
        for (int i = 0; i < n; ++i) {
          const bool hit = tree.SearchHybrid(q[size_t(i)], max_radius_m, 1, idx, d2) > 0;
          index[i] = hit ? idx[0] : -1;
          sq[i] = hit ? d2[0] : std::numeric_limits<double>::infinity();
        }
      }
    } else {
      std::vector<int> idx;
      std::vector<double> d2;
      for (int i = 0; i < n; ++i) {
        const bool hit = tree.SearchHybrid(q[size_t(i)], max_radius_m, 1, idx, d2) > 0;
        index[i] = hit ? idx[0] : -1;
        sq[i] = hit ? d2[0] : std::numeric_limits<double>::infinity();
      }
    }
    const Clock::time_point t2 = Clock::now();
    if (run >= warmup) {
      result.build_ms.push_back(Ms(t0, t1));
      result.query_ms.push_back(Ms(t1, t2));
    }
  }
  result.found =
      int(std::count_if(result.index.begin(), result.index.end(), [](int i) { return i >= 0; }));
  result.median_build_ms = Median(result.build_ms);
  result.median_query_ms = Median(result.query_ms);
  result.queries_per_s =
      result.median_query_ms > 0 ? 1e3 * double(n) / result.median_query_ms : 0.0;
  return result;
}

PeerRegistrationResult RunOpen3dRegistration(const PeerCloud& source, const PeerCloud& target,
                                             const PeerMatrix4& T_init,
                                             PeerRegistrationMethod method,
                                             const PeerRegistrationOptions& options) {
  if (method != PeerRegistrationMethod::kOpen3dPointToPoint &&
      method != PeerRegistrationMethod::kOpen3dPointToPlane &&
      method != PeerRegistrationMethod::kOpen3dGeneralized) {
    throw std::invalid_argument(std::string("RunOpen3dRegistration: ") +
                                PeerRegistrationMethodName(method) + " is not an Open3D method");
  }
  CheckCloud(source, "Open3D registration: source", true);
  CheckCloud(target, "Open3D registration: target", true);
  const bool plane = method == PeerRegistrationMethod::kOpen3dPointToPlane;
  if (plane && options.normals == PeerNormals::kGiven && target.normals == nullptr) {
    throw std::invalid_argument(
        "Open3D point-to-plane with PeerNormals::kGiven: target has no "
        "normals");
  }

  PeerRegistrationResult result;
  result.version = "Open3D " OPEN3D_VERSION;
  const ScopedThreads scoped(options.threads);
  result.threads = scoped.threads();
  result.source_points = int(source.count);
  result.target_points = int(target.count);

  // GICP gets clouds without normals, so it estimates its own (k = 20) inside the call.
  const open3d::geometry::PointCloud src = ToOpen3d(source, false);
  open3d::geometry::PointCloud tgt =
      ToOpen3d(target, plane && options.normals == PeerNormals::kGiven);
  if (plane && options.normals == PeerNormals::kEstimate) {
    const Clock::time_point t0 = Clock::now();
    tgt.EstimateNormals(
        open3d::geometry::KDTreeSearchParamHybrid(options.normal_radius_m, options.normal_max_nn));
    result.normals_ms = Ms(t0, Clock::now());
  }

  const reg::ICPConvergenceCriteria criteria(options.relative_fitness, options.relative_rmse,
                                             options.max_iterations);
  const Eigen::Matrix4d init = FromRowMajor(T_init);
  const double dist = options.max_correspondence_distance_m;
  auto call = [&]() -> reg::RegistrationResult {
    switch (method) {
      case PeerRegistrationMethod::kOpen3dPointToPoint:
        return reg::RegistrationICP(src, tgt, dist, init,
                                    reg::TransformationEstimationPointToPoint(false), criteria);
      case PeerRegistrationMethod::kOpen3dPointToPlane:
        return reg::RegistrationICP(src, tgt, dist, init,
                                    reg::TransformationEstimationPointToPlane(), criteria);
      default:
        return reg::RegistrationGeneralizedICP(
            src, tgt, dist, init, reg::TransformationEstimationForGeneralizedICP(), criteria);
    }
  };

  reg::RegistrationResult last;
  for (int run = 0; run < options.warmup + options.runs; ++run) {
    const Clock::time_point t0 = Clock::now();
    last = call();
    const Clock::time_point t1 = Clock::now();
    if (run >= options.warmup) result.wall_ms.push_back(Ms(t0, t1));
  }
  result.median_ms = Median(result.wall_ms);
  result.T_target_source = ToRowMajor(last.transformation_);
  result.fitness = last.fitness_;
  result.inlier_rmse = last.inlier_rmse_;
  if (options.count_iterations) result.iterations = CountLoggedIterations([&] { call(); });
  result.iterations_source = "Open3D debug log lines 'ICP Iteration #k', one extra untimed run";
  result.converged = result.iterations < options.max_iterations;

  std::string estimation;
  switch (method) {
    case PeerRegistrationMethod::kOpen3dPointToPoint:
      estimation = "TransformationEstimationPointToPoint(with_scaling = false)";
      break;
    case PeerRegistrationMethod::kOpen3dPointToPlane:
      estimation = "TransformationEstimationPointToPlane() (L2, no robust kernel)";
      break;
    default:
      estimation = "TransformationEstimationForGeneralizedICP(epsilon = 1e-3, L2)";
  }
  result.settings = {
      {"call", method == PeerRegistrationMethod::kOpen3dGeneralized
                   ? "pipelines::registration::RegistrationGeneralizedICP"
                   : "pipelines::registration::RegistrationICP"},
      {"estimation", estimation},
      {"max_correspondence_distance", std::to_string(dist)},
      {"criteria", "ICPConvergenceCriteria(relative_fitness " +
                       std::to_string(criteria.relative_fitness_) + ", relative_rmse " +
                       std::to_string(criteria.relative_rmse_) + ", max_iteration " +
                       std::to_string(criteria.max_iteration_) + ")"},
      {"threads",
       std::to_string(result.threads) + " (omp_get_max_threads after omp_set_num_threads)"},
      {"timed", "the registration call (includes its target k-d tree build)"},
  };
  if (plane) {
    result.settings.emplace_back(
        "target_normals",
        options.normals == PeerNormals::kGiven
            ? std::string("given by the caller")
            : "EstimateNormals(KDTreeSearchParamHybrid(" + std::to_string(options.normal_radius_m) +
                  ", " + std::to_string(options.normal_max_nn) + ")), untimed (normals_ms)");
  }
  if (method == PeerRegistrationMethod::kOpen3dGeneralized) {
    result.settings.emplace_back("covariances",
                                 "inside the call: EstimateNormals(KNN 20) on both clouds");
  }
  return result;
}

std::vector<float> ReadCloudOpen3d(const std::string& path) {
  open3d::geometry::PointCloud cloud;
  open3d::io::ReadPointCloudOption option;
  option.remove_nan_points = true;
  option.remove_infinite_points = true;
  if (!open3d::io::ReadPointCloud(path, cloud, option) || cloud.points_.empty()) {
    throw std::runtime_error("Open3D could not read a point cloud from " + path);
  }
  return ToFloats(cloud);
}

std::vector<float> VoxelDownsampleOpen3d(const PeerCloud& cloud, double leaf_m) {
  CheckCloud(cloud, "Open3D voxel filter: cloud", false);
  return ToFloats(*ToOpen3d(cloud, false).VoxelDownSample(leaf_m));
}

}  // namespace bench
}  // namespace vkslam
