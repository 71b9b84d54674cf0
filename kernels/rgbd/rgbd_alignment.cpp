// Validates DenseRgbdAlignment's inputs once, prepares the push constants, dispatches to the
// chosen backend and combines the terms.
#include <algorithm>
#include <cctype>
#include <cmath>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/kernels/core/shader_packing_internal.h"
#include "vkslam/kernels/rgbd/rgbd_alignment_backends.h"

namespace vkslam {
namespace {

std::string Lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return text;
}

void CheckWeighting(const RobustWeighting& w, const char* term) {
  const std::string name = std::string("RgbdAlignmentOptions::") + term;
  auto positive = [&](float value, const char* field) {
    if (!(value > 0.0f) || !std::isfinite(value)) {
      ThrowInvalidArgument(name + "." + field + " = " + std::to_string(value) + " must be finite and > 0");
    }
  };
  positive(w.sigma, "sigma");
  positive(w.huber_k, "huber_k");
  positive(w.student_t_dof, "student_t_dof");
  positive(w.min_sigma, "min_sigma");
  if (w.scale_iterations < 1 || w.scale_iterations > 50) {
    ThrowInvalidArgument(name + ".scale_iterations = " + std::to_string(w.scale_iterations) +
            " must be in [1, 50]");
  }
}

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

const char* RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kL2: return "l2";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kStudentT: return "student-t";
  }
  return "?";
}

RobustLoss ParseRobustLoss(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "l2") return RobustLoss::kL2;
  if (t == "huber") return RobustLoss::kHuber;
  if (t == "student-t" || t == "student_t" || t == "t") return RobustLoss::kStudentT;
  ThrowInvalidArgument("unknown robust loss '" + text + "' (expected l2, huber or student-t)");
}

const char* AlignmentTermsName(AlignmentTerms terms) {
  switch (terms) {
    case AlignmentTerms::kPhotometric: return "photometric";
    case AlignmentTerms::kGeometric: return "geometric";
    case AlignmentTerms::kHybrid: return "hybrid";
  }
  return "?";
}

AlignmentTerms ParseAlignmentTerms(const std::string& text) {
  const std::string t = Lower(text);
  if (t == "photometric") return AlignmentTerms::kPhotometric;
  if (t == "geometric") return AlignmentTerms::kGeometric;
  if (t == "hybrid") return AlignmentTerms::kHybrid;
  ThrowInvalidArgument("unknown alignment mode '" + text + "' (expected photometric, geometric or hybrid)");
}

void CheckAlignmentOptions(const RgbdAlignmentOptions& o) {
  CheckWeighting(o.photometric, "photometric");
  CheckWeighting(o.geometric, "geometric");
  if (!(o.max_distance_m > 0.0f) || !std::isfinite(o.max_distance_m)) {
    ThrowInvalidArgument("RgbdAlignmentOptions::max_distance_m = " + std::to_string(o.max_distance_m) +
            " must be finite and > 0");
  }
  if (!(o.max_normal_angle_deg > 0.0f && o.max_normal_angle_deg <= 180.0f)) {
    ThrowInvalidArgument("RgbdAlignmentOptions::max_normal_angle_deg = " +
            std::to_string(o.max_normal_angle_deg) + " must be in (0, 180]");
  }
  if (!(o.geometric_weight >= 0.0) || !std::isfinite(o.geometric_weight)) {
    ThrowInvalidArgument("RgbdAlignmentOptions::geometric_weight = " + std::to_string(o.geometric_weight) +
            " must be finite and >= 0");
  }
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
  CheckAlignmentOptions(options);
  CheckPose(T_current_reference);
  const internal::RgbdFrameStorage& ref = reference.storage();
  const internal::RgbdFrameStorage& cur = current.storage();
  const Backend backend = context_->backend();
  if (ref.backend != backend || cur.backend != backend ||
      (backend == Backend::kVulkan &&
       (ref.device != context_->vulkan() || cur.device != context_->vulkan()))) {
    ThrowInvalidArgument("DenseRgbdAlignment: the frames were built on another context or backend than the "
            "alignment's (" + std::string(BackendName(backend)) + ")");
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
