// TUM RGB-D lists from memory and from files: what the file readers add (directories named as
// such) and what the parsers take. Folder pairing: trajectory_test.cpp.
#include "vkslam/host/io/tum_dataset.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

std::vector<TumFileEntry> List(const std::string& text) {
  return ParseTumList(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "rgb.txt");
}

TEST(TumDataset, ListFromMemory) {
  const std::vector<TumFileEntry> entries =
      List("# colour images\ntimestamp filename\r\n1.5 rgb/a.png\r\n\n  \t\n2.25\trgb/b.png");
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].timestamp_s, 1.5);
  EXPECT_EQ(entries[0].path, "rgb/a.png");
  EXPECT_EQ(entries[1].timestamp_s, 2.25);
  EXPECT_EQ(entries[1].path, "rgb/b.png");  // last line without '\n'
  EXPECT_TRUE(List("").empty());
  ExpectError([] { List("1.0 a.png\n2.0 b.png c\n"); }, Error::Category::kInvalidArgument,
              "TUM list 'rgb.txt' line 2: expected 'timestamp path', got '2.0 b.png c'");
  ExpectError([] { List(std::string("1.0\0x a.png\n", 12)); }, Error::Category::kInvalidArgument,
              "line 1");
  ExpectError([] { List("inf a.png\n"); }, Error::Category::kInvalidArgument,
              "'inf' is not a timestamp in seconds");
}

TEST(TumDataset, AssociationsFromMemoryArePrefixedWithTheFolder) {
  const std::string text = "1 rgb/a.png 1.01 depth/a.png\n2 /abs/b.png 2.01 depth/b.png\n";
  const std::vector<TumFrame> frames = ParseTumAssociations(
      reinterpret_cast<const uint8_t*>(text.data()), text.size(), "assoc.txt", "seq");
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].rgb_path, "seq/rgb/a.png");
  EXPECT_EQ(frames[0].depth_timestamp_s, 1.01);
  EXPECT_EQ(frames[1].rgb_path, "/abs/b.png");
}

TEST(TumDataset, ADirectoryIsNamedAsOne) {
  const std::string folder = ::testing::TempDir() + "vkslam_tum_" + std::to_string(getpid());
  mkdir(folder.c_str(), 0700);
  const std::string list = folder + "/rgb.txt";
  mkdir(list.c_str(), 0700);  // a folder where the list should be
  ExpectError([&] { ReadTumList(list); }, Error::Category::kIo,
              "TUM list '" + list + "' is a directory");
  ExpectError([&] { ReadTumRgbdFolder(folder); }, Error::Category::kIo,
              "TUM list '" + list + "' is a directory");
  ExpectError([&] { ReadTumRgbdFolder(folder, folder); }, Error::Category::kIo,
              "TUM associations file '" + folder + "' is a directory");
  rmdir(list.c_str());
  rmdir(folder.c_str());
}

}  // namespace
}  // namespace vkslam::testing
