// TUM RGB-D folders (tum_dataset.h).
#include "vkslam/host/io/tum_dataset.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string_view>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/read_file_internal.h"
#include "vkslam/host/io/trajectory.h"

namespace vkslam {
namespace {

[[noreturn]] void Malformed(const std::string& name, int line, const std::string& why) {
  throw Error(Error::Category::kInvalidArgument,
              "TUM list '" + name + "' line " + std::to_string(line) + ": " + why);
}

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f' || c == '\n';
}

// The non-comment lines of [data, data + size), split at white space, with their numbers.
template <typename Fields>
void ForEachLine(const uint8_t* data, size_t size, const std::string& name, const Fields& fields) {
  if (data == nullptr && size != 0) {
    throw Error(Error::Category::kInvalidArgument,
                "TUM list '" + name + "': null data with size " + std::to_string(size));
  }
  const std::string_view all(reinterpret_cast<const char*>(data), size);
  bool seen_data = false;
  std::vector<std::string> split;
  size_t begin = 0;
  for (int line = 1; begin < all.size(); ++line) {
    const size_t newline = all.find('\n', begin);
    const size_t end = newline == std::string_view::npos ? all.size() : newline;
    const std::string_view text = all.substr(begin, end - begin);
    begin = end + 1;
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string_view::npos || text[first] == '#') continue;
    // Some copies of the TUM files lost the '#' of the "timestamp filename" header line.
    if (!seen_data && text.compare(first, 9, "timestamp") == 0) continue;
    seen_data = true;
    split.clear();
    for (size_t i = 0; i < text.size();) {
      while (i < text.size() && IsSpace(text[i])) ++i;
      const size_t start = i;
      while (i < text.size() && !IsSpace(text[i])) ++i;
      if (i > start) split.emplace_back(text.substr(start, i - start));
    }
    fields(line, std::string(text), split);
  }
}

double Timestamp(const std::string& name, int line, const std::string& word) {
  char* end = nullptr;
  const double t = std::strtod(word.c_str(), &end);
  if (word.empty() || end != word.c_str() + word.size() || !std::isfinite(t)) {
    Malformed(name, line, "'" + word + "' is not a timestamp in seconds");
  }
  return t;
}

std::string InFolder(const std::string& folder, const std::string& path) {
  if (path.empty() || path[0] == '/') return path;
  return folder.empty() || folder.back() == '/' ? folder + path : folder + "/" + path;
}

}  // namespace

std::vector<TumFileEntry> ParseTumList(const uint8_t* data, size_t size,
                                       const std::string& name_for_messages) {
  const std::string& name = name_for_messages;
  std::vector<TumFileEntry> out;
  ForEachLine(data, size, name,
              [&](int line, const std::string& text, const std::vector<std::string>& f) {
                if (f.size() != 2) {
                  Malformed(name, line, "expected 'timestamp path', got '" + text + "'");
                }
                out.push_back({Timestamp(name, line, f[0]), f[1]});
              });
  return out;
}

std::vector<TumFileEntry> ReadTumList(const std::string& path) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "TUM list");
  return ParseTumList(bytes.data(), bytes.size(), path);
}

std::vector<TumFrame> ParseTumAssociations(const uint8_t* data, size_t size,
                                           const std::string& name_for_messages,
                                           const std::string& folder) {
  const std::string& name = name_for_messages;
  std::vector<TumFrame> frames;
  ForEachLine(data, size, name,
              [&](int line, const std::string& text, const std::vector<std::string>& f) {
                if (f.size() != 4) {
                  Malformed(name, line,
                            "expected 't_rgb rgb_path t_depth depth_path', got '" + text + "'");
                }
                frames.push_back({Timestamp(name, line, f[0]), InFolder(folder, f[1]),
                                  Timestamp(name, line, f[2]), InFolder(folder, f[3])});
              });
  return frames;
}

std::vector<TumFrame> ReadTumRgbdFolder(const std::string& folder,
                                        const std::string& associations_path,
                                        double max_difference_s) {
  if (!(max_difference_s > 0.0) || !std::isfinite(max_difference_s)) {
    throw Error(Error::Category::kInvalidArgument,
                "ReadTumRgbdFolder: max_difference_s = " + std::to_string(max_difference_s) +
                    " must be finite and > 0");
  }
  if (!associations_path.empty()) {
    const std::vector<uint8_t> bytes =
        internal::ReadFileBytes(associations_path, "TUM associations file");
    return ParseTumAssociations(bytes.data(), bytes.size(), associations_path, folder);
  }
  const std::vector<TumFileEntry> rgb = ReadTumList(InFolder(folder, "rgb.txt"));
  const std::vector<TumFileEntry> depth = ReadTumList(InFolder(folder, "depth.txt"));
  std::vector<double> rgb_t, depth_t;
  for (const TumFileEntry& e : rgb) rgb_t.push_back(e.timestamp_s);
  for (const TumFileEntry& e : depth) depth_t.push_back(e.timestamp_s);
  std::vector<TumFrame> frames;
  for (const auto& [i, j] : AssociateTimestamps(rgb_t, depth_t, max_difference_s)) {
    frames.push_back({rgb[i].timestamp_s, InFolder(folder, rgb[i].path), depth[j].timestamp_s,
                      InFolder(folder, depth[j].path)});
  }
  return frames;
}

}  // namespace vkslam
