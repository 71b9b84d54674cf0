// TUM RGB-D benchmark folders: the colour and depth lists and their association.
//
// A folder holds rgb.txt and depth.txt ("timestamp path" per line, '#' comments, paths relative
// to the folder) and, optionally, groundtruth.txt (host/io/trajectory.h). Colour and depth frames
// are paired as the benchmark's associate.py does (AssociateTimestamps: nearest within 0.02 s,
// each frame at most once), or read from an associations file ("t_rgb rgb_path t_depth
// depth_path" per line). Malformed lines are kInvalidArgument errors naming the file and line;
// missing files and directories given as files ("TUM list 'x' is a directory") are kIo errors.
// The parsers never crash, hang or read outside their input on any bytes (fuzzed: tests/fuzz).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace vkslam {

struct TumFrame {
  double rgb_timestamp_s = 0.0;
  std::string rgb_path;  // absolute or relative to the working directory (folder prepended)
  double depth_timestamp_s = 0.0;
  std::string depth_path;
};

struct TumFileEntry {
  double timestamp_s = 0.0;
  std::string path;  // as written in the list
};

// A TUM list file (rgb.txt, depth.txt): "timestamp path" per line, blank lines and '#' lines
// skipped, and before the first entry one "timestamp ..." header line whose '#' was lost.
std::vector<TumFileEntry> ReadTumList(const std::string& path);

// ReadTumList on a list's bytes in memory (need not be 0-terminated); `name_for_messages` names
// the input in errors.
std::vector<TumFileEntry> ParseTumList(const uint8_t* data, size_t size,
                                       const std::string& name_for_messages);

// An associations file's bytes ("t_rgb rgb_path t_depth depth_path" per line, comments as in a
// list); relative paths are prefixed with `folder` (none when empty).
std::vector<TumFrame> ParseTumAssociations(const uint8_t* data, size_t size,
                                           const std::string& name_for_messages,
                                           const std::string& folder);

// The frames of a TUM folder, in colour-timestamp order. associations_path empty: pairs
// rgb.txt with depth.txt (max_difference_s apart at most); else reads that file (relative paths
// in it are taken relative to the folder).
std::vector<TumFrame> ReadTumRgbdFolder(const std::string& folder,
                                        const std::string& associations_path = "",
                                        double max_difference_s = 0.02);

}  // namespace vkslam
