#include "vkslam/host/io/ply_io.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <string_view>
#include <system_error>
#include <utility>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/ply_io_internal.h"
#include "vkslam/host/io/point_cloud_io_internal.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {

using namespace internal;  // this file's shared helpers

namespace {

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

void AppendText(std::string_view text, std::vector<uint8_t>* out) {
  out->insert(out->end(), text.begin(), text.end());
}

void AppendFloatText(float value, std::vector<uint8_t>* out) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  out->insert(out->end(), buffer, ec == std::errc() ? end : buffer);
}

}  // namespace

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

PointCloud ReadPly(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PLY file");
  return ParsePly(bytes.data(), bytes.size(), path);
}

TriangleMesh ReadPlyMesh(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PLY file");
  return ParsePlyMesh(bytes.data(), bytes.size(), path);
}

namespace internal {

std::vector<uint8_t> EncodePlyVertices(const PointCloud& cloud, PlyEncoding encoding,
                                       const PlyVertexLayout& layout) {
  std::string header = "ply\nformat ";
  header += encoding == PlyEncoding::kAscii                ? "ascii"
            : encoding == PlyEncoding::kBinaryLittleEndian ? "binary_little_endian"
                                                           : "binary_big_endian";
  header += " 1.0\ncomment " + layout.comment + "\nelement vertex " + Str(cloud.size()) +
            "\nproperty float x\nproperty float y\nproperty float z\n";
  if (layout.normals) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (layout.colours) {
    header += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  }
  if (layout.scalar) header += "property float " + layout.scalar_name + "\n";
  if (layout.faces >= 0) {
    header += "element face " + Str(layout.faces) + "\nproperty list uchar uint vertex_indices\n";
  }
  header += "end_header\n";

  std::vector<uint8_t> out(header.begin(), header.end());
  size_t per_point = 12;
  if (layout.normals) per_point += 12;
  if (layout.colours) per_point += 3;
  if (layout.scalar) per_point += 4;
  out.reserve(out.size() + cloud.size() * (encoding == PlyEncoding::kAscii ? 4 * per_point
                                                                            : per_point));
  const bool swap = (encoding == PlyEncoding::kBinaryLittleEndian) != kHostLittleEndian;
  std::array<float, 7> floats{};
  std::array<uint8_t, 3> bytes{};
  for (size_t i = 0; i < cloud.size(); ++i) {
    size_t count = 0;
    for (int k = 0; k < 3; ++k) floats[count++] = cloud.points[i][k];
    if (layout.normals) {
      for (int k = 0; k < 3; ++k) floats[count++] = cloud.normals[i][k];
    }
    if (layout.colours) {
      for (int k = 0; k < 3; ++k) {
        bytes[size_t(k)] = uint8_t(std::lround(cloud.colours[i][k] * 255.f));
      }
    }
    if (encoding == PlyEncoding::kAscii) {
      for (size_t k = 0; k < count; ++k) {
        if (k != 0) out.push_back(' ');
        AppendFloatText(floats[k], &out);
      }
      if (layout.colours) {
        for (const uint8_t b : bytes) AppendText(" " + Str(b), &out);
      }
      if (layout.scalar) {
        out.push_back(' ');
        AppendFloatText(cloud.intensities[i], &out);
      }
      out.push_back('\n');
    } else {
      for (size_t k = 0; k < count; ++k) Store(floats[k], swap, &out);
      if (layout.colours) out.insert(out.end(), bytes.begin(), bytes.end());
      if (layout.scalar) Store(cloud.intensities[i], swap, &out);
    }
  }
  return out;
}

}  // namespace internal

std::vector<uint8_t> EncodePly(const PointCloud& cloud, PlyEncoding encoding) {
  PointCloudRequirements requirements;
  requirements.min_points = 0;
  requirements.finite_points = false;
  requirements.max_abs_coordinate = std::numeric_limits<float>::infinity();
  CheckPointCloud(cloud, "cloud to encode as PLY", requirements);
  PlyVertexLayout layout;
  layout.normals = cloud.has_normals();
  layout.colours = cloud.has_colours();
  layout.scalar = cloud.has_intensities();
  layout.scalar_name = "intensity";
  layout.comment = "written by vkslam";
  return EncodePlyVertices(cloud, encoding, layout);
}

std::vector<uint8_t> EncodePlyMesh(const TriangleMesh& mesh, PlyEncoding encoding) {
  PointCloudRequirements requirements;
  requirements.min_points = 0;
  requirements.max_abs_coordinate = std::numeric_limits<float>::infinity();
  CheckPointCloud(mesh.vertices, "mesh vertices to encode as PLY", requirements);
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (uint32_t v : mesh.triangles[t]) {
      if (v >= mesh.vertices.size()) {
        ThrowInvalidArgument("mesh to encode as PLY: triangle " + Str(t) + " names vertex " +
                             Str(v) + " of " + Str(mesh.vertices.size()));
      }
    }
  }
  PlyVertexLayout layout;
  layout.normals = mesh.vertices.has_normals();
  layout.colours = mesh.vertices.has_colours();
  layout.comment = "written by vkslam";
  layout.faces = int64_t(mesh.triangles.size());
  std::vector<uint8_t> out = EncodePlyVertices(mesh.vertices, encoding, layout);
  const bool swap = (encoding == PlyEncoding::kBinaryLittleEndian) != kHostLittleEndian;
  for (const std::array<uint32_t, 3>& t : mesh.triangles) {
    if (encoding == PlyEncoding::kAscii) {
      AppendText("3 " + Str(t[0]) + " " + Str(t[1]) + " " + Str(t[2]) + "\n", &out);
    } else {
      out.push_back(3);
      for (uint32_t v : t) Store(v, swap, &out);
    }
  }
  return out;
}

void WritePlyMesh(const std::string& path, const TriangleMesh& mesh, PlyEncoding encoding) {
  const std::vector<uint8_t> bytes = EncodePlyMesh(mesh, encoding);
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

void WritePly(const std::string& path, const PointCloud& cloud, PlyEncoding encoding) {
  const std::vector<uint8_t> bytes = EncodePly(cloud, encoding);
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace vkslam
