#include "vkslam/host/io/point_cloud_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <memory>
#include <string_view>
#include <system_error>
#include <utility>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

using Category = Error::Category;

constexpr bool kHostLittleEndian = __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__;
constexpr uint64_t kMaxPoints = uint64_t(std::numeric_limits<int>::max());  // PointCloud::width

// ---------------------------------------------------------------------------------------------
// Messages

// A token as it may appear in a message: at most 40 characters, control and non-ASCII bytes
// escaped (fuzzed headers hold anything).
std::string Printable(std::string_view text) {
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

std::string Quoted(std::string_view text) { return "'" + Printable(text) + "'"; }

std::string Str(uint64_t value) { return std::to_string(value); }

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
std::string TruncatedBody(uint64_t count, uint64_t stride, const std::string& what,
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

bool IsBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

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
void Split(std::string_view line, bool commas, std::vector<std::string_view>* tokens) {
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

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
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
std::string_view DropPlus(std::string_view token) {
  if (token.size() > 1 && token[0] == '+' && token[1] != '-' && token[1] != '+') {
    return token.substr(1);
  }
  return token;
}

enum class Parsed { kOk, kNotANumber, kOutOfRange };

float ToFloat(double value) {
  if (std::isfinite(value) && std::fabs(value) > double(std::numeric_limits<float>::max())) {
    return std::copysign(std::numeric_limits<float>::infinity(), float(value > 0 ? 1 : -1));
  }
  return static_cast<float>(value);
}

Parsed ParseDouble(std::string_view token, double* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  if (ec == std::errc::result_out_of_range && ptr == end) return Parsed::kOutOfRange;
  return ec == std::errc() && ptr == end ? Parsed::kOk : Parsed::kNotANumber;
}

// Correctly rounded to float; beyond float's range (but within double's) +-inf or 0.
Parsed ParseFloat(std::string_view token, float* value) {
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

bool ParseUint64(std::string_view token, uint64_t* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

bool ParseInt64(std::string_view token, int64_t* value) {
  token = DropPlus(token);
  const char* end = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
  return ec == std::errc() && ptr == end;
}

std::string NumberProblem(Parsed parsed, std::string_view token) {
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
void Store(T value, bool swap, std::vector<uint8_t>* out) {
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

size_t SizeOf(ScalarType type) {
  switch (type) {
    case ScalarType::kInt8: case ScalarType::kUint8: return 1;
    case ScalarType::kInt16: case ScalarType::kUint16: return 2;
    case ScalarType::kInt32: case ScalarType::kUint32: case ScalarType::kFloat32: return 4;
    default: return 8;
  }
}

bool IsInteger(ScalarType type) {
  return type != ScalarType::kFloat32 && type != ScalarType::kFloat64;
}

// Colours stored as integers are divided by the type's largest value (uchar 255 -> 1).
float ColourDivisor(ScalarType type) {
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

float LoadAsFloat(const uint8_t* p, ScalarType type, bool swap) {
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

std::string_view AsText(const uint8_t* data, size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

void CheckData(const uint8_t* data, size_t size, const Source& source) {
  if (data == nullptr && size != 0) {
    source.Fail(Category::kInvalidArgument, "null data with size " + Str(size));
  }
}

// ---------------------------------------------------------------------------------------------
// PLY

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

bool ParsePlyType(std::string_view name, ScalarType* type) {
  static const std::pair<const char*, ScalarType> kNames[] = {
      {"char", ScalarType::kInt8},     {"uchar", ScalarType::kUint8},
      {"short", ScalarType::kInt16},   {"ushort", ScalarType::kUint16},
      {"int", ScalarType::kInt32},     {"uint", ScalarType::kUint32},
      {"float", ScalarType::kFloat32}, {"double", ScalarType::kFloat64},
      {"int8", ScalarType::kInt8},     {"uint8", ScalarType::kUint8},
      {"int16", ScalarType::kInt16},   {"uint16", ScalarType::kUint16},
      {"int32", ScalarType::kInt32},   {"uint32", ScalarType::kUint32},
      {"float32", ScalarType::kFloat32}, {"float64", ScalarType::kFloat64}};
  for (const auto& [text, value] : kNames) {
    if (name == text) {
      *type = value;
      return true;
    }
  }
  return false;
}

constexpr const char* kPlyTypeList =
    "char uchar short ushort int uint float double int8 uint8 int16 uint16 int32 uint32 "
    "float32 float64";

struct PlyProperty {
  std::string name;
  bool is_list = false;
  ScalarType type = ScalarType::kFloat32;        // the value type (a list's item type)
  ScalarType count_type = ScalarType::kUint8;    // lists only
  size_t line = 0;
  int slot = -1;                                 // vertex properties the reader takes
};

struct PlyElement {
  std::string name;
  uint64_t count = 0;
  size_t line = 0;
  std::vector<PlyProperty> properties;

  bool HasLists() const {
    return std::any_of(properties.begin(), properties.end(),
                       [](const PlyProperty& p) { return p.is_list; });
  }
  // Bytes of one instance when its lists are empty.
  uint64_t MinBinaryStride() const {
    uint64_t stride = 0;
    for (const PlyProperty& p : properties) stride += SizeOf(p.is_list ? p.count_type : p.type);
    return stride;
  }
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<PlyElement> elements;
  size_t vertex = 0;            // index of the vertex element
  size_t end_header_line = 0;
};

PlyHeader ParsePlyHeader(LineReader* lines, const Source& source) {
  PlyHeader header;
  std::string_view line;
  std::vector<std::string_view> tokens;
  if (!lines->Next(&line)) source.FailLine(1, "empty file; expected the magic line 'ply'");
  Split(line, false, &tokens);
  if (tokens.size() != 1 || tokens[0] != "ply") {
    source.FailLine(1, "expected the magic line 'ply', found " + Quoted(line));
  }
  bool have_format = false;
  while (true) {
    if (!lines->Next(&line)) {
      source.FailLine(lines->line_number(), "file ends before 'end_header'");
    }
    const size_t n = lines->line_number();
    Split(line, false, &tokens);
    if (tokens.empty()) continue;
    const std::string_view keyword = tokens[0];
    if (keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      if (tokens.size() != 1) source.FailLine(n, "expected 'end_header' alone on its line");
      header.end_header_line = n;
      break;
    }
    if (keyword == "format") {
      if (have_format) source.FailLine(n, "second 'format' line");
      if (tokens.size() != 3 || tokens[2] != "1.0") {
        source.FailLine(n, "expected 'format <ascii | binary_little_endian | "
                           "binary_big_endian> 1.0', found " + Quoted(line));
      }
      if (tokens[1] == "ascii") {
        header.format = PlyFormat::kAscii;
      } else if (tokens[1] == "binary_little_endian") {
        header.format = PlyFormat::kBinaryLittleEndian;
      } else if (tokens[1] == "binary_big_endian") {
        header.format = PlyFormat::kBinaryBigEndian;
      } else {
        source.FailLine(n, "unknown format " + Quoted(tokens[1]) +
                               " (expected ascii, binary_little_endian or binary_big_endian)");
      }
      have_format = true;
    } else if (keyword == "element") {
      PlyElement element;
      if (tokens.size() != 3) {
        source.FailLine(n, "expected 'element <name> <count>', found " + Quoted(line));
      }
      if (!ParseUint64(tokens[2], &element.count)) {
        source.FailLine(n, "element " + Quoted(tokens[1]) + " count " + Quoted(tokens[2]) +
                               " is not a non-negative integer");
      }
      element.name = std::string(tokens[1]);
      element.line = n;
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) source.FailLine(n, "property before any 'element' line");
      PlyProperty property;
      property.line = n;
      if (tokens.size() >= 2 && tokens[1] == "list") {
        if (tokens.size() != 5) {
          source.FailLine(n, "expected 'property list <count type> <item type> <name>', found " +
                                 Quoted(line));
        }
        if (!ParsePlyType(tokens[2], &property.count_type) ||
            !IsInteger(property.count_type)) {
          source.FailLine(n, "list count type " + Quoted(tokens[2]) +
                                 " is not an integer type (expected uchar, ushort, uint, char, "
                                 "short or int)");
        }
        if (!ParsePlyType(tokens[3], &property.type)) {
          source.FailLine(n, "unknown property type " + Quoted(tokens[3]) + " (expected one of " +
                                 kPlyTypeList + ")");
        }
        property.is_list = true;
        property.name = std::string(tokens[4]);
      } else {
        if (tokens.size() != 3) {
          source.FailLine(n, "expected 'property <type> <name>', found " + Quoted(line));
        }
        if (!ParsePlyType(tokens[1], &property.type)) {
          source.FailLine(n, "unknown property type " + Quoted(tokens[1]) + " (expected one of " +
                                 kPlyTypeList + ")");
        }
        property.name = std::string(tokens[2]);
      }
      header.elements.back().properties.push_back(std::move(property));
    } else {
      source.FailLine(n, "unknown header keyword " + Quoted(keyword) +
                             " (expected format, comment, obj_info, element, property or "
                             "end_header)");
    }
  }
  if (!have_format) source.FailLine(header.end_header_line, "no 'format' line before end_header");

  size_t vertex_elements = 0;
  for (size_t e = 0; e < header.elements.size(); ++e) {
    if (header.elements[e].name != "vertex") continue;
    if (++vertex_elements > 1) source.FailLine(header.elements[e].line, "second 'element vertex'");
    header.vertex = e;
  }
  if (vertex_elements == 0) {
    source.FailLine(header.end_header_line, "no 'element vertex' in the header");
  }

  PlyElement& vertex = header.elements[header.vertex];
  if (vertex.count > kMaxPoints) {
    source.FailLine(vertex.line, "element vertex count " + Str(vertex.count) +
                                     " exceeds the supported " + Str(kMaxPoints));
  }
  static const std::pair<const char*, Slot> kSlotNames[] = {
      {"x", kX}, {"y", kY}, {"z", kZ}, {"nx", kNx}, {"ny", kNy}, {"nz", kNz},
      {"red", kRed}, {"green", kGreen}, {"blue", kBlue}};
  std::array<const PlyProperty*, kSlotCount> taken{};
  for (PlyProperty& property : vertex.properties) {
    int slot = -1;
    for (const auto& [name, value] : kSlotNames) {
      if (property.name == name) slot = value;
    }
    if (slot < 0 && (EqualsIgnoreCase(property.name, "intensity") ||
                     EqualsIgnoreCase(property.name, "scalar_intensity"))) {
      if (taken[kIntensity] != nullptr) continue;  // the first one declared is taken
      slot = kIntensity;
    }
    if (slot < 0) continue;
    if (taken[slot] != nullptr) {
      source.FailLine(property.line, "second vertex property " + Quoted(property.name) +
                                         " (first on line " + Str(taken[slot]->line) + ")");
    }
    if (property.is_list) {
      source.FailLine(property.line, "vertex property " + Quoted(property.name) +
                                         " is a list; expected a scalar");
    }
    property.slot = slot;
    taken[slot] = &property;
  }
  for (const char* name : {"x", "y", "z"}) {
    const Slot slot = name[0] == 'x' ? kX : name[0] == 'y' ? kY : kZ;
    if (taken[slot] == nullptr) {
      source.FailLine(vertex.line, std::string("element vertex has no property '") + name +
                                       "' (x, y and z are required)");
    }
  }
  const auto all_or_none = [&](Slot a, const char* what) {
    const int present = (taken[a] != nullptr) + (taken[a + 1] != nullptr) +
                        (taken[a + 2] != nullptr);
    if (present != 0 && present != 3) {
      source.FailLine(vertex.line, std::string("element vertex has only ") + Str(present) +
                                       " of the 3 " + what + " properties (all or none)");
    }
  };
  all_or_none(kNx, "normal (nx ny nz)");
  all_or_none(kRed, "colour (red green blue)");
  return header;
}

struct VertexPlan {
  bool normals = false, colours = false, intensities = false;
  std::array<float, kSlotCount> divisor{};
};

VertexPlan MakeVertexPlan(const PlyElement& vertex) {
  VertexPlan plan;
  plan.divisor.fill(1.f);
  for (const PlyProperty& p : vertex.properties) {
    if (p.slot < 0) continue;
    if (p.slot == kNx) plan.normals = true;
    if (p.slot == kRed) plan.colours = true;
    if (p.slot == kIntensity) plan.intensities = true;
    if (p.slot >= kRed && p.slot <= kBlue) plan.divisor[size_t(p.slot)] = ColourDivisor(p.type);
  }
  return plan;
}

float PlyTokenValue(std::string_view token, ScalarType type, size_t line,
                    const Source& source) {
  float value = 0.f;
  Parsed parsed;
  if (type == ScalarType::kFloat32) {
    parsed = ParseFloat(token, &value);
  } else {
    double wide = 0.0;
    parsed = ParseDouble(token, &wide);
    value = ToFloat(wide);
  }
  if (parsed != Parsed::kOk) source.FailLine(line, NumberProblem(parsed, token));
  return value;
}

// Walks the ASCII lines of elements [begin, end) (one line per instance; the loop ends at the
// latest with the file).
void SkipAsciiElements(const PlyHeader& header, size_t begin, size_t end, LineReader* lines,
                       const Source& source) {
  std::string_view line;
  for (size_t e = begin; e < end; ++e) {
    const PlyElement& element = header.elements[e];
    for (uint64_t i = 0; i < element.count; ++i) {
      if (!lines->Next(&line)) {
        source.FailLine(lines->line_number(), "file ends after " + Str(i) + " of the " +
                                                  Str(element.count) + " " +
                                                  Quoted(element.name) + " elements");
      }
    }
  }
}

PointCloud ParsePlyAscii(const PlyHeader& header, LineReader* lines, const Source& source) {
  std::string_view line;
  std::vector<std::string_view> tokens;
  SkipAsciiElements(header, 0, header.vertex, lines, source);

  const PlyElement& vertex = header.elements[header.vertex];
  // Each value takes at least one character and one separator (the last one may lack it).
  const uint64_t min_bytes = 2 * uint64_t(vertex.properties.size());
  if (vertex.count > (uint64_t(lines->remaining()) + 1) / min_bytes) {
    source.FailLine(vertex.line, "element vertex declares " + Str(vertex.count) +
                                     " vertices, but the " + Str(lines->remaining()) +
                                     " bytes after the header can hold at most " +
                                     Str((uint64_t(lines->remaining()) + 1) / min_bytes));
  }
  const VertexPlan plan = MakeVertexPlan(vertex);
  CloudBuilder builder(size_t(vertex.count), plan.normals, plan.colours, plan.intensities);
  std::array<float, kSlotCount> values{};
  for (uint64_t v = 0; v < vertex.count; ++v) {
    if (!lines->Next(&line)) {
      source.FailLine(lines->line_number(), "file ends after " + Str(v) + " of the " +
                                                Str(vertex.count) + " vertices");
    }
    const size_t n = lines->line_number();
    Split(line, false, &tokens);
    size_t t = 0;
    for (const PlyProperty& property : vertex.properties) {
      if (t >= tokens.size()) {
        source.FailLine(n, "vertex " + Str(v) + " ends after " + Str(tokens.size()) +
                               " values; property " + Quoted(property.name) + " (line " +
                               Str(property.line) + ") has none");
      }
      if (!property.is_list) {
        if (property.slot >= 0) {
          values[size_t(property.slot)] = PlyTokenValue(tokens[t], property.type, n, source) /
                                          plan.divisor[size_t(property.slot)];
        }
        ++t;
        continue;
      }
      uint64_t items = 0;
      if (!ParseUint64(tokens[t], &items)) {
        source.FailLine(n, "list length " + Quoted(tokens[t]) + " of property " +
                               Quoted(property.name) + " is not a non-negative integer");
      }
      ++t;
      if (items > tokens.size() - t) {
        source.FailLine(n, "list " + Quoted(property.name) + " of vertex " + Str(v) +
                               " declares " + Str(items) + " items, the line holds " +
                               Str(tokens.size() - t) + " more values");
      }
      t += size_t(items);
    }
    if (t != tokens.size()) {
      source.FailLine(n, "vertex " + Str(v) + " has " + Str(tokens.size()) +
                             " values; its properties take " + Str(t));
    }
    builder.Add(values.data());
  }
  return builder.Finish(int(vertex.count), 1);
}

// Reads a list length at `pos` (bounds already checked) as an item count.
uint64_t LoadListLength(const uint8_t* p, ScalarType type, bool swap, bool* negative) {
  int64_t signed_value = 0;
  uint64_t value = 0;
  switch (type) {
    case ScalarType::kInt8: signed_value = Load<int8_t>(p, swap); break;
    case ScalarType::kInt16: signed_value = Load<int16_t>(p, swap); break;
    case ScalarType::kInt32: signed_value = Load<int32_t>(p, swap); break;
    case ScalarType::kInt64: signed_value = Load<int64_t>(p, swap); break;
    case ScalarType::kUint8: return Load<uint8_t>(p, swap);
    case ScalarType::kUint16: return Load<uint16_t>(p, swap);
    case ScalarType::kUint32: return Load<uint32_t>(p, swap);
    default: return Load<uint64_t>(p, swap);
  }
  *negative = signed_value < 0;
  value = *negative ? 0 : uint64_t(signed_value);
  return value;
}

// Walks one instance of an element with lists from `*pos`, storing taken values; every read is
// bounds-checked.
void WalkBinaryInstance(const PlyElement& element, uint64_t index, const uint8_t* data,
                        size_t size, bool swap, const VertexPlan* plan, float* values,
                        size_t* pos, const Source& source) {
  for (const PlyProperty& property : element.properties) {
    const size_t start = *pos;
    if (!property.is_list) {
      const size_t bytes = SizeOf(property.type);
      if (bytes > size - start) {
        source.FailByte(start, TruncatedBody(1, bytes, "property " + Quoted(property.name) +
                                                           " of " + Quoted(element.name) + " " +
                                                           Str(index), start, size));
      }
      if (property.slot >= 0) {
        values[property.slot] = LoadAsFloat(data + start, property.type, swap) /
                                plan->divisor[size_t(property.slot)];
      }
      *pos += bytes;
      continue;
    }
    const size_t count_bytes = SizeOf(property.count_type);
    if (count_bytes > size - start) {
      source.FailByte(start, TruncatedBody(1, count_bytes, "list length of " +
                                                               Quoted(property.name) + " in " +
                                                               Quoted(element.name) + " " +
                                                               Str(index), start, size));
    }
    bool negative = false;
    const uint64_t items = LoadListLength(data + start, property.count_type, swap, &negative);
    if (negative) {
      source.FailByte(start, "negative list length for " + Quoted(property.name) + " in " +
                                 Quoted(element.name) + " " + Str(index));
    }
    *pos += count_bytes;
    const uint64_t item_bytes = SizeOf(property.type);
    if (items > (size - *pos) / item_bytes) {
      source.FailByte(*pos, TruncatedBody(items, item_bytes, "list " + Quoted(property.name) +
                                                                 " of " + Quoted(element.name) +
                                                                 " " + Str(index),
                                          *pos, size));
    }
    *pos += size_t(items * item_bytes);
  }
}

// *end: the byte after the vertex data.
PointCloud ParsePlyBinary(const PlyHeader& header, const uint8_t* data, size_t size,
                          size_t body, const Source& source, size_t* end = nullptr) {
  const bool file_little = header.format == PlyFormat::kBinaryLittleEndian;
  const bool swap = file_little != kHostLittleEndian;
  size_t pos = body;
  for (size_t e = 0; e < header.vertex; ++e) {
    const PlyElement& element = header.elements[e];
    const uint64_t stride = element.MinBinaryStride();
    if (element.count == 0 || stride == 0) continue;
    if (element.count > (size - pos) / stride) {
      source.FailByte(pos, TruncatedBody(element.count, stride,
                                         Quoted(element.name) + " data", pos, size));
    }
    if (!element.HasLists()) {
      pos += size_t(element.count * stride);
      continue;
    }
    for (uint64_t i = 0; i < element.count; ++i) {
      WalkBinaryInstance(element, i, data, size, swap, nullptr, nullptr, &pos, source);
    }
  }

  const PlyElement& vertex = header.elements[header.vertex];
  const VertexPlan plan = MakeVertexPlan(vertex);
  const uint64_t stride = vertex.MinBinaryStride();
  if (vertex.count > (size - pos) / stride) {
    source.FailByte(pos, TruncatedBody(vertex.count, stride,
                                       "vertex data for " + Str(vertex.count) + " vertices", pos,
                                       size));
  }
  CloudBuilder builder(size_t(vertex.count), plan.normals, plan.colours, plan.intensities);
  std::array<float, kSlotCount> values{};
  if (vertex.HasLists()) {
    for (uint64_t v = 0; v < vertex.count; ++v) {
      WalkBinaryInstance(vertex, v, data, size, swap, &plan, values.data(), &pos, source);
      builder.Add(values.data());
    }
  } else {
    struct Take {
      size_t offset;
      ScalarType type;
      int slot;
    };
    std::vector<Take> takes;
    size_t offset = 0;
    for (const PlyProperty& p : vertex.properties) {
      if (p.slot >= 0) takes.push_back({offset, p.type, p.slot});
      offset += SizeOf(p.type);
    }
    for (uint64_t v = 0; v < vertex.count; ++v) {
      const uint8_t* record = data + pos + size_t(v * stride);
      for (const Take& take : takes) {
        values[size_t(take.slot)] = LoadAsFloat(record + take.offset, take.type, swap) /
                                    plan.divisor[size_t(take.slot)];
      }
      builder.Add(values.data());
    }
    pos += size_t(vertex.count * stride);
  }
  if (end != nullptr) *end = pos;
  return builder.Finish(int(vertex.count), 1);
}

// ---------------------------------------------------------------------------------------------
// PLY faces (ParsePlyMesh)

// The face element and its vertex index list.
struct FacePlan {
  size_t element = 0;
  size_t indices = 0;  // property index of vertex_indices / vertex_index
};

FacePlan MakeFacePlan(const PlyHeader& header, const Source& source) {
  FacePlan plan;
  bool found = false;
  for (size_t e = 0; e < header.elements.size() && !found; ++e) {
    if (header.elements[e].name == "face") {
      plan.element = e;
      found = true;
    }
  }
  if (!found) source.FailLine(header.end_header_line, "no 'element face' in the header (a mesh needs one)");
  const PlyElement& face = header.elements[plan.element];
  if (plan.element < header.vertex) {
    source.FailLine(face.line, "element face comes before element vertex; faces are read only "
                               "after the vertices");
  }
  for (size_t k = 0; k < face.properties.size(); ++k) {
    const PlyProperty& p = face.properties[k];
    if (p.name != "vertex_indices" && p.name != "vertex_index") continue;
    if (!p.is_list || !IsInteger(p.type)) {
      source.FailLine(p.line, "face property " + Quoted(p.name) +
                                  " must be a list of an integer type");
    }
    plan.indices = k;
    return plan;
  }
  source.FailLine(face.line, "element face has no list property 'vertex_indices' (or "
                             "'vertex_index')");
}

// Appends face `f`'s polygon as a triangle fan (v0, v_i, v_i+1) after checking its indices;
// `fail` throws, naming the line or byte.
template <typename Fail>
void AddPolygon(const std::vector<int64_t>& polygon, uint64_t f, uint64_t vertices,
                std::vector<std::array<uint32_t, 3>>* triangles, Fail fail) {
  if (polygon.size() < 3) {
    fail("face " + Str(f) + " has " + Str(polygon.size()) + " vertex indices; a face needs at "
         "least 3");
  }
  for (const int64_t v : polygon) {
    if (v < 0 || uint64_t(v) >= vertices) {
      fail("face " + Str(f) + ": vertex index " + std::to_string(v) + " is out of range (the "
           "file has " + Str(vertices) + " vertices)");
    }
  }
  for (size_t i = 1; i + 1 < polygon.size(); ++i) {
    triangles->push_back({uint32_t(polygon[0]), uint32_t(polygon[i]), uint32_t(polygon[i + 1])});
  }
}

void ReadPlyFacesAscii(const PlyHeader& header, const FacePlan& plan, LineReader* lines,
                       const Source& source, std::vector<std::array<uint32_t, 3>>* triangles) {
  SkipAsciiElements(header, header.vertex + 1, plan.element, lines, source);
  std::string_view line;
  const PlyElement& face = header.elements[plan.element];
  const uint64_t vertices = header.elements[header.vertex].count;
  std::vector<std::string_view> tokens;
  std::vector<int64_t> polygon;
  for (uint64_t f = 0; f < face.count; ++f) {
    if (!lines->Next(&line)) {
      source.FailLine(lines->line_number(), "file ends after " + Str(f) + " of the " +
                                                Str(face.count) + " faces");
    }
    const size_t n = lines->line_number();
    const auto fail = [&](const std::string& what) { source.FailLine(n, what); };
    Split(line, false, &tokens);
    size_t t = 0;
    for (size_t k = 0; k < face.properties.size(); ++k) {
      const PlyProperty& property = face.properties[k];
      if (t >= tokens.size()) {
        fail("face " + Str(f) + " ends after " + Str(tokens.size()) + " values; property " +
             Quoted(property.name) + " (line " + Str(property.line) + ") has none");
      }
      if (!property.is_list) {
        ++t;
        continue;
      }
      uint64_t items = 0;
      if (!ParseUint64(tokens[t], &items)) {
        fail("list length " + Quoted(tokens[t]) + " of property " + Quoted(property.name) +
             " is not a non-negative integer");
      }
      ++t;
      if (items > tokens.size() - t) {
        fail("list " + Quoted(property.name) + " of face " + Str(f) + " declares " + Str(items) +
             " items, the line holds " + Str(tokens.size() - t) + " more values");
      }
      if (k == plan.indices) {
        polygon.clear();
        for (uint64_t i = 0; i < items; ++i) {
          int64_t v = 0;
          if (!ParseInt64(tokens[t + size_t(i)], &v)) {
            fail("vertex index " + Quoted(tokens[t + size_t(i)]) + " of face " + Str(f) +
                 " is not an integer");
          }
          polygon.push_back(v);
        }
        AddPolygon(polygon, f, vertices, triangles, fail);
      }
      t += size_t(items);
    }
    if (t != tokens.size()) {
      fail("face " + Str(f) + " has " + Str(tokens.size()) + " values; its properties take " +
           Str(t));
    }
  }
}

void ReadPlyFacesBinary(const PlyHeader& header, const FacePlan& plan, const uint8_t* data,
                        size_t size, size_t pos, const Source& source,
                        std::vector<std::array<uint32_t, 3>>* triangles) {
  const bool swap = (header.format == PlyFormat::kBinaryLittleEndian) != kHostLittleEndian;
  for (size_t e = header.vertex + 1; e < plan.element; ++e) {
    const PlyElement& element = header.elements[e];
    for (uint64_t i = 0; i < element.count; ++i) {
      WalkBinaryInstance(element, i, data, size, swap, nullptr, nullptr, &pos, source);
    }
  }
  const PlyElement& face = header.elements[plan.element];
  const uint64_t vertices = header.elements[header.vertex].count;
  if (face.count > 0 && face.count > (size - pos) / face.MinBinaryStride()) {
    source.FailByte(pos, TruncatedBody(face.count, face.MinBinaryStride(), "face data", pos,
                                       size));
  }
  std::vector<int64_t> polygon;
  for (uint64_t f = 0; f < face.count; ++f) {
    for (size_t k = 0; k < face.properties.size(); ++k) {
      const PlyProperty& property = face.properties[k];
      const size_t start = pos;
      const auto fail = [&](const std::string& what) { source.FailByte(start, what); };
      const size_t head = SizeOf(property.is_list ? property.count_type : property.type);
      if (head > size - start) {
        fail(TruncatedBody(1, head, "property " + Quoted(property.name) + " of face " + Str(f),
                           start, size));
      }
      pos += head;
      if (!property.is_list) continue;
      bool negative = false;
      const uint64_t items = LoadListLength(data + start, property.count_type, swap, &negative);
      if (negative) fail("negative list length for " + Quoted(property.name) + " in face " + Str(f));
      const size_t item_bytes = SizeOf(property.type);
      if (items > (size - pos) / item_bytes) {
        fail(TruncatedBody(items, item_bytes, "list " + Quoted(property.name) + " of face " +
                                                  Str(f), pos, size));
      }
      if (k == plan.indices) {
        polygon.clear();
        for (uint64_t i = 0; i < items; ++i) {
          bool below_zero = false;
          const uint64_t v = LoadListLength(data + pos + size_t(i) * item_bytes, property.type,
                                            swap, &below_zero);
          constexpr uint64_t kMax = uint64_t(std::numeric_limits<int64_t>::max());
          polygon.push_back(below_zero ? -1 : int64_t(std::min(v, kMax)));
        }
        AddPolygon(polygon, f, vertices, triangles, fail);
      }
      pos += size_t(items) * item_bytes;
    }
  }
}

// ---------------------------------------------------------------------------------------------
// PCD

struct PcdField {
  std::string name;
  char type = 'F';
  uint64_t size = 4;
  uint64_t count = 1;
  int slot = -1;
  bool packed_colour = false;
};

enum class PcdData { kAscii, kBinary, kBinaryCompressed };

bool PcdScalarType(char type, uint64_t size, ScalarType* out) {
  if (type == 'F') {
    if (size == 4) *out = ScalarType::kFloat32;
    if (size == 8) *out = ScalarType::kFloat64;
    return size == 4 || size == 8;
  }
  const bool is_signed = type == 'I';
  switch (size) {
    case 1: *out = is_signed ? ScalarType::kInt8 : ScalarType::kUint8; return true;
    case 2: *out = is_signed ? ScalarType::kInt16 : ScalarType::kUint16; return true;
    case 4: *out = is_signed ? ScalarType::kInt32 : ScalarType::kUint32; return true;
    case 8: *out = is_signed ? ScalarType::kInt64 : ScalarType::kUint64; return true;
    default: return false;
  }
}

std::string UpperCase(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = char(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

float PackedColourChannel(uint32_t packed, int shift) {
  return float((packed >> shift) & 0xffu) / 255.f;
}

PointCloud ParsePcdImpl(const uint8_t* data, size_t size, const Source& source) {
  const std::string_view text = AsText(data, size);
  LineReader lines(text.data(), text.data() + text.size());
  std::string_view line;
  std::vector<std::string_view> tokens;

  std::vector<std::string_view> names, sizes, types, counts;
  size_t fields_line = 0, sizes_line = 0, types_line = 0, counts_line = 0;
  size_t width_line = 0, height_line = 0, points_line = 0, data_line = 0, version_line = 0,
         viewpoint_line = 0;
  uint64_t width = 0, height = 1, points = 0;
  PcdData encoding = PcdData::kAscii;
  auto once = [&](size_t* seen, const std::string& keyword, size_t n) {
    if (*seen != 0) {
      source.FailLine(n, "second " + keyword + " line (first on line " + Str(*seen) + ")");
    }
    *seen = n;
  };
  auto list = [&](size_t n, const std::string& keyword) {
    if (tokens.size() < 2) source.FailLine(n, keyword + " has no entries");
    return std::vector<std::string_view>(tokens.begin() + 1, tokens.end());
  };
  auto number = [&](size_t n, const std::string& keyword) {
    uint64_t value = 0;
    if (tokens.size() != 2 || !ParseUint64(tokens[1], &value)) {
      source.FailLine(n, "expected '" + keyword + " <non-negative integer>', found " +
                             Quoted(std::string_view(line)));
    }
    return value;
  };
  while (data_line == 0) {
    if (!lines.Next(&line)) {
      source.FailLine(std::max<size_t>(lines.line_number(), 1), "file ends before the DATA line");
    }
    const size_t n = lines.line_number();
    Split(line, false, &tokens);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    const std::string keyword = UpperCase(tokens[0]);
    if (keyword == "VERSION") {
      once(&version_line, keyword, n);
      if (tokens.size() != 2) source.FailLine(n, "expected 'VERSION <number>'");
    } else if (keyword == "FIELDS" || keyword == "COLUMNS") {
      once(&fields_line, "FIELDS", n);
      names = list(n, keyword);
    } else if (keyword == "SIZE") {
      once(&sizes_line, keyword, n);
      sizes = list(n, keyword);
    } else if (keyword == "TYPE") {
      once(&types_line, keyword, n);
      types = list(n, keyword);
    } else if (keyword == "COUNT") {
      once(&counts_line, keyword, n);
      counts = list(n, keyword);
    } else if (keyword == "WIDTH") {
      once(&width_line, keyword, n);
      width = number(n, keyword);
    } else if (keyword == "HEIGHT") {
      once(&height_line, keyword, n);
      height = number(n, keyword);
    } else if (keyword == "POINTS") {
      once(&points_line, keyword, n);
      points = number(n, keyword);
    } else if (keyword == "VIEWPOINT") {
      once(&viewpoint_line, keyword, n);
      double ignored = 0.0;
      bool numeric = tokens.size() == 8;
      for (size_t i = 1; numeric && i < tokens.size(); ++i) {
        numeric = ParseDouble(tokens[i], &ignored) == Parsed::kOk;
      }
      if (!numeric) source.FailLine(n, "expected 'VIEWPOINT tx ty tz qw qx qy qz' (7 numbers)");
    } else if (keyword == "DATA") {
      if (tokens.size() != 2) {
        source.FailLine(n, "expected 'DATA <ascii | binary | binary_compressed>'");
      }
      if (tokens[1] == "ascii") {
        encoding = PcdData::kAscii;
      } else if (tokens[1] == "binary") {
        encoding = PcdData::kBinary;
      } else if (tokens[1] == "binary_compressed") {
        encoding = PcdData::kBinaryCompressed;
      } else {
        source.FailLine(n, "unknown DATA " + Quoted(tokens[1]) +
                               " (expected ascii, binary or binary_compressed)");
      }
      data_line = n;
    } else {
      source.FailLine(n, "unknown header keyword " + Quoted(tokens[0]) +
                             " (expected VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT, "
                             "VIEWPOINT, POINTS or DATA)");
    }
  }
  // The header text may hold anything up to DATA: only the strings above went into messages.
  const auto require = [&](size_t seen, const char* keyword) {
    if (seen == 0) source.FailLine(data_line, std::string("no ") + keyword + " line before DATA");
  };
  require(fields_line, "FIELDS");
  require(sizes_line, "SIZE");
  require(types_line, "TYPE");
  require(width_line, "WIDTH");
  const auto one_per_field = [&](const std::vector<std::string_view>& entries, size_t seen,
                                 const char* keyword) {
    if (seen != 0 && entries.size() != names.size()) {
      source.FailLine(seen, std::string(keyword) + " has " + Str(entries.size()) +
                                " entries for the " + Str(names.size()) + " FIELDS on line " +
                                Str(fields_line));
    }
  };
  one_per_field(sizes, sizes_line, "SIZE");
  one_per_field(types, types_line, "TYPE");
  one_per_field(counts, counts_line, "COUNT");
  if (height_line != 0 && height == 0 && width != 0) {
    source.FailLine(height_line, "HEIGHT 0 with WIDTH " + Str(width));
  }
  uint64_t grid = 0;
  if (__builtin_mul_overflow(width, std::max<uint64_t>(height, 1), &grid) || grid > kMaxPoints) {
    source.FailLine(width_line, "WIDTH x HEIGHT = " + Str(width) + " x " + Str(height) +
                                    " exceeds the supported " + Str(kMaxPoints) + " points");
  }
  if (points_line == 0) {
    points = grid;
  } else if (points != grid) {
    source.FailLine(points_line, "POINTS " + Str(points) + " does not match WIDTH x HEIGHT = " +
                                     Str(width) + " x " + Str(height));
  }

  std::vector<PcdField> fields(names.size());
  std::array<size_t, kSlotCount> taken{};  // field index + 1
  bool have_packed_colour = false;
  uint64_t stride = 0, tokens_per_point = 0;
  for (size_t f = 0; f < fields.size(); ++f) {
    PcdField& field = fields[f];
    field.name = std::string(names[f]);
    if (types[f].size() != 1 || std::string_view("IUF").find(types[f][0]) ==
                                    std::string_view::npos) {
      source.FailLine(types_line, "TYPE " + Quoted(types[f]) + " of field " +
                                      Quoted(field.name) + " (expected I, U or F)");
    }
    field.type = types[f][0];
    if (!ParseUint64(sizes[f], &field.size) || field.size == 0 || field.size > (1u << 20)) {
      source.FailLine(sizes_line, "SIZE " + Quoted(sizes[f]) + " of field " +
                                      Quoted(field.name) + " (expected 1 to 1048576 bytes)");
    }
    if (counts_line != 0 && (!ParseUint64(counts[f], &field.count) || field.count == 0 ||
                             field.count > (1u << 20))) {
      source.FailLine(counts_line, "COUNT " + Quoted(counts[f]) + " of field " +
                                       Quoted(field.name) + " (expected 1 to 1048576)");
    }
    if (__builtin_add_overflow(stride, field.size * field.count, &stride)) {
      source.FailLine(sizes_line, "SIZE x COUNT of the fields exceeds 2^64 bytes per point");
    }
    tokens_per_point += field.count;  // <= 2^20 per field: a header cannot make it overflow
    static const std::pair<const char*, Slot> kSlotNames[] = {
        {"x", kX}, {"y", kY}, {"z", kZ}, {"normal_x", kNx}, {"normal_y", kNy},
        {"normal_z", kNz}, {"intensity", kIntensity}};
    int slot = -1;
    for (const auto& [name, value] : kSlotNames) {
      if (field.name == name) slot = value;
    }
    if (field.name == "rgb" || field.name == "rgba") {
      if (have_packed_colour) continue;  // the first one declared is taken
      have_packed_colour = true;
      field.packed_colour = true;
      slot = kRed;
    }
    if (slot < 0) continue;
    if (taken[size_t(slot)] != 0) {
      source.FailLine(fields_line, "field " + Quoted(field.name) + " appears twice");
    }
    taken[size_t(slot)] = f + 1;
    field.slot = slot;
    ScalarType ignored;
    if (field.count != 1) {
      source.FailLine(counts_line, "field " + Quoted(field.name) + " has COUNT " +
                                       Str(field.count) + "; expected 1");
    }
    if (field.packed_colour ? field.size != 4 : !PcdScalarType(field.type, field.size, &ignored)) {
      source.FailLine(sizes_line, "field " + Quoted(field.name) + " has SIZE " +
                                      Str(field.size) + " and TYPE " + field.type +
                                      (field.packed_colour
                                           ? " (expected SIZE 4: packed 0x00RRGGBB)"
                                           : " (expected I / U of 1, 2, 4, 8 or F of 4, 8)"));
    }
  }
  for (const Slot slot : {kX, kY, kZ}) {
    if (taken[size_t(slot)] == 0) {
      source.FailLine(fields_line, std::string("FIELDS has no '") + "xyz"[slot] +
                                       "' (x, y and z are required)");
    }
  }
  const int normals = (taken[kNx] != 0) + (taken[kNy] != 0) + (taken[kNz] != 0);
  if (normals != 0 && normals != 3) {
    source.FailLine(fields_line, "FIELDS has only " + Str(normals) +
                                     " of normal_x normal_y normal_z (all or none)");
  }
  if (encoding == PcdData::kBinaryCompressed) {
    source.Fail(Category::kUnsupported,
                "binary_compressed PCD (LZF) is not supported; re-save as binary");
  }

  const bool organized = height > 1;
  const int out_width = organized ? int(width) : int(points);
  const int out_height = organized ? int(height) : 1;
  const size_t body = lines.offset();
  const size_t remaining = size - body;
  std::array<float, kSlotCount> values{};
  auto finish_point = [&](std::array<float, kSlotCount>* v, uint32_t packed) {
    if (have_packed_colour) {
      (*v)[kRed] = PackedColourChannel(packed, 16);
      (*v)[kGreen] = PackedColourChannel(packed, 8);
      (*v)[kBlue] = PackedColourChannel(packed, 0);
    }
  };

  if (encoding == PcdData::kBinary) {
    if (points > remaining / stride) {
      source.FailByte(body, TruncatedBody(points, stride, "point data (" + Str(points) +
                                                              " points)", body, size));
    }
    CloudBuilder builder(size_t(points), normals == 3, have_packed_colour,
                         taken[kIntensity] != 0);
    struct Take {
      size_t offset;
      ScalarType type;
      int slot;
      bool packed;
    };
    std::vector<Take> takes;
    size_t offset = 0;
    for (const PcdField& field : fields) {
      ScalarType type = ScalarType::kUint32;
      if (field.slot >= 0 && !field.packed_colour) PcdScalarType(field.type, field.size, &type);
      if (field.slot >= 0) takes.push_back({offset, type, field.slot, field.packed_colour});
      offset += size_t(field.size * field.count);
    }
    const bool swap = !kHostLittleEndian;
    for (uint64_t p = 0; p < points; ++p) {
      const uint8_t* record = data + body + size_t(p * stride);
      uint32_t packed = 0;
      for (const Take& take : takes) {
        if (take.packed) {
          packed = Load<uint32_t>(record + take.offset, swap);
        } else {
          values[size_t(take.slot)] = LoadAsFloat(record + take.offset, take.type, swap);
        }
      }
      finish_point(&values, packed);
      builder.Add(values.data());
    }
    return builder.Finish(out_width, out_height);
  }

  // ASCII: each value takes at least one character and one separator.
  if (points > (uint64_t(remaining) + 1) / (2 * tokens_per_point)) {
    source.FailLine(points_line != 0 ? points_line : width_line,
                    Str(points) + " points of " + Str(tokens_per_point) +
                        " values cannot fit in the " + Str(remaining) +
                        " bytes after the header");
  }
  std::vector<size_t> first_token(fields.size());
  for (size_t f = 0, t = 0; f < fields.size(); ++f) {
    first_token[f] = t;
    t += size_t(fields[f].count);
  }
  CloudBuilder builder(size_t(points), normals == 3, have_packed_colour, taken[kIntensity] != 0);
  uint64_t p = 0;
  while (lines.Next(&line)) {
    const size_t n = lines.line_number();
    Split(line, false, &tokens);
    if (tokens.empty()) continue;
    if (p == points) {
      source.FailLine(n, "more point lines than POINTS " + Str(points));
    }
    if (tokens.size() != tokens_per_point) {
      source.FailLine(n, "point " + Str(p) + " has " + Str(tokens.size()) +
                             " values; FIELDS / COUNT declare " + Str(tokens_per_point));
    }
    uint32_t packed = 0;
    for (size_t f = 0; f < fields.size(); ++f) {
      const PcdField& field = fields[f];
      if (field.slot < 0) continue;
      const std::string_view token = tokens[first_token[f]];
      if (field.packed_colour) {
        bool ok = false;
        if (field.type == 'F') {
          float as_float = 0.f;
          ok = ParseFloat(token, &as_float) == Parsed::kOk;
          std::memcpy(&packed, &as_float, sizeof(packed));
        } else {
          int64_t as_integer = 0;
          ok = ParseInt64(token, &as_integer) &&
               as_integer >= std::numeric_limits<int32_t>::min() &&
               as_integer <= int64_t(std::numeric_limits<uint32_t>::max());
          packed = uint32_t(as_integer);
        }
        if (!ok) {
          source.FailLine(n, "packed colour " + Quoted(token) + " of field " +
                                 Quoted(field.name) + " is not a " +
                                 (field.type == 'F' ? "float" : "32-bit integer"));
        }
        continue;
      }
      float value = 0.f;
      Parsed parsed;
      if (field.type == 'F' && field.size == 4) {
        parsed = ParseFloat(token, &value);
      } else {
        double wide = 0.0;
        parsed = ParseDouble(token, &wide);
        value = ToFloat(wide);
      }
      if (parsed != Parsed::kOk) source.FailLine(n, NumberProblem(parsed, token));
      values[size_t(field.slot)] = value;
    }
    finish_point(&values, packed);
    builder.Add(values.data());
    ++p;
  }
  if (p != points) {
    source.FailLine(lines.line_number(), "file ends after " + Str(p) + " of the POINTS " +
                                             Str(points) + " point lines");
  }
  return builder.Finish(out_width, out_height);
}

// ---------------------------------------------------------------------------------------------
// Files

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};

std::vector<uint8_t> ReadFileBytes(const std::string& path, const char* format) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (file == nullptr) {
    throw Error(Category::kIo, std::string("cannot open ") + format + " file '" + path +
                                   "': " + std::strerror(errno));
  }
  std::vector<uint8_t> bytes;
  constexpr size_t kChunk = size_t(1) << 20;
  while (true) {
    const size_t old_size = bytes.size();
    bytes.resize(old_size + kChunk);
    errno = 0;
    const size_t got = std::fread(bytes.data() + old_size, 1, kChunk, file.get());
    bytes.resize(old_size + got);
    if (got == kChunk) continue;
    if (std::ferror(file.get())) {
      const int error = errno;
      throw Error(Category::kIo, std::string("cannot read ") + format + " file '" + path +
                                     "': " + std::strerror(error != 0 ? error : EIO));
    }
    break;
  }
  return bytes;
}

std::string LowerCaseExtension(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string extension = path.substr(dot);
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

void AppendText(std::string_view text, std::vector<uint8_t>* out) {
  out->insert(out->end(), text.begin(), text.end());
}

void AppendFloatText(float value, std::vector<uint8_t>* out) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->insert(out->end(), buffer, ec == std::errc() ? end : buffer);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

PointCloud ParsePly(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("PLY", name_for_messages);
  CheckData(data, size, source);
  const std::string_view text = AsText(data, size);
  LineReader lines(text.data(), text.data() + text.size());
  const PlyHeader header = ParsePlyHeader(&lines, source);
  if (header.format == PlyFormat::kAscii) return ParsePlyAscii(header, &lines, source);
  return ParsePlyBinary(header, data, size, lines.offset(), source);
}

TriangleMesh ParsePlyMesh(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("PLY", name_for_messages);
  CheckData(data, size, source);
  const std::string_view text = AsText(data, size);
  LineReader lines(text.data(), text.data() + text.size());
  const PlyHeader header = ParsePlyHeader(&lines, source);
  const FacePlan plan = MakeFacePlan(header, source);
  TriangleMesh mesh;
  if (header.format == PlyFormat::kAscii) {
    mesh.vertices = ParsePlyAscii(header, &lines, source);
    ReadPlyFacesAscii(header, plan, &lines, source, &mesh.triangles);
  } else {
    size_t end = 0;
    mesh.vertices = ParsePlyBinary(header, data, size, lines.offset(), source, &end);
    ReadPlyFacesBinary(header, plan, data, size, end, source, &mesh.triangles);
  }
  return mesh;
}

PointCloud ParsePcd(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("PCD", name_for_messages);
  CheckData(data, size, source);
  return ParsePcdImpl(data, size, source);
}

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

PointCloud ReadPly(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PLY");
  return ParsePly(bytes.data(), bytes.size(), path);
}

TriangleMesh ReadPlyMesh(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PLY");
  return ParsePlyMesh(bytes.data(), bytes.size(), path);
}

PointCloud ReadPcd(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PCD");
  return ParsePcd(bytes.data(), bytes.size(), path);
}

PointCloud ReadKittiBin(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "KITTI bin");
  return ParseKittiBin(bytes.data(), bytes.size(), path);
}

PointCloud ReadXyz(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "XYZ");
  return ParseXyz(bytes.data(), bytes.size(), path);
}

PointCloud ReadPointCloud(const std::string& path) {
  const std::string extension = LowerCaseExtension(path);
  if (extension == ".ply") return ReadPly(path);
  if (extension == ".pcd") return ReadPcd(path);
  if (extension == ".bin") return ReadKittiBin(path);
  if (extension == ".xyz" || extension == ".txt" || extension == ".pts") return ReadXyz(path);
  throw Error(Category::kInvalidArgument,
              "cannot read point cloud '" + path + "': " +
                  (extension.empty() ? std::string("it has no extension")
                                     : "unsupported extension " + Quoted(extension)) +
                  " (supported: .ply, .pcd, .bin (KITTI), .xyz, .txt, .pts)");
}

std::vector<uint8_t> EncodePly(const PointCloud& cloud, PlyEncoding encoding) {
  PointCloudRequirements requirements;
  requirements.min_points = 0;
  requirements.finite_points = false;
  requirements.max_abs_coordinate = std::numeric_limits<float>::infinity();
  CheckPointCloud(cloud, "cloud to encode as PLY", requirements);

  std::string header = "ply\nformat ";
  header += encoding == PlyEncoding::kAscii                ? "ascii"
            : encoding == PlyEncoding::kBinaryLittleEndian ? "binary_little_endian"
                                                           : "binary_big_endian";
  header += " 1.0\ncomment written by vkslam\nelement vertex " + Str(cloud.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\n";
  if (cloud.has_normals()) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (cloud.has_colours()) {
    header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  }
  if (cloud.has_intensities()) header += "property float intensity\n";
  header += "end_header\n";

  std::vector<uint8_t> out(header.begin(), header.end());
  size_t per_point = 12;
  if (cloud.has_normals()) per_point += 12;
  if (cloud.has_colours()) per_point += 3;
  if (cloud.has_intensities()) per_point += 4;
  out.reserve(out.size() + cloud.size() * (encoding == PlyEncoding::kAscii ? 4 * per_point
                                                                            : per_point));
  const bool swap = (encoding == PlyEncoding::kBinaryLittleEndian) != kHostLittleEndian;
  std::array<float, 7> floats{};
  std::array<uint8_t, 3> bytes{};
  for (size_t i = 0; i < cloud.size(); ++i) {
    size_t count = 0;
    for (int k = 0; k < 3; ++k) floats[count++] = cloud.points[i][k];
    if (cloud.has_normals()) {
      for (int k = 0; k < 3; ++k) floats[count++] = cloud.normals[i][k];
    }
    if (cloud.has_colours()) {
      for (int k = 0; k < 3; ++k) {
        bytes[size_t(k)] = uint8_t(std::lround(cloud.colours[i][k] * 255.f));
      }
    }
    if (encoding == PlyEncoding::kAscii) {
      for (size_t k = 0; k < count; ++k) {
        if (k != 0) out.push_back(' ');
        AppendFloatText(floats[k], &out);
      }
      if (cloud.has_colours()) {
        for (const uint8_t b : bytes) AppendText(" " + Str(b), &out);
      }
      if (cloud.has_intensities()) {
        out.push_back(' ');
        AppendFloatText(cloud.intensities[i], &out);
      }
      out.push_back('\n');
    } else {
      for (size_t k = 0; k < count; ++k) Store(floats[k], swap, &out);
      if (cloud.has_colours()) out.insert(out.end(), bytes.begin(), bytes.end());
      if (cloud.has_intensities()) Store(cloud.intensities[i], swap, &out);
    }
  }
  return out;
}

void WritePly(const std::string& path, const PointCloud& cloud, PlyEncoding encoding) {
  const std::vector<uint8_t> bytes = EncodePly(cloud, encoding);
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "wb"));
  if (file == nullptr) {
    throw Error(Category::kIo,
                "cannot open PLY '" + path + "' for writing: " + std::strerror(errno));
  }
  errno = 0;
  const bool written = std::fwrite(bytes.data(), 1, bytes.size(), file.get()) == bytes.size();
  const int write_errno = errno;
  errno = 0;
  const bool closed = std::fclose(file.release()) == 0;
  const int close_errno = errno;
  if (!written || !closed) {
    const int error = !written ? write_errno : close_errno;
    throw Error(Category::kIo, "cannot write PLY '" + path + "' completely (" +
                                   Str(bytes.size()) + " bytes): " +
                                   std::strerror(error != 0 ? error : EIO));
  }
}

}  // namespace vkslam
