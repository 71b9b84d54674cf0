#include "vkslam/host/io/kitti_bin_io.h"

#include <array>
#include <string_view>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io_internal.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {

using namespace internal;  // this file's shared helpers

PointCloud ParseKittiBin(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("KITTI bin", name_for_messages);
  CheckData(data, size, source);
  constexpr size_t kRecord = 4 * sizeof(float);
  if (size % kRecord != 0) {
    source.FailByte(size - size % kRecord,
                    "size " + Str(size) + " bytes is not a multiple of 16 (float32 x y z "
                    "intensity records): the last record is incomplete");
  }
  const size_t count = size / kRecord;
  if (count > kMaxPoints) {
    source.Fail(Category::kInvalidArgument, Str(count) + " points exceed the supported " +
                                                Str(kMaxPoints));
  }
  CloudBuilder builder(count, false, false, true);
  std::array<float, kSlotCount> values{};
  const bool swap = !kHostLittleEndian;
  for (size_t i = 0; i < count; ++i) {
    const uint8_t* record = data + i * kRecord;
    values[kX] = Load<float>(record, swap);
    values[kY] = Load<float>(record + 4, swap);
    values[kZ] = Load<float>(record + 8, swap);
    values[kIntensity] = Load<float>(record + 12, swap);
    builder.Add(values.data());
  }
  return builder.Finish(int(count), 1);
}

PointCloud ReadKittiBin(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "KITTI bin file");
  return ParseKittiBin(bytes.data(), bytes.size(), path);
}

}  // namespace vkslam
