// PCL peer: pcl::KdTreeFLANN 1-NN queries, IterativeClosestPoint and
// GeneralizedIterativeClosestPoint (peers_registration.h). Built without -march=native into
// vkslam_bench_pcl.
#include <omp.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/pcl_config.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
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
using peers::Median;
using peers::Ms;
using peers::ToRowMajor;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

std::string Number(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", x);
  return buffer;
}

Cloud::Ptr ToPcl(const PeerCloud& c) {
  Cloud::Ptr out(new Cloud);
  out->resize(c.count);
  for (size_t i = 0; i < c.count; ++i) {
    (*out)[i] = pcl::PointXYZ(c.xyz[3 * i], c.xyz[3 * i + 1], c.xyz[3 * i + 2]);
  }
  out->width = static_cast<uint32_t>(c.count);
  out->height = 1;
  out->is_dense = true;
  return out;
}

// PCL keeps the iteration count in the protected nr_iterations_; these expose it.
class Icp : public pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  int iterations() const { return nr_iterations_; }
};
class Gicp : public pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> {
 public:
  int iterations() const { return nr_iterations_; }
};

// `make` returns a configured, fresh registration object: PCL caches the target tree and GICP's
// covariances in the object (and its convergence criteria and estimation callbacks refer to
// the object itself, so it cannot be copied), and a caller registering a new pair pays for both.
template <typename Make>
void RunAligned(const Make& make, const Cloud::Ptr& src, const Cloud::Ptr& tgt,
                const Eigen::Matrix4f& init, const PeerRegistrationOptions& options,
                PeerRegistrationResult* result) {
  Cloud aligned;
  for (int run = 0; run < options.warmup + options.runs; ++run) {
    const auto reg = make();
    const Clock::time_point t0 = Clock::now();
    reg->setInputSource(src);
    reg->setInputTarget(tgt);
    reg->align(aligned, init);
    const Clock::time_point t1 = Clock::now();
    if (run >= options.warmup) result->wall_ms.push_back(Ms(t0, t1));
    if (run + 1 == options.warmup + options.runs) {
      result->T_target_source = ToRowMajor(reg->getFinalTransformation());
      result->iterations = reg->iterations();
      result->converged = reg->hasConverged();
      result->fitness_score = reg->getFitnessScore(options.max_correspondence_distance_m);
    }
  }
  result->median_ms = Median(result->wall_ms);
}

}  // namespace

NearestNeighbourResult RunPclNearestNeighbours(const PeerCloud& target, const PeerCloud& queries,
                                               double max_radius_m, PeerLoop loop, int threads,
                                               int warmup, int runs) {
  CheckCloud(target, "PCL 1-NN: target", true);
  CheckCloud(queries, "PCL 1-NN: queries", false);
  NearestNeighbourResult result;
  result.version = "PCL " PCL_VERSION_PRETTY;
  result.warmup = warmup;
  const int previous_threads = omp_get_max_threads();
  if (loop == PeerLoop::kOpenMp && threads > 0) omp_set_num_threads(threads);
  result.threads = loop == PeerLoop::kOpenMp ? omp_get_max_threads() : 1;
  result.settings = {
      {"tree", "pcl::KdTreeFLANN<PointXYZ> (FLANN KDTreeSingleIndex, epsilon 0, sorted)"},
      {"query",
       "nearestKSearch(q, 1), then squared distance <= " + std::to_string(max_radius_m) + "^2"},
      {"loop", loop == PeerLoop::kOpenMp ? "omp parallel for schedule(static)" : "serial"},
  };
  const Cloud::Ptr cloud = ToPcl(target);
  const Cloud::Ptr q = ToPcl(queries);
  const int n = static_cast<int>(q->size());
  const float max_sq = float(max_radius_m * max_radius_m);
  result.index.assign(q->size(), -1);
  result.squared_distance.assign(q->size(), std::numeric_limits<double>::infinity());

  for (int run = 0; run < warmup + runs; ++run) {
    const Clock::time_point t0 = Clock::now();
    pcl::KdTreeFLANN<pcl::PointXYZ> tree;
    tree.setInputCloud(cloud);
    const Clock::time_point t1 = Clock::now();
    int* index = result.index.data();
    double* sq = result.squared_distance.data();
    if (loop == PeerLoop::kOpenMp) {
#pragma omp parallel
      {
        pcl::Indices idx(1);
        std::vector<float> d2(1);
#pragma omp for schedule(static)
        for (int i = 0; i < n; ++i) {
          const bool hit = tree.nearestKSearch((*q)[size_t(i)], 1, idx, d2) > 0 && d2[0] <= max_sq;
          index[i] = hit ? int(idx[0]) : -1;
          sq[i] = hit ? double(d2[0]) : std::numeric_limits<double>::infinity();
        }
      }
    } else {
      pcl::Indices idx(1);
      std::vector<float> d2(1);
      for (int i = 0; i < n; ++i) {
        const bool hit = tree.nearestKSearch((*q)[size_t(i)], 1, idx, d2) > 0 && d2[0] <= max_sq;
        index[i] = hit ? int(idx[0]) : -1;
        sq[i] = hit ? double(d2[0]) : std::numeric_limits<double>::infinity();
      }
    }
    const Clock::time_point t2 = Clock::now();
    if (run >= warmup) {
      result.build_ms.push_back(Ms(t0, t1));
      result.query_ms.push_back(Ms(t1, t2));
    }
  }
  omp_set_num_threads(previous_threads);
  result.found =
      int(std::count_if(result.index.begin(), result.index.end(), [](int i) { return i >= 0; }));
  result.median_build_ms = Median(result.build_ms);
  result.median_query_ms = Median(result.query_ms);
  result.queries_per_s =
      result.median_query_ms > 0 ? 1e3 * double(n) / result.median_query_ms : 0.0;
  return result;
}

PeerRegistrationResult RunPclRegistration(const PeerCloud& source, const PeerCloud& target,
                                          const PeerMatrix4& T_init, PeerRegistrationMethod method,
                                          const PeerRegistrationOptions& options) {
  if (method != PeerRegistrationMethod::kPclIcp && method != PeerRegistrationMethod::kPclGicp) {
    throw std::invalid_argument(std::string("RunPclRegistration: ") +
                                PeerRegistrationMethodName(method) + " is not a PCL method");
  }
  CheckCloud(source, "PCL registration: source", true);
  CheckCloud(target, "PCL registration: target", true);
  PeerRegistrationResult result;
  result.version = "PCL " PCL_VERSION_PRETTY;
  result.threads = 1;
  result.source_points = int(source.count);
  result.target_points = int(target.count);
  result.iterations_source = "nr_iterations_ (protected member, read through a subclass)";
  const Cloud::Ptr src = ToPcl(source);
  const Cloud::Ptr tgt = ToPcl(target);
  const Eigen::Matrix4f init = peers::FromRowMajor<float>(T_init);

  if (method == PeerRegistrationMethod::kPclIcp) {
    const auto make = [&options] {
      auto icp = std::make_unique<Icp>();
      icp->setMaxCorrespondenceDistance(options.max_correspondence_distance_m);
      icp->setMaximumIterations(options.max_iterations);
      icp->setTransformationEpsilon(options.transformation_epsilon);
      icp->setEuclideanFitnessEpsilon(options.euclidean_fitness_epsilon);
      return icp;
    };
    const auto icp = make();
    result.settings = {
        {"class", "pcl::IterativeClosestPoint<PointXYZ, PointXYZ> (SVD estimation, float)"},
        {"setMaxCorrespondenceDistance", std::to_string(icp->getMaxCorrespondenceDistance())},
        {"setMaximumIterations", std::to_string(icp->getMaximumIterations())},
        {"setTransformationEpsilon", Number(icp->getTransformationEpsilon())},
        {"setEuclideanFitnessEpsilon", Number(icp->getEuclideanFitnessEpsilon())},
        {"timed", "setInputSource + setInputTarget + align on a fresh object"},
    };
    RunAligned(make, src, tgt, init, options, &result);
  } else {
    const auto make = [&options] {
      auto gicp = std::make_unique<Gicp>();
      gicp->setMaxCorrespondenceDistance(options.max_correspondence_distance_m);
      gicp->setMaximumIterations(options.max_iterations);
      gicp->setCorrespondenceRandomness(options.gicp_k_correspondences);
      if (options.gicp_transformation_epsilon > 0) {
        gicp->setTransformationEpsilon(options.gicp_transformation_epsilon);
      }
      if (options.gicp_translation_gradient_tolerance > 0) {
        gicp->setTranslationGradientTolerance(options.gicp_translation_gradient_tolerance);
      }
      if (options.gicp_rotation_gradient_tolerance > 0) {
        gicp->setRotationGradientTolerance(options.gicp_rotation_gradient_tolerance);
      }
      return gicp;
    };
    const auto gicp = make();
    result.settings = {
        {"class", "pcl::GeneralizedIterativeClosestPoint<PointXYZ, PointXYZ> (BFGS, float)"},
        {"setMaxCorrespondenceDistance", std::to_string(gicp->getMaxCorrespondenceDistance())},
        {"setMaximumIterations", std::to_string(gicp->getMaximumIterations())},
        {"setCorrespondenceRandomness", std::to_string(gicp->getCorrespondenceRandomness())},
        {"transformation_epsilon", Number(gicp->getTransformationEpsilon())},
        {"rotation_epsilon", Number(gicp->getRotationEpsilon())},
        {"translation_gradient_tolerance", Number(gicp->getTranslationGradientTolerance())},
        {"rotation_gradient_tolerance", Number(gicp->getRotationGradientTolerance())},
        {"timed",
         "setInputSource + setInputTarget + align on a fresh object (covariances of "
         "both clouds and the target tree inside)"},
    };
    RunAligned(make, src, tgt, init, options, &result);
  }
  return result;
}

std::vector<float> VoxelDownsamplePcl(const PeerCloud& cloud, float leaf_m) {
  CheckCloud(cloud, "PCL voxel filter: cloud", false);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(ToPcl(cloud));
  grid.setLeafSize(leaf_m, leaf_m, leaf_m);
  Cloud out;
  grid.filter(out);
  std::vector<float> xyz;
  xyz.reserve(3 * out.size());
  for (const pcl::PointXYZ& p : out) {
    xyz.push_back(p.x);
    xyz.push_back(p.y);
    xyz.push_back(p.z);
  }
  return xyz;
}

}  // namespace bench
}  // namespace vkslam
