// TUM RGB-D folders (tum_dataset.h).
#include "vkslam/host/io/tum_dataset.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/trajectory.h"

namespace vkslam {
namespace {

[[noreturn]] void Malformed(const std::string& path, int line, const std::string& why) {
  throw Error(Error::Category::kInvalidArgument,
              "TUM list '" + path + "' line " + std::to_string(line) + ": " + why);
}

// The non-comment lines of a file, split at white space, with their line numbers.
template <typename Fields>
void ForEachLine(const std::string& path, const Fields& fields) {
  std::ifstream in(path);
  if (!in) throw Error(Error::Category::kIo, "cannot open '" + path + "': " + std::strerror(errno));
  std::string text;
  bool seen_data = false;
  for (int line = 1; std::getline(in, text); ++line) {
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    // Some copies of the TUM files lost the '#' of the "timestamp filename" header line.
    if (!seen_data && text.compare(first, 9, "timestamp") == 0) continue;
    seen_data = true;
    std::istringstream words(text);
    std::vector<std::string> split;
    for (std::string w; words >> w;) split.push_back(w);
    fields(line, text, split);
  }
}

double Timestamp(const std::string& path, int line, const std::string& word) {
  char* end = nullptr;
  const double t = std::strtod(word.c_str(), &end);
  if (word.empty() || *end != '\0' || !std::isfinite(t)) {
    Malformed(path, line, "'" + word + "' is not a timestamp in seconds");
  }
  return t;
}

std::string InFolder(const std::string& folder, const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return folder.empty() || folder.back() == '/' ? folder + path : folder + "/" + path;
}

}  // namespace

std::vector<TumFileEntry> ReadTumList(const std::string& path) {
  std::vector<TumFileEntry> out;
  ForEachLine(path, [&](int line, const std::string& text, const std::vector<std::string>& f) {
    if (f.size() != 2) Malformed(path, line, "expected 'timestamp path', got '" + text + "'");
    out.push_back({Timestamp(path, line, f[0]), f[1]});
  });
  return out;
}

std::vector<TumFrame> ReadTumRgbdFolder(const std::string& folder,
                                        const std::string& associations_path,
                                        double max_difference_s) {
  if (!(max_difference_s > 0.0) || !std::isfinite(max_difference_s)) {
    throw Error(Error::Category::kInvalidArgument,
                "ReadTumRgbdFolder: max_difference_s = " + std::to_string(max_difference_s) +
                    " must be finite and > 0");
  }
  std::vector<TumFrame> frames;
  if (!associations_path.empty()) {
    ForEachLine(associations_path, [&](int line, const std::string& text, const std::vector<std::string>& f) {
      if (f.size() != 4) {
        Malformed(associations_path, line, "expected 't_rgb rgb_path t_depth depth_path', got '" + text + "'");
      }
      frames.push_back({Timestamp(associations_path, line, f[0]), InFolder(folder, f[1]),
                        Timestamp(associations_path, line, f[2]), InFolder(folder, f[3])});
    });
    return frames;
  }
  const std::vector<TumFileEntry> rgb = ReadTumList(InFolder(folder, "rgb.txt"));
  const std::vector<TumFileEntry> depth = ReadTumList(InFolder(folder, "depth.txt"));
  std::vector<double> rgb_t, depth_t;
  for (const TumFileEntry& e : rgb) rgb_t.push_back(e.timestamp_s);
  for (const TumFileEntry& e : depth) depth_t.push_back(e.timestamp_s);
  for (const auto& [i, j] : AssociateTimestamps(rgb_t, depth_t, max_difference_s)) {
    frames.push_back({rgb[i].timestamp_s, InFolder(folder, rgb[i].path), depth[j].timestamp_s,
                      InFolder(folder, depth[j].path)});
  }
  return frames;
}

}  // namespace vkslam
