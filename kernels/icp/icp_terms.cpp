// IcpTerm: validation, storage, the host-side rejection rules (trimmed, median), and the choice
// between the CPU twin and the Vulkan path.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <iterator>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/normal_equations_internal.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/icp/icp_terms_backends.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {
namespace {

void CheckOptions(const IcpTermOptions& o, const IcpTerm::Storage& s) {
  ThrowIfInvalid(o.Validate());
  const bool normal_test = o.max_normal_angle_deg < 180.f;
  const bool source_normals = normal_test || o.search.mode != CorrespondenceMode::kNearest;
  if (source_normals && s.source_normals.empty()) {
    ThrowInvalidArgument("source cloud has no normals, which the normal-angle test / normal shooting / "
            "compatible-point search need");
  }
  if ((normal_test || o.metric == IcpMetric::kPointToPlane) && s.target_normals.empty()) {
    ThrowInvalidArgument(std::string("target cloud has no normals, which ") +
            (normal_test ? "the normal-angle test" : "point-to-plane ICP") + " needs");
  }
  if (o.metric == IcpMetric::kGicp &&
      (s.source_covariances.empty() || s.target_covariances.empty())) {
    ThrowInvalidArgument("GICP needs covariances of both clouds (EstimateGicpCovariances)");
  }
}

std::vector<Eigen::Vector4f> Homogeneous(const std::vector<Eigen::Vector3f>& v, float w) {
  std::vector<Eigen::Vector4f> out(v.size());
  for (size_t i = 0; i < v.size(); ++i) out[i] << v[i], w;
  return out;
}

std::vector<Eigen::Vector4f> PackCovariances(const std::vector<PackedCovariance>& c) {
  std::vector<Eigen::Vector4f> out(2 * c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    out[2 * i] << c[i][0], c[i][1], c[i][2], c[i][3];
    out[2 * i + 1] << c[i][4], c[i][5], 0.f, 0.f;
  }
  return out;
}

// The squared distance above which found pairs are dropped: the search radius, lowered by
// trimming (keep the (1 - trim) closest) and by the median rule.
float AcceptedDistance2(const std::vector<int32_t>& pairs, const std::vector<float>& d2,
                        const IcpTermOptions& o) {
  float limit = o.search.max_distance_m * o.search.max_distance_m;
  if (o.trim_fraction <= 0.f && o.median_factor <= 0.f) return limit;
  std::vector<float> found;
  found.reserve(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    if (pairs[i] >= 0) found.push_back(d2[i]);
  }
  if (found.empty()) return limit;
  if (o.median_factor > 0.f) {
    auto mid = found.begin() + found.size() / 2;
    std::nth_element(found.begin(), mid, found.end());
    limit = std::min(limit, o.median_factor * o.median_factor * *mid);
  }
  if (o.trim_fraction > 0.f) {
    const size_t keep = size_t(std::floor(double(found.size()) * (1.0 - o.trim_fraction)));
    if (keep == 0) return 0.f;
    auto kth = found.begin() + (keep - 1);
    std::nth_element(found.begin(), kth, found.end());
    limit = std::min(limit, *kth);
  }
  return limit;
}

shader::IcpPush MakePush(const Eigen::Isometry3d& T, const IcpTermOptions& o, size_t n) {
  shader::IcpPush u{};
  u.T_target_source = internal::PackSe3Rows(T);
  const int groups = int((n + internal::kIcpPointsPerGroup - 1) / internal::kIcpPointsPerGroup);
  u.counts = shader::ivec4(int(n), internal::kIcpPointsPerGroup, groups, 0);
  const bool normal_test = o.max_normal_angle_deg < 180.f;
  u.mode = shader::ivec4(int(o.metric), int(o.loss), normal_test ? 1 : 0, 0);
  const float max_d2 = o.search.max_distance_m * o.search.max_distance_m;
  const float unpaired = o.unpaired_cost < 0.f ? max_d2 : o.unpaired_cost;
  u.limits = shader::vec4(o.loss_scale, max_d2,
                          float(std::cos(double(o.max_normal_angle_deg) * M_PI / 180.0)),
                          unpaired);
  return u;
}

IcpEvaluation Finish(const NormalEquations& e, double inlier_d2, size_t n) {
  IcpEvaluation out;
  out.equations = e;
  out.fitness = n > 0 ? double(e.count) / double(n) : 0.0;
  out.inlier_rmse = e.count > 0 ? std::sqrt(inlier_d2 / double(e.count)) : 0.0;
  return out;
}

}  // namespace

std::string IcpTermOptions::Validate() const {
  return FieldCheck("IcpTermOptions")
      .NamedValue("metric", metric, "IcpMetric")
      .OneOf("loss", loss, kIcpLosses, "ICP implements")
      .Positive("loss_scale", loss_scale)
      .Nested("search", search.Validate())
      .InHalfOpenBelow("trim_fraction", trim_fraction, 0.0, 1.0)
      .Rule(std::isfinite(median_factor) && median_factor >= 0.f, "median_factor", median_factor,
            "must be 0 (off) or > 0")
      .InHalfOpenAbove("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0)
      .Rule(std::isfinite(unpaired_cost), "unpaired_cost", unpaired_cost, "must be finite")
      .NamedValue("device_nearest", device_nearest, "DeviceNearestStructure")
      .problem();
}

IcpTerm::IcpTerm(Context& context, const PointCloud& source,
                 std::shared_ptr<const PointGrid> target,
                 std::vector<PackedCovariance> source_covariances,
                 std::vector<PackedCovariance> target_covariances)
    : storage_(std::make_unique<Storage>()) {
  CheckPointCloud(source, "source cloud");
  if (!target) ThrowInvalidArgument("IcpTerm: the target grid is null");
  if (target->backend() != context.backend()) {
    ThrowInvalidArgument("IcpTerm: the target grid was built on another backend than the context's");
  }
  if (!source_covariances.empty() && source_covariances.size() != source.size()) {
    ThrowInvalidArgument("source covariances: " + std::to_string(source_covariances.size()) + " for " +
            std::to_string(source.size()) + " points");
  }
  if (!target_covariances.empty() && target_covariances.size() != target->size()) {
    ThrowInvalidArgument("target covariances: " + std::to_string(target_covariances.size()) + " for " +
            std::to_string(target->size()) + " points");
  }
  Storage& s = *storage_;
  s.context = &context;
  s.source = source;
  s.target = std::move(target);
  s.source_points = Homogeneous(source.points, 1.f);
  if (source.has_normals()) s.source_normals = Homogeneous(source.normals, 0.f);
  s.source_covariances = PackCovariances(source_covariances);
  s.source_intensities = MatchingIntensities(source);
  s.target_points = Homogeneous(s.target->target().points, 1.f);
  if (s.target->target().has_normals()) {
    s.target_normals = Homogeneous(s.target->target().normals, 0.f);
  }
  s.target_covariances = PackCovariances(target_covariances);
  const size_t n = s.source_points.size();
  s.pairs.assign(n, -1);
  s.distance2.assign(n, 0.f);
  if (context.backend() == Backend::kVulkan) {
    engine::VulkanDevice& device = *context.vulkan();
    auto make = [&](const std::vector<Eigen::Vector4f>& data, const char* what) {
      auto buffer = std::make_unique<engine::DeviceBuffer>(device, data.size() * 16, what);
      return buffer;
    };
    s.device_source_points = make(s.source_points, "icp source points");
    if (!s.source_normals.empty()) s.device_source_normals = make(s.source_normals, "icp source normals");
    if (!s.source_covariances.empty()) {
      s.device_source_covariances = make(s.source_covariances, "icp source covariances");
    }
    if (!s.source_intensities.empty()) {
      s.device_source_intensities =
          std::make_unique<engine::DeviceBuffer>(device, n * 4, "icp source intensities");
    }
    if (!s.target_covariances.empty()) {
      s.device_target_covariances = make(s.target_covariances, "icp target covariances");
    }
    s.device_pairs = std::make_unique<engine::DeviceBuffer>(device, n * 4, "icp pairs");
    s.device_distance2 = std::make_unique<engine::DeviceBuffer>(device, n * 4, "icp distances");
    s.device_dummy = std::make_unique<engine::DeviceBuffer>(device, 32, "icp unused binding");
    engine::CommandStream stream(device);
    stream.Upload(*s.device_source_points, s.source_points.data(), n * 16);
    if (s.device_source_intensities) {
      stream.Upload(*s.device_source_intensities, s.source_intensities.data(), n * 4);
    }
    if (s.device_source_normals) stream.Upload(*s.device_source_normals, s.source_normals.data(), n * 16);
    if (s.device_source_covariances) {
      stream.Upload(*s.device_source_covariances, s.source_covariances.data(), n * 32);
    }
    if (s.device_target_covariances) {
      stream.Upload(*s.device_target_covariances, s.target_covariances.data(),
                    s.target_covariances.size() * 16);
    }
    const float zeros[8] = {};
    stream.Upload(*s.device_dummy, zeros, sizeof(zeros));
    stream.Submit();
  }
}

IcpTerm::~IcpTerm() = default;
IcpTerm::IcpTerm(IcpTerm&&) noexcept = default;
IcpTerm& IcpTerm::operator=(IcpTerm&&) noexcept = default;

const PointCloud& IcpTerm::source() const { return storage_->source; }
const PointGrid& IcpTerm::target() const { return *storage_->target; }

IcpEvaluation IcpTerm::Evaluate(const Eigen::Isometry3d& T, const IcpTermOptions& options) {
  Storage& s = *storage_;
  CheckOptions(options, s);
  if (!T.matrix().allFinite()) ThrowInvalidArgument("IcpTerm::Evaluate: T_target_source is not finite");
  const size_t n = s.source_points.size();
  shader::IcpPush push = MakePush(T, options, n);
  const Eigen::Matrix4f T_previous = s.last_T;
  s.last_T = T.matrix().cast<float>();
  const bool host_rule = options.trim_fraction > 0.f || options.median_factor > 0.f;
  const Eigen::Vector4f* normals = s.source_normals.empty() ? nullptr : s.source_normals.data();
  // Intensities (or colour luminance) take part only in the compatible-point search.
  const bool compatible = options.search.mode == CorrespondenceMode::kCompatible;
  const float* intensities = s.source_intensities.empty() ? nullptr : s.source_intensities.data();
  double inlier_d2 = 0.0;
  NormalEquations e;
  size_t found = 0;
  if (s.context->backend() == Backend::kCpu) {
    // The last search's pairs warm-start this one, and certify most of its answers outright
    // once ICP moves little between iterations (the same result, far fewer cells probed).
    // s.pairs and s.others2 are read and written per element, in place.
    const bool nearest = options.search.mode == CorrespondenceMode::kNearest;
    internal::NearestWarmStart warm;
    if (nearest) {
      s.others2.resize(n, 0.f);
      const bool same_search = s.has_pairs && s.pairs_radius_m == options.search.max_distance_m;
      warm.previous_index = same_search ? s.pairs.data() : nullptr;
      warm.previous_others2 = same_search ? s.others2.data() : nullptr;
      warm.T_previous = T_previous;
      warm.out_others2 = s.others2.data();
    }
    internal::FindCorrespondencesCpu(*s.target, s.source_points.data(), normals, n, s.last_T,
                                     options.search, s.context->cpu_threads(), s.pairs.data(),
                                     s.distance2.data(), compatible ? intensities : nullptr,
                                     nearest ? &warm : nullptr);
    s.has_pairs = nearest;
    s.pairs_radius_m = options.search.max_distance_m;
    s.pairs_on_host = true;
    push.limits.y = AcceptedDistance2(s.pairs, s.distance2, options);
    for (int32_t j : s.pairs) found += j >= 0;
    e = internal::ReduceIcpCpu(s, push, s.context->cpu_threads(), &inlier_d2);
  } else {
    engine::VulkanDevice& device = *s.context->vulkan();
    float sums[32];
    {
      engine::CommandStream stream(device);
      if (options.search.mode == CorrespondenceMode::kNearest) {
        // Warm-started and certified on the device as on the CPU (the same answers).
        if (!s.device_others2) {
          s.device_others2 = std::make_unique<engine::DeviceBuffer>(device, n * 4,
                                                                    "icp search bounds");
          s.device_queue = std::make_unique<engine::DeviceBuffer>(
              device, internal::NearestQueueWords(n) * 4, "icp search queue");
        }
        const bool warm = s.has_pairs && s.pairs_radius_m == options.search.max_distance_m;
        internal::RecordNearestVulkan(stream, *s.target, *s.device_source_points, uint32_t(n),
                                      s.last_T, T_previous, options.search.max_distance_m, warm,
                                      options.device_nearest, *s.device_pairs, *s.device_distance2,
                                      *s.device_others2, *s.device_queue);
        s.has_pairs = true;
      } else {
        internal::RecordCorrespondencesVulkan(
            stream, *s.target, *s.device_source_points, s.device_source_normals.get(), uint32_t(n),
            s.last_T, options.search, *s.device_pairs, *s.device_distance2,
            compatible ? s.device_source_intensities.get() : nullptr);
        s.has_pairs = false;
      }
      s.pairs_radius_m = options.search.max_distance_m;
      if (host_rule) {
        stream.Download(*s.device_pairs, s.pairs.data(), n * 4);
        stream.Download(*s.device_distance2, s.distance2.data(), n * 4);
      } else {
        internal::RecordIcpReduceVulkan(stream, s, push, sums);
      }
      stream.Submit();
    }
    s.pairs_on_host = host_rule;
    if (host_rule) {
      push.limits.y = AcceptedDistance2(s.pairs, s.distance2, options);
      for (int32_t j : s.pairs) found += j >= 0;
      engine::CommandStream stream(device);
      internal::RecordIcpReduceVulkan(stream, s, push, sums);
      stream.Submit();
    }
    inlier_d2 = sums[30];
    e = internal::UnpackNormalSums(sums);
    if (!host_rule) found = size_t(-1);  // filled below from the counts when needed
  }
  s.last_push = push;
  IcpEvaluation out = Finish(e, inlier_d2, n);
  out.found = found == size_t(-1) ? size_t(e.count) : found;
  out.accepted_distance_m = std::sqrt(push.limits.y);
  return out;
}

IcpEvaluation IcpTerm::EvaluateWithLastPairs(const Eigen::Isometry3d& T) {
  Storage& s = *storage_;
  if (s.last_push.counts.x == 0 && !s.source_points.empty()) {
    ThrowInvalidArgument("IcpTerm::EvaluateWithLastPairs called before Evaluate");
  }
  if (!T.matrix().allFinite()) ThrowInvalidArgument("IcpTerm::EvaluateWithLastPairs: T is not finite");
  IcpTermOptions dummy;
  shader::IcpPush push = MakePush(T, dummy, s.source_points.size());
  push.mode = s.last_push.mode;
  push.limits = s.last_push.limits;
  // Pairs held fixed: the distance test of the search pose (already applied) is not repeated,
  // except for the pairs a host rule (trim, median) dropped, which keep failing it.
  const float original_limit = s.last_push.limits.y;
  const size_t n = s.source_points.size();
  double inlier_d2 = 0.0;
  NormalEquations e;
  if (s.context->backend() == Backend::kCpu || s.pairs_on_host) {
    // Drop what the host rule rejected once, so the fixed set is exactly the accepted pairs.
    // A dropped pair's search bound (others2) leaves its point out, so it must not certify
    // that the next search finds no pair: zeroed, that query is searched again.
    if (s.pairs_on_host) {
      for (size_t i = 0; i < n; ++i) {
        if (s.pairs[i] >= 0 && !(s.distance2[i] <= original_limit)) {
          s.pairs[i] = -1;
          if (i < s.others2.size()) s.others2[i] = 0.f;
        }
      }
    }
  }
  push.limits.y = FLT_MAX;
  if (s.context->backend() == Backend::kCpu) {
    e = internal::ReduceIcpCpu(s, push, s.context->cpu_threads(), &inlier_d2);
  } else {
    engine::VulkanDevice& device = *s.context->vulkan();
    float sums[32];
    engine::CommandStream stream(device);
    // The dropped pairs leave the device's search bounds behind: the next search starts cold.
    if (s.pairs_on_host) {
      stream.Upload(*s.device_pairs, s.pairs.data(), n * 4);
      s.has_pairs = false;
    }
    internal::RecordIcpReduceVulkan(stream, s, push, sums);
    stream.Submit();
    inlier_d2 = sums[30];
    e = internal::UnpackNormalSums(sums);
  }
  IcpEvaluation out = Finish(e, inlier_d2, n);
  out.found = size_t(e.count);
  out.accepted_distance_m = std::sqrt(original_limit);
  return out;
}

IcpEvaluation IcpTerm::EvaluatePairs(const Eigen::Isometry3d& T,
                                     const std::vector<int32_t>& target_index,
                                     const IcpTermOptions& options) {
  Storage& s = *storage_;
  CheckOptions(options, s);
  if (!T.matrix().allFinite()) ThrowInvalidArgument("IcpTerm::EvaluatePairs: T_target_source is not finite");
  const size_t n = s.source_points.size();
  if (target_index.size() != n) {
    ThrowInvalidArgument("IcpTerm::EvaluatePairs: " + std::to_string(target_index.size()) +
                         " target indices for " + std::to_string(n) + " source points");
  }
  const Eigen::Matrix4f T_f = T.matrix().cast<float>();
  for (size_t i = 0; i < n; ++i) {
    const int32_t j = target_index[i];
    if (j < -1 || j >= int64_t(s.target_points.size())) {
      ThrowInvalidArgument("IcpTerm::EvaluatePairs: target_index[" + std::to_string(i) + "] = " +
                           std::to_string(j) + " is not -1 or a target point index (< " +
                           std::to_string(s.target_points.size()) + ")");
    }
    s.distance2[i] = j < 0 ? 0.f : (T_f * s.source_points[i] - s.target_points[size_t(j)]).squaredNorm();
  }
  s.pairs = target_index;
  s.pairs_on_host = true;
  s.has_pairs = false;  // not a nearest search's answers: no warm start from them
  s.last_T = T_f;
  shader::IcpPush push = MakePush(T, options, n);
  push.limits.y = FLT_MAX;  // the caller accepted them
  double inlier_d2 = 0.0;
  NormalEquations e;
  if (s.context->backend() == Backend::kCpu) {
    e = internal::ReduceIcpCpu(s, push, s.context->cpu_threads(), &inlier_d2);
  } else {
    float sums[32];
    engine::CommandStream stream(*s.context->vulkan());
    stream.Upload(*s.device_pairs, s.pairs.data(), n * 4);
    internal::RecordIcpReduceVulkan(stream, s, push, sums);
    stream.Submit();
    inlier_d2 = sums[30];
    e = internal::UnpackNormalSums(sums);
  }
  s.last_push = push;
  IcpEvaluation out = Finish(e, inlier_d2, n);
  out.found = size_t(e.count);
  out.accepted_distance_m = std::sqrt(push.limits.y);
  return out;
}

Correspondences IcpTerm::LastCorrespondences() {
  Storage& s = *storage_;
  const size_t n = s.source_points.size();
  if (!s.pairs_on_host && s.context->backend() == Backend::kVulkan) {
    engine::CommandStream stream(*s.context->vulkan());
    stream.Download(*s.device_pairs, s.pairs.data(), n * 4);
    stream.Download(*s.device_distance2, s.distance2.data(), n * 4);
    stream.Submit();
    s.pairs_on_host = true;
  }
  Correspondences out;
  out.target_index = s.pairs;
  out.distance2 = s.distance2;
  const float limit = s.last_push.limits.y;
  const bool normal_test = s.last_push.mode.z == 1;
  const Eigen::Matrix3f R = s.last_T.topLeftCorner<3, 3>();
  for (size_t i = 0; i < n; ++i) {
    const int32_t j = out.target_index[i];
    if (j < 0) continue;
    bool ok = out.distance2[i] <= limit;
    if (ok && normal_test) {
      const Eigen::Vector3f ns = R * s.source_normals[i].head<3>();
      ok = ns.dot(s.target_normals[size_t(j)].head<3>()) >= s.last_push.limits.z;
    }
    if (!ok) {
      out.target_index[i] = -1;
      out.distance2[i] = 0.f;
    }
  }
  return out;
}

}  // namespace vkslam
