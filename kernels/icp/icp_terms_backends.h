// Internal: IcpTerm's storage and the two reductions behind IcpTerm::Evaluate (inputs
// validated by kernels/icp/icp_terms.cpp).
#pragma once

#include <memory>
#include <vector>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/vulkan/device_buffer.h"
#include "vkslam/kernels/icp/icp_terms.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/icp_layout.h"
static_assert(kIcpPointToPoint == int(IcpMetric::kPointToPoint) &&
              kIcpPointToPlane == int(IcpMetric::kPointToPlane) &&
              kIcpGicp == int(IcpMetric::kGicp));
}  // namespace shader

struct IcpTerm::Storage {
  Context* context = nullptr;
  PointCloud source;
  std::shared_ptr<const PointGrid> target;
  // Host arrays, both backends (the CPU twin reads them; Vulkan keeps them for the host-side
  // rejection rules): vec4 per point, covariances as two vec4 (xx xy xz yy | yz zz 0 0).
  std::vector<Eigen::Vector4f> source_points;
  std::vector<Eigen::Vector4f> source_normals;      // empty without normals
  std::vector<Eigen::Vector4f> source_covariances;  // 2 per point, empty without
  std::vector<float> source_intensities;            // MatchingIntensities(source)
  std::vector<Eigen::Vector4f> target_normals;      // CPU copy of the grid cloud's normals
  std::vector<Eigen::Vector4f> target_points;
  std::vector<Eigen::Vector4f> target_covariances;
  // The last search (host copy; on Vulkan filled on demand) and the pose / limits it used.
  std::vector<int32_t> pairs;
  std::vector<float> distance2;
  bool pairs_on_host = false;
  // s.pairs (CPU) or device_pairs / device_others2 (Vulkan) hold a nearest search's result and
  // bounds (the warm start of the next), at radius pairs_radius_m.
  bool has_pairs = false;
  float pairs_radius_m = 0.f;
  std::vector<float> others2;
  Eigen::Matrix4f last_T = Eigen::Matrix4f::Identity();
  shader::IcpPush last_push{};
  // Vulkan: the uploaded arrays and the search results.
  std::unique_ptr<engine::DeviceBuffer> device_source_intensities;  // null without
  std::unique_ptr<engine::DeviceBuffer> device_source_points, device_source_normals,
      device_source_covariances, device_target_covariances, device_pairs, device_distance2,
      device_dummy;
  std::unique_ptr<engine::DeviceBuffer> device_others2, device_queue;  // nearest mode only
};

namespace internal {

constexpr int kIcpGroupSize = 64;
constexpr int kIcpPointsPerGroup = 1024;

// Sums of every source point's pair term at push.rotation rows, over storage.pairs (host).
NormalEquations ReduceIcpCpu(const IcpTerm::Storage& s, const shader::IcpPush& push,
                             int threads, double* inlier_d2_sum);
// The same on the device, recorded after the search in `stream`; `sums` receives 32 floats.
void RecordIcpReduceVulkan(engine::CommandStream& stream, IcpTerm::Storage& s,
                           const shader::IcpPush& push, float* sums);

}  // namespace internal
}  // namespace vkslam
