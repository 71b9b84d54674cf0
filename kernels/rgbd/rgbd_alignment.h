// Dense RGB-D alignment terms: residuals, Jacobians, robust weights and their reduction to
// normal equations, on the device.
//
// For a reference frame, a current frame (kernels/rgbd/rgbd_frame.h, same backend and level sizes)
// and a pose T_current_reference (maps reference camera points into the current camera),
// DenseRgbdAlignment::Evaluate computes per reference pixel of one pyramid level:
//  Photometric (Kerl, Sturm, Cremers, "Robust Odometry Estimation for RGB-D Cameras",
//    ICRA 2013): the reference point p (valid depth) is warped, q = T p, projected into the
//    current level; where q.z > 0 and the four pixels around pi(q) lie inside the image,
//    r = I_cur(pi(q)) - I_ref(u), with I_cur and its gradient bilinearly interpolated, and the
//    analytic Jacobian row (shaders/common/rgbd.glsl, PhotometricRow).
//  Geometric (Newcombe et al., KinectFusion, ISMAR 2011): projective association of q with the
//    current pixel nearest to pi(q); kept where both points and normals are valid,
//    |q - s| <= max_distance_m and the angle between R n_ref and n_cur is at most
//    max_normal_angle_deg; r = n_cur . (q - s) (point to plane).
// Jacobians are taken with respect to the left perturbation T <- exp(delta) T,
// delta = (v, w), translation first (kernels/core/normal_equations.h).
//
// Robust weights (RobustWeighting), per residual r with scale sigma:
//   w = rho'(r / sigma) / (r / sigma) / sigma^2, i.e. L2: 1 / sigma^2; Huber (threshold k
//   sigmas): min(1, k sigma / |r|) / sigma^2; Student-t (nu dof): (nu + 1) / (nu sigma^2 + r^2).
// The cost returned is sum 2 rho(r) of the loss whose IRLS weight this is (L2: r^2 / sigma^2;
// Huber: a^2 or 2 k a - k^2 with a = |r| / sigma; Student-t: (nu + 1) log(1 + r^2 / (nu sigma^2))),
// so for a fixed sigma cost, gradient and Gauss-Newton Hessian belong to one objective.
// Dividing by sigma^2 puts each term in units of its own noise, so the photometric term
// (intensity in [0, 1]) and the geometric term (metres) add without a unit choice: hybrid
// alignment minimises E_photometric + geometric_weight * E_geometric, and
// geometric_weight = 1 weighs a residual of one photometric sigma like one of one geometric
// sigma. sigma is fixed (sigma option) for L2 and Huber; for Student-t (with estimate_scale) it
// is estimated from the evaluation's own residuals, as DVO does: starting from the mean of
// r^2, scale_iterations steps of sigma^2 <- mean(r^2 (nu + 1) / (nu + r^2 / sigma^2))
// (Kerl et al. eq. 15), never below min_sigma^2. (The odometry estimates it once per pyramid
// level, at the pose the level starts from, and holds it while Ceres iterates.)
//
// Each evaluation on the Vulkan backend is one submit (residual kernel, scale steps, two-pass
// reduction per term, both terms for hybrid) that reads back only the packed sums (8 vec4 per
// term). The reductions are deterministic: a fixed block per group, a fixed order within it and
// a fixed tree, so the same input gives the same bits on one device.
//
// Parity: the backends run the same per-pixel math; the CPU backend sums in double. The normal
// equations agree within kAlignmentParityRelative (relative Frobenius norm of H and of g,
// relative cost), the counts exactly except where a warped point lies within float rounding of
// a pixel or image border (see tests/kernels/rgbd/rgbd_alignment_test.cpp).
//
// Errors (vkslam::Error, kInvalidArgument): frames from different backends or contexts, a
// level missing in either frame, options out of range, a non-rigid or non-finite pose.
#pragma once

#include <Eigen/Geometry>
#include <memory>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/core/normal_equations.h"
#include "vkslam/kernels/core/robust_loss.h"
#include "vkslam/kernels/rgbd/rgbd_frame.h"

namespace vkslam {

// The robust losses the RGB-D terms implement (kernels/core/robust_loss.h).
constexpr RobustLoss kRgbdLosses[] = {RobustLoss::kL2, RobustLoss::kHuber, RobustLoss::kStudentT};

struct RobustWeighting {
  RobustLoss loss = RobustLoss::kStudentT;
  float sigma = 0.02f;           // fixed scale (L2, Huber) and Student-t's fallback when no
                                 // residual exists; in the term's units; > 0
  float huber_k = 1.345f;        // Huber threshold in sigmas, > 0
  float student_t_dof = 5.0f;    // nu, > 0 (DVO: 5)
  int scale_iterations = 8;      // Student-t fixed-point steps, [1, 50]
  float min_sigma = 1e-3f;       // Student-t: sigma never below this, > 0
  // Student-t: estimate sigma from this evaluation's residuals (true) or use `sigma` (false;
  // a solver holds the scale fixed while it compares costs, see host/odometry/rgbd_odometry.cpp).
  bool estimate_scale = true;

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

enum class AlignmentTerms { kPhotometric, kGeometric, kHybrid };
template <>
struct EnumNames<AlignmentTerms> {
  static constexpr const char* kWhat = "alignment mode";
  static constexpr NamedValue<AlignmentTerms> kTable[] = {
      {AlignmentTerms::kPhotometric, "photometric"},
      {AlignmentTerms::kGeometric, "geometric"},
      {AlignmentTerms::kHybrid, "hybrid"}};
};

struct RgbdAlignmentOptions {
  AlignmentTerms terms = AlignmentTerms::kHybrid;
  RobustWeighting photometric;  // intensity units ([0, 1])
  RobustWeighting geometric = {RobustLoss::kHuber, 0.01f, 1.345f, 5.0f, 8, 1e-4f};  // metres
  float max_distance_m = 0.1f;        // geometric association, > 0
  float max_normal_angle_deg = 30.0f;  // geometric association, (0, 180]
  double geometric_weight = 1.0;       // hybrid: E_photometric + weight * E_geometric, >= 0

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

// Relative tolerance between the backends' normal equations.
constexpr double kAlignmentParityRelative = 1e-4;

struct RgbdTermEquations {
  NormalEquations photometric;  // zero unless the photometric term is evaluated
  NormalEquations geometric;    // zero unless the geometric term is evaluated
  float photometric_sigma = 0.0f;  // the scale used (estimated for Student-t)
  float geometric_sigma = 0.0f;
  // The combined equations the solver uses: photometric + geometric_weight * geometric.
  NormalEquations combined;
};

namespace internal {
struct AlignmentWorkspace;  // kernels/rgbd/rgbd_alignment_backends.h
}

class DenseRgbdAlignment {
 public:
  // Workspace for one context (reused between evaluations, grown to the largest level seen).
  explicit DenseRgbdAlignment(Context& context);
  ~DenseRgbdAlignment();
  DenseRgbdAlignment(DenseRgbdAlignment&&) noexcept;
  DenseRgbdAlignment& operator=(DenseRgbdAlignment&&) noexcept;

  RgbdTermEquations Evaluate(const RgbdFrame& reference, const RgbdFrame& current, int level,
                             const Eigen::Isometry3d& T_current_reference,
                             const RgbdAlignmentOptions& options);

 private:
  Context* context_;
  std::unique_ptr<internal::AlignmentWorkspace> workspace_;
};

}  // namespace vkslam
