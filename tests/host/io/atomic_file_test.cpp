#include "vkslam/host/io/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Files in `dir` other than the one named.
int OtherFiles(const fs::path& dir, const fs::path& keep) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path() != keep;
  return n;
}

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("vkslam_atomic_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesAndReplaces) {
  const fs::path p = dir_ / "out.txt";
  WriteFileAtomically(p.string(), [](std::ostream& o) { o << "first\n"; });
  EXPECT_EQ(Slurp(p), "first\n");
  WriteFileAtomically(p.string(), "second", 6);
  EXPECT_EQ(Slurp(p), "second");
  EXPECT_EQ(OtherFiles(dir_, p), 0) << "a temporary file was left behind";
}

TEST_F(AtomicFileTest, AFailingWriterLeavesTheOldFileAndNoTemporary) {
  const fs::path p = dir_ / "out.txt";
  WriteFileAtomically(p.string(), "old", 3);
  EXPECT_THROW(WriteFileAtomicallyC(p.string(),
                                    [](std::FILE* f) {
                                      std::fputs("half", f);
                                      throw std::runtime_error("encoder failed");
                                    }),
               std::runtime_error);
  EXPECT_EQ(Slurp(p), "old");
  EXPECT_EQ(OtherFiles(dir_, p), 0);
}

TEST_F(AtomicFileTest, AMissingFolderIsAnIoErrorNamingThePath) {
  const std::string p = (dir_ / "no_such_folder" / "out.txt").string();
  try {
    WriteFileAtomically(p, "x", 1);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kIo);
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
        << e.what();
  }
}

TEST_F(AtomicFileTest, AFullDeviceIsReported) {
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full here";
  try {
    WriteFileAtomically("/dev/full", [](std::ostream& o) { o << std::string(100000, 'x'); });
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("No space left on device"), std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(fs::is_character_file("/dev/full")) << "the device was replaced";
}

TEST_F(AtomicFileTest, ADirectoryIsRefused) {
  EXPECT_THROW(WriteFileAtomically(dir_.string(), "x", 1), Error);
  EXPECT_TRUE(fs::is_directory(dir_));
}

}  // namespace
}  // namespace vkslam
