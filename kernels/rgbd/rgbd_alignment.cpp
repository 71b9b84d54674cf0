// Validates DenseRgbdAlignment's inputs once, prepares the push constants, dispatches to the
// chosen backend and combines the terms.
#include <algorithm>
#include <cmath>
#include <iterator>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/rgbd/rgbd_alignment_backends.h"

namespace vkslam {
namespace {

void CheckPose(const Eigen::Isometry3d& T) {
  CheckRigidTransform(T.matrix(), "DenseRgbdAlignment: T_current_reference");
}

shader::ReducePush ReduceFor(const RobustWeighting& w) {
  shader::ReducePush p{};
  p.weighting = shader::vec4(float(int(w.loss)), w.student_t_dof, w.huber_k, w.sigma * w.sigma);
  p.scale = shader::vec4(w.min_sigma * w.min_sigma, 0.0f, 0.0f, 0.0f);
  return p;
}

}  // namespace

std::string RobustWeighting::Validate() const {
  return FieldCheck("RobustWeighting")
      .OneOf("loss", loss, kRgbdLosses, "the RGB-D terms implement")
      .Positive("sigma", sigma)
      .Positive("huber_k", huber_k)
      .Positive("student_t_dof", student_t_dof)
      .Positive("min_sigma", min_sigma)
      .InRange("scale_iterations", scale_iterations, 1, 50)
      .problem();
}

std::string RgbdAlignmentOptions::Validate() const {
  return FieldCheck("RgbdAlignmentOptions")
      .NamedValue("terms", terms, "AlignmentTerms")
      .Nested("photometric", photometric.Validate())
      .Nested("geometric", geometric.Validate())
      .Positive("max_distance_m", max_distance_m)
      .InHalfOpenAbove("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0)
      .NonNegative("geometric_weight", geometric_weight)
      .problem();
}

DenseRgbdAlignment::DenseRgbdAlignment(Context& context)
    : context_(&context), workspace_(std::make_unique<internal::AlignmentWorkspace>()) {}
DenseRgbdAlignment::~DenseRgbdAlignment() = default;
DenseRgbdAlignment::DenseRgbdAlignment(DenseRgbdAlignment&&) noexcept = default;
DenseRgbdAlignment& DenseRgbdAlignment::operator=(DenseRgbdAlignment&&) noexcept = default;

RgbdTermEquations DenseRgbdAlignment::Evaluate(const RgbdFrame& reference,
                                               const RgbdFrame& current, int level,
                                               const Eigen::Isometry3d& T_current_reference,
                                               const RgbdAlignmentOptions& options) {
  ThrowIfInvalid(options.Validate());
  CheckPose(T_current_reference);
  const internal::RgbdFrameStorage& ref = reference.storage();
  const internal::RgbdFrameStorage& cur = current.storage();
  const Backend backend = context_->backend();
  if (ref.backend != backend || cur.backend != backend ||
      (backend == Backend::kVulkan &&
       (ref.device != context_->vulkan() || cur.device != context_->vulkan()))) {
    ThrowInvalidArgument(
        "DenseRgbdAlignment: the frames were built on another context or backend than the "
        "alignment's (" +
        std::string(EnumName(backend)) + ")");
  }
  if (level < 0 || level >= reference.levels() || level >= current.levels()) {
    ThrowInvalidArgument("DenseRgbdAlignment: level " + std::to_string(level) + " is not in both frames (" +
            std::to_string(reference.levels()) + " and " + std::to_string(current.levels()) +
            " levels)");
  }

  internal::PreparedAlignment prepared;
  shader::WarpPush warp{};
  warp.T_current_reference = internal::PackSe3Rows(T_current_reference);
  warp.current_camera = internal::PackCamera(current.intrinsics(level));
  warp.sizes = shader::ivec4(reference.width(level), reference.height(level),
                             current.width(level), current.height(level));
  warp.limits = shader::vec4(options.max_distance_m,
                             float(std::cos(double(options.max_normal_angle_deg) * M_PI / 180.0)),
                             0.0f, 0.0f);
  auto prepare = [&](internal::PreparedTerm* term, const RobustWeighting& w, bool enabled) {
    term->enabled = enabled;
    term->warp = warp;
    term->reduce = ReduceFor(w);
    term->estimate_scale = w.loss == RobustLoss::kStudentT && w.estimate_scale;
    term->scale_iterations = w.scale_iterations;
  };
  prepare(&prepared.photometric, options.photometric,
          options.terms != AlignmentTerms::kGeometric);
  prepare(&prepared.geometric, options.geometric, options.terms != AlignmentTerms::kPhotometric);

  internal::TermResult photometric, geometric;
  if (backend == Backend::kVulkan) {
    internal::EvaluateAlignmentVulkan(*context_->vulkan(), ref, cur, level, prepared, &photometric,
                                      &geometric);
  } else {
    internal::EvaluateAlignmentCpu(ref, cur, level, prepared, context_->cpu_threads(),
                                   workspace_.get(), &photometric, &geometric);
  }
  RgbdTermEquations out;
  out.photometric = photometric.equations;
  out.geometric = geometric.equations;
  out.photometric_sigma = std::sqrt(photometric.sigma2);
  out.geometric_sigma = std::sqrt(geometric.sigma2);
  out.combined = out.photometric;
  if (prepared.geometric.enabled) {
    const double weight = options.terms == AlignmentTerms::kHybrid ? options.geometric_weight : 1.0;
    out.combined += out.geometric.Scaled(weight);
  }
  return out;
}

}  // namespace vkslam
