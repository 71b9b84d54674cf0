// Validates the correspondence and k-nearest searches' inputs once and runs them on the grid's
// backend.
#include "vkslam/kernels/search/correspondences.h"

#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace {

void CheckBackend(const Context& context, const PointGrid& grid, const char* what) {
  if (context.backend() != grid.backend()) {
    ThrowInvalidArgument(std::string(what) + ": the grid was built on the " +
                         EnumName(grid.backend()) + " backend, the context runs " +
                         EnumName(context.backend()));
  }
}

std::vector<Eigen::Vector4f> Homogeneous(const std::vector<Eigen::Vector3f>& v, float w) {
  std::vector<Eigen::Vector4f> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] << v[i], w;
  return out;
}

}  // namespace

std::string CorrespondenceOptions::Validate() const {
  return FieldCheck("CorrespondenceOptions")
      .NamedValue("mode", mode, "CorrespondenceMode")
      .Positive("max_distance_m", max_distance_m)
      .InClosed("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0)
      .Rule(max_intensity_difference >= 0.f, "max_intensity_difference", max_intensity_difference,
            "must be >= 0 (infinity disables the check)")
      .problem();
}

void internal::ValidateCorrespondenceOptions(const PointGrid& grid,
                                             const CorrespondenceOptions& o) {
  ThrowIfInvalid(o.Validate());
  if (!(o.max_distance_m <= 4.f * grid.cell_size_m())) {
    ThrowInvalidArgument(
        "CorrespondenceOptions::max_distance_m = " + FormatFieldValue(o.max_distance_m) +
        " must be in (0, 4 x grid cell size " + FormatFieldValue(grid.cell_size_m()) + "]");
  }
}

void internal::ValidateKNearest(const PointGrid& grid, int k, float radius_m) {
  std::ostringstream s;
  if (k < 1 || k > 64) {
    s << "FindKNearest: k = " << k << " must be in [1, 64]";
  } else if (!(radius_m > 0.f && radius_m <= 4.f * grid.cell_size_m())) {
    s << "FindKNearest: radius_m = " << radius_m << " must be in (0, 4 x grid cell size "
      << grid.cell_size_m() << "]";
  }
  if (!s.str().empty()) ThrowInvalidArgument(s.str());
}

Correspondences FindCorrespondences(Context& context, const PointGrid& grid,
                                    const PointCloud& source,
                                    const Eigen::Matrix4f& T_target_source,
                                    const CorrespondenceOptions& options) {
  CheckBackend(context, grid, "FindCorrespondences");
  PointCloudRequirements requirements;
  requirements.min_points = 0;
  requirements.finite_points = false;
  CheckPointCloud(source, "source cloud", requirements);
  internal::ValidateCorrespondenceOptions(grid, options);
  if (!T_target_source.allFinite()) ThrowInvalidArgument("FindCorrespondences: T_target_source is not finite");
  const bool shooting = options.mode == CorrespondenceMode::kNormalShooting;
  if (shooting && !source.has_normals()) {
    ThrowInvalidArgument("source cloud: has no normals (kNormalShooting needs them)");
  }
  const bool use_normals = source.has_normals() && options.mode != CorrespondenceMode::kNearest;
  const std::vector<float> source_intensities = options.mode == CorrespondenceMode::kCompatible
                                                     ? MatchingIntensities(source)
                                                     : std::vector<float>();
  const bool use_intensities = !source_intensities.empty();
  Correspondences out;
  const size_t n = source.size();
  out.target_index.resize(n);
  out.distance2.resize(n);
  if (n == 0) return out;
  const std::vector<Eigen::Vector4f> points = Homogeneous(source.points, 1.f);
  const std::vector<Eigen::Vector4f> normals =
      use_normals ? Homogeneous(source.normals, 0.f) : std::vector<Eigen::Vector4f>();
  const float* intensities = use_intensities ? source_intensities.data() : nullptr;
  if (context.backend() == Backend::kCpu) {
    internal::FindCorrespondencesCpu(grid, points.data(), use_normals ? normals.data() : nullptr, n,
                                     T_target_source, options, context.cpu_threads(),
                                     out.target_index.data(), out.distance2.data(), intensities);
    return out;
  }
  engine::VulkanDevice& device = *context.vulkan();
  engine::DeviceBuffer& point_buffer = device.Workspace("correspondences.source_points", n * 16);
  engine::DeviceBuffer* normal_buffer =
      use_normals ? &device.Workspace("correspondences.source_normals", n * 16) : nullptr;
  engine::DeviceBuffer* intensity_buffer =
      use_intensities ? &device.Workspace("correspondences.source_intensities", n * 4) : nullptr;
  engine::DeviceBuffer& index = device.Workspace("correspondences.index", n * 4);
  engine::DeviceBuffer& distance2 = device.Workspace("correspondences.distance2", n * 4);
  engine::CommandStream stream(device);
  stream.Upload(point_buffer, points.data(), n * 16);
  if (normal_buffer != nullptr) stream.Upload(*normal_buffer, normals.data(), n * 16);
  if (intensity_buffer != nullptr) stream.Upload(*intensity_buffer, intensities, n * 4);
  internal::RecordCorrespondencesVulkan(stream, grid, point_buffer, normal_buffer, uint32_t(n),
                                        T_target_source, options, index, distance2,
                                        intensity_buffer);
  stream.Download(index, out.target_index.data(), n * 4);
  stream.Download(distance2, out.distance2.data(), n * 4);
  stream.Submit();
  return out;
}

KNearest FindKNearest(Context& context, const PointGrid& grid,
                      const std::vector<Eigen::Vector3f>& queries, int k, float radius_m) {
  CheckBackend(context, grid, "FindKNearest");
  internal::ValidateKNearest(grid, k, radius_m);
  KNearest out;
  out.k = k;
  const size_t n = queries.size();
  out.indices.resize(n * size_t(k));
  out.distance2.resize(n * size_t(k));
  if (n == 0) return out;
  const std::vector<Eigen::Vector4f> points = Homogeneous(queries, 1.f);
  if (context.backend() == Backend::kCpu) {
    internal::FindKNearestCpu(grid, points.data(), n, k, radius_m, context.cpu_threads(),
                              out.indices.data(), out.distance2.data());
    return out;
  }
  engine::VulkanDevice& device = *context.vulkan();
  const size_t results = n * size_t(k);
  engine::DeviceBuffer& query_buffer = device.Workspace("knn.queries", n * 16);
  engine::DeviceBuffer& index = device.Workspace("knn.index", results * 4);
  engine::DeviceBuffer& distance2 = device.Workspace("knn.distance2", results * 4);
  engine::CommandStream stream(device);
  stream.Upload(query_buffer, points.data(), n * 16);
  internal::RecordKNearestVulkan(stream, grid, query_buffer, uint32_t(n), k, radius_m, index,
                                 distance2);
  stream.Download(index, out.indices.data(), results * 4);
  stream.Download(distance2, out.distance2.data(), results * 4);
  stream.Submit();
  return out;
}

}  // namespace vkslam
