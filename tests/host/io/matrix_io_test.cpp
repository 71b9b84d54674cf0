// 4x4 matrix files (host/io/matrix_io.h): layout, and every malformed input named.
#include "vkslam/host/io/matrix_io.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

Eigen::Matrix4d Parse(const std::string& text) {
  return ParseMatrix4(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "m.txt");
}

void ExpectBad(const std::string& text, const std::string& message) {
  ExpectError([&] { Parse(text); }, Error::Category::kInvalidArgument, message);
}

TEST(MatrixIo, SixteenNumbersRowMajorWithAnyWhiteSpace) {
  const Eigen::Matrix4d m = Parse("1 2 3 4\n5 6 7 8\r\n9 10\t11 12 13 14 15 16.5e0\n");
  EXPECT_EQ(m(0, 1), 2.0);
  EXPECT_EQ(m(1, 0), 5.0);
  EXPECT_EQ(m(2, 3), 12.0);
  EXPECT_EQ(m(3, 3), 16.5);
  EXPECT_EQ(Parse(" 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 "), Eigen::Matrix4d::Identity());
  // Bytes need not end in 0: only `size` of them are read.
  const std::string text = "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 99";
  EXPECT_EQ(ParseMatrix4(reinterpret_cast<const uint8_t*>(text.data()), text.size() - 3, "m"),
            Eigen::Matrix4d::Identity());
}

TEST(MatrixIo, MalformedInputIsNamed) {
  ExpectBad("", "'m.txt' is empty");
  ExpectBad(" \n\t", "'m.txt' is empty");
  ExpectBad("1 2 3", "expected 16 numbers (4x4 row-major), read 3");
  ExpectBad("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1 7", "more than 16 numbers ('7')");
  ExpectBad("1 0 0 x 0 1 0 0 0 0 1 0 0 0 0 1", "number 4 'x' is not a number");
  ExpectBad("1 0 0 0,5 0 1 0 0 0 0 1 0 0 0 0 1", "number 4 '0,5' is not a number");
  ExpectBad("1 0 nan 0 0 1 0 0 0 0 1 0 0 0 0 1", "number 3 'nan' is not finite");
  ExpectBad("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 inf", "number 16 'inf' is not finite");
  ExpectBad(std::string("1\0 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", 32), "number 1");
}

TEST(MatrixIo, ReadsFilesAndNamesBadPaths) {
  const std::string path = ::testing::TempDir() + "matrix_io_test.txt";
  std::ofstream(path) << "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";
  EXPECT_EQ(ReadMatrix4(path)(0, 3), 0.5);
  EXPECT_EQ(ReadMatrix4(DataPath("stanford_bunny/bun045_to_bun000_truth.txt"))(3, 3), 1.0);
  ExpectError([&] { ReadMatrix4("/nonexistent/m.txt"); }, Error::Category::kIo,
              "/nonexistent/m.txt");
  ExpectError([&] { ReadMatrix4(::testing::TempDir()); }, Error::Category::kIo, "is a directory");
  ExpectError([&] { ReadMatrix4(DataPath("stanford_bunny/bun000.ply")); },
              Error::Category::kInvalidArgument, "bun000.ply': number 1 'ply' is not a number");
}

}  // namespace
}  // namespace vkslam::testing
