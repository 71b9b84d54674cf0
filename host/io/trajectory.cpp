// TUM trajectory files, timestamp association and pose interpolation (trajectory.h).
#include "vkslam/host/io/trajectory.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <iomanip>
#include <sstream>
#include <tuple>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {
namespace {

[[noreturn]] void Malformed(const std::string& path, int line, const std::string& why) {
  throw Error(Error::Category::kInvalidArgument,
              "TUM trajectory '" + path + "' line " + std::to_string(line) + ": " + why);
}

}  // namespace

Trajectory ParseTumTrajectory(const uint8_t* data, size_t size,
                              const std::string& name_for_messages) {
  const std::string& path = name_for_messages;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  Trajectory out;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    // Some copies of groundtruth.txt lost the '#' of the "timestamp tx ty ..." header line.
    if (out.empty() && text.compare(first, 9, "timestamp") == 0) continue;
    std::istringstream fields(text);
    double v[8];
    int n = 0;
    std::string token;
    bool numbers = true;
    while (fields >> token) {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end);  // also reads nan and inf
      numbers = numbers && end == token.c_str() + token.size() && n < 8;
      if (n < 8) v[n] = x;
      ++n;
    }
    if (!numbers || n != 8) {
      Malformed(path, line, "expected 8 numbers 'timestamp tx ty tz qx qy qz qw', got '" + text + "'");
    }
    for (double x : v) {
      if (!std::isfinite(x)) Malformed(path, line, "non-finite value in '" + text + "'");
    }
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-6)) Malformed(path, line, "quaternion (qx qy qz qw) is zero");
    q.normalize();
    if (!out.empty() && !(v[0] > out.back().timestamp_s)) {
      Malformed(path, line, "timestamp " + std::to_string(v[0]) + " does not follow the previous one");
    }
    StampedPose p;
    p.timestamp_s = v[0];
    p.T_world_camera.linear() = q.toRotationMatrix();
    p.T_world_camera.translation() = Eigen::Vector3d(v[1], v[2], v[3]);
    out.push_back(p);
  }
  return out;
}

Trajectory ReadTumTrajectory(const std::string& path) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "TUM trajectory");
  return ParseTumTrajectory(bytes.data(), bytes.size(), path);
}

void WriteTumTrajectory(const std::string& path, const Trajectory& trajectory) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw (T_world_camera)\n";
    for (const StampedPose& p : trajectory) {
      const Eigen::Quaterniond q(p.T_world_camera.rotation());
      const Eigen::Vector3d t = p.T_world_camera.translation();
      out << std::fixed << std::setprecision(6) << p.timestamp_s << std::defaultfloat
          << std::setprecision(9) << ' ' << t.x() << ' ' << t.y() << ' ' << t.z() << ' '
          << q.x() << ' ' << q.y() << ' ' << q.z() << ' ' << q.w() << '\n';
    }
  });
}

std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_difference_s,
                                                           double offset_s) {
  // Candidates by increasing difference (ties: by a's index, then b's, so the result does not
  // depend on the sort), then greedily one-to-one. Both lists are usually sorted, so each a
  // only looks at the b within the window.
  std::vector<std::tuple<double, size_t, size_t>> candidates;
  std::vector<size_t> b_order(b.size());
  for (size_t j = 0; j < b.size(); ++j) b_order[j] = j;
  std::sort(b_order.begin(), b_order.end(), [&](size_t x, size_t y) { return b[x] < b[y]; });
  for (size_t i = 0; i < a.size(); ++i) {
    const double target = a[i] - offset_s;
    auto first = std::lower_bound(b_order.begin(), b_order.end(), target - max_difference_s,
                                  [&](size_t j, double t) { return b[j] < t; });
    for (auto it = first; it != b_order.end() && b[*it] <= target + max_difference_s; ++it) {
      const double difference = std::abs(a[i] - (b[*it] + offset_s));
      if (difference < max_difference_s) candidates.emplace_back(difference, i, *it);
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<uint8_t> a_used(a.size(), 0), b_used(b.size(), 0);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const auto& [difference, i, j] : candidates) {
    if (a_used[i] || b_used[j]) continue;
    a_used[i] = b_used[j] = 1;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

bool InterpolatePose(const Trajectory& trajectory, double t, double max_gap_s,
                     Eigen::Isometry3d* pose) {
  auto after = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                                [](const StampedPose& p, double time) { return p.timestamp_s < time; });
  if (after == trajectory.end()) return false;
  if (after->timestamp_s == t) {
    *pose = after->T_world_camera;
    return true;
  }
  if (after == trajectory.begin()) return false;
  const StampedPose& p0 = *(after - 1);
  const StampedPose& p1 = *after;
  if (t - p0.timestamp_s > max_gap_s || p1.timestamp_s - t > max_gap_s) return false;
  const double s = (t - p0.timestamp_s) / (p1.timestamp_s - p0.timestamp_s);
  const Eigen::Quaterniond q0(p0.T_world_camera.rotation()), q1(p1.T_world_camera.rotation());
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = q0.slerp(s, q1).toRotationMatrix();
  out.translation() =
      (1.0 - s) * p0.T_world_camera.translation() + s * p1.T_world_camera.translation();
  *pose = out;
  return true;
}

}  // namespace vkslam
