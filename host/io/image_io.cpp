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

namespace vkslam {
namespace {

constexpr int kSignatureBytes = 8;
// Refuse images whose decoded buffer would not fit comfortably in memory; libpng's own limit
// (1e6 x 1e6) allows far more than Image<T> should hold.
constexpr size_t kMaxPixels = size_t(1) << 28;

// libpng reports errors by longjmp. The functions that call setjmp (ReadHeader, PrepareRows,
// ReadRows, WriteRows) touch only this plain struct through a pointer and call only libpng, so
// a longjmp never skips a destructor and no local is modified between setjmp and longjmp.
// Buffers and strings live in their C++ callers, above the setjmp frame.
struct PngSession {
  png_structp png = nullptr;
  png_infop info = nullptr;
  std::FILE* file = nullptr;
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

class ScopedReadSession {
 public:
  ScopedReadSession() = default;
  ScopedReadSession(const ScopedReadSession&) = delete;
  ScopedReadSession& operator=(const ScopedReadSession&) = delete;
  ~ScopedReadSession() {
    if (session_.png != nullptr) png_destroy_read_struct(&session_.png, &session_.info, nullptr);
    if (session_.file != nullptr) std::fclose(session_.file);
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
    if (session_.file != nullptr) std::fclose(session_.file);
  }
  PngSession* get() { return &session_; }
  // Closes the file, reporting whether buffered data reached it.
  bool Close() {
    std::FILE* file = session_.file;
    session_.file = nullptr;
    return std::fclose(file) == 0;
  }

 private:
  PngSession session_;
};

bool ReadHeader(PngSession* session, PngHeader* header) {
  if (setjmp(png_jmpbuf(session->png))) return false;
  png_init_io(session->png, session->file);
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
  png_init_io(session->png, session->file);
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

// Decodes `path` into rows of `row_bytes` bytes. `what` ("depth PNG", "PNG") starts messages.
std::vector<uint8_t> DecodePng(const std::string& path, PixelMode mode, const char* what,
                               int* width, int* height, png_size_t* row_bytes) {
  ScopedReadSession scoped;
  PngSession* session = scoped.get();
  session->file = std::fopen(path.c_str(), "rb");
  if (session->file == nullptr) {
    throw Error(Error::Category::kIo, std::string("cannot open ") + what + " " + Quoted(path) +
                                          ": " + std::strerror(errno));
  }
  png_byte signature[kSignatureBytes];
  const size_t got = std::fread(signature, 1, kSignatureBytes, session->file);
  if (got != kSignatureBytes || png_sig_cmp(signature, 0, kSignatureBytes) != 0) {
    throw Error(Error::Category::kIo,
                std::string(what) + " " + Quoted(path) + " is not a PNG file (" +
                    (got != kSignatureBytes ? "shorter than the 8-byte signature"
                                            : "no PNG signature") +
                    ")");
  }
  session->png = png_create_read_struct(PNG_LIBPNG_VER_STRING, session, OnPngError, OnPngWarning);
  if (session->png != nullptr) session->info = png_create_info_struct(session->png);
  if (session->png == nullptr || session->info == nullptr) {
    throw Error(Error::Category::kIo, std::string("cannot decode ") + what + " " + Quoted(path) +
                                          ": libpng could not allocate its state");
  }
  auto decode_failure = [&]() {
    const bool truncated = std::feof(session->file) != 0;
    return Error(Error::Category::kIo,
                 std::string(what) + " " + Quoted(path) +
                     (truncated ? " is truncated" : " is corrupt") + " (libpng: " +
                     session->message + ")");
  };

  PngHeader header;
  if (!ReadHeader(session, &header)) throw decode_failure();
  if (mode == PixelMode::kGrey16 &&
      (header.bit_depth != 16 || header.color_type != PNG_COLOR_TYPE_GRAY)) {
    throw Error(Error::Category::kInvalidArgument,
                std::string(what) + " " + Quoted(path) + " is " +
                    FormatName(header.bit_depth, header.color_type) +
                    "; expected 16-bit greyscale");
  }
  if (size_t(header.width) * size_t(header.height) > kMaxPixels) {
    throw Error(Error::Category::kUnsupported,
                std::string(what) + " " + Quoted(path) + " is " + std::to_string(header.width) +
                    "x" + std::to_string(header.height) + " pixels; at most " +
                    std::to_string(kMaxPixels) + " pixels are supported");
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
                std::string(what) + " " + Quoted(path) + " (" +
                    FormatName(header.bit_depth, header.color_type) + ") decodes to " +
                    std::to_string(channels) + " channel(s) of " + std::to_string(bit_depth) +
                    " bits; expected " + std::to_string(want_channels) + " of " +
                    std::to_string(want_depth));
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

  ScopedWriteSession scoped;
  PngSession* session = scoped.get();
  session->file = std::fopen(path.c_str(), "wb");
  if (session->file == nullptr) {
    throw Error(Error::Category::kIo, "cannot open PNG " + Quoted(path) +
                                          " for writing: " + std::strerror(errno));
  }
  session->png = png_create_write_struct(PNG_LIBPNG_VER_STRING, session, OnPngError, OnPngWarning);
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
    scoped.Close();
    throw Error(Error::Category::kIo,
                "cannot write PNG " + Quoted(path) + " (libpng: " + session->message + ")");
  }
  errno = 0;
  if (!scoped.Close()) {
    const int close_errno = errno;
    throw Error(Error::Category::kIo, "cannot write PNG " + Quoted(path) + ": " +
                                          (close_errno != 0 ? std::strerror(close_errno)
                                                            : "close failed"));
  }
}

uint8_t ColourChannel(float n) {
  float c = (n + 1.f) * 127.5f;
  if (!(c >= 0.f)) c = 0.f;  // also catches NaN
  if (c > 255.f) c = 255.f;
  return uint8_t(c + 0.5f);
}

}  // namespace

DepthImageU16 ReadDepthPng(const std::string& path) {
  int width = 0;
  int height = 0;
  png_size_t row_bytes = 0;
  const std::vector<uint8_t> pixels =
      DecodePng(path, PixelMode::kGrey16, "depth PNG", &width, &height, &row_bytes);
  DepthImageU16 depth(width, height);
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = pixels.data() + size_t(v) * row_bytes;
    for (int u = 0; u < width; ++u) {
      depth.at(u, v) = uint16_t((unsigned(row[2 * u]) << 8) | unsigned(row[2 * u + 1]));
    }
  }
  return depth;
}

RgbImage ReadRgbPng(const std::string& path) {
  int width = 0;
  int height = 0;
  png_size_t row_bytes = 0;
  const std::vector<uint8_t> pixels =
      DecodePng(path, PixelMode::kRgb8, "PNG", &width, &height, &row_bytes);
  RgbImage image(width, height);
  for (int v = 0; v < height; ++v) {
    const uint8_t* row = pixels.data() + size_t(v) * row_bytes;
    for (int u = 0; u < width; ++u) {
      image.at(u, v) = Rgb8{row[3 * u], row[3 * u + 1], row[3 * u + 2]};
    }
  }
  return image;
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
