// The shaders read RobustLoss as the integer codes of shaders/common/robust_loss_layout.h.
#include "vkslam/kernels/core/robust_loss.h"

#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam::shader {
#include "vkslam/shaders/common/robust_loss_layout.h"
static_assert(kRobustL2 == int(RobustLoss::kL2) && kRobustHuber == int(RobustLoss::kHuber) &&
              kRobustCauchy == int(RobustLoss::kCauchy) &&
              kRobustTukey == int(RobustLoss::kTukey) &&
              kRobustStudentT == int(RobustLoss::kStudentT));
}  // namespace vkslam::shader
