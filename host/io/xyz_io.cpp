#include "vkslam/host/io/xyz_io.h"

#include <array>
#include <string_view>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io_internal.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {

using namespace internal;  // this file's shared helpers

namespace {

bool HasNumber(const std::vector<std::string_view>& tokens) {
  float value = 0.f;
  for (const std::string_view token : tokens) {
    if (ParseFloat(token, &value) == Parsed::kOk) return true;
  }
  return false;
}

}  // namespace

PointCloud ParseXyz(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("XYZ", name_for_messages);
  CheckData(data, size, source);
  const std::string_view text = AsText(data, size);
  LineReader lines(text.data(), text.data() + text.size());
  std::string_view line;
  std::vector<std::string_view> tokens;
  size_t columns = 0, columns_line = 0, count_line = 0;
  uint64_t declared = 0;
  bool first = true;
  std::array<float, kSlotCount> values{};
  PointCloud cloud;
  while (lines.Next(&line)) {
    const size_t n = lines.line_number();
    Split(line, true, &tokens);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    if (first && tokens.size() == 1 && ParseUint64(tokens[0], &declared)) {
      first = false;
      count_line = n;
      continue;
    }
    if (first && !HasNumber(tokens)) {  // a column header such as "x y z"
      first = false;
      continue;
    }
    first = false;
    if (columns == 0) {
      if (tokens.size() < 3) {
        source.FailLine(n, Str(tokens.size()) + " columns; expected at least 3 (x y z)");
      }
      columns = tokens.size();
      columns_line = n;
    } else if (tokens.size() != columns) {
      source.FailLine(n, Str(tokens.size()) + " columns, but line " + Str(columns_line) +
                             " has " + Str(columns) +
                             " (every point line needs the same column count)");
    }
    const size_t taken = columns == 6 ? 6 : 3;
    for (size_t c = 0; c < taken; ++c) {
      const Parsed parsed = ParseFloat(tokens[c], &values[c]);
      if (parsed != Parsed::kOk) {
        source.FailLine(n, "column " + Str(c + 1) + ": " + NumberProblem(parsed, tokens[c]));
      }
    }
    cloud.points.emplace_back(values[kX], values[kY], values[kZ]);
    if (columns == 6) cloud.normals.emplace_back(values[kNx], values[kNy], values[kNz]);
    if (cloud.points.size() > kMaxPoints) {
      source.FailLine(n, "more than the supported " + Str(kMaxPoints) + " points");
    }
  }
  if (count_line != 0 && declared != cloud.points.size()) {
    source.FailLine(count_line, "PTS point count " + Str(declared) + ", but the file holds " +
                                    Str(cloud.points.size()) + " point lines");
  }
  cloud.width = int(cloud.points.size());
  cloud.height = 1;
  return cloud;
}

PointCloud ReadXyz(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "XYZ file");
  return ParseXyz(bytes.data(), bytes.size(), path);
}

}  // namespace vkslam
