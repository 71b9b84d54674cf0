// The robust losses of every alignment term (IRLS weights), one enum so that RGB-D alignment,
// ICP and the CLI name them alike. Each term takes the subset it implements (kRgbdLosses in
// kernels/rgbd/rgbd_alignment.h, kIcpLosses in kernels/icp/icp_terms.h); its options'
// Validate() names the field when given another.
#pragma once

#include "vkslam/engine/enum_names.h"

namespace vkslam {

enum class RobustLoss {
  kL2,        // rho(e) = e^2 / 2
  kHuber,     // quadratic up to k, linear beyond
  kCauchy,    // k^2 / 2 log(1 + e^2 / k^2)
  kTukey,     // biweight: zero weight beyond k
  kStudentT,  // t-distribution with nu degrees of freedom and an estimated scale (DVO)
};

template <>
struct EnumNames<RobustLoss> {
  static constexpr const char* kWhat = "robust loss";
  static constexpr NamedValue<RobustLoss> kTable[] = {{RobustLoss::kL2, "l2"},
                                                      {RobustLoss::kHuber, "huber"},
                                                      {RobustLoss::kCauchy, "cauchy"},
                                                      {RobustLoss::kTukey, "tukey"},
                                                      {RobustLoss::kStudentT, "student-t"}};
};

}  // namespace vkslam
