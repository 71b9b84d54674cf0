# The host layer: what chains several kernels, and never a Vulkan type.
#   io/  geometry/  solvers/  registration/  odometry/  planes/  graph/  slam/  evaluation/
#   synthetic/
vkslam_add_layer(host SEES engine_api kernels
                 LINKS PNG::PNG liblzf::liblzf embree Ceres::ceres OpenMP::OpenMP_CXX)
