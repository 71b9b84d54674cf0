// The robust-loss codes shared by GLSL and C++: RobustLoss's order
// (kernels/core/robust_loss.h static_asserts it). RGB-D alignment reads them from
// ReducePush::weighting.x, ICP from IcpPush::mode.y.
#ifndef VKSLAM_ROBUST_LOSS_LAYOUT_H
#define VKSLAM_ROBUST_LOSS_LAYOUT_H

const int kRobustL2 = 0;
const int kRobustHuber = 1;
const int kRobustCauchy = 2;
const int kRobustTukey = 3;
const int kRobustStudentT = 4;

#endif
