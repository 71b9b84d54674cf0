// GLSL only (the CPU twin reads its mask directly): whether pixel px gets a normal under the
// push block's NormalsCellPush `mask` and the shader's mask_words (uint8 per cell, 4 per word,
// raster order). The last cell row and column also take the pixels past cells << level.
#ifndef VKSLAM_NORMALS_CELL_MASK_GLSL
#define VKSLAM_NORMALS_CELL_MASK_GLSL

bool CellWanted(ivec2 px) {
  if (mask.cells.x == 0) return true;
  int level = mask.cells.y;
  int c = min(px.y >> level, mask.cells.w - 1) * mask.cells.z + min(px.x >> level, mask.cells.z - 1);
  return ((mask_words[c >> 2] >> (8 * (c & 3))) & 0xffu) != 0u;
}

#endif
