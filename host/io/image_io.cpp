#include "vkslam/host/io/image_io.h"

#include <png.h>

#include <algorithm>
#include <cerrno>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/io/atomic_file.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {
namespace {

constexpr int kSignatureBytes = 8;
// Deflate's largest expansion: a run codes 258 bytes in at least 2 bits, i.e. 1032:1 (zlib's
// documented limit). Image data that would need more compressed bytes than the file holds is
// refused before anything is allocated.
constexpr uint64_t kMaxDeflateRatio = 1032;

// libpng reports errors by longjmp. The functions that call setjmp (ReadHeader, PrepareRows,
// ReadRows, WriteRows) touch only this plain struct through a pointer and call only libpng, so
// a longjmp never skips a destructor and no local is modified between setjmp and longjmp.
// Buffers and strings live in their C++ callers, above the setjmp frame.
struct PngSession {
  png_structp png = nullptr;
  png_infop info = nullptr;
  const uint8_t* data = nullptr;  // reading: the whole file
  size_t size = 0;
  size_t pos = 0;
  bool past_end = false;          // reading: libpng asked for bytes beyond the end
  std::FILE* file = nullptr;      // writing: owned by WriteFileAtomicallyC
  int write_errno = 0;            // writing: errno of the first failed fwrite
  char message[256] = {};
};

struct PngHeader {
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int bit_depth = 0;
  int color_type = 0;
  int interlace = 0;
};

enum class PixelMode { kGrey16, kRgb8 };

[[noreturn]] void OnPngError(png_structp png, png_const_charp message) {
  auto* session = static_cast<PngSession*>(png_get_error_ptr(png));
  std::snprintf(session->message, sizeof(session->message), "%s", message);
  png_longjmp(png, 1);
}

// Warnings (e.g. a bad ancillary-chunk CRC or an odd iCCP profile) do not affect the pixels.
void OnPngWarning(png_structp, png_const_charp) {}

void ReadFromMemory(png_structp png, png_bytep out, png_size_t count) {
  auto* session = static_cast<PngSession*>(png_get_io_ptr(png));
  if (count > session->size - session->pos) {
    session->past_end = true;
    png_error(png, "file ends inside the image data");
  }
  std::memcpy(out, session->data + session->pos, count);
  session->pos += count;
}

void WriteToFile(png_structp png, png_bytep bytes, png_size_t count) {
  auto* session = static_cast<PngSession*>(png_get_io_ptr(png));
  errno = 0;
  if (std::fwrite(bytes, 1, count, session->file) != count) {
    session->write_errno = errno != 0 ? errno : EIO;
    png_error(png, "write failed");
  }
}

void FlushFile(png_structp png) {
  auto* session = static_cast<PngSession*>(png_get_io_ptr(png));
  std::fflush(session->file);  // a failure is seen by ferror in WriteFileAtomicallyC
}

class ScopedReadSession {
 public:
  ScopedReadSession() = default;
  ScopedReadSession(const ScopedReadSession&) = delete;
  ScopedReadSession& operator=(const ScopedReadSession&) = delete;
  ~ScopedReadSession() {
    if (session_.png != nullptr) png_destroy_read_struct(&session_.png, &session_.info, nullptr);
  }
  PngSession* get() { return &session_; }

 private:
  PngSession session_;
};

class ScopedWriteSession {
 public:
  ScopedWriteSession() = default;
  ScopedWriteSession(const ScopedWriteSession&) = delete;
  ScopedWriteSession& operator=(const ScopedWriteSession&) = delete;
  ~ScopedWriteSession() {
    if (session_.png != nullptr) png_destroy_write_struct(&session_.png, &session_.info);
  }
  PngSession* get() { return &session_; }

 private:
  PngSession session_;
};

bool ReadHeader(PngSession* session, PngHeader* header) {
  if (setjmp(png_jmpbuf(session->png))) return false;
  png_set_read_fn(session->png, session, ReadFromMemory);
  png_set_sig_bytes(session->png, kSignatureBytes);
  png_read_info(session->png, session->info);
  png_get_IHDR(session->png, session->info, &header->width, &header->height,
               &header->bit_depth, &header->color_type, &header->interlace, nullptr, nullptr);
  return true;
}

// Sets the transforms for `mode` and reports the decoded row layout. 16-bit samples are left
// in PNG (big-endian) byte order; the caller assembles them, so no host-endianness test.
bool PrepareRows(PngSession* session, PixelMode mode, const PngHeader* header,
                 png_size_t* row_bytes, int* channels, int* bit_depth) {
  if (setjmp(png_jmpbuf(session->png))) return false;
  if (mode == PixelMode::kRgb8) {
    if (header->color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(session->png);
    if ((header->color_type & PNG_COLOR_MASK_COLOR) == 0) {
      if (header->bit_depth < 8) png_set_expand_gray_1_2_4_to_8(session->png);
      png_set_gray_to_rgb(session->png);
    }
    if (header->bit_depth == 16) png_set_scale_16(session->png);
    // Also drops the alpha that palette expansion creates from a tRNS chunk.
    png_set_strip_alpha(session->png);
  }
  png_set_interlace_handling(session->png);
  png_read_update_info(session->png, session->info);
  *row_bytes = png_get_rowbytes(session->png, session->info);
  *channels = png_get_channels(session->png, session->info);
  *bit_depth = png_get_bit_depth(session->png, session->info);
  return true;
}

bool ReadRows(PngSession* session, png_bytepp rows) {
  if (setjmp(png_jmpbuf(session->png))) return false;
  png_read_image(session->png, rows);
  png_read_end(session->png, nullptr);
  return true;
}

bool WriteRows(PngSession* session, const PngHeader* header, png_bytepp rows) {
  if (setjmp(png_jmpbuf(session->png))) return false;
  png_set_write_fn(session->png, session, WriteToFile, FlushFile);
  png_set_IHDR(session->png, session->info, header->width, header->height, header->bit_depth,
               header->color_type, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_write_info(session->png, session->info);
  png_write_image(session->png, rows);
  png_write_end(session->png, nullptr);
  return true;
}

std::string Quoted(const std::string& path) { return "'" + path + "'"; }

std::string FormatName(int bit_depth, int color_type) {
  const char* colour = "unknown colour type";
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY: colour = "greyscale"; break;
    case PNG_COLOR_TYPE_GRAY_ALPHA: colour = "greyscale+alpha"; break;
    case PNG_COLOR_TYPE_RGB: colour = "RGB"; break;
    case PNG_COLOR_TYPE_RGB_ALPHA: colour = "RGBA"; break;
    case PNG_COLOR_TYPE_PALETTE: colour = "palette"; break;
  }
  return std::to_string(bit_depth) + "-bit " + colour;
}

int ChannelsOf(int color_type) {
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY_ALPHA: return 2;
    case PNG_COLOR_TYPE_RGB: return 3;
    case PNG_COLOR_TYPE_RGB_ALPHA: return 4;
    default: return 1;  // greyscale, palette
  }
}

// The bytes of all IDAT chunks' data: a walk over the chunk lengths, stopping at IEND or at the
// first chunk that runs past the end (libpng reports that one while decoding).
uint64_t IdatBytes(const uint8_t* data, size_t size) {
  uint64_t total = 0;
  size_t pos = kSignatureBytes;
  while (size >= 8 && pos <= size - 8) {
    const uint64_t length = (uint64_t(data[pos]) << 24) | (uint64_t(data[pos + 1]) << 16) |
                            (uint64_t(data[pos + 2]) << 8) | uint64_t(data[pos + 3]);
    const uint8_t* type = data + pos + 4;
    if (std::memcmp(type, "IEND", 4) == 0) break;
    const uint64_t available = size - pos - 8;
    if (std::memcmp(type, "IDAT", 4) == 0) total += std::min(length, available);
    if (length + 4 > available) break;
    pos += size_t(length) + 12;
  }
  return total;
}

// Decodes the PNG in [data, data + size) into rows of `row_bytes` bytes. `what` ("depth PNG",
// "PNG") and `name` start messages.
std::vector<uint8_t> DecodePng(const uint8_t* data, size_t size, const std::string& name,
                               PixelMode mode, const char* what, const PngReadOptions& options,
                               int* width, int* height, png_size_t* row_bytes) {
  ThrowIfInvalid(options.Validate());
  const std::string subject = std::string(what) + " " + Quoted(name);
  if (size < kSignatureBytes || png_sig_cmp(data, 0, kSignatureBytes) != 0) {
    throw Error(Error::Category::kIo, subject + " is not a PNG file (" +
                                          (size < kSignatureBytes
                                               ? "shorter than the 8-byte signature"
                                               : "no PNG signature") +
                                          ")");
  }
  ScopedReadSession scoped;
  PngSession* session = scoped.get();
  session->data = data;
  session->size = size;
  session->pos = kSignatureBytes;
  session->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, session, OnPngError, OnPngWarning);
  if (session->png != nullptr) session->info = png_create_info_struct(session->png);
  if (session->png == nullptr || session->info == nullptr) {
    throw Error(Error::Category::kIo,
                "cannot decode " + subject + ": libpng could not allocate its state");
  }
  auto decode_failure = [&]() {
    return Error(Error::Category::kIo, subject +
                                           (session->past_end ? " is truncated" : " is corrupt") +
                                           " (libpng: " + session->message + ")");
  };

  PngHeader header;
  if (!ReadHeader(session, &header)) throw decode_failure();
  if (mode == PixelMode::kGrey16 &&
      (header.bit_depth != 16 || header.color_type != PNG_COLOR_TYPE_GRAY)) {
    throw Error(Error::Category::kInvalidArgument,
                subject + " is " + FormatName(header.bit_depth, header.color_type) +
                    "; expected 16-bit greyscale");
  }
  const uint64_t pixels_declared = uint64_t(header.width) * uint64_t(header.height);
  if (pixels_declared > options.max_pixels) {
    throw Error(Error::Category::kUnsupported,
                subject + " is " + std::to_string(header.width) + "x" +
                    std::to_string(header.height) + " pixels; at most " +
                    std::to_string(options.max_pixels) +
                    " pixels are accepted (PngReadOptions::max_pixels)");
  }
  // The samples the header declares need at least this many compressed bytes; checked before
  // the image buffer is allocated, so a small file cannot make the reader reserve gigabytes.
  const uint64_t sample_bytes =
      (pixels_declared * uint64_t(ChannelsOf(header.color_type) * header.bit_depth) + 7) / 8;
  const uint64_t idat_bytes = IdatBytes(data, size);
  if (sample_bytes > idat_bytes * kMaxDeflateRatio) {
    throw Error(Error::Category::kIo,
                subject + " is truncated or corrupt: its header declares " +
                    std::to_string(header.width) + "x" + std::to_string(header.height) + " " +
                    FormatName(header.bit_depth, header.color_type) + " (" +
                    std::to_string(sample_bytes) + " bytes of samples), but its " +
                    std::to_string(idat_bytes) +
                    " bytes of image data (IDAT) decompress to at most " +
                    std::to_string(idat_bytes * kMaxDeflateRatio) + " bytes");
  }

  int channels = 0;
  int bit_depth = 0;
  if (!PrepareRows(session, mode, &header, row_bytes, &channels, &bit_depth)) {
    throw decode_failure();
  }
  const int want_channels = mode == PixelMode::kGrey16 ? 1 : 3;
  const int want_depth = mode == PixelMode::kGrey16 ? 16 : 8;
  if (channels != want_channels || bit_depth != want_depth ||
      *row_bytes != size_t(header.width) * size_t(want_channels * want_depth / 8)) {
    throw Error(Error::Category::kUnsupported,
                subject + " (" + FormatName(header.bit_depth, header.color_type) +
                    ") decodes to " + std::to_string(channels) + " channel(s) of " +
                    std::to_string(bit_depth) + " bits; expected " +
                    std::to_string(want_channels) + " of " + std::to_string(want_depth));
  }

  std::vector<uint8_t> pixels(*row_bytes * header.height);
  std::vector<png_bytep> rows(header.height);
  for (png_uint_32 v = 0; v < header.height; ++v) rows[v] = pixels.data() + v * *row_bytes;
  if (!ReadRows(session, rows.data())) throw decode_failure();
  *width = int(header.width);
  *height = int(header.height);
  return pixels;
}

void CheckWritable(const std::string& path, int width, int height, size_t size) {
  if (width <= 0 || height <= 0) {
    throw Error(Error::Category::kInvalidArgument,
                "cannot write PNG " + Quoted(path) + ": image is empty (" +
                    std::to_string(width) + "x" + std::to_string(height) + ")");
  }
  if (size != size_t(width) * size_t(height)) {
    throw Error(Error::Category::kInvalidArgument,
                "cannot write PNG " + Quoted(path) + ": data holds " + std::to_string(size) +
                    " pixels; expected width * height = " + std::to_string(width) + " * " +
                    std::to_string(height));
  }
}

void EncodePng(const std::string& path, int width, int height, int bit_depth, int color_type,
               std::vector<uint8_t>* pixels) {
  const size_t row_count = size_t(height);
  const size_t row_bytes = pixels->size() / row_count;
  std::vector<png_bytep> rows(row_count);
  for (size_t v = 0; v < row_count; ++v) rows[v] = pixels->data() + v * row_bytes;

  WriteFileAtomicallyC(path, [&](std::FILE* file) {
    ScopedWriteSession scoped;
    PngSession* session = scoped.get();
    session->file = file;
    session->png =
        png_create_write_struct(PNG_LIBPNG_VER_STRING, session, OnPngError, OnPngWarning);
    if (session->png != nullptr) session->info = png_create_info_struct(session->png);
    bool ok = session->png != nullptr && session->info != nullptr;
    if (!ok) std::snprintf(session->message, sizeof(session->message), "out of memory");
    PngHeader header;
    header.width = png_uint_32(width);
    header.height = png_uint_32(height);
    header.bit_depth = bit_depth;
    header.color_type = color_type;
    ok = ok && WriteRows(session, &header, rows.data());
    if (!ok) {
      // The system's reason when the bytes did not reach the file, else libpng's.
      throw Error(Error::Category::kIo,
                  "cannot write PNG " + Quoted(path) + ": " +
                      (session->write_errno != 0 ? std::string(std::strerror(session->write_errno))
                                                 : "libpng: " + std::string(session->message)));
    }
  });
}

uint8_t ColourChannel(float n) {
  float c = (n + 1.f) * 127.5f;
  if (!(c >= 0.f)) c = 0.f;  // also catches NaN
  if (c > 255.f) c = 255.f;
  return uint8_t(c + 0.5f);
}

}  // namespace

std::string PngReadOptions::Validate() const { return {}; }

DepthImageU16 DecodeDepthPng(const uint8_t* data, size_t size,
                             const std::string& name_for_messages, const PngReadOptions& options) {
  int width = 0;
  int height = 0;
  png_size_t row_bytes = 0;
  const std::vector<uint8_t> pixels = DecodePng(data, size, name_for_messages, PixelMode::kGrey16,
                                                "depth PNG", options, &width, &height, &row_bytes);
  DepthImageU16 depth(width, height);
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = pixels.data() + size_t(v) * row_bytes;
    for (int u = 0; u < width; ++u) {
      depth.at(u, v) = uint16_t((unsigned(row[2 * u]) << 8) | unsigned(row[2 * u + 1]));
    }
  }
  return depth;
}

RgbImage DecodeRgbPng(const uint8_t* data, size_t size, const std::string& name_for_messages,
                      const PngReadOptions& options) {
  int width = 0;
  int height = 0;
  png_size_t row_bytes = 0;
  const std::vector<uint8_t> pixels = DecodePng(data, size, name_for_messages, PixelMode::kRgb8,
                                                "PNG", options, &width, &height, &row_bytes);
  RgbImage image(width, height);
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = pixels.data() + size_t(v) * row_bytes;
    for (int u = 0; u < width; ++u) {
      image.at(u, v) = Rgb8{row[3 * u], row[3 * u + 1], row[3 * u + 2]};
    }
  }
  return image;
}

DepthImageU16 ReadDepthPng(const std::string& path, const PngReadOptions& options) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "depth PNG");
  return DecodeDepthPng(bytes.data(), bytes.size(), path, options);
}

RgbImage ReadRgbPng(const std::string& path, const PngReadOptions& options) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "PNG");
  return DecodeRgbPng(bytes.data(), bytes.size(), path, options);
}

void WriteRgbPng(const std::string& path, const RgbImage& image) {
  CheckWritable(path, image.width, image.height, image.data.size());
  std::vector<uint8_t> pixels(image.data.size() * 3);
  for (size_t i = 0; i < image.data.size(); ++i) {
    pixels[3 * i] = image.data[i].r;
    pixels[3 * i + 1] = image.data[i].g;
    pixels[3 * i + 2] = image.data[i].b;
  }
  EncodePng(path, image.width, image.height, 8, PNG_COLOR_TYPE_RGB, &pixels);
}

void WriteDepthPng(const std::string& path, const DepthImageU16& depth) {
  CheckWritable(path, depth.width, depth.height, depth.data.size());
  std::vector<uint8_t> pixels(depth.data.size() * 2);
  for (size_t i = 0; i < depth.data.size(); ++i) {
    pixels[2 * i] = uint8_t(depth.data[i] >> 8);  // PNG samples are big-endian
    pixels[2 * i + 1] = uint8_t(depth.data[i] & 0xff);
  }
  EncodePng(path, depth.width, depth.height, 16, PNG_COLOR_TYPE_GRAY, &pixels);
}

RgbImage NormalsToColour(const NormalMap& normals) {
  const size_t pixel_count =
      size_t(std::max(normals.width, 0)) * size_t(std::max(normals.height, 0));
  if (normals.normals.size() != pixel_count || normals.valid.size() != pixel_count) {
    throw Error(Error::Category::kInvalidArgument,
                "NormalsToColour: a " + std::to_string(normals.width) + "x" +
                    std::to_string(normals.height) + " normal map needs " +
                    std::to_string(pixel_count) + " normals and valid flags; got " +
                    std::to_string(normals.normals.size()) + " normals and " +
                    std::to_string(normals.valid.size()) + " valid flags");
  }
  if (pixel_count == 0) return RgbImage();
  RgbImage colour(normals.width, normals.height);
  for (size_t i = 0; i < pixel_count; ++i) {
    if (normals.valid[i] != 1) continue;
    const Eigen::Vector4f& n = normals.normals[i];
    colour.data[i] = Rgb8{ColourChannel(n.x()), ColourChannel(n.y()), ColourChannel(n.z())};
  }
  return colour;
}

}  // namespace vkslam
