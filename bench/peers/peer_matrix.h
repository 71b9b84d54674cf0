// PeerMatrix4 (row-major 4x4, peers_odometry.h) to and from Eigen, for the peer wrappers that
// hand Open3D and PCL their matrices (in double or float).
#pragma once

#include <Eigen/Core>
#include <cstddef>

#include "peers_odometry.h"  // PeerMatrix4

namespace vkslam {
namespace bench {
namespace peers {

template <typename Scalar = double>
Eigen::Matrix<Scalar, 4, 4> FromRowMajor(const PeerMatrix4& m) {
  Eigen::Matrix<Scalar, 4, 4> out;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out(r, c) = Scalar(m[size_t(4 * r + c)]);
  }
  return out;
}

// Any 4x4 Eigen expression (Open3D's unaligned Matrix4d_u included).
template <typename Derived>
PeerMatrix4 ToRowMajor(const Eigen::MatrixBase<Derived>& m) {
  PeerMatrix4 out{};
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) out[size_t(4 * r + c)] = double(m(r, c));
  }
  return out;
}

}  // namespace peers
}  // namespace bench
}  // namespace vkslam
