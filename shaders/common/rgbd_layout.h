// Push-constant layouts of the RGB-D frame and dense alignment shaders (rgbd_*.comp,
// robust_scale_*.comp, normal_equations_partials.comp), shared by GLSL and C++ (std430: vec4 /
// ivec4 members only, each at a 16-byte offset).
#ifndef VKSLAM_RGBD_LAYOUT_H
#define VKSLAM_RGBD_LAYOUT_H

#include "camera_layout.h"
#include "robust_loss_layout.h"
#include "se3_layout.h"

// rgbd_luma, rgbd_gradient, rgbd_intensity_downsample.
struct ImageSizePush {
  ivec4 size;  // input width, height, output width, height (the same for per-pixel kernels)
};

// rgbd_bilateral: edge-preserving smoothing of depth in metres (0 = invalid).
struct BilateralPush {
  ivec4 size_radius;  // width, height, window radius (pixels), unused
  vec4 weights;       // 1 / (2 sigma_space^2) (1/px^2), 1 / (2 sigma_depth^2) (1/m^2),
                      // largest |z_n - z_c| used (m), unused
};

// rgbd_photometric, rgbd_geometric: one residual per reference pixel.
struct WarpPush {
  Se3Rows T_current_reference;
  CameraLayout current_camera;  // the current level's (reference points come unprojected)
  ivec4 sizes;  // reference width, height, current width, height
  vec4 limits;  // geometric: max point distance (m), cos(max normal angle);
                // photometric: smallest |gradient| (intensity / px); unused
};

// robust_scale_partials, robust_scale_finish, normal_equations_partials.
struct ReducePush {
  ivec4 counts;     // residuals, residuals per group, groups, pass (see the shaders)
  vec4 weighting;   // loss (kRobust*, as a float), Student-t dof, Huber k (in sigmas),
                    // fixed sigma^2 (L2, Huber; Student-t: its fallback)
  vec4 scale;       // smallest sigma^2, unused x3
};

#endif
