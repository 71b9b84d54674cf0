// Point-cloud readers and the PLY writer (host/io/point_cloud_io.h): the bundled fixtures of
// tests/data/point_clouds (written by its make_fixtures.py, independently of the writer) against
// their analytic contents, round trips through every PLY encoding, malformed inputs with the
// line / byte their error must name, and the real files of ../shared/data when present.
#include "vkslam/host/io/point_cloud_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <liblzf/lzf.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/ply_writer.h"

namespace vkslam {
namespace {

using ::testing::HasSubstr;

using Parser = PointCloud (*)(const uint8_t*, size_t, const std::string&);

std::string FixturePath(const std::string& name) {
  return std::string(VKSLAM_TEST_DATA_DIR) + "/point_clouds/" + name;
}

std::string SharedDataPath(const std::string& relative) {
  const char* env = std::getenv("VKSLAM_SHARED_DATA");
  return std::string(env != nullptr ? env : VKSLAM_SHARED_DATA_DIR) + "/" + relative;
}

bool Exists(const std::string& path) { return std::ifstream(path).good(); }

std::vector<uint8_t> FileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

PointCloud ParseString(Parser parse, const std::string& text) {
  return parse(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "test input");
}

// A folder of this test process under the GoogleTest temp dir.
std::string TempPath(const std::string& name) {
  static const std::string folder = [] {
    std::string path = ::testing::TempDir() + "vkslam_point_cloud_io_" + std::to_string(getpid());
    mkdir(path.c_str(), 0700);
    return path;
  }();
  return folder + "/" + name;
}

// The reference cloud of make_fixtures.py, point i of 10.
Eigen::Vector3f ReferencePoint(int i) {
  return {0.25f * float(i) - 1.f, 0.5f * float(i) + 0.125f, -0.75f * float(i)};
}
Eigen::Vector3f ReferenceNormal(int i) {
  const Eigen::Vector3f normals[4] = {{1.f, 0.f, 0.f}, {0.f, -1.f, 0.f}, {0.f, 0.f, 1.f},
                                      {0.6f, 0.8f, 0.f}};
  return normals[i % 4];
}
Eigen::Vector3f ReferenceColour(int i) {
  return Eigen::Vector3f(float(25 * i), float(255 - 20 * i), float(7 * i)) / 255.f;
}
float ReferenceIntensity(int i) { return 10.f * float(i) + 0.5f; }

struct Expected {
  bool normals = false, colours = false, intensities = false;
};

// Every value exactly: the fixtures hold float32 values, their shortest decimal forms or
// doubles of them, and colours as bytes (byte / 255.f is what the reader must produce).
void ExpectReferenceCloud(const PointCloud& cloud, const Expected& expected) {
  ASSERT_EQ(cloud.size(), 10u);
  EXPECT_EQ(cloud.width, 10);
  EXPECT_EQ(cloud.height, 1);
  ASSERT_EQ(cloud.has_normals(), expected.normals);
  ASSERT_EQ(cloud.has_colours(), expected.colours);
  ASSERT_EQ(cloud.has_intensities(), expected.intensities);
  for (int i = 0; i < 10; ++i) {
    SCOPED_TRACE("point " + std::to_string(i));
    EXPECT_EQ(cloud.points[size_t(i)], ReferencePoint(i));
    if (expected.normals) EXPECT_EQ(cloud.normals[size_t(i)], ReferenceNormal(i));
    if (expected.colours) EXPECT_EQ(cloud.colours[size_t(i)], ReferenceColour(i));
    if (expected.intensities) EXPECT_EQ(cloud.intensities[size_t(i)], ReferenceIntensity(i));
  }
  EXPECT_NO_THROW(CheckPointCloud(cloud, "fixture"));
}

// The Error `action` throws (the test fails when it throws nothing or something else).
Error ErrorOf(const std::function<void()>& action) {
  try {
    action();
  } catch (const Error& error) {
    return error;
  }
  ADD_FAILURE() << "no vkslam::Error thrown";
  return Error(Error::Category::kDevice, "<none>");
}

// --- Fixtures, one per format and encoding

TEST(PointCloudIoPlyTest, AsciiFixtureSkipsOtherPropertiesAndElements) {
  ExpectReferenceCloud(ReadPly(FixturePath("cloud_ascii.ply")), {true, true, true});
}

TEST(PointCloudIoPlyTest, BinaryLittleEndianFixtureWithAnElementBeforeTheVertices) {
  ExpectReferenceCloud(ReadPly(FixturePath("cloud_binary_le.ply")), {true, true, true});
}

TEST(PointCloudIoPlyTest, BinaryBigEndianFixtureWithDoublesAndAListInTheVertex) {
  ExpectReferenceCloud(ReadPly(FixturePath("cloud_binary_be.ply")), {true, true, true});
}

TEST(PointCloudIoPlyTest, IntegerCoordinatesAndColourTypes) {
  std::string text =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty short x\n"
      "property int y\nproperty uchar z\nproperty ushort red\nproperty ushort green\n"
      "property ushort blue\nend_header\n";
  const auto append = [&](const void* value, size_t bytes) {
    text.append(static_cast<const char*>(value), bytes);
  };
  for (int i = 0; i < 2; ++i) {
    const int16_t x = int16_t(-300 + i);
    const int32_t y = 16777216 + 2 * i;  // 2^24 + 2i: exact in float
    const uint8_t z = uint8_t(200 + i);
    const uint16_t rgb[3] = {0, 65535, uint16_t(13107 * (i + 1))};
    append(&x, 2);
    append(&y, 4);
    append(&z, 1);
    append(rgb, 6);
  }
  const PointCloud cloud = ParseString(ParsePly, text);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(-299.f, 16777218.f, 201.f));
  EXPECT_EQ(cloud.colours[0], Eigen::Vector3f(0.f, 1.f, 13107.f / 65535.f));
  EXPECT_EQ(cloud.colours[1], Eigen::Vector3f(0.f, 1.f, 26214.f / 65535.f));
}

TEST(PointCloudIoPlyTest, EmptyOnePointAndNonFiniteCoordinatesAreKept) {
  const std::string header =
      "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\nproperty float y\r\n"
      "property double z\r\nend_header\r\n";
  const PointCloud cloud = ParseString(ParsePly, header + "nan 1e39 -inf\r\n+1.5 -2 1e300\r\n"
                                                          "3.4e38 1e-45 -0\r\n");
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_TRUE(std::isnan(cloud.points[0].x()));
  EXPECT_EQ(cloud.points[0].y(), std::numeric_limits<float>::infinity());  // beyond float
  EXPECT_EQ(cloud.points[0].z(), -std::numeric_limits<float>::infinity());
  EXPECT_EQ(cloud.points[1], Eigen::Vector3f(1.5f, -2.f, std::numeric_limits<float>::infinity()));
  EXPECT_EQ(cloud.points[2], Eigen::Vector3f(3.4e38f, 1e-45f, 0.f));
  EXPECT_THROW(CheckPointCloud(cloud, "kernel input"), Error);  // the kernels refuse them

  const PointCloud one = ParseString(
      ParsePly, "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                "property float z\nend_header\n1 2 3");  // no final newline
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one.points[0], Eigen::Vector3f(1.f, 2.f, 3.f));

  const PointCloud empty = ParseString(
      ParsePly, "ply\nformat binary_big_endian 1.0\nelement vertex 0\nproperty float x\n"
                "property float y\nproperty float z\nend_header\n");
  EXPECT_TRUE(empty.empty());
  EXPECT_EQ(empty.width, 0);
  EXPECT_EQ(empty.height, 1);
}

TEST(PointCloudIoPcdTest, AsciiFixtureWithPackedFloatRgbAndPadding) {
  ExpectReferenceCloud(ReadPcd(FixturePath("cloud_ascii.pcd")), {true, true, true});
}

TEST(PointCloudIoPcdTest, BinaryFixtureWithRgbaAndSkippedFieldsOfEverySize) {
  ExpectReferenceCloud(ReadPcd(FixturePath("cloud_binary.pcd")), {false, true, true});
}

TEST(PointCloudIoPcdTest, OrganizedBinaryKeepsWidthHeightAndNaNPoints) {
  const PointCloud cloud = ReadPcd(FixturePath("organized_nan.pcd"));
  ASSERT_EQ(cloud.size(), 12u);
  EXPECT_EQ(cloud.width, 4);
  EXPECT_EQ(cloud.height, 3);
  EXPECT_TRUE(cloud.organized());
  for (int k = 0; k < 12; ++k) {
    SCOPED_TRACE("point " + std::to_string(k));
    if (k == 2 || k == 5 || k == 11) {
      EXPECT_TRUE(cloud.points[size_t(k)].array().isNaN().all());
    } else {
      EXPECT_EQ(cloud.points[size_t(k)], Eigen::Vector3f(0.5f * float(k % 4), 0.25f * float(k / 4),
                                                         2.f));
    }
    EXPECT_EQ(cloud.colours[size_t(k)], ReferenceColour(k % 10));
  }
  PointCloudRequirements skip_missing;
  skip_missing.finite_points = false;
  EXPECT_NO_THROW(CheckPointCloud(cloud, "organized", skip_missing));
}

TEST(PointCloudIoPcdTest, OrganizedAsciiOldHeaderAndIntegerRgb) {
  // 0.6-style: no VERSION, COUNT or VIEWPOINT line; POINTS defaults to WIDTH x HEIGHT.
  const PointCloud cloud = ParseString(
      ParsePcd,
      "# comment\nFIELDS x y z rgb\nSIZE 4 4 8 4\nTYPE F F F U\nWIDTH 2\nHEIGHT 2\nDATA ascii\n"
      "1 2 3 16711680\n\nnan nan nan 65280\n-1 -2 -3 255\n4 5 6 4294967295\n");
  ASSERT_EQ(cloud.size(), 4u);
  EXPECT_EQ(cloud.width, 2);
  EXPECT_EQ(cloud.height, 2);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(1.f, 2.f, 3.f));
  EXPECT_TRUE(std::isnan(cloud.points[1].z()));
  EXPECT_EQ(cloud.colours[0], Eigen::Vector3f(1.f, 0.f, 0.f));
  EXPECT_EQ(cloud.colours[1], Eigen::Vector3f(0.f, 1.f, 0.f));
  EXPECT_EQ(cloud.colours[2], Eigen::Vector3f(0.f, 0.f, 1.f));
  EXPECT_EQ(cloud.colours[3], Eigen::Vector3f(1.f, 1.f, 1.f));  // alpha byte ignored
}

// binary_compressed as PCL writes it: the same organized 2x2 cloud (x y z, a 3-byte padding
// field, packed rgb; one NaN point) as binary records and as LZF-compressed fields one after
// the other read the same.
std::string CompressedPcdHeader() {
  return "VERSION 0.7\nFIELDS x y z _ rgb\nSIZE 4 4 4 1 4\nTYPE F F F U U\nCOUNT 1 1 1 3 1\n"
         "WIDTH 2\nHEIGHT 2\nPOINTS 4\n";
}

struct CompressedPcdBody {
  std::string binary_records;  // interleaved, for DATA binary
  std::string raw_fields;      // x x x x y y y y ..., what LZF compresses
};

CompressedPcdBody TwoByTwoBody() {
  const float xyz[4][3] = {{1, 2, 3}, {NAN, NAN, NAN}, {-1, -2, -3}, {4, 5, 6}};
  const uint32_t rgb[4] = {0xff0000u, 0x00ff00u, 0x0000ffu, 0x102030u};
  CompressedPcdBody body;
  auto bytes = [](const void* p, size_t n) { return std::string(static_cast<const char*>(p), n); };
  for (int i = 0; i < 4; ++i) {
    body.binary_records += bytes(xyz[i], 12) + std::string("\x07\x08\x09", 3) + bytes(&rgb[i], 4);
  }
  for (int f = 0; f < 3; ++f) {
    for (int i = 0; i < 4; ++i) body.raw_fields += bytes(&xyz[i][f], 4);
  }
  for (int i = 0; i < 4; ++i) body.raw_fields += std::string("\x07\x08\x09", 3);
  for (int i = 0; i < 4; ++i) body.raw_fields += bytes(&rgb[i], 4);
  return body;
}

std::string Lzf(const std::string& raw) {
  std::string out(raw.size() + 64, '\0');
  const unsigned int n =
      lzf_compress(raw.data(), unsigned(raw.size()), out.data(), unsigned(out.size()));
  EXPECT_GT(n, 0u);
  out.resize(n);
  return out;
}

std::string U32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

TEST(PointCloudIoPcdTest, BinaryCompressedReadsAsBinary) {
  const CompressedPcdBody body = TwoByTwoBody();
  const PointCloud binary =
      ParseString(ParsePcd, CompressedPcdHeader() + "DATA binary\n" + body.binary_records);
  const std::string packed = Lzf(body.raw_fields);
  const PointCloud compressed = ParseString(
      ParsePcd, CompressedPcdHeader() + "DATA binary_compressed\n" + U32(uint32_t(packed.size())) +
                    U32(uint32_t(body.raw_fields.size())) + packed);
  ASSERT_EQ(compressed.size(), 4u);
  EXPECT_EQ(compressed.width, 2);
  EXPECT_EQ(compressed.height, 2);
  for (size_t i = 0; i < 4; ++i) {
    SCOPED_TRACE(i);
    if (i == 1) {
      EXPECT_TRUE(compressed.points[i].array().isNaN().all());
    } else {
      EXPECT_EQ(compressed.points[i], binary.points[i]);
    }
    EXPECT_EQ(compressed.colours[i], binary.colours[i]);
  }
  EXPECT_EQ(compressed.points[3], Eigen::Vector3f(4, 5, 6));
  EXPECT_EQ(compressed.colours[0], Eigen::Vector3f(1, 0, 0));
}

TEST(PointCloudIoPcdTest, BinaryCompressedBadBodiesAreNamed) {
  const CompressedPcdBody body = TwoByTwoBody();
  const std::string packed = Lzf(body.raw_fields);
  const std::string head = CompressedPcdHeader() + "DATA binary_compressed\n";
  const uint32_t raw = uint32_t(body.raw_fields.size()), size = uint32_t(packed.size());
  struct Case {
    const char* what;
    std::string text;
    const char* message;
  };
  std::string corrupt = packed;
  corrupt[0] = char(0xe0);  // a back reference before any output
  const Case cases[] = {
      {"no size header", head + "\x10\0", "shorter than its 8-byte size header"},
      {"block past the end", head + U32(size + 1) + U32(raw) + packed, "bytes, but only"},
      {"raw size", head + U32(size) + U32(raw + 4) + packed, "is not POINTS 4 x 19 bytes"},
      {"corrupt", head + U32(size) + U32(raw) + corrupt, "is not LZF data of 76 bytes"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const Error error = ErrorOf([&] { ParseString(ParsePcd, c.text); });
    EXPECT_EQ(error.category(), Error::Category::kInvalidArgument);
    EXPECT_THAT(error.what(), HasSubstr(c.message));
  }
  // A raw size no LZF block of this length can expand to is refused before it is allocated.
  const std::string huge_header =
      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000\nHEIGHT 100\nDATA binary_compressed\n";
  const Error huge = ErrorOf([&] {
    ParseString(ParsePcd, huge_header + U32(4) + U32(120000000) + std::string("\0\0\0\0", 4));
  });
  EXPECT_THAT(huge.what(), HasSubstr("more than LZF can expand 4 bytes to"));
  // A broken header is still reported as such.
  const Error broken = ErrorOf([] {
    ParseString(ParsePcd, "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 3\nDATA binary_compressed\n");
  });
  EXPECT_EQ(broken.category(), Error::Category::kInvalidArgument);
  EXPECT_THAT(broken.what(), HasSubstr("line 1: FIELDS has no 'z'"));
}

TEST(PointCloudIoKittiTest, FixtureAndEmptyFile) {
  ExpectReferenceCloud(ReadKittiBin(FixturePath("cloud.bin")), {false, false, true});
  const PointCloud empty = ParseKittiBin(nullptr, 0, "empty.bin");
  EXPECT_TRUE(empty.empty());
  EXPECT_FALSE(empty.has_intensities());
}

TEST(PointCloudIoXyzTest, ThreeColumnsWithCommentsAndBlankLines) {
  ExpectReferenceCloud(ReadXyz(FixturePath("cloud3.xyz")), {false, false, false});
}

TEST(PointCloudIoXyzTest, SixColumnsAreNormalsCrLfAndTabs) {
  ExpectReferenceCloud(ReadXyz(FixturePath("cloud6.txt")), {true, false, false});
}

TEST(PointCloudIoXyzTest, PtsCountLineAndSevenColumnsTakeXyzOnly) {
  ExpectReferenceCloud(ReadXyz(FixturePath("cloud7.pts")), {false, false, false});
  const PointCloud four = ParseString(ParseXyz, "1,2,3,9\n4, 5, 6, 9\n");
  ASSERT_EQ(four.size(), 2u);
  EXPECT_EQ(four.points[1], Eigen::Vector3f(4.f, 5.f, 6.f));
  EXPECT_FALSE(four.has_normals());
}

TEST(PointCloudIoFileTest, ReadPointCloudChoosesTheReaderByExtension) {
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud_binary_le.ply")), {true, true, true});
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud_ascii.pcd")), {true, true, true});
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud.bin")), {false, false, true});
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud3.xyz")), {false, false, false});
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud6.txt")), {true, false, false});
  ExpectReferenceCloud(ReadPointCloud(FixturePath("cloud7.pts")), {false, false, false});
  const std::string upper = TempPath("CLOUD.PLY");
  WritePly(upper, ReadPly(FixturePath("cloud_ascii.ply")));
  ExpectReferenceCloud(ReadPointCloud(upper), {true, true, true});

  const Error unknown = ErrorOf([] { ReadPointCloud("scans/mesh.obj"); });
  EXPECT_EQ(unknown.category(), Error::Category::kInvalidArgument);
  EXPECT_THAT(unknown.what(), HasSubstr("'scans/mesh.obj'"));
  EXPECT_THAT(unknown.what(), HasSubstr("'.obj'"));
  EXPECT_THAT(unknown.what(), HasSubstr("supported: .ply, .pcd, .bin (KITTI), .xyz, .txt, .pts"));
  EXPECT_THAT(ErrorOf([] { ReadPointCloud("scans.v2/cloud"); }).what(),
              HasSubstr("no extension"));
}

TEST(PointCloudIoFileTest, MissingOrUnreadableFilesAreIoErrorsNamingThePath) {
  const std::string missing = TempPath("does_not_exist.ply");
  for (const auto& read : std::vector<std::function<PointCloud(const std::string&)>>{
           ReadPly, ReadPcd, ReadKittiBin, ReadXyz, ReadPointCloud}) {
    const Error error = ErrorOf([&] { read(missing); });
    EXPECT_EQ(error.category(), Error::Category::kIo);
    EXPECT_THAT(error.what(), HasSubstr("'" + missing + "'"));
    EXPECT_THAT(error.what(), HasSubstr(std::strerror(ENOENT)));
  }
  const std::string folder = TempPath("folder.ply");
  mkdir(folder.c_str(), 0700);
  const Error directory = ErrorOf([&] { ReadPly(folder); });
  EXPECT_EQ(directory.category(), Error::Category::kIo);
  EXPECT_THAT(directory.what(), HasSubstr("'" + folder + "'"));
  EXPECT_THAT(directory.what(), HasSubstr(std::strerror(EISDIR)));

  const std::string unwritable = TempPath("no_such_folder/out.ply");
  const Error write = ErrorOf([&] { WritePly(unwritable, MakePointCloud({{1.f, 2.f, 3.f}})); });
  EXPECT_EQ(write.category(), Error::Category::kIo);
  EXPECT_THAT(write.what(), HasSubstr("'" + unwritable + "'"));
}

// --- Writer round trips

class PointCloudIoRoundTripTest : public ::testing::TestWithParam<PlyEncoding> {};

bool SameFloat(float a, float b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::memcmp(&a, &b, sizeof(a)) == 0;  // also tells -0 from +0
}

void ExpectSameVectors(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b,
                       const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(SameFloat(a[i][k], b[i][k]))
          << what << " " << i << "[" << k << "]: " << a[i][k] << " vs " << b[i][k];
    }
  }
}

TEST_P(PointCloudIoRoundTripTest, EveryAttributeReadsBackBitForBit) {
  PointCloud cloud;
  const float kInf = std::numeric_limits<float>::infinity();
  const float kNaN = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> specials = {
      {kNaN, kNaN, kNaN}, {kInf, -kInf, -0.f}, {std::numeric_limits<float>::max(),
      std::numeric_limits<float>::denorm_min(), -std::numeric_limits<float>::min()},
      {0.1f, 1.f / 3.f, 123456.789f}};
  for (int i = 0; i < 10; ++i) {
    cloud.points.push_back(ReferencePoint(i));
    cloud.normals.push_back(ReferenceNormal(i));
    cloud.colours.push_back(ReferenceColour(i));
    cloud.intensities.push_back(ReferenceIntensity(i) * 1e-3f);
  }
  for (const Eigen::Vector3f& p : specials) {
    cloud.points.push_back(p);
    cloud.normals.push_back(Eigen::Vector3f(0.f, 0.f, 0.f));
    cloud.colours.push_back(Eigen::Vector3f(1.f, 0.f, 128.f / 255.f));
    cloud.intensities.push_back(-7.25e-20f);
  }
  cloud.width = int(cloud.points.size());
  const std::string path = TempPath("round_trip_" + std::to_string(int(GetParam())) + ".ply");
  WritePly(path, cloud, GetParam());
  const PointCloud back = ReadPly(path);
  EXPECT_EQ(back.width, cloud.width);
  EXPECT_EQ(back.height, 1);
  ExpectSameVectors(back.points, cloud.points, "point");
  ExpectSameVectors(back.normals, cloud.normals, "normal");
  ExpectSameVectors(back.colours, cloud.colours, "colour");
  ASSERT_EQ(back.intensities.size(), cloud.intensities.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_TRUE(SameFloat(back.intensities[i], cloud.intensities[i])) << i;
  }
}

TEST_P(PointCloudIoRoundTripTest, PointsOnlyOrganizedAndEmptyClouds) {
  PointCloud organized;
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 2; ++u) organized.points.emplace_back(float(u), float(v), 1.f);
  }
  organized.width = 2;
  organized.height = 3;
  const std::vector<uint8_t> bytes = EncodePly(organized, GetParam());
  const PointCloud back = ParsePly(bytes.data(), bytes.size(), "encoded");
  EXPECT_FALSE(back.has_normals() || back.has_colours() || back.has_intensities());
  EXPECT_EQ(back.width, 6);  // a PLY has no grid: raster order, unorganized
  EXPECT_EQ(back.height, 1);
  ExpectSameVectors(back.points, organized.points, "point");

  const std::vector<uint8_t> empty = EncodePly(PointCloud(), GetParam());
  EXPECT_TRUE(ParsePly(empty.data(), empty.size(), "empty").empty());
}

TEST_P(PointCloudIoRoundTripTest, BrokenCloudsAreRefusedBeforeWriting) {
  PointCloud cloud = MakePointCloud({{1.f, 2.f, 3.f}, {4.f, 5.f, 6.f}});
  cloud.normals.resize(1);
  const std::string path = TempPath("refused.ply");
  const Error sizes = ErrorOf([&] { WritePly(path, cloud, GetParam()); });
  EXPECT_EQ(sizes.category(), Error::Category::kInvalidArgument);
  EXPECT_THAT(sizes.what(), HasSubstr("normals holds 1 entries for 2 points"));
  EXPECT_FALSE(Exists(path));
  cloud.normals.clear();
  cloud.colours = {{0.f, 0.f, 0.f}, {0.f, 1.5f, 0.f}};
  EXPECT_THAT(ErrorOf([&] { EncodePly(cloud, GetParam()); }).what(),
              HasSubstr("colour 1 is outside [0, 1]"));
}

INSTANTIATE_TEST_SUITE_P(PointCloudIo, PointCloudIoRoundTripTest,
                         ::testing::Values(PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                           PlyEncoding::kBinaryBigEndian),
                         [](const ::testing::TestParamInfo<PlyEncoding>& info) {
                           switch (info.param) {
                             case PlyEncoding::kAscii: return std::string("Ascii");
                             case PlyEncoding::kBinaryLittleEndian: return std::string("LE");
                             case PlyEncoding::kBinaryBigEndian: return std::string("BE");
                           }
                           return std::string("Unknown");
                         });

// --- Malformed inputs: each must name where it went wrong

struct Malformed {
  const char* label;
  Parser parse;
  std::string bytes;
  std::vector<std::string> expected;  // substrings of the message
};

std::string Floats(std::initializer_list<float> values) {
  std::string out;
  for (const float v : values) out.append(reinterpret_cast<const char*>(&v), sizeof(v));
  return out;
}

const char kPlyXyz[] =
    "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
    "property float z\nend_header\n";  // 7 header lines, 106 bytes
const char kPlyXyzBinary[] =
    "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
    "property float y\nproperty float z\nend_header\n";  // 115 bytes
const char kPcdXyz[] =
    "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\n"
    "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n";  // 10 lines, DATA on line 11

std::vector<Malformed> MalformedInputs() {
  const std::string ply = kPlyXyz;
  const std::string plyb = kPlyXyzBinary;
  const std::string pcd = kPcdXyz;
  const std::string pcd_binary = pcd + "DATA binary\n";  // 133 bytes
  return {
      {"ply magic", ParsePly, "plx\nformat ascii 1.0\n", {"line 1: expected the magic line 'ply'"}},
      {"ply empty", ParsePly, "", {"line 1: empty file"}},
      {"ply keyword", ParsePly, "ply\nformat ascii 1.0\nelemnt vertex 1\n",
       {"line 3: unknown header keyword 'elemnt'"}},
      {"ply format", ParsePly, "ply\nformat binary 1.0\n", {"line 2: unknown format 'binary'"}},
      {"ply version", ParsePly, "ply\nformat ascii 2.0\n", {"line 2: expected 'format"}},
      {"ply type", ParsePly, "ply\nformat ascii 1.0\nelement vertex 1\nproperty flaot x\n",
       {"line 4: unknown property type 'flaot'"}},
      {"ply list count type", ParsePly,
       "ply\nformat ascii 1.0\nelement face 1\nproperty list float int v\n",
       {"line 4: list count type 'float' is not an integer type"}},
      {"ply property first", ParsePly, "ply\nformat ascii 1.0\nproperty float x\n",
       {"line 3: property before any 'element' line"}},
      {"ply count", ParsePly, "ply\nformat ascii 1.0\nelement vertex -3\n",
       {"line 3: element 'vertex' count '-3' is not a non-negative integer"}},
      {"ply no end_header", ParsePly, "ply\nformat ascii 1.0\nelement vertex 0\n",
       {"line 3: file ends before 'end_header'"}},
      {"ply no format", ParsePly, "ply\nelement vertex 0\nend_header\n",
       {"line 3: no 'format' line"}},
      {"ply no vertex", ParsePly, "ply\nformat ascii 1.0\nelement face 0\nend_header\n",
       {"line 4: no 'element vertex'"}},
      {"ply missing z", ParsePly,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "end_header\n1 2\n",
       {"line 3: element vertex has no property 'z'"}},
      {"ply x twice", ParsePly,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property float z\nproperty double x\nend_header\n1 2 3 4\n",
       {"line 7: second vertex property 'x' (first on line 4)"}},
      {"ply partial normals", ParsePly,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property float z\nproperty float nx\nend_header\n1 2 3 4\n",
       {"line 3: element vertex has only 1 of the 3 normal"}},
      {"ply ascii too few values", ParsePly, ply + "1 2 3\n4.0 5.0\n",
       {"line 9: vertex 1 ends after 2 values; property 'z' (line 6) has none"}},
      {"ply ascii too many values", ParsePly, ply + "1 2 3 4\n4 5 6\n",
       {"line 8: vertex 0 has 4 values; its properties take 3"}},
      {"ply ascii not a number", ParsePly, ply + "1 2 3\n4 abc 6\n",
       {"line 9: expected a number, found 'abc'"}},
      {"ply ascii out of range", ParsePly, ply + "1 2 3\n4 1e999 6\n",
       {"line 9: '1e999' is out of range"}},
      {"ply ascii truncated", ParsePly, ply + "1.00 2.00 3.00\n",
       {"line 8: file ends after 1 of the 2"}},
      {"ply ascii absurd count", ParsePly,
       "ply\nformat ascii 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\n"
       "property float z\nend_header\n1 2 3\n",
       {"line 3: element vertex declares 1000000 vertices", "can hold at most 1"}},
      {"ply ascii skipped element truncated", ParsePly,
       "ply\nformat ascii 1.0\nelement camera 3\nproperty float f\nelement vertex 1\n"
       "property float x\nproperty float y\nproperty float z\nend_header\n500\n",
       {"line 10: file ends after 1 of the 3 'camera' elements"}},
      {"ply ascii list too long", ParsePly,
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
       "property float z\nproperty list uchar int idx\nend_header\n1 2 3 5 1 2\n",
       {"line 9: list 'idx' of vertex 0 declares 5 items, the line holds 2 more values"}},
      {"ply binary truncated", ParsePly, plyb + Floats({1, 2, 3, 4, 5}),
       {"byte 115: expected 24 bytes of vertex data for 2 vertices at byte 115, file ends at "
        "byte 135"}},
      {"ply binary absurd count", ParsePly,
       "ply\nformat binary_big_endian 1.0\nelement vertex 2000000000\nproperty double x\n"
       "property double y\nproperty double z\nend_header\n" + Floats({1, 2, 3}),
       {"byte 124: expected 48000000000 bytes of vertex data", "file ends at byte 136"}},
      {"ply binary too many vertices", ParsePly,
       "ply\nformat binary_big_endian 1.0\nelement vertex 4000000000\nproperty float x\n"
       "property float y\nproperty float z\nend_header\n",
       {"line 3: element vertex count 4000000000 exceeds the supported 2147483647"}},
      {"ply binary list truncated", ParsePly,
       "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
       "property float y\nproperty float z\nproperty list uchar int idx\nend_header\n" +
           Floats({1, 2, 3}) + "\xc8" + Floats({0, 0}),
       {"byte 156: expected 800 bytes of list 'idx' of 'vertex' 0 at byte 156, file ends at "
        "byte 164"}},
      {"ply binary negative list length", ParsePly,
       "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char int idx\n"
       "element vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
       "\xff",
       {"byte 157: negative list length for 'idx' in 'face' 0"}},
      {"ply binary skipped element truncated", ParsePly,
       "ply\nformat binary_little_endian 1.0\nelement camera 2\nproperty double f\n"
       "element vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n"
       "12345678",
       {"byte 150: expected 16 bytes of 'camera' data at byte 150, file ends at byte 158"}},

      {"pcd keyword", ParsePcd, "VERSION 0.7\nFEILDS x y z\n",
       {"line 2: unknown header keyword 'FEILDS'"}},
      {"pcd no DATA", ParsePcd, pcd, {"line 10: file ends before the DATA line"}},
      {"pcd size count", ParsePcd, "FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n",
       {"line 2: SIZE has 2 entries for the 3 FIELDS on line 1"}},
      {"pcd no TYPE", ParsePcd, "FIELDS x y z\nSIZE 4 4 4\nWIDTH 1\nDATA ascii\n",
       {"line 4: no TYPE line before DATA"}},
      {"pcd type letter", ParsePcd,
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F Q F\nWIDTH 1\nDATA ascii\n1 2 3\n",
       {"line 3: TYPE 'Q' of field 'y' (expected I, U or F)"}},
      {"pcd float size", ParsePcd,
       "FIELDS x y z\nSIZE 4 2 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
       {"line 2: field 'y' has SIZE 2 and TYPE F"}},
      {"pcd points", ParsePcd,
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 3\nHEIGHT 2\nPOINTS 5\nDATA ascii\n",
       {"line 6: POINTS 5 does not match WIDTH x HEIGHT = 3 x 2"}},
      {"pcd missing z", ParsePcd,
       "FIELDS x y intensity\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n1 2 3\n",
       {"line 1: FIELDS has no 'z'"}},
      {"pcd twice", ParsePcd, "WIDTH 1\nFIELDS x y z\nWIDTH 2\n",
       {"line 3: second WIDTH line (first on line 1)"}},
      {"pcd ascii count", ParsePcd, pcd + "DATA ascii\n1 2 3\n4 5\n7 8 9.0\n",
       {"line 13: point 1 has 2 values; FIELDS / COUNT declare 3"}},
      {"pcd ascii not a number", ParsePcd, pcd + "DATA ascii\n1 2 3\n4 5 6\n7 8 x9\n",
       {"line 14: expected a number, found 'x9'"}},
      {"pcd ascii truncated", ParsePcd, pcd + "DATA ascii\n1.000 2.000 3.000\n",
       {"line 12: file ends after 1 of the POINTS 3 point lines"}},
      {"pcd ascii extra", ParsePcd, pcd + "DATA ascii\n1 2 3\n4 5 6\n7 8 9\n1 1 1\n",
       {"line 15: more point lines than POINTS 3"}},
      {"pcd ascii packed colour", ParsePcd,
       "FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nWIDTH 1\nDATA ascii\n1 2 3 red\n",
       {"line 6: packed colour 'red' of field 'rgb' is not a 32-bit integer"}},
      {"pcd binary truncated", ParsePcd, pcd_binary + Floats({1, 2, 3, 4, 5, 6, 7}),
       {"byte 133: expected 36 bytes of point data (3 points) at byte 133, file ends at byte "
        "161"}},
      {"pcd binary absurd count", ParsePcd,
       "FIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nWIDTH 100000000\nDATA binary\n" + Floats({1, 2}),
       {"expected 2400000000 bytes of point data (100000000 points) at byte 63"}},
      {"pcd too many points", ParsePcd,
       "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 100000\nHEIGHT 100000\nDATA binary\n",
       {"line 4: WIDTH x HEIGHT = 100000 x 100000 exceeds the supported"}},

      {"kitti size", ParseKittiBin, Floats({1, 2, 3, 4, 5}),
       {"byte 16: size 20 bytes is not a multiple of 16"}},

      {"xyz columns", ParseXyz, "# header\n1 2 3\n4 5\n",
       {"line 3: 2 columns, but line 2 has 3"}},
      {"xyz too few columns", ParseXyz, "\n1 2\n", {"line 2: 2 columns; expected at least 3"}},
      {"xyz not a number", ParseXyz, "1 2 3\n4 y 6\n",
       {"line 2: column 2: expected a number, found 'y'"}},
      {"xyz out of range", ParseXyz, "1 2 3\n4 5 -1e400\n", {"line 2: column 3: '-1e400' is"}},
      {"xyz pts count", ParseXyz, "5\n1 2 3\n4 5 6\n",
       {"line 1: PTS point count 5, but the file holds 2 point lines"}},
  };
}

TEST(PointCloudIoMalformedTest, EachErrorNamesTheLineOrByteAndWhatWasExpected) {
  for (const Malformed& input : MalformedInputs()) {
    SCOPED_TRACE(input.label);
    const Error error = ErrorOf([&] { ParseString(input.parse, input.bytes); });
    EXPECT_EQ(error.category(), Error::Category::kInvalidArgument) << error.what();
    EXPECT_THAT(error.what(), HasSubstr("'test input'"));
    for (const std::string& expected : input.expected) {
      EXPECT_THAT(error.what(), HasSubstr(expected));
    }
  }
}

// Every proper prefix of every fixture is either an Error or a cloud as long as the whole file's
// (the count is in the header; XYZ and KITTI have none: then no longer), never a crash or an
// out-of-bounds read (the ASan build of this test and the fuzzers check that).
TEST(PointCloudIoMalformedTest, EveryTruncationOfTheFixturesIsAnErrorOrTheWholeCloud) {
  struct File {
    const char* name;
    Parser parse;
    bool declares_count;
  };
  const File files[] = {
      {"cloud_ascii.ply", ParsePly, true}, {"cloud_binary_le.ply", ParsePly, true},
      {"cloud_binary_be.ply", ParsePly, true}, {"cloud_ascii.pcd", ParsePcd, true},
      {"cloud_binary.pcd", ParsePcd, true}, {"organized_nan.pcd", ParsePcd, true},
      {"cloud.bin", ParseKittiBin, false}, {"cloud3.xyz", ParseXyz, false},
      {"cloud7.pts", ParseXyz, false}};
  for (const File& file : files) {
    SCOPED_TRACE(file.name);
    const std::vector<uint8_t> bytes = FileBytes(FixturePath(file.name));
    ASSERT_FALSE(bytes.empty());
    const PointCloud whole = file.parse(bytes.data(), bytes.size(), file.name);
    size_t errors = 0;
    for (size_t cut = 0; cut < bytes.size(); ++cut) {
      // A copy of exactly `cut` bytes, so that ASan sees any read past the end.
      const std::vector<uint8_t> prefix(bytes.begin(), bytes.begin() + long(cut));
      try {
        const PointCloud cloud = file.parse(prefix.data(), prefix.size(), file.name);
        if (file.declares_count) {
          EXPECT_EQ(cloud.size(), whole.size()) << "cut at byte " << cut;
        } else {
          EXPECT_LE(cloud.size(), whole.size()) << "cut at byte " << cut;
        }
        EXPECT_EQ(size_t(cloud.width) * size_t(cloud.height), cloud.size());
      } catch (const Error& error) {
        ++errors;
        EXPECT_EQ(error.category(), Error::Category::kInvalidArgument) << error.what();
      }
    }
    EXPECT_GT(errors, 0u);
  }
}

// --- Real files (../shared/data), skipped without them

TEST(PointCloudIoRealDataTest, StanfordBunnyAsciiPlyWithRangeGrid) {
  const std::string path = SharedDataPath("stanford_bunny_scans/bun000.ply");
  if (!Exists(path)) GTEST_SKIP() << path << " is not here (set VKSLAM_SHARED_DATA)";
  const PointCloud cloud = ReadPly(path);
  ASSERT_EQ(cloud.size(), 40256u);
  EXPECT_FALSE(cloud.has_normals() || cloud.has_colours() || cloud.has_intensities());
  EXPECT_NO_THROW(CheckPointCloud(cloud, "bun000"));
  // The first vertex line, parsed independently.
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
  }
  std::getline(in, line);
  float x = 0.f, y = 0.f, z = 0.f;
  ASSERT_EQ(std::sscanf(line.c_str(), "%f %f %f", &x, &y, &z), 3) << line;
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(x, y, z));
}

TEST(PointCloudIoRealDataTest, VelodyneBinaryPcdPair) {
  for (const auto& [name, count] : {std::pair<const char*, size_t>{"251370668.pcd", 69088},
                                    std::pair<const char*, size_t>{"251371071.pcd", 69792}}) {
    const std::string path = SharedDataPath(std::string("fast_gicp_velodyne_pair/") + name);
    if (!Exists(path)) GTEST_SKIP() << path << " is not here (set VKSLAM_SHARED_DATA)";
    const PointCloud cloud = ReadPcd(path);
    ASSERT_EQ(cloud.size(), count);
    EXPECT_EQ(cloud.width, int(count));
    EXPECT_EQ(cloud.height, 1);
    ASSERT_TRUE(cloud.has_intensities());
    EXPECT_FALSE(cloud.has_normals() || cloud.has_colours());
    // The last record is the file's last 16 bytes.
    const std::vector<uint8_t> bytes = FileBytes(path);
    float last[4];
    std::memcpy(last, bytes.data() + bytes.size() - 16, 16);
    EXPECT_EQ(cloud.points.back(), Eigen::Vector3f(last[0], last[1], last[2]));
    EXPECT_EQ(cloud.intensities.back(), last[3]);
    PointCloudRequirements any;
    any.finite_points = false;
    EXPECT_NO_THROW(CheckPointCloud(cloud, name, any));
  }
}

TEST(PointCloudIoRealDataTest, PclTestClouds) {
  const std::string folder = SharedDataPath("pcl_test_clouds");
  if (!Exists(folder + "/bun0.pcd")) GTEST_SKIP() << folder << " is not here";
  const PointCloud bun0 = ReadPcd(folder + "/bun0.pcd");  // ascii, normals + curvature
  ASSERT_EQ(bun0.size(), 397u);
  ASSERT_TRUE(bun0.has_normals());
  EXPECT_EQ(bun0.points[0], Eigen::Vector3f(0.0054215998f, 0.11349f, 0.040748999f));
  EXPECT_EQ(bun0.normals[0], Eigen::Vector3f(-0.16884723f, -0.45159745f, -0.87609947f));
  EXPECT_NO_THROW(CheckPointCloud(bun0, "bun0", {1, true, true}));
  const PointCloud bun4 = ReadPcd(folder + "/bun4.pcd");  // "VERSION .5"
  ASSERT_EQ(bun4.size(), 361u);
  EXPECT_EQ(bun4.points[0], Eigen::Vector3f(0.053026f, 0.11349f, 0.077131f));
  // binary_compressed, organized 640x480 x y z rgba; its README counts 209280 valid points.
  const PointCloud table = ReadPcd(folder + "/table_scene_mug_stereo_textured.pcd");
  EXPECT_EQ(table.width, 640);
  EXPECT_EQ(table.height, 480);
  ASSERT_TRUE(table.has_colours());
  size_t finite = 0;
  for (const Eigen::Vector3f& p : table.points) finite += p.allFinite() ? 1 : 0;
  EXPECT_EQ(finite, 209280u);
}


TEST(PointCloudIoFileTest, ADirectoryIsNamedAsOneByEveryReader) {
  const std::string folder = TempPath("folder_cloud.xyz");
  mkdir(folder.c_str(), 0700);
  const std::vector<std::pair<const char*, std::function<PointCloud(const std::string&)>>>
      readers = {{"PLY file", ReadPly},         {"PCD file", ReadPcd},
                 {"KITTI bin file", ReadKittiBin}, {"XYZ file", ReadXyz},
                 {"XYZ file", ReadPointCloud}};
  for (const auto& [what, read] : readers) {
    const Error error = ErrorOf([&] { read(folder); });
    EXPECT_EQ(error.category(), Error::Category::kIo);
    EXPECT_THAT(error.what(), HasSubstr(std::string(what) + " '" + folder + "' is a directory"));
  }
  rmdir(folder.c_str());
}

TEST(PointCloudIoXyzTest, AColumnHeaderFirstLineIsSkipped) {
  const PointCloud cloud = ParseString(ParseXyz, "x y z\n1 2 3\n4 5 6\n");
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.points[0], Eigen::Vector3f(1.f, 2.f, 3.f));
  // After blank and comment lines, with commas, and with six columns.
  const PointCloud six = ParseString(ParseXyz, "# exported\n\nX,Y,Z,Nx,Ny,Nz\n1,2,3,0,0,1\n");
  ASSERT_EQ(six.size(), 1u);
  EXPECT_TRUE(six.has_normals());
  // Only one header line, and only one without any number.
  const Error second = ErrorOf([] { ParseString(ParseXyz, "x y z\nx y z\n1 2 3\n"); });
  EXPECT_THAT(second.what(), HasSubstr("line 2: column 1: expected a number, found 'x'"));
  const Error mixed = ErrorOf([] { ParseString(ParseXyz, "1 y 3\n4 5 6\n"); });
  EXPECT_THAT(mixed.what(), HasSubstr("line 1: column 2: expected a number, found 'y'"));
  const Error only_header = ErrorOf([] { ParseString(ParseXyz, "x y\n1 2\n"); });
  EXPECT_THAT(only_header.what(), HasSubstr("line 2: 2 columns; expected at least 3"));
  EXPECT_EQ(ParseString(ParseXyz, "x y z\n").size(), 0u);
}

TEST(PointCloudIoPlyTest, NormalMapWriterSharesEncodePlysLayout) {
  // WritePlyWithNormals = EncodePly's encoder with "curvature" for "intensity" and its own
  // comment: the bytes after the header are those of the equivalent cloud.
  NormalMap map;
  map.width = 3;
  map.height = 2;
  for (int i = 0; i < 6; ++i) {
    map.points.emplace_back(0.1f * float(i), -0.2f * float(i), 1.f + float(i), 1.f);
    map.normals.emplace_back(0.f, 0.6f, -0.8f, 0.01f * float(i));
    map.valid.push_back(i % 2 == 0 ? 1 : 0);
  }
  const std::string path = TempPath("normals.ply");
  WritePlyWithNormals(path, map);
  PointCloud cloud;
  for (int i = 0; i < 6; i += 2) {
    cloud.points.push_back(map.points[size_t(i)].head<3>());
    cloud.normals.push_back(map.normals[size_t(i)].head<3>());
    cloud.intensities.push_back(map.normals[size_t(i)].w());
  }
  cloud.width = 3;
  cloud.height = 1;
  const std::vector<uint8_t> expected = EncodePly(cloud);
  const std::vector<uint8_t> written = FileBytes(path);
  const std::string header =
      "ply\nformat binary_little_endian 1.0\n"
      "comment vkslam normals: camera frame (x right, y down, z forward), metres\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\nproperty float curvature\n"
      "end_header\n";
  ASSERT_EQ(written.size(), header.size() + 3 * 7 * sizeof(float));
  EXPECT_EQ(std::string(written.begin(), written.begin() + long(header.size())), header);
  const size_t body = 3 * 7 * sizeof(float);
  EXPECT_TRUE(std::equal(written.end() - long(body), written.end(), expected.end() - long(body)));
  // No valid pixel: still all seven properties, zero vertices.
  std::fill(map.valid.begin(), map.valid.end(), 0);
  WritePlyWithNormals(path, map);
  const std::vector<uint8_t> empty = FileBytes(path);
  std::string zero = header;
  zero.replace(zero.find("vertex 3"), 8, "vertex 0");
  EXPECT_EQ(std::string(empty.begin(), empty.end()), zero);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace vkslam
