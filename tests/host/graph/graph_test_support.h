// Synthetic pose graphs with known truth for the tests of host/graph, and the shared data path.
#pragma once

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

#include "vkslam/host/graph/pose_graph.h"

namespace vkslam::testing {

// Folder of the g2o benchmark files (VKSLAM_SHARED_DATA overrides the shared data root).
inline std::string PoseGraphDataPath(const std::string& file) {
  const char* env = std::getenv("VKSLAM_SHARED_DATA");
  return std::string(env != nullptr ? env : VKSLAM_SHARED_DATA_DIR) + "/pose_graphs/" + file;
}

inline Eigen::Isometry3d ExpSe3(const Eigen::Vector3d& t, const Eigen::Vector3d& w) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (w.norm() > 0) T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

struct SyntheticGraph {
  PoseGraph truth;  // true poses, exact measurements
  PoseGraph noisy;  // the same poses, measurements with noise (poses: the truth's)
};

// A path of `laps` laps of `per_lap` nodes around a circle of radius 5 m (3D: climbing 0.5 m per
// lap and rolling/pitching a little), odometry between consecutive nodes and a loop edge from
// each node of lap k >= 1 to the node at the same place on lap k - 1. Measurement noise: normal,
// sigma_t_m on each translation axis and sigma_r_rad on each rotation axis (2D: yaw only);
// information diag(1 / sigma^2) (sigma 0 gives information diag(1e4) with exact measurements).
inline SyntheticGraph MakeRingGraph(int dimension, int laps, int per_lap, double sigma_t_m,
                                    double sigma_r_rad, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  SyntheticGraph out{PoseGraph(dimension), PoseGraph(dimension)};
  const int n = laps * per_lap;
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * M_PI * k / per_lap;
    Eigen::Isometry3d T;
    if (dimension == 3) {
      T = ExpSe3(Eigen::Vector3d(5.0 * std::cos(a), 5.0 * std::sin(a), 0.5 * k / per_lap),
                 Eigen::Vector3d(0.1 * std::sin(3.0 * a), 0.1 * std::cos(2.0 * a), a + M_PI / 2));
      T.linear() =
          Eigen::AngleAxisd(a + M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
          Eigen::AngleAxisd(0.1 * std::sin(3.0 * a), Eigen::Vector3d::UnitX()).toRotationMatrix() *
          Eigen::AngleAxisd(0.1 * std::cos(2.0 * a), Eigen::Vector3d::UnitY()).toRotationMatrix();
    } else {
      T = Planar(5.0 * std::cos(a), 5.0 * std::sin(a), a + M_PI / 2);
    }
    out.truth.AddNode(k, T);
    out.noisy.AddNode(k, T);
  }
  const int info_size = dimension == 3 ? 6 : 3;
  Eigen::MatrixXd information = Eigen::MatrixXd::Identity(info_size, info_size);
  const double wt = sigma_t_m > 0 ? 1.0 / (sigma_t_m * sigma_t_m) : 1e4;
  const double wr = sigma_r_rad > 0 ? 1.0 / (sigma_r_rad * sigma_r_rad) : 1e4;
  for (int r = 0; r < info_size; ++r) information(r, r) = r < dimension ? wt : wr;
  if (dimension == 2) information(2, 2) = wr;
  auto add = [&](int i, int j) {
    PoseGraphEdge edge;
    edge.from_id = i;
    edge.to_id = j;
    edge.information = information;
    edge.T_from_to = out.truth.Node(i).T_world_node.inverse() * out.truth.Node(j).T_world_node;
    out.truth.AddEdge(edge);
    Eigen::Isometry3d noise;
    if (dimension == 3) {
      noise = ExpSe3(sigma_t_m * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)),
                     sigma_r_rad * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)));
    } else {
      const double x = sigma_t_m * normal(rng), y = sigma_t_m * normal(rng);
      noise = Planar(x, y, sigma_r_rad * normal(rng));
    }
    edge.T_from_to = edge.T_from_to * noise;
    if (dimension == 2) {
      edge.T_from_to = Planar(edge.T_from_to.translation().x(), edge.T_from_to.translation().y(),
                              Yaw(edge.T_from_to));
    }
    out.noisy.AddEdge(edge);
  };
  for (int k = 1; k < n; ++k) add(k - 1, k);
  for (int k = per_lap; k < n; ++k) add(k - per_lap, k);
  return out;
}

// Rotation angle (rad) and translation (m) between two poses.
inline double AngleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace vkslam::testing
