// What the point-cloud readers and the PLY writers share (ply_io.cpp, pcd_io.cpp,
// kitti_bin_io.cpp, xyz_io.cpp): message helpers, line splitting, number parsing, byte-order
// loads and stores, the scalar types of PLY and PCD, and the cloud builder. Not installed.
#pragma once

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {
namespace internal {

using Category = Error::Category;

inline constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
inline constexpr uint64_t kMaxPoints = uint64_t(std::numeric_limits<int>::max());  // width

// ---------------------------------------------------------------------------------------------
// Messages

// A token as it may appear in a message: at most 40 characters, control and non-ASCII bytes
// escaped (fuzzed headers hold anything).
inline std::string Printable(std::string_view text) {
  constexpr size_t kMaxShown = 40;
  std::string out;
  for (size_t i = 0; i < text.size() && i < kMaxShown; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      static const char kHex[] = "0123456789abcdef";
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  if (text.size() > kMaxShown) out += "...";
  return out;
}

inline std::string Quoted(std::string_view text) { return "'" + Printable(text) + "'"; }

inline std::string Str(uint64_t value) { return std::to_string(value); }

// The start of every message: "PLY 'scan.ply'".
class Source {
 public:
  Source(const char* format, const std::string& name)
      : prefix_(std::string(format) + " '" + name + "'") {}

  [[noreturn]] void FailLine(size_t line, const std::string& what) const {
    throw Error(Category::kInvalidArgument, prefix_ + ", line " + Str(line) + ": " + what);
  }
  [[noreturn]] void FailByte(size_t byte, const std::string& what) const {
    throw Error(Category::kInvalidArgument, prefix_ + ", byte " + Str(byte) + ": " + what);
  }
  [[noreturn]] void Fail(Category category, const std::string& what) const {
    throw Error(category, prefix_ + ": " + what);
  }

 private:
  std::string prefix_;
};

// "expected 120 bytes of vertex data at byte 2179, file ends at byte 2150" (count x stride may
// exceed 64 bits in a fuzzed header: then it is spelled as a product).
inline std::string TruncatedBody(uint64_t count, uint64_t stride, const std::string& what,
                                 size_t offset, size_t size) {
  uint64_t bytes = 0;
  const std::string amount = __builtin_mul_overflow(count, stride, &bytes)
                                 ? Str(count) + " x " + Str(stride)
                                 : Str(bytes);
  return "expected " + amount + " bytes of " + what + " at byte " + Str(offset) +
         ", file ends at byte " + Str(size);
}

// ---------------------------------------------------------------------------------------------
// Text

inline bool IsBlank(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// Lines of [begin, end): '\n' ends a line, a '\r' before it is dropped.
class LineReader {
 public:
  LineReader(const char* begin, const char* end) : begin_(begin), pos_(begin), end_(end) {}

  bool Next(std::string_view* line) {
    if (pos_ == end_) return false;
    const char* newline = static_cast<const char*>(std::memchr(pos_, '\n', size_t(end_ - pos_)));
    const char* stop = newline != nullptr ? newline : end_;
    const char* last = stop;
    if (last > pos_ && last[-1] == '\r') --last;
    *line = std::string_view(pos_, size_t(last - pos_));
    pos_ = newline != nullptr ? newline + 1 : end_;
    ++line_number_;
    return true;
  }
  // 1-based number of the line Next returned last (0 before the first).
  size_t line_number() const { return line_number_; }
  // Byte offset just past the line Next returned last.
  size_t offset() const { return size_t(pos_ - begin_); }
  size_t remaining() const { return size_t(end_ - pos_); }

 private:
  const char* begin_;
  const char* pos_;
  const char* end_;
  size_t line_number_ = 0;
};

// Splits on blanks (and on commas when `commas`); runs of separators count as one.
inline void Split(std::string_view line, bool commas, std::vector<std::string_view>* tokens) {
  tokens->clear();
  size_t i = 0;
  const size_t n = line.size();
  auto separator = [&](char c) { return IsBlank(c) || (commas && c == ','); };
  while (i < n) {
    while (i < n && separator(line[i])) ++i;
    if (i == n) break;
    const size_t start = i;
    while (i < n && !separator(line[i])) ++i;
    tokens->push_back(line.substr(start, i - start));
  }
}

inline bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i]))) {
      return false;
    }
  }
  return true;
}

// from_chars takes no leading '+'; a file may write one.
inline std::string_view DropPlus(std::string_view token) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
    return token.substr(1);
  }
  return token;
}

enum class Parsed { kOk, kNotANumber, kOutOfRange };

inline float ToFloat(double value) {
  if (std::isfinite(value) && std::fabs(value) > double(std::numeric_limits<float>::max())) {
    return std::copysign(std::numeric_limits<float>::infinity(), float(value > 0 ? 1 : -1));
  }
  return static_cast<float>(value);
}

inline Parsed ParseDouble(std::string_view token, double* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  if (ec == std::errc::result_out_of_range && ptr == end) return Parsed::kOutOfRange;
  return ec == std::errc() && ptr == end ? Parsed::kOk : Parsed::kNotANumber;
}

// Correctly rounded to float; beyond float's range (but within double's) +-inf or 0.
inline Parsed ParseFloat(std::string_view token, float* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  if (ec == std::errc() && ptr == end) return Parsed::kOk;
  if (ec != std::errc::result_out_of_range || ptr != end) return Parsed::kNotANumber;
  double wide = 0.0;
  const Parsed parsed = ParseDouble(token, &wide);
  if (parsed == Parsed::kOk) *value = ToFloat(wide);
  return parsed;
}

inline bool ParseUint64(std::string_view token, uint64_t* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

inline bool ParseInt64(std::string_view token, int64_t* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

inline std::string NumberProblem(Parsed parsed, std::string_view token) {
  return parsed == Parsed::kOutOfRange ? Quoted(token) + " is out of range for a double"
                                       : "expected a number, found " + Quoted(token);
}

// ---------------------------------------------------------------------------------------------
// Binary values

template <typename Bits>
Bits ByteSwap(Bits bits) {
  if constexpr (sizeof(Bits) == 1) {
    return bits;
  } else if constexpr (sizeof(Bits) == 2) {
    return __builtin_bswap16(bits);
  } else if constexpr (sizeof(Bits) == 4) {
    return __builtin_bswap32(bits);
  } else {
    return __builtin_bswap64(bits);
  }
}

template <size_t kBytes> struct BitsOf;
template <> struct BitsOf<1> { using Type = uint8_t; };
template <> struct BitsOf<2> { using Type = uint16_t; };
template <> struct BitsOf<4> { using Type = uint32_t; };
template <> struct BitsOf<8> { using Type = uint64_t; };

template <typename T>
T Load(const uint8_t* p, bool swap) {
  using Bits = typename BitsOf<sizeof(T)>::Type;
  Bits bits;
  std::memcpy(&bits, p, sizeof(bits));
  if (swap) bits = ByteSwap(bits);
  T value;
  std::memcpy(&value, &bits, sizeof(value));
  return value;
}

template <typename T>
inline void Store(T value, bool swap, std::vector<uint8_t>* out) {
  using Bits = typename BitsOf<sizeof(T)>::Type;
  Bits bits;
  std::memcpy(&bits, &value, sizeof(bits));
  if (swap) bits = ByteSwap(bits);
  uint8_t bytes[sizeof(bits)];
  std::memcpy(bytes, &bits, sizeof(bits));
  out->insert(out->end(), bytes, bytes + sizeof(bits));
}

// The scalar types of both formats (PCD's I / U / F with SIZE 1 2 4 8 map onto these).
enum class ScalarType : uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kInt64,
                                  kUint64, kFloat32, kFloat64 };

inline size_t SizeOf(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8: case ScalarType::kUint8: return 1;
    case ScalarType::kInt16: case ScalarType::kUint16: return 2;
    case ScalarType::kInt32: case ScalarType::kUint32: case ScalarType::kFloat32: return 4;
    default: return 8;
  }
}

inline bool IsInteger(ScalarType type) {
  return type != ScalarType::kFloat32 && type != ScalarType::kFloat64;
}

// Colours stored as integers are divided by the type's largest value (uchar 255 -> 1).
inline float ColourDivisor(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8: return 127.f;
    case ScalarType::kUint8: return 255.f;
    case ScalarType::kInt16: return 32767.f;
    case ScalarType::kUint16: return 65535.f;
    case ScalarType::kInt32: return 2147483647.f;
    case ScalarType::kUint32: return 4294967295.f;
    case ScalarType::kInt64: return 9223372036854775807.f;
    case ScalarType::kUint64: return 18446744073709551615.f;
    default: return 1.f;
  }
}

inline float LoadAsFloat(const uint8_t* p, ScalarType type, bool swap) {
  switch (type) {
    case ScalarType::kInt8: return float(Load<int8_t>(p, swap));
    case ScalarType::kUint8: return float(Load<uint8_t>(p, swap));
    case ScalarType::kInt16: return float(Load<int16_t>(p, swap));
    case ScalarType::kUint16: return float(Load<uint16_t>(p, swap));
    case ScalarType::kInt32: return float(Load<int32_t>(p, swap));
    case ScalarType::kUint32: return float(Load<uint32_t>(p, swap));
    case ScalarType::kInt64: return float(Load<int64_t>(p, swap));
    case ScalarType::kUint64: return float(Load<uint64_t>(p, swap));
    case ScalarType::kFloat32: return Load<float>(p, swap);
    case ScalarType::kFloat64: return ToFloat(Load<double>(p, swap));
  }
  return 0.f;
}

// ---------------------------------------------------------------------------------------------
// What a reader takes from a point, and how the cloud is assembled.

enum Slot { kX, kY, kZ, kNx, kNy, kNz, kRed, kGreen, kBlue, kIntensity, kSlotCount };

class CloudBuilder {
 public:
  CloudBuilder(size_t count, bool normals, bool colours, bool intensities)
      : normals_(normals), colours_(colours), intensities_(intensities) {
    cloud_.points.reserve(count);
    if (normals_) cloud_.normals.reserve(count);
    if (colours_) cloud_.colours.reserve(count);
    if (intensities_) cloud_.intensities.reserve(count);
  }

  void Add(const float* v) {
    cloud_.points.emplace_back(v[kX], v[kY], v[kZ]);
    if (normals_) cloud_.normals.emplace_back(v[kNx], v[kNy], v[kNz]);
    if (colours_) cloud_.colours.emplace_back(v[kRed], v[kGreen], v[kBlue]);
    if (intensities_) cloud_.intensities.push_back(v[kIntensity]);
  }

  PointCloud Finish(int width, int height) {
    cloud_.width = width;
    cloud_.height = height;
    return std::move(cloud_);
  }

 private:
  PointCloud cloud_;
  bool normals_, colours_, intensities_;
};

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

inline void CheckData(const uint8_t* data, size_t size, const Source& source) {
  if (data == nullptr && size != 0) {
    source.Fail(Category::kInvalidArgument, "null data with size " + Str(size));
  }
}
}  // namespace internal
}  // namespace vkslam
