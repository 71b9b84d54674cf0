// PCD (Point Cloud Library) reader.
// Contract common to every point-cloud reader (errors, values, limits): point_cloud_io.h.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

// --- PCD (Point Cloud Library), v0.7 headers and older ones (VERSION .5 / 0.6, or no VERSION,
// COUNT or VIEWPOINT line: COUNT defaults to 1, HEIGHT to 1, POINTS to WIDTH * HEIGHT; when
// POINTS is given it must equal WIDTH * HEIGHT). '#' lines are comments; keywords are matched
// case-insensitively; DATA ends the header. Fields taken:
//   x y z                          required, COUNT 1, TYPE I / U (SIZE 1 2 4 8) or F (SIZE 4 8);
//   normal_x normal_y normal_z     optional, all three or none -> normals;
//   rgb or rgba                    optional, SIZE 4, packed 0x00RRGGBB (alpha byte ignored):
//                                  TYPE F is the float's bit pattern, U / I the integer ->
//                                  colours = byte / 255;
//   intensity                      optional, any numeric type.
// Any other field (padding "_", curvature, label, ...) may have any SIZE >= 1, TYPE I / U / F
// and COUNT >= 1: it is skipped (in ASCII bodies its tokens are counted, not parsed).
// DATA ascii: one point per line, sum(COUNT) tokens; blank lines are skipped; exactly POINTS
// point lines. DATA binary: POINTS records of sum(SIZE * COUNT) bytes right after the DATA
// line, little-endian, fields interleaved; bytes after the last record are ignored.
// DATA binary_compressed (PCL's default for saved clouds): uint32 compressed size, uint32 raw
// size (must be POINTS x the record size), an LZF block (liblzf) of the fields one after the
// other, each for every point. HEIGHT > 1 gives an organized cloud (width,
// height kept; NaN points kept as NaN). VIEWPOINT is checked for 7 numbers and not applied.
PointCloud ReadPcd(const std::string& path);
PointCloud ParsePcd(const uint8_t* data, size_t size, const std::string& name_for_messages);

}  // namespace vkslam
