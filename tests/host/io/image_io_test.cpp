// host/ image and point-cloud files: round trips, real fixtures, and unreadable input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

std::string TempPath(const std::string& name) {
  return ::testing::TempDir() + "vkslam_" + name;
}

TEST(ImageIo, BundledTumDepthFrameReads) {
  const DepthImageU16 depth = ReadDepthPng(BundledTumDepthFrames()[1]);
  EXPECT_EQ(depth.width, 640);
  EXPECT_EQ(depth.height, 480);
  size_t measured = 0;
  for (uint16_t d : depth.data) measured += d > 0;
  EXPECT_EQ(measured, 231098u);  // counted independently with Python's PNG decoder
  const RgbImage rgb = ReadRgbPng(DataPath("tum_fr1_xyz/rgb/1305031102.275326.png"));
  EXPECT_EQ(rgb.width, 640);
  EXPECT_EQ(rgb.height, 480);
}

TEST(ImageIo, DepthRoundTripIsBitExact) {
  DepthImageU16 depth(37, 11);
  for (size_t i = 0; i < depth.data.size(); ++i) depth.data[i] = uint16_t(i * 2654435761u >> 16);
  const std::string path = TempPath("roundtrip.png");
  WriteDepthPng(path, depth);
  EXPECT_EQ(ReadDepthPng(path).data, depth.data);
  std::remove(path.c_str());
}

TEST(ImageIo, BadFilesAreNamed) {
  ExpectError([] { ReadDepthPng("/nonexistent/depth.png"); }, Error::Category::kIo,
              "/nonexistent/depth.png");
  const std::string rgb = DataPath("tum_fr1_xyz/rgb/1305031102.275326.png");
  ExpectError([&] { ReadDepthPng(rgb); }, Error::Category::kInvalidArgument,
              "expected 16-bit greyscale");
  // A truncated copy of a real frame.
  std::ifstream in(BundledTumDepthFrames()[0], std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string cut = TempPath("truncated.png");
  std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size() / 2));
  ExpectError([&] { ReadDepthPng(cut); }, Error::Category::kIo, "truncated.png");
  const std::string text = TempPath("not_a_png.png");
  std::ofstream(text) << "depth? no";
  ExpectError([&] { ReadDepthPng(text); }, Error::Category::kIo, "not_a_png.png");
  ExpectError([] { WriteDepthPng("/nonexistent/dir/out.png", DepthImageU16(2, 2, 1)); },
              Error::Category::kIo, "/nonexistent/dir/out.png");
  ExpectError([] { WriteDepthPng(TempPath("empty.png"), DepthImageU16()); },
              Error::Category::kInvalidArgument, "empty");
  std::remove(cut.c_str());
  std::remove(text.c_str());
}

TEST(ImageIo, NormalColouringAndPly) {
  Context& cpu = SharedContext(Backend::kCpu);
  const NormalMap map = ComputeNormals(cpu, ReadDepthPng(BundledTumDepthFrames()[1]),
                                       TumFreiburg1Intrinsics());
  const RgbImage colour = NormalsToColour(map);
  size_t black = 0, invalid = 0;
  for (size_t i = 0; i < map.valid.size(); ++i) {
    invalid += !map.valid[i];
    const Rgb8 c = colour.data[i];
    black += c.r == 0 && c.g == 0 && c.b == 0;
    if (map.valid[i]) {
      ASSERT_NEAR(c.r, (map.normals[i].x() + 1) / 2 * 255, 0.51) << i;
    }
  }
  EXPECT_GE(black, invalid);
  const std::string ply = TempPath("points.ply");
  WritePlyWithNormals(ply, map);
  std::ifstream in(ply, std::ios::binary);
  std::string line, header;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  const size_t valid = std::count(map.valid.begin(), map.valid.end(), 1);
  EXPECT_THAT(header, HasSubstr("format binary_little_endian 1.0"));
  EXPECT_THAT(header, HasSubstr("element vertex " + std::to_string(valid)));
  const std::streampos body = in.tellg();
  in.seekg(0, std::ios::end);
  EXPECT_EQ(size_t(in.tellg() - body), valid * 7 * sizeof(float));
  std::remove(ply.c_str());
}

// --- Decompression bombs (reliability D4): PNGs built here byte by byte, no binary fixtures.

uint32_t Crc32(const std::string& bytes) {
  uint32_t crc = 0xffffffffu;
  for (const char c : bytes) {
    crc ^= uint8_t(c);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

std::string BigEndian32(uint32_t v) {
  return {char(v >> 24), char(v >> 16), char(v >> 8), char(v)};
}

std::string Chunk(const std::string& type, const std::string& data) {
  return BigEndian32(uint32_t(data.size())) + type + data + BigEndian32(Crc32(type + data));
}

// A PNG whose IHDR declares width x height at `bit_depth` / `colour_type` and whose one IDAT
// holds `payload` zero bytes as a stored (uncompressed) zlib stream: far too little data.
std::string BombPng(uint32_t width, uint32_t height, int bit_depth, int colour_type,
                    uint16_t payload = 1000) {
  const std::string ihdr = BigEndian32(width) + BigEndian32(height) + char(bit_depth) +
                           char(colour_type) + std::string(3, '\0');
  std::string zlib = "\x78\x01";
  zlib += char(1);  // final stored block
  zlib += {char(payload & 0xff), char(payload >> 8), char(~payload & 0xff), char(~payload >> 8)};
  zlib += std::string(payload, '\0');
  zlib += BigEndian32((uint32_t(payload) << 16) | 1u);  // Adler-32 of zeros: a = 1, b = n
  return std::string("\x89PNG\r\n\x1a\n", 8) + Chunk("IHDR", ihdr) + Chunk("IDAT", zlib) +
         Chunk("IEND", "");
}

const uint8_t* Bytes(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }

TEST(ImageIo, BombWithinThePixelCapIsRefusedBeforeAllocating) {
  // 8192 x 8192 16-bit = 128 MiB of samples from 1,011 bytes of IDAT: at most ~1 MB inflated.
  const std::string bomb = BombPng(8192, 8192, 16, 0);
  ExpectError([&] { DecodeDepthPng(Bytes(bomb), bomb.size(), "bomb.png"); }, Error::Category::kIo,
              "depth PNG 'bomb.png' is truncated or corrupt: its header declares 8192x8192 "
              "16-bit greyscale (134217728 bytes of samples), but its 1011 bytes of image data "
              "(IDAT) decompress to at most 1043352 bytes");
  const std::string rgb = BombPng(8000, 8000, 8, 2);
  ExpectError([&] { DecodeRgbPng(Bytes(rgb), rgb.size(), "rgb.png"); }, Error::Category::kIo,
              "8000x8000 8-bit RGB (192000000 bytes of samples)");
}

TEST(ImageIo, BombBeyondThePixelCapIsRefusedByTheCap) {
  // The 74-byte-class bomb of reliability D4: 16384 x 16384 16-bit.
  const std::string bomb = BombPng(16384, 16384, 16, 0, 10);
  ExpectError([&] { DecodeDepthPng(Bytes(bomb), bomb.size(), "h.png"); },
              Error::Category::kUnsupported,
              "depth PNG 'h.png' is 16384x16384 pixels; at most 67108864 pixels are accepted "
              "(PngReadOptions::max_pixels)");
  // Raising the cap does not let it through: the data bound still holds.
  PngReadOptions unlimited;
  unlimited.max_pixels = uint64_t(1) << 40;
  ExpectError([&] { DecodeDepthPng(Bytes(bomb), bomb.size(), "h.png", unlimited); },
              Error::Category::kIo, "is truncated or corrupt");
  // And the cap applies to honest files too.
  DepthImageU16 depth(40, 30, 7);
  const std::string path = TempPath("capped.png");
  WriteDepthPng(path, depth);
  PngReadOptions small;
  small.max_pixels = 1000;
  ExpectError([&] { ReadDepthPng(path, small); }, Error::Category::kUnsupported,
              "is 40x30 pixels; at most 1000 pixels");
  EXPECT_EQ(ReadDepthPng(path).data, depth.data);
  std::remove(path.c_str());
}

TEST(ImageIo, HighlyCompressedHonestImagesPassTheDataBound) {
  // Constant images compress best (close to deflate's 1032:1): they must still read.
  DepthImageU16 depth(2048, 2048, 5000);
  const std::string path = TempPath("constant.png");
  WriteDepthPng(path, depth);
  EXPECT_EQ(ReadDepthPng(path).data, depth.data);
  RgbImage rgb(3000, 1000);
  WriteRgbPng(path, rgb);
  EXPECT_EQ(ReadRgbPng(path).width, 3000);
  std::remove(path.c_str());
}

TEST(ImageIo, DecodeFromMemoryMatchesTheFileReader) {
  const std::string path = BundledTumDepthFrames()[1];
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(DecodeDepthPng(Bytes(bytes), bytes.size(), "mem").data, ReadDepthPng(path).data);
  ExpectError([&] { DecodeDepthPng(Bytes(bytes), 7, "short"); }, Error::Category::kIo,
              "depth PNG 'short' is not a PNG file (shorter than the 8-byte signature)");
  ExpectError([&] { DecodeDepthPng(Bytes(bytes), bytes.size() - 100, "cut"); },
              Error::Category::kIo, "depth PNG 'cut' is truncated");
}

TEST(ImageIo, ADirectoryIsNamedAsOne) {
  const std::string folder = TempPath("folder.png");
  mkdir(folder.c_str(), 0700);
  ExpectError([&] { ReadDepthPng(folder); }, Error::Category::kIo,
              "depth PNG '" + folder + "' is a directory");
  ExpectError([&] { ReadRgbPng(folder); }, Error::Category::kIo,
              "PNG '" + folder + "' is a directory");
  rmdir(folder.c_str());
}

}  // namespace
}  // namespace vkslam::testing
