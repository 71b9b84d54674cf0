// Plane stage 4 (kernels/image/planes.h), connected components: raster-order numbering, a
// flood-fill reference on adversarial shapes (both backends), and CPU vs Vulkan on the offset
// classes of real frames.
#include "vkslam/tests/kernels/image/planes_test_support.h"

namespace vkslam::testing {
namespace {

TEST_P(PlaneStagesTest, ComponentsNumberedInRasterOrderOfFirstPixel) {
  Image<uint16_t> classes(5, 4, 0);
  classes.data = {1, 1, 0, 2, 2,  //
                  0, 1, 0, 2, 0,  //
                  3, 0, 0, 0, 2,  //
                  3, 3, 1, 1, 0};
  Context& c = context();
  const ComponentLabels l = LabelConnectedComponents(c, classes);
  EXPECT_EQ(l.count, 5);
  const std::vector<uint32_t> expected = {1, 1, 0, 2, 2,  //
                                          0, 1, 0, 2, 0,  //
                                          3, 0, 0, 0, 4,  //
                                          3, 3, 5, 5, 0};
  EXPECT_EQ(l.labels.data, expected);
  // A U whose arms join only in the last row is one component; diagonal contact is not 4-connected;
  // equal class is required.
  Image<uint16_t> u(4, 3, 0);
  u.data = {7, 0, 7, 9,  //
            7, 0, 7, 0,  //
            7, 7, 7, 8};
  const ComponentLabels lu = LabelConnectedComponents(c, u);
  EXPECT_EQ(lu.count, 3);
  EXPECT_EQ(lu.labels.data, (std::vector<uint32_t>{1, 0, 1, 2, 1, 0, 1, 0, 1, 1, 1, 3}));
}

// Reference labelling by breadth-first flood fill from each unlabelled pixel in raster order
// (so components are numbered by their first pixel, as kernels/image/planes.h specifies).
ComponentLabels FloodFillComponents(const Image<uint16_t>& classes) {
  const int w = classes.width, h = classes.height;
  ComponentLabels out;
  out.labels = Image<uint32_t>(w, h, 0u);
  std::vector<size_t> queue;
  for (size_t start = 0; start < classes.data.size(); ++start) {
    if (classes.data[start] == 0 || out.labels.data[start] != 0) continue;
    const uint32_t label = uint32_t(++out.count);
    const uint16_t c = classes.data[start];
    queue.assign(1, start);
    out.labels.data[start] = label;
    while (!queue.empty()) {
      const size_t i = queue.back();
      queue.pop_back();
      const int u = int(i % size_t(w)), v = int(i / size_t(w));
      const int du[] = {-1, 1, 0, 0}, dv[] = {0, 0, -1, 1};
      for (int k = 0; k < 4; ++k) {
        const int x = u + du[k], y = v + dv[k];
        if (x < 0 || x >= w || y < 0 || y >= h) continue;
        const size_t j = size_t(y) * size_t(w) + size_t(x);
        if (classes.data[j] != c || out.labels.data[j] != 0) continue;
        out.labels.data[j] = label;
        queue.push_back(j);
      }
    }
  }
  return out;
}

// Class images that are hard for a parallel labelling: long thin paths (deep trees, many
// hooks), one pixel per component, one component everywhere, degenerate shapes.
std::vector<std::pair<std::string, Image<uint16_t>>> AdversarialClassImages() {
  std::vector<std::pair<std::string, Image<uint16_t>>> images;
  auto add = [&](const std::string& name, Image<uint16_t> image) {
    images.emplace_back(name, std::move(image));
  };
  {
    // A square spiral one pixel wide (class 3) with one-pixel gaps (class 0) between its
    // turns: walk, and turn right where the next pixel or the one after it is taken or outside.
    const int w = 101, h = 97;
    Image<uint16_t> s(w, h, 0);
    auto inside = [&](int u, int v) { return u >= 0 && u < w && v >= 0 && v < h; };
    auto free_ahead = [&](int u, int v, int du, int dv) {
      const int u1 = u + du, v1 = v + dv, u2 = u1 + du, v2 = v1 + dv;
      return inside(u1, v1) && s.at(u1, v1) == 0 && !(inside(u2, v2) && s.at(u2, v2) != 0);
    };
    int u = 0, v = 0, du = 1, dv = 0;
    s.at(0, 0) = 3;
    for (;;) {
      if (!free_ahead(u, v, du, dv)) {
        const int t = du;
        du = -dv;
        dv = t;
        if (!free_ahead(u, v, du, dv)) break;
      }
      u += du;
      v += dv;
      s.at(u, v) = 3;
    }
    add("spiral 101x97", std::move(s));
  }
  {
    // A snake: rows of class 1 joined alternately at the right and left ends, separated by rows
    // of class 2 (themselves one comb-shaped component per gap); the snake's first pixel is 0.
    const int w = 160, h = 120;
    Image<uint16_t> s(w, h, 2);
    for (int v = 0; v < h; v += 2) {
      for (int u = 0; u < w; ++u) s.at(u, v) = 1;
      if (v + 1 < h) s.at((v / 2) % 2 == 0 ? w - 1 : 0, v + 1) = 1;
    }
    // The same turned by 90 degrees: columns joined at the bottom and top.
    Image<uint16_t> t(h, w, 0);
    for (int v = 0; v < w; ++v) {
      for (int u = 0; u < h; ++u) t.at(u, v) = s.at(v, u);
    }
    add("snake 160x120", std::move(s));
    add("snake 120x160 (columns)", std::move(t));
  }
  {
    // A comb: teeth (class 5) joined only in the last row, so every tooth is its own tree until
    // the bottom row links them all; and its mirror image, joined in the first row.
    const int w = 129, h = 64;
    Image<uint16_t> comb(w, h, 0), mirror(w, h, 0);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; u += 2) comb.at(u, v) = mirror.at(u, v) = 5;
    }
    for (int u = 0; u < w; ++u) comb.at(u, h - 1) = mirror.at(u, 0) = 5;
    add("comb 129x64", std::move(comb));
    add("comb mirrored 129x64", std::move(mirror));
  }
  {
    Image<uint16_t> checker(64, 65, 0), blocks(65, 63, 0), diagonal(33, 33, 0);
    for (int v = 0; v < checker.height; ++v) {
      for (int u = 0; u < checker.width; ++u) checker.at(u, v) = uint16_t(1 + (u + v) % 2);
    }
    for (int v = 0; v < blocks.height; ++v) {
      for (int u = 0; u < blocks.width; ++u) {
        blocks.at(u, v) = ((u / 2 + v / 2) % 2) ? uint16_t(65535) : uint16_t(0);
      }
    }
    // Stairs of one class touching only at corners: not 4-connected.
    for (int v = 0; v < diagonal.height; ++v) diagonal.at(v, v) = 7;
    add("checkerboard of classes 1 and 2, 64x65", std::move(checker));
    add("2x2 checkerboard of class 65535 and 0, 65x63", std::move(blocks));
    add("diagonal 33x33", std::move(diagonal));
  }
  add("one class 640x480", Image<uint16_t>(640, 480, 9));
  add("all zero 160x120", Image<uint16_t>(160, 120, 0));
  add("1x1", Image<uint16_t>(1, 1, 4));
  {
    Image<uint16_t> row(1000, 1, 1), column(1, 999, 1);
    for (int u = 0; u < 1000; ++u) row.at(u, 0) = uint16_t(u % 7 == 6 ? 0 : 1 + (u / 97) % 2);
    for (int v = 0; v < 999; ++v) column.at(0, v) = uint16_t(v % 5 == 4 ? 2 : 1);
    add("1000x1", std::move(row));
    add("1x999", std::move(column));
    add("1x65 one class", Image<uint16_t>(1, 65, 3));
    add("65x1 one class", Image<uint16_t>(65, 1, 3));
  }
  {
    // Random classes 0..3 (fixed seed): many small components of every shape, odd sizes.
    uint32_t state = 12345;
    auto next = [&] {
      state = state * 1664525u + 1013904223u;
      return state >> 16;
    };
    for (auto [w, h] : {std::pair{641, 479}, {63, 64}, {33, 1}}) {
      Image<uint16_t> r(w, h, 0);
      for (uint16_t& c : r.data) c = uint16_t(next() % 4);
      add("random 0..3 " + std::to_string(w) + "x" + std::to_string(h), std::move(r));
    }
    // Random but mostly one class: large components with ragged borders and holes.
    Image<uint16_t> ragged(640, 480, 0);
    for (uint16_t& c : ragged.data) c = next() % 8 == 0 ? uint16_t(next() % 3) : uint16_t(1);
    add("ragged 640x480", std::move(ragged));
  }
  return images;
}

TEST_P(PlaneStagesTest, ComponentsMatchAFloodFill) {
  for (const auto& [name, classes] : AdversarialClassImages()) {
    const ComponentLabels expected = FloodFillComponents(classes);
    const ComponentLabels got = LabelConnectedComponents(context(), classes);
    ASSERT_EQ(got.labels.width, classes.width) << name;
    ASSERT_EQ(got.labels.height, classes.height) << name;
    EXPECT_EQ(got.count, expected.count) << name;
    EXPECT_EQ(Mismatches(expected.labels, got.labels, name + " (flood fill vs this backend)"), 0u)
        << name;
  }
  // The spiral and the snake are one component each, the checkerboard has one per pixel.
  for (const auto& [name, classes] : AdversarialClassImages()) {
    const int count = LabelConnectedComponents(context(), classes).count;
    if (name.rfind("spiral", 0) == 0 || name.rfind("one class", 0) == 0) {
      EXPECT_EQ(count, 1) << name;
    }
    if (name.rfind("snake", 0) == 0) EXPECT_EQ(count, 1 + 60) << name;  // + the 60 gap rows
    if (name.rfind("checkerboard of classes", 0) == 0) EXPECT_EQ(count, 64 * 65) << name;
    if (name.rfind("all zero", 0) == 0) EXPECT_EQ(count, 0) << name;
  }
}

// Stage 4 on class images of real frames (stages 1-3 on the CPU, at full resolution and at
// pyramid level 2 as the plane pipeline clusters): integer labels, so no tolerance: labels
// and counts must be equal element by element.
TEST_F(PlaneStagesParityTest, ComponentsOnRealTumFrames) {
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    for (int level : {0, 2}) {
      const Image<uint16_t> classes = ClassesAtLevel(path, level).classes;
      const std::string what = path.substr(path.rfind('/') + 1) + " level " + std::to_string(level);
      const ComponentLabels c = LabelConnectedComponents(cpu(), classes);
      const ComponentLabels g = LabelConnectedComponents(gpu(), classes);
      EXPECT_GT(c.count, 10) << what << ": a test with few components tests little";
      EXPECT_EQ(g.count, c.count) << what;
      const size_t mismatch = Mismatches(c.labels, g.labels, what + " components");
      EXPECT_EQ(mismatch, 0u) << what;
      EXPECT_EQ(LabelConnectedComponents(gpu(), classes).labels.data, g.labels.data)
          << what << ": second call, kept workspaces";
      std::cout << "[parity] " << what << ": " << classes.width << "x" << classes.height << ", "
                << c.count << " components, label mismatches " << mismatch << "\n";
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
