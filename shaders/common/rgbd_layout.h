// Push-constant layouts of the RGB-D frame and dense alignment shaders (rgbd_*.comp,
// robust_scale_*.comp, normal_equations_*.comp), shared by GLSL and C++ (std430: vec4 / ivec4
// members only, each at a 16-byte offset).
#ifndef VKSLAM_RGBD_LAYOUT_H
#define VKSLAM_RGBD_LAYOUT_H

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
  vec4 rotation_row0;     // T_current_reference as three rows (R | t)
  vec4 rotation_row1;
  vec4 rotation_row2;
  vec4 reference_camera;  // fx, fy, cx, cy of the reference level
  vec4 reference_inverse; // 1 / fx, 1 / fy of the reference level, unused x2
  vec4 current_camera;    // fx, fy, cx, cy of the current level
  ivec4 sizes;            // reference width, height, current width, height
  vec4 limits;            // geometric: max point distance (m), cos(max normal angle);
                          // photometric: smallest |gradient| (intensity / px); unused
};

// robust_scale_partials, robust_scale_finish, normal_equations_partials,
// normal_equations_finish.
struct ReducePush {
  ivec4 counts;     // residuals, residuals per group, groups, pass (see the shaders)
  vec4 weighting;   // loss (0 L2, 1 Huber, 2 Student-t), Student-t dof, Huber k (in sigmas),
                    // fixed sigma^2 (L2, Huber; Student-t: its fallback)
  vec4 scale;       // smallest sigma^2, unused x3
};

#endif
