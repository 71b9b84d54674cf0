#include "vkslam/host/io/pcd_io.h"

#include <liblzf/lzf.h>

#include <array>
#include <string_view>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/point_cloud_io_internal.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {

using namespace internal;  // this file's shared helpers

namespace {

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

// The raw bytes of a binary_compressed body that starts at `body`: points * stride of them, or
// a named error. LZF turns at most 3 input bytes into 264 output bytes, so a raw size beyond
// 88 times the compressed size is refused before anything is allocated.
std::vector<uint8_t> DecompressPcdBody(const uint8_t* data, size_t size, size_t body,
                                       uint64_t points, uint64_t stride, const Source& source) {
  constexpr uint64_t kLzfMaxRatio = 88;
  if (size - body < 8) {
    source.FailByte(body, "binary_compressed body is shorter than its 8-byte size header");
  }
  const uint32_t compressed = Load<uint32_t>(data + body, !kHostLittleEndian);
  const uint32_t raw_size = Load<uint32_t>(data + body + 4, !kHostLittleEndian);
  if (compressed > size - body - 8) {
    source.FailByte(body, "binary_compressed block of " + Str(compressed) + " bytes, but only " +
                              Str(size - body - 8) + " follow its size header");
  }
  if (uint64_t(raw_size) != points * stride) {
    source.FailByte(body + 4, "binary_compressed raw size " + Str(raw_size) + " is not POINTS " +
                                  Str(points) + " x " + Str(stride) + " bytes per point");
  }
  if (uint64_t(raw_size) > kLzfMaxRatio * uint64_t(compressed)) {
    source.FailByte(body + 4, "binary_compressed raw size " + Str(raw_size) +
                                  " is more than LZF can expand " + Str(compressed) + " bytes to");
  }
  std::vector<uint8_t> raw(raw_size);
  if (raw_size == 0) return raw;
  const unsigned int got = lzf_decompress(data + body + 8, compressed, raw.data(), raw_size);
  if (got != raw_size) {
    source.FailByte(body + 8, "binary_compressed block is not LZF data of " + Str(raw_size) +
                                  " bytes (" +
                                  (got == 0 ? std::string("corrupt, or it expands further")
                                            : "it expands to " + Str(got)) +
                                  ")");
  }
  return raw;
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

  if (encoding != PcdData::kAscii) {
    // binary: records of `stride` bytes, fields interleaved. binary_compressed (PCL's writer):
    // uint32 compressed size, uint32 raw size, then an LZF block whose raw bytes hold each
    // field for all points before the next field (x x x ... y y y ...).
    const uint8_t* records = data + body;
    std::vector<uint8_t> raw;
    if (encoding == PcdData::kBinaryCompressed) {
      raw = DecompressPcdBody(data, size, body, points, stride, source);
      records = raw.data();
    } else if (points > remaining / stride) {
      source.FailByte(body, TruncatedBody(points, stride, "point data (" + Str(points) +
                                                              " points)", body, size));
    }
    CloudBuilder builder(size_t(points), normals == 3, have_packed_colour,
                         taken[kIntensity] != 0);
    struct Take {
      size_t offset;  // of point 0's value
      size_t step;    // from one point's value to the next
      ScalarType type;
      int slot;
      bool packed;
    };
    std::vector<Take> takes;
    size_t offset = 0;
    for (const PcdField& field : fields) {
      const size_t field_bytes = size_t(field.size * field.count);
      ScalarType type = ScalarType::kUint32;
      if (field.slot >= 0 && !field.packed_colour) PcdScalarType(field.type, field.size, &type);
      if (field.slot >= 0) {
        if (encoding == PcdData::kBinary) {
          takes.push_back({offset, size_t(stride), type, field.slot, field.packed_colour});
        } else {
          takes.push_back(
              {offset * size_t(points), field_bytes, type, field.slot, field.packed_colour});
        }
      }
      offset += field_bytes;
    }
    const bool swap = !kHostLittleEndian;
    for (uint64_t p = 0; p < points; ++p) {
      uint32_t packed = 0;
      for (const Take& take : takes) {
        const uint8_t* value = records + take.offset + size_t(p) * take.step;
        if (take.packed) {
          packed = Load<uint32_t>(value, swap);
        } else {
          values[size_t(take.slot)] = LoadAsFloat(value, take.type, swap);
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

}  // namespace

PointCloud ParsePcd(const uint8_t* data, size_t size, const std::string& name_for_messages) {
  const Source source("PCD", name_for_messages);
  CheckData(data, size, source);
  return ParsePcdImpl(data, size, source);
}

PointCloud ReadPcd(const std::string& path) {
  const std::vector<uint8_t> bytes = ReadFileBytes(path, "PCD file");
  return ParsePcd(bytes.data(), bytes.size(), path);
}

}  // namespace vkslam
