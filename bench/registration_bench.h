// The registration section of vkslam-bench: nearest-neighbour queries per second and whole
// ICP registrations, vkslam (CPU, 1 thread and all threads; Vulkan) against PCL and Open3D on
// the same clouds in the same run (bench/peers/peers_registration.h), with the error of every result
// against the pair's ground truth or reference.
//
// Pairs: the bundled TUM fr1/xyz depth pair unprojected and voxelised to 1 cm (the issue's
// reference case, ~35k points each; ground truth from the bundled groundtruth.txt at the depth
// timestamps); the bundled Stanford bunny scans bun045 -> bun000 (40k points, started from the
// bun.conf ground truth perturbed by 10 deg and 2 cm); the bundled Velodyne pair voxelised to
// 0.25 m (against fast_gicp's reference). Every implementation gets the same clouds, the same
// initial pose, the same largest correspondence distance and iteration cap, one scale; point-to-
// plane implementations get the same target normals (vkslam's k-NN PCA), so the solvers are
// compared, and normal estimation is timed on its own.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vkslam/engine/context.h"
#include "vkslam/kernels/search/spatial_grid.h"

namespace vkslam {
namespace bench {

struct RegistrationBenchOptions {
  std::string test_data;         // tests/data
  std::vector<std::string> backends = {"cpu", "vulkan"};
  int runs = 3;                  // timed runs per implementation (median reported)
  bool peers = true;             // when built with peers
  bool quick = false;            // TUM pair only
  // What the vulkan rows' ICP nearest search walks (RegistrationOptions::device_nearest; set in
  // registration_common.cpp PairOptions only).
  DeviceNearestStructure device_nearest = DeviceNearestStructure::kAuto;
};

// Prints the tables to stdout; returns them as JSON (the "registration" key of the bench file).
nlohmann::json RunRegistrationBench(const RegistrationBenchOptions& options);

}  // namespace bench
}  // namespace vkslam
