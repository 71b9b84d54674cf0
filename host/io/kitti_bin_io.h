// KITTI Velodyne .bin reader.
// Contract common to every point-cloud reader (errors, values, limits): point_cloud_io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// --- KITTI Velodyne scans (.bin): records of four little-endian float32 x y z intensity, no
// header; points in the sensor frame in metres, intensity as recorded (KITTI: reflectance in
// [0, 1]). A size that is not a multiple of 16 bytes is an error naming the size and the byte
// where the incomplete record starts.
PointCloud ReadKittiBin(const std::string& path);
PointCloud ParseKittiBin(const uint8_t* data, size_t size, const std::string& name_for_messages);

}  // namespace vkslam
