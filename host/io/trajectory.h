// Camera trajectories: TUM RGB-D trajectory files and timestamp association.
//
// A trajectory is a list of stamped poses T_world_camera (the pose maps camera points into the
// world frame), as the TUM RGB-D benchmark's files store them: one line per pose,
// "timestamp tx ty tz qx qy qz qw" (seconds, metres, unit quaternion with w last), '#' starts a
// comment line. Readers reject malformed input with a kInvalidArgument Error naming the file
// and line; unreadable files are kIo errors.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

namespace vkslam {

struct StampedPose {
  double timestamp_s = 0.0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};
using Trajectory = std::vector<StampedPose>;

// Parses a TUM trajectory file's bytes (need not be 0-terminated); `name_for_messages` names the
// input in errors, e.g. the file's path. Quaternions are normalised (files round them to 4
// decimals); a zero or non-finite quaternion, a non-finite value or a line without 8 numbers is
// an error. Poses come back in file order; timestamps must increase strictly. A file with no
// pose lines gives an empty trajectory (callers that need poses say so).
Trajectory ParseTumTrajectory(const uint8_t* data, size_t size,
                              const std::string& name_for_messages);

// Reads and parses the TUM trajectory file at `path` (ParseTumTrajectory); a directory is a
// kInvalidArgument error, an unreadable file kIo.
Trajectory ReadTumTrajectory(const std::string& path);

// Writes `trajectory` in the TUM format (timestamps with microseconds, 9 significant digits
// elsewhere), with a comment header, atomically (atomic_file.h): on any failure, kIo with the
// system's reason, and the file that was at `path` is left as it was.
void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory);

// The TUM benchmark's association of two timestamp lists (its associate.py): every pair
// (i, j) with |a[i] - (b[j] + offset_s)| < max_difference_s is a candidate; candidates are taken
// in increasing difference, each index at most once; the result is sorted by i.
std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_difference_s = 0.02,
                                                           double offset_s = 0.0);

// The pose of `trajectory` (timestamps increasing) at time t: linear in translation, slerp in
// rotation between the two poses around t. false (and *pose untouched) if t lies outside the
// trajectory or either neighbour is farther than max_gap_s away.
bool InterpolatePose(const Trajectory& trajectory, double t, double max_gap_s,
                     Eigen::Isometry3d* pose);

}  // namespace vkslam
