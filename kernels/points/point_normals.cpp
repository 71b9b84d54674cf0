// Validates EstimatePointNormals / EstimateGicpCovariances inputs once and dispatches to the
// chosen backend.
#include "vkslam/kernels/points/point_normals.h"

#include <cmath>
#include <limits>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/points/point_kernels_backends.h"

namespace vkslam {
namespace {

void CheckInputs(const char* call, const std::vector<Eigen::Vector3f>& points,
                 const NeighbourLists& lists, int min_neighbours) {
  std::ostringstream s;
  const size_t n = points.size();
  if (lists.k < 1) {
    s << call << ": NeighbourLists::k = " << lists.k << " must be >= 1";
    ThrowInvalidArgument(s.str());
  }
  // The shader indexes the lists with int32.
  if (n * size_t(lists.k) > size_t(std::numeric_limits<int32_t>::max())) {
    s << call << ": " << n << " points x k = " << lists.k
      << " neighbours exceed the int32 index range";
    throw Error(Error::Category::kUnsupported, s.str());
  }
  if (lists.indices.size() != n * size_t(lists.k)) {
    s << call << ": NeighbourLists holds " << lists.indices.size() << " indices for " << n
      << " points x k = " << lists.k << " (must be N * k = " << n * size_t(lists.k) << ")";
    ThrowInvalidArgument(s.str());
  }
  if (min_neighbours < 3 || min_neighbours > lists.k) {
    s << call << ": min_neighbours = " << min_neighbours << " must be in [3, k = " << lists.k
      << "]";
    ThrowInvalidArgument(s.str());
  }
  for (size_t i = 0; i < n; ++i) {
    if (!points[i].allFinite()) {
      s << call << ": point " << i << " is not finite";
      ThrowInvalidArgument(s.str());
    }
  }
  for (size_t e = 0; e < lists.indices.size(); ++e) {
    const int32_t index = lists.indices[e];
    if (index < -1 || (index >= 0 && size_t(index) >= n)) {
      s << call << ": neighbour " << e % size_t(lists.k) << " of point " << e / size_t(lists.k)
        << " is index " << index << ", outside [-1, " << n << ")";
      ThrowInvalidArgument(s.str());
    }
  }
}

// Runs the chosen backend; normals / covariances are sized N when non-null.
void Run(Context& context, const std::vector<Eigen::Vector3f>& points, const NeighbourLists& lists,
         const shader::PointNormalsPush& push, std::vector<Eigen::Vector4f>* normals,
         std::vector<Eigen::Vector4f>* covariances) {
  const size_t n = points.size();
  if (normals != nullptr) normals->resize(n);
  if (covariances != nullptr) covariances->resize(2 * n);
  Eigen::Vector4f* normals_out = normals != nullptr ? normals->data() : nullptr;
  Eigen::Vector4f* covariances_out = covariances != nullptr ? covariances->data() : nullptr;
  if (context.backend() == Backend::kVulkan) {
    internal::PointNormalsVulkan(*context.vulkan(), points.data(), lists.indices.data(), push,
                                 normals_out, covariances_out);
  } else {
    internal::PointNormalsCpu(points.data(), lists.indices.data(), push, context.cpu_threads(),
                              normals_out, covariances_out);
  }
}

}  // namespace

std::string PointNormalOptions::Validate() const {
  FieldCheck check("PointNormalOptions");
  check.Rule(min_neighbours >= 3, "min_neighbours", std::to_string(min_neighbours),
             "must be >= 3 (and at most the neighbour lists' k)");
  if (!viewpoint.allFinite()) {
    std::ostringstream point;
    point << "(" << viewpoint.x() << ", " << viewpoint.y() << ", " << viewpoint.z() << ")";
    check.Rule(false, "viewpoint", point.str(), "must be finite");
  }
  return check.problem();
}

shader::PointNormalsPush internal::MakePointNormalsPush(size_t n, int k, int min_neighbours,
                                                        const Eigen::Vector3f& viewpoint,
                                                        float epsilon, int outputs) {
  shader::PointNormalsPush push{};
  push.size = shader::ivec4(int(n), k, min_neighbours, outputs);
  push.viewpoint_epsilon = shader::vec4(viewpoint.x(), viewpoint.y(), viewpoint.z(), epsilon);
  return push;
}

PointNormals EstimatePointNormals(Context& context, const std::vector<Eigen::Vector3f>& points,
                                  const NeighbourLists& neighbours,
                                  const PointNormalOptions& options) {
  ThrowIfInvalid(options.Validate());
  CheckInputs("EstimatePointNormals", points, neighbours, options.min_neighbours);
  PointNormals out;
  if (points.empty()) return out;
  const shader::PointNormalsPush push =
      internal::MakePointNormalsPush(points.size(), neighbours.k, options.min_neighbours,
                                     options.viewpoint, 1.0f, VKSLAM_POINT_NORMALS_WRITE_NORMALS);
  std::vector<Eigen::Vector4f> normals;
  Run(context, points, neighbours, push, &normals, nullptr);
  out.normals.resize(points.size());
  out.curvature.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    out.normals[i] = normals[i].head<3>();
    out.curvature[i] = normals[i].w();
  }
  return out;
}

PointCovariances EstimateGicpCovariances(Context& context,
                                         const std::vector<Eigen::Vector3f>& points,
                                         const NeighbourLists& neighbours, float epsilon,
                                         int min_neighbours) {
  CheckInputs("EstimateGicpCovariances", points, neighbours, min_neighbours);
  if (!(epsilon > 0.0f && epsilon <= 1.0f)) {
    std::ostringstream s;
    s << "EstimateGicpCovariances: epsilon = " << epsilon << " must be in (0, 1]";
    ThrowInvalidArgument(s.str());
  }
  PointCovariances out;
  if (points.empty()) return out;
  const shader::PointNormalsPush push = internal::MakePointNormalsPush(
      points.size(), neighbours.k, min_neighbours, Eigen::Vector3f::Zero(), epsilon,
      VKSLAM_POINT_NORMALS_WRITE_COVARIANCES);
  std::vector<Eigen::Vector4f> covariances;
  Run(context, points, neighbours, push, nullptr, &covariances);
  out.upper.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector4f& a = covariances[2 * i];
    const Eigen::Vector4f& b = covariances[2 * i + 1];
    out.upper[i] << a[0], a[1], a[2], a[3], b[0], b[1];
  }
  return out;
}

}  // namespace vkslam
