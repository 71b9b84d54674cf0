// Reads a TUM depth PNG, estimates normals with the default backend, prints what it found.
#include <vkslam/vkslam.h>

#include <algorithm>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: normals_app depth.png\n";
    return 2;
  }
  try {
    vkslam::Context context;  // kAuto: GPU, else lavapipe, else CPU (VKSLAM_BACKEND overrides)
    const vkslam::DepthImageU16 depth = vkslam::ReadDepthPng(argv[1]);
    const vkslam::NormalMap normals =
        vkslam::ComputeNormals(context, depth, vkslam::TumFreiburg1Intrinsics());
    const long valid = std::count(normals.valid.begin(), normals.valid.end(), 1);
    std::cout << "normals_app: " << valid << " valid normals on " << context.device_name() << "\n";
    return valid > 0 ? 0 : 1;
  } catch (const vkslam::Error& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
}
