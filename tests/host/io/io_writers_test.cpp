// The file writers of host/io (PNG, PLY point clouds, PLY normal maps) write atomically: a
// failed write names the reason, keeps the file that was there and leaves no temporary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// Files over this size cannot be written while it is alive (RLIMIT_FSIZE; SIGXFSZ ignored, so
// write() fails with EFBIG): a writer that fails half way through on a regular file.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) {
    getrlimit(RLIMIT_FSIZE, &old_);
    old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
    rlimit limit = old_;
    limit.rlim_cur = bytes;
    setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    setrlimit(RLIMIT_FSIZE, &old_);
    std::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  void (*old_handler_)(int) = nullptr;
};

// Each writer of host/io on data big enough (> 64 KiB encoded) to cross the limit above.
struct Writer {
  const char* name;
  std::function<void(const std::string&)> write;
};

std::vector<Writer> Writers() {
  RgbImage rgb(256, 256);
  DepthImageU16 depth(256, 256);
  uint32_t state = 12345;
  for (size_t i = 0; i < rgb.data.size(); ++i) {  // noise: does not compress
    state = state * 1664525u + 1013904223u;
    rgb.data[i] = Rgb8{uint8_t(state >> 24), uint8_t(state >> 16), uint8_t(state >> 8)};
    depth.data[i] = uint16_t(state >> 12);
  }
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 10000; ++i) points.emplace_back(float(i), 0.5f * float(i), 1.f);
  const PointCloud cloud = MakePointCloud(points);
  NormalMap normals;
  normals.width = 100;
  normals.height = 100;
  normals.points.assign(10000, Eigen::Vector4f(1.f, 2.f, 3.f, 1.f));
  normals.normals.assign(10000, Eigen::Vector4f(0.f, 0.f, -1.f, 0.01f));
  normals.valid.assign(10000, 1);
  return {{"WriteRgbPng", [rgb](const std::string& p) { WriteRgbPng(p, rgb); }},
          {"WriteDepthPng", [depth](const std::string& p) { WriteDepthPng(p, depth); }},
          {"WritePly", [cloud](const std::string& p) { WritePly(p, cloud); }},
          {"WritePlyWithNormals", [normals](const std::string& p) {
             WritePlyWithNormals(p, normals);
           }}};
}

class IoWritersTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("vkslam_io_writers_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  size_t EntryCount() const {
    return size_t(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()));
  }
  fs::path dir_;
};

TEST_F(IoWritersTest, AFailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  for (const Writer& writer : Writers()) {
    SCOPED_TRACE(writer.name);
    const fs::path target = dir_ / "out.bin";
    const std::string old_bytes = "the previous content";
    std::ofstream(target, std::ios::binary) << old_bytes;
    {
      const FileSizeLimit limit(64 * 1024);
      ExpectError([&] { writer.write(target.string()); }, Error::Category::kIo,
                  std::strerror(EFBIG));
    }
    EXPECT_EQ(ReadAll(target), old_bytes);
    EXPECT_EQ(EntryCount(), 1u) << "a temporary was left beside the target";
    // Without the limit the same call replaces the file.
    writer.write(target.string());
    EXPECT_GT(fs::file_size(target), 64u * 1024u);
    EXPECT_EQ(EntryCount(), 1u);
  }
}

TEST_F(IoWritersTest, MissingFolderAndFullDeviceGiveTheSystemsReason) {
  for (const Writer& writer : Writers()) {
    SCOPED_TRACE(writer.name);
    const std::string missing = (dir_ / "no_such_folder" / "out.bin").string();
    ExpectError([&] { writer.write(missing); }, Error::Category::kIo, std::strerror(ENOENT));
    ExpectError([&] { writer.write(missing); }, Error::Category::kIo, missing);
    if (fs::exists("/dev/full")) {
      // Not "libpng: Write Error": the reason the bytes did not reach the device.
      ExpectError([&] { writer.write("/dev/full"); }, Error::Category::kIo,
                  std::strerror(ENOSPC));
    }
  }
  EXPECT_EQ(EntryCount(), 0u);
}

}  // namespace
}  // namespace vkslam::testing
