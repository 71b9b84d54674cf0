// Writes the seed corpus of fuzz_png into the folder given as its argument: small PNGs of every
// colour type and bit depth the readers meet (16-bit grey depth, RGB, RGBA, palette with tRNS,
// 1-bit grey, 16-bit RGB interlaced), made with libpng so no binary seed is kept in the tree.
#include <png.h>

#include <cstdio>
#include <string>
#include <vector>

namespace {

bool Write(const std::string& path, int width, int height, int bit_depth, int color_type,
           int interlace) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) return false;
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
  png_infop info = png_create_info_struct(png);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    std::fclose(file);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, png_uint_32(width), png_uint_32(height), bit_depth, color_type, interlace,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  if (color_type == PNG_COLOR_TYPE_PALETTE) {
    png_color palette[4] = {{0, 0, 0}, {255, 0, 0}, {0, 255, 0}, {0, 0, 255}};
    png_set_PLTE(png, info, palette, 4);
    png_byte alpha[2] = {0, 128};
    png_set_tRNS(png, info, alpha, 2, nullptr);
  }
  png_write_info(png, info);
  const int channels = color_type == PNG_COLOR_TYPE_RGB    ? 3
                       : color_type == PNG_COLOR_TYPE_RGBA ? 4
                                                           : 1;
  const size_t row_bytes = (size_t(width) * size_t(channels * bit_depth) + 7) / 8;
  const int passes = png_set_interlace_handling(png);
  std::vector<png_byte> row(row_bytes);
  for (int pass = 0; pass < passes; ++pass) {
    for (int v = 0; v < height; ++v) {
      for (size_t i = 0; i < row_bytes; ++i) row[i] = png_byte((i * 37 + size_t(v) * 11) & 0xff);
      // 4-bit palette indices below the palette's 4 entries.
      if (color_type == PNG_COLOR_TYPE_PALETTE) {
        for (png_byte& b : row) b &= 0x33;
      }
      png_write_row(png, row.data());
    }
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return std::fclose(file) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_png_seeds <folder>\n");
    return 2;
  }
  const std::string folder = std::string(argv[1]) + "/";
  const bool ok =
      Write(folder + "depth16.png", 8, 6, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE) &&
      Write(folder + "rgb8.png", 5, 3, 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE) &&
      Write(folder + "rgba8.png", 4, 4, 8, PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE) &&
      Write(folder + "palette4.png", 7, 2, 4, PNG_COLOR_TYPE_PALETTE, PNG_INTERLACE_NONE) &&
      Write(folder + "grey1.png", 9, 3, 1, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE) &&
      Write(folder + "rgb16_adam7.png", 9, 9, 16, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_ADAM7);
  return ok ? 0 : 1;
}
