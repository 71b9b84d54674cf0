// PNG reading and writing for depth and colour images, and normal-map colouring.
//
// All functions decode and encode with libpng (no other image library). Images follow
// kernels/core/image.h: row-major, tightly packed, pixel (u, v) = (column, row) at
// data[v * width + u], (0, 0) the top-left pixel as stored in the file.
//
// Errors (vkslam::Error), every message naming the path (or the name given to a Decode*):
//   kIo              the file cannot be opened or is a directory, is not a PNG, is truncated or
//                    corrupt (including a header that declares more samples than its IDAT bytes
//                    can inflate to, see PngReadOptions), or cannot be written (the message
//                    gives the system's reason; the file that was there is kept, see
//                    host/io/atomic_file.h).
//   kInvalidArgument the PNG has a pixel format the function does not accept (the message
//                    states the file's bit depth and colour type and what was expected), or
//                    an image to be written is empty or its data size != width * height.
//   kUnsupported     the PNG has more than PngReadOptions::max_pixels pixels.
//
// The functions keep no state between calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "vkslam/kernels/core/image.h"
#include "vkslam/kernels/image/normals.h"

namespace vkslam {

// Limits of the PNG readers. Both are checked on the header, before any image buffer exists,
// so a decompression bomb (a few bytes declaring a huge image) fails fast and small:
//  - width * height must not exceed max_pixels;
//  - the header's samples (width * height * channels * bit depth / 8 bytes) must fit in what
//    the file's IDAT bytes can inflate to at deflate's largest ratio, 1032:1. A real PNG always
//    passes; a bomb is refused as truncated or corrupt (kIo).
// Only then are the decoded rows allocated (width * height * 2 bytes for depth, * 3 for RGB).
struct PngReadOptions {
  // 64 Mi pixels (8192 x 8192): a 128 MiB depth image, beyond any depth sensor; the kernels'
  // working set is several times the image. Raise it for bigger images.
  uint64_t max_pixels = uint64_t(1) << 26;

  // Empty when every field is in range, else the first broken rule naming the field. Every
  // value is in range (0 refuses every PNG, as kUnsupported).
  std::string Validate() const;
};

// Reads a 16-bit single-channel (greyscale, no alpha) PNG such as a TUM RGB-D or Kinect depth
// frame. Values are returned exactly as stored, in sensor units (TUM: metres = value / 5000;
// 0 = no measurement); PNG's big-endian samples are converted to host order, no gamma or
// scaling is applied. Interlaced files are accepted.
// Throws kInvalidArgument for any other format, e.g.
//   "depth PNG 'x.png' is 8-bit RGB; expected 16-bit greyscale".
DepthImageU16 ReadDepthPng(const std::string& path, const PngReadOptions& options = {});

// ReadDepthPng on the bytes of a PNG file in memory (need not outlive the call);
// `name_for_messages` names the input in errors.
DepthImageU16 DecodeDepthPng(const uint8_t* data, size_t size,
                             const std::string& name_for_messages,
                             const PngReadOptions& options = {});

// Reads any PNG as 8-bit RGB: palette entries are expanded, greyscale is replicated into
// r = g = b, 16-bit samples are scaled to 8 bits (round(v * 255 / 65535)), and alpha or a
// transparency chunk is dropped without compositing. No gamma or colour-profile conversion.
RgbImage ReadRgbPng(const std::string& path, const PngReadOptions& options = {});

// ReadRgbPng on the bytes of a PNG file in memory.
RgbImage DecodeRgbPng(const uint8_t* data, size_t size, const std::string& name_for_messages,
                      const PngReadOptions& options = {});

// Writes an 8-bit RGB PNG (non-interlaced, default zlib compression), replacing `path`
// atomically (host/io/atomic_file.h).
void WriteRgbPng(const std::string& path, const RgbImage& image);

// Writes a 16-bit greyscale PNG with the values unchanged (the inverse of ReadDepthPng), so
// a depth image round-trips bit-exactly.
void WriteDepthPng(const std::string& path, const DepthImageU16& depth);

// Colours a normal map the usual way for viewing: for each pixel with valid[i] == 1,
//   (r, g, b) = round((n + 1) / 2 * 255) for n = (nx, ny, nz),
// each channel clamped to [0, 255], in the camera frame of kernels/core/camera.h (x right, y down,
// z forward). Normals face the camera, so a surface seen head-on (n ~ (0, 0, -1)) is olive
// (128, 128, 0); red grows as the normal turns right (+x), green as it turns down (+y).
// Pixels with valid[i] != 1 are black (0, 0, 0). The result has the map's width and height;
// an empty map gives an empty image.
// Throws kInvalidArgument when normals.normals or normals.valid does not hold width * height
// entries.
RgbImage NormalsToColour(const NormalMap& normals);

}  // namespace vkslam
