// Compiled by tests/layering/check_layering.cmake with the kernels layer's include roots: the
// host header must not be found. (Without LAYERING_INCLUDE_HOST it is the control, which must
// compile: the same roots do find the kernels' own headers.)
#include "vkslam/kernels/core/camera.h"
#ifdef LAYERING_INCLUDE_HOST
#include "vkslam/host/io/image_io.h"
#endif

int main() { return 0; }
