// Plane stage 7 (kernels/image/planes.h), full-resolution refinement from coarse labels: a crease
// (both backends, both overloads), its bad input, and CPU vs Vulkan on real frames.
#include "vkslam/tests/kernels/image/planes_test_support.h"

namespace vkslam::testing {
namespace {

// A crease seen at level 2: full 34x16 pixels (coarse 8x4; columns 32 and 33 fall into the
// last cell by the clamp), f = 500 px, principal point (16, 8). Plane A (label 1) is z = 1.5 m
// left of column 13.5, plane B (label 2) turns away 45 degrees about y from there. The coarse
// cells 0..3 carry label 1 and A's normal, so cell 3 (columns 12..15) straddles the crease; it
// alone is curved (curvature 0.05, the others 0).
struct Crease {
  NormalMap full, coarse;
  Image<uint16_t> coarse_labels;
  std::vector<Eigen::Vector4f> planes;
  Eigen::Vector3f n_a{0.f, 0.f, -1.f};
  Eigen::Vector3f n_b = Eigen::Vector3f(1.f, 0.f, -1.f).normalized();
};

constexpr int kCreaseW = 34, kCreaseH = 16, kCreaseLevel = 2;

Crease MakeCrease() {
  const PinholeIntrinsics k{500.f, 500.f, 16.f, 8.f};
  Crease s;
  const float z_a = 1.5f, x_crease = (13.5f - k.cx) / k.fx * z_a;
  const float d_a = z_a, d_b = -s.n_b.dot(Eigen::Vector3f(x_crease, 0.f, z_a));
  s.planes = {{s.n_a.x(), s.n_a.y(), s.n_a.z(), d_a}, {s.n_b.x(), s.n_b.y(), s.n_b.z(), d_b}};
  auto resize = [](NormalMap* m, int w, int h) {
    m->width = w;
    m->height = h;
    m->points.assign(size_t(w) * h, Eigen::Vector4f::Zero());
    m->normals.assign(size_t(w) * h, Eigen::Vector4f::Zero());
    m->valid.assign(size_t(w) * h, 1);
  };
  resize(&s.full, kCreaseW, kCreaseH);
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < kCreaseW; ++u) {
      const bool on_a = u < 14;
      const Eigen::Vector3f n = on_a ? s.n_a : s.n_b;
      const float d = on_a ? d_a : d_b;
      const Eigen::Vector3f ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.f);
      const size_t i = size_t(v) * kCreaseW + u;
      s.full.points[i] << ray * (d / -n.dot(ray)), 1.f;
      s.full.normals[i] << n, 0.f;
    }
  }
  const int cw = kCreaseW >> kCreaseLevel, ch = kCreaseH >> kCreaseLevel;
  resize(&s.coarse, cw, ch);
  s.coarse_labels = Image<uint16_t>(cw, ch, 0);
  for (int cv = 0; cv < ch; ++cv) {
    for (int cu = 0; cu < cw; ++cu) {
      const size_t c = size_t(cv) * cw + cu;
      const size_t centre = size_t(cv * 4 + 2) * kCreaseW + size_t(cu * 4 + 2);
      s.coarse.points[c] = s.full.points[centre];
      s.coarse.normals[c] << (cu < 4 ? s.n_a : s.n_b), (cu == 3 ? 0.05f : 0.f);
      s.coarse_labels.at(cu, cv) = cu < 4 ? 1 : 2;
    }
  }
  return s;
}

TEST_P(PlaneStagesTest, RefineGivesCreasePixelsToTheNearerPlane) {
  Crease s = MakeCrease();
  const int w = kCreaseW;
  auto at = [&](int u, int v) { return size_t(v) * w + u; };
  // (u=5, v=2): 10 cm behind A along its ray, off both planes -> 0. (u=6, v=2): no point -> 0.
  s.full.points[at(5, 2)].head<3>() *= (1.6f / 1.5f);
  s.full.points[at(6, 2)] = Eigen::Vector4f::Zero();
  s.full.normals[at(6, 2)] = Eigen::Vector4f::Zero();
  s.full.valid[at(6, 2)] = 0;
  // (u=14, v=5) and (u=15, v=5) lie on B but carry A's normal, agreeing with their coarse cell:
  // the coarse normal (A's) is then checked and rules B out, and A is within the depth tolerance
  // (0.5 and 1.5 px from the crease: ~1.5 and ~4.5 mm; the tolerance is ~1.05 cm at 1.5 m).
  s.full.normals[at(14, 5)] << s.n_a, 0.f;
  s.full.normals[at(15, 5)] << s.n_a, 0.f;
  // (u=14, v=9): B's normal but flagged invalid: never checked, distance alone.
  s.full.normals[at(14, 9)] = Eigen::Vector4f::Zero();
  s.full.valid[at(14, 9)] = 0;
  // (u=15, v=11): a point on A (3.2 mm from B) with B's normal, disagreeing with its cell.
  {
    const Eigen::Vector3f ray((15 - 16.f) / 500.f, (11 - 8.f) / 500.f, 1.f);
    s.full.points[at(15, 11)] << ray * 1.5f, 1.f;
  }
  const DepthTolerance tol;
  const float a20 = Rad(20);
  // edge_min_curvature = 1 (above any cell's): a pixel whose normal disagrees with its cell's
  // is placed by distance alone.
  const Image<uint16_t> out =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 1.f, 1});
  ASSERT_EQ(out.width, w);
  ASSERT_EQ(out.height, kCreaseH);
  auto expected_at = [](int u, int v) {
    // Columns 0..13 (A) keep label 1. Columns 12..15 see both labels; in 14 and 15 the pixel's
    // normal (B's) disagrees with its cell's (A's) by 45 degrees, so distance alone decides and
    // the nearer plane B wins. From column 16 on the cells' normal is B's, which rules A out
    // even where A's label is in the window (cell 4 sees cell 3).
    int expected = u < 14 ? 1 : 2;
    if (v == 2 && (u == 5 || u == 6)) expected = 0;
    if (v == 5 && (u == 14 || u == 15)) expected = 1;
    if (v == 11 && u == 15) expected = 1;  // nearer to A; its normal is not checked
    return expected;
  };
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < w; ++u) {
      ASSERT_EQ(int(out.at(u, v)), expected_at(u, v)) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  // The same into a kept output image of another size and content.
  Image<uint16_t> kept(3, 2, 7);
  RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                    RefineParams{tol, a20, a20, a20, 1.f, 1}, &kept);
  EXPECT_EQ(kept.width, w);
  EXPECT_EQ(kept.height, kCreaseH);
  EXPECT_EQ(kept.data, out.data);
  // With edge_min_curvature 0.01 the disagreeing pixels of the curved cell 3 are checked with
  // their own normal within the edge angle: (15, 11)'s normal (B's) rules A out, and B is
  // within the tolerance; the other disagreeing pixels lie on B and keep it. A looser edge
  // angle (50 degrees > 45) lets A back in, nearer; a threshold above the cell's curvature
  // (0.1 > 0.05) leaves it to distance alone.
  const Image<uint16_t> edge =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 0.01f, 1});
  const Image<uint16_t> loose =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, Rad(50), 0.01f, 1});
  const Image<uint16_t> flat =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 0.1f, 1});
  for (int v = 0; v < kCreaseH; ++v) {
    for (int u = 0; u < w; ++u) {
      const int expected = (u == 15 && v == 11) ? 2 : expected_at(u, v);
      ASSERT_EQ(int(edge.at(u, v)), expected) << "edge check, pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(int(loose.at(15, 11)), 1);
  EXPECT_EQ(flat.data, out.data);
  // Radius 0: a pixel sees only its own cell's label, so cell 3's B pixels stay with A (within
  // the tolerance, normal unchecked). With max_disagreement pi every valid normal agrees, the
  // coarse normal (A's) is checked in all of cell 3, and its valid pixels get A as well.
  const Image<uint16_t> r0 =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, a20, a20, 1.f, 0});
  const Image<uint16_t> agree =
      RefinePlaneLabels(context(), s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                        RefineParams{tol, a20, float(M_PI), a20, 0.01f, 1});
  for (int v : {0, 9, 15}) {
    for (int u : {14, 15}) {
      EXPECT_EQ(int(r0.at(u, v)), 1) << "radius 0, pixel (u=" << u << ", v=" << v << ")";
      if (v != 9 || u != 14) {
        EXPECT_EQ(int(agree.at(u, v)), 1) << "all agree, pixel (u=" << u << ", v=" << v << ")";
      }
    }
    EXPECT_EQ(int(r0.at(16, v)), 2);
  }
  EXPECT_EQ(int(agree.at(14, 9)), 2) << "an invalid normal never counts as agreeing";
}

// Stage 7's checks, through both overloads; a rejected call leaves *out as it was.
TEST_P(PlaneStagesTest, RefineBadInputIsRejectedWithAClearMessage) {
  Context& c = context();
  const Crease s = MakeCrease();  // 34x16 full, 8x4 coarse, level 2, labels 1 and 2
  const DepthTolerance tol;
  struct Case {
    std::string what;
    NormalMap coarse;
    Image<uint16_t> labels;
    int level = kCreaseLevel;
    std::vector<Eigen::Vector4f> planes;
    float max_angle = 0.3f, max_disagreement = 0.5f, max_edge_angle = 1.f;
    float edge_min_curvature = 0.03f;
    int radius = 1;
    std::string fragment;
  };
  auto base = [&](const std::string& what, const std::string& fragment) {
    Case k;
    k.what = what;
    k.coarse = s.coarse;
    k.labels = s.coarse_labels;
    k.planes = s.planes;
    k.fragment = fragment;
    return k;
  };
  std::vector<Case> cases;
  {
    Case k = base("coarse of level 1", "coarse map 8x4 is not level 1 of 34x16");
    k.level = 1;
    cases.push_back(k);
  }
  {
    // A 9x4 map is level 2 of 34 columns (ceil 34 / 4 = 9) but then its labels must match it.
    Case k = base("labels of another size",
                  "coarse label image is 8x4 (32 pixels) but the normal map is 9x4");
    k.coarse.width = 9;
    k.coarse.points.resize(36);
    k.coarse.normals.resize(36);
    k.coarse.valid.resize(36);
    cases.push_back(k);
  }
  {
    Case k = base("coarse too small", "coarse map 7x4 is not level 2 of 34x16");
    k.coarse.width = 7;
    k.coarse.points.resize(28);
    k.coarse.normals.resize(28);
    k.coarse.valid.resize(28);
    k.labels = Image<uint16_t>(7, 4, 1);
    cases.push_back(k);
  }
  {
    Case k = base("empty coarse", "normal map is empty (0x0)");
    k.coarse = NormalMap{};
    cases.push_back(k);
  }
  for (int level : {-1, 5}) {
    Case k = base("level", "level " + std::to_string(level) + " not in [0, 4]");
    k.level = level;
    cases.push_back(k);
  }
  for (int radius : {-1, 5}) {
    Case k =
        base("radius", "RefineParams::radius = " + std::to_string(radius) + " must be in [0, 4]");
    k.radius = radius;
    cases.push_back(k);
  }
  {
    Case k = base("missing plane", "label image holds label 3 but only 2 planes");
    k.labels.at(2, 1) = 3;
    cases.push_back(k);
  }
  {
    Case k = base("no planes", "label image holds label 1 but only 0 planes");
    k.planes.clear();
    cases.push_back(k);
  }
  {
    Case k = base("non-unit normal", "plane 1 is not finite with a unit normal");
    k.planes[1].head<3>() *= 1.01f;
    cases.push_back(k);
  }
  {
    Case k = base("non-finite plane", "plane 0 is not finite with a unit normal");
    k.planes[0].w() = NAN;
    cases.push_back(k);
  }
  {
    Case k = base("negative angle", "RefineParams::max_angle_rad = -0.1");
    k.max_angle = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("negative disagreement", "RefineParams::max_disagreement_rad = -0.1");
    k.max_disagreement = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("NaN disagreement", "max_disagreement_rad = nan");
    k.max_disagreement = NAN;
    cases.push_back(k);
  }
  {
    Case k = base("negative edge angle", "RefineParams::max_edge_angle_rad = -0.1");
    k.max_edge_angle = -0.1f;
    cases.push_back(k);
  }
  {
    Case k = base("edge angle over pi", "RefineParams::max_edge_angle_rad = 4");
    k.max_edge_angle = 4.f;
    cases.push_back(k);
  }
  for (float curvature : {-1.f, float(NAN)}) {
    Case k = base("edge curvature", "RefineParams::edge_min_curvature = ");
    k.edge_min_curvature = curvature;
    cases.push_back(k);
  }
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    ExpectInvalid(
        [&] {
          RefinePlaneLabels(c, s.full, k.coarse, k.labels, k.level, k.planes,
                            RefineParams{tol, k.max_angle, k.max_disagreement, k.max_edge_angle,
                                         k.edge_min_curvature, k.radius});
        },
        k.fragment);
    Image<uint16_t> kept(2, 3, 5);
    ExpectInvalid(
        [&] {
          RefinePlaneLabels(c, s.full, k.coarse, k.labels, k.level, k.planes,
                            RefineParams{tol, k.max_angle, k.max_disagreement, k.max_edge_angle,
                                         k.edge_min_curvature, k.radius},
                            &kept);
        },
        k.fragment);
    EXPECT_EQ(kept.width, 2);
    EXPECT_EQ(kept.data, std::vector<uint16_t>(6, 5)) << "a rejected call wrote *out";
  }
  // The full map is checked too, and the tolerance.
  NormalMap short_full = s.full;
  short_full.valid.resize(3);
  ExpectInvalid(
      [&] {
        RefinePlaneLabels(c, short_full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1});
      },
      "holds 544 points, 544 normals, 3 valid flags");
  DepthTolerance zero_min;
  zero_min.min_m = 0.f;
  ExpectInvalid(
      [&] {
        RefinePlaneLabels(c, s.full, s.coarse, s.coarse_labels, kCreaseLevel, s.planes,
                          RefineParams{zero_min, 0.3f, 0.5f, 1.f, 0.03f, 1});
      },
      "RefineParams::tolerance.min_m = 0 must be finite and > 0");
  // RefineNormalCells takes the same coarse inputs.
  Image<uint8_t> cells(1, 1, 7);
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 5}, &cells);
      },
      "RefineParams::radius = 5 must be in [0, 4]");
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, NAN, 0.5f, 1.f, 0.03f, 1}, &cells);
      },
      "RefineParams::max_angle_rad = nan");
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, -1.f, 1}, &cells);
      },
      "edge_min_curvature = -1");
  const std::vector<Eigen::Vector4f> one_plane(s.planes.begin(), s.planes.begin() + 1);
  ExpectInvalid(
      [&] {
        RefineNormalCells(s.coarse, s.coarse_labels, one_plane,
                          RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1}, &cells);
      },
      "only 1 planes were given");
  EXPECT_EQ(cells.data, std::vector<uint8_t>(1, 7)) << "a rejected call wrote *cells";
  // RefinePlaneLabelsFromDepth checks its depth, mask and coarse inputs.
  DepthImageF32 depth(kCreaseW, kCreaseH, 1.5f);
  NormalCellMask mask;
  mask.level = kCreaseLevel;
  mask.cells = Image<uint8_t>(s.coarse.width, s.coarse.height, 1);
  Image<uint16_t> labels_out;
  auto from_depth = [&](const DepthImageF32& d, const NormalCellMask& m) {
    RefinePlaneLabelsFromDepth(c, d, kK, NormalOptions{}, m, s.coarse, s.coarse_labels,
                               kCreaseLevel, s.planes, RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1},
                               &labels_out, nullptr);
  };
  DepthImageF32 nan_depth = depth;
  nan_depth.at(3, 4) = -1.f;
  ExpectInvalid([&] { from_depth(nan_depth, mask); }, "(u=3, v=4) is -1: negative depth");
  NormalCellMask bad_mask = mask;
  bad_mask.cells = Image<uint8_t>(20, 2, 1);
  ExpectInvalid([&] { from_depth(depth, bad_mask); }, "do not tile a 34x16 image");
  ExpectInvalid([&] { from_depth(DepthImageF32(68, 16, 1.f), mask); }, "is not level 2 of 68x16");
  from_depth(depth, mask);
  EXPECT_EQ(labels_out.width, kCreaseW);
  RefineNormalCells(s.coarse, s.coarse_labels, s.planes,
                    RefineParams{tol, 0.3f, 0.5f, 1.f, 0.03f, 1}, &cells);
  EXPECT_EQ(cells.width, s.coarse.width);
  EXPECT_EQ(cells.height, s.coarse.height);
}

// Stage 7 on real frames: the coarse labels come from the CPU stages 1-3 and 6 run on pyramid
// level `level` of the frame (as host/planes/plane_extraction.cpp does, with one plane per offset
// peak), so both backends refine the same coarse labels. Tolerance: kLabelMismatchFraction of
// the full-resolution pixels, as the other label stages (a distance within a last bit of the
// depth tolerance, or a score tie decided by a last-bit difference, moves a pixel; measured on
// lavapipe: 0 on all four frames, levels 1 and 2, radius 1 and 2).
TEST_F(PlaneStagesParityTest, RefineOnRealTumFrames) {
  const SphereGrid grid;
  const OffsetHistogramRange range;
  const DepthTolerance tol;
  for (const std::string& path : TumDepthFramesForThisBuild()) {
    const DepthImageU16 raw = ReadDepthPng(path);
    DepthImageF32 depth_m(raw.width, raw.height, 0.f);
    for (size_t i = 0; i < raw.data.size(); ++i) depth_m.data[i] = raw.data[i] / 5000.f;
    const NormalMap full = ComputeNormals(cpu(), depth_m, kK, Covariance5());
    const std::vector<DepthImageF32> pyramid = BuildDepthPyramid(cpu(), depth_m, {3, 0.05f});
    for (int level : {1, 2}) {
      NormalOptions coarse_options;
      coarse_options.method = NormalMethod::kCovariance;
      coarse_options.window = 3;
      const NormalMap coarse =
          ComputeNormals(cpu(), pyramid[size_t(level)], kK.AtLevel(level), coarse_options);
      const std::vector<Eigen::Vector3f> modes =
          ModesFrom(VoteNormalSphere(cpu(), coarse, grid), grid, 8);
      ASSERT_FALSE(modes.empty()) << path;
      const ModeAssignment a = AssignNormalModes(cpu(), coarse, modes, Rad(15), range);
      const std::vector<OffsetPeak> peaks = PeaksFrom(a, range);
      ASSERT_FALSE(peaks.empty()) << path;
      std::vector<Eigen::Vector4f> planes;
      for (const OffsetPeak& p : peaks) {
        const Eigen::Vector3f& n = modes[p.mode - 1];
        planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
      }
      const Image<uint16_t> classes = AssignOffsetClasses(cpu(), coarse, a.mode, modes, peaks, tol);
      const Image<uint16_t> labels =
          ReassignToPlanes(cpu(), coarse, classes, planes, tol, Rad(20), 2);
      for (int radius : {1, 2}) {
        const std::string what = path.substr(path.rfind('/') + 1) + " level " +
                                 std::to_string(level) + " radius " + std::to_string(radius);
        // host/planes/plane_extraction.h's defaults (45, 30, 60 degrees, edge cells from curvature
        // 0.03): all three normal checks of RefineNormalCheck occur on these frames.
        auto refine = [&](Context& c, Image<uint16_t>* out) {
          RefinePlaneLabels(c, full, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, out);
        };
        // The reusing overload, the Vulkan one from an image of the wrong size.
        Image<uint16_t> ref_cpu, ref_gpu(1, 1, 9);
        refine(cpu(), &ref_cpu);
        refine(gpu(), &ref_gpu);
        ASSERT_EQ(ref_gpu.width, full.width) << what;
        ASSERT_EQ(ref_gpu.height, full.height) << what;
        const size_t mismatch = Mismatches(ref_cpu, ref_gpu, what + " refine");
        const size_t labelled =
            ref_cpu.data.size() - std::count(ref_cpu.data.begin(), ref_cpu.data.end(), 0);
        EXPECT_GT(labelled, ref_cpu.data.size() / 4)
            << what << ": a test that labels little tests little";
        EXPECT_LE(double(mismatch), kLabelMismatchFraction * double(ref_cpu.data.size())) << what;
        EXPECT_EQ(RefinePlaneLabels(gpu(), full, coarse, labels, level, planes,
                                    RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius})
                      .data,
                  ref_gpu.data)
            << what << ": value-returning overload (Vulkan)";
        EXPECT_EQ(RefinePlaneLabels(cpu(), full, coarse, labels, level, planes,
                                    RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius})
                      .data,
                  ref_cpu.data)
            << what << ": value-returning overload (CPU)";
        {
          // Past 63 labels the CPU lists a cell's candidates by search instead of as a bit
          // set: the same coarse labels moved up by 70 (unused planes in front) give the same
          // labels, moved up.
          Image<uint16_t> moved = labels, expected = ref_cpu, shifted;
          for (uint16_t& c : moved.data) c = c == 0 ? 0 : uint16_t(c + 70);
          for (uint16_t& c : expected.data) c = c == 0 ? 0 : uint16_t(c + 70);
          std::vector<Eigen::Vector4f> padded(70, Eigen::Vector4f(0, 0, -1, 100.f));
          padded.insert(padded.end(), planes.begin(), planes.end());
          RefinePlaneLabels(cpu(), full, coarse, moved, level, padded,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &shifted);
          EXPECT_EQ(shifted.data, expected.data) << what << ": labels moved past 63";
        }
        // Labels and their moments from one pass: the labels as before, the moments those of
        // AccumulateSegmentMoments on the same backend, bit for bit.
        for (Context* c : {&cpu(), &gpu()}) {
          const Image<uint16_t>& ref = c == &cpu() ? ref_cpu : ref_gpu;
          const char* name = c == &cpu() ? "cpu" : "vulkan";
          Image<uint16_t> fused;
          std::vector<SegmentMoments> moments;
          RefinePlaneLabels(*c, full, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &fused,
                            &moments);
          EXPECT_EQ(fused.data, ref.data) << what << ": labels with moments on " << name;
          const std::vector<SegmentMoments> separate =
              AccumulateSegmentMoments(*c, full, ref, int(planes.size()));
          ASSERT_EQ(moments.size(), separate.size()) << what << " " << name;
          for (size_t k = 0; k < moments.size(); ++k) {
            EXPECT_EQ(moments[k].count, separate[k].count) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum, separate[k].sum) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum_outer, separate[k].sum_outer)
                << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].sum_z_cubed, separate[k].sum_z_cubed)
                << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].u_min, separate[k].u_min) << what << " " << name << " label " << k;
            EXPECT_EQ(moments[k].v_max, separate[k].v_max) << what << " " << name << " label " << k;
          }
        }
        // Full-resolution normals only in the cells RefineNormalCells names (each backend
        // computing its own): the same labels, exactly.
        NormalCellMask mask;
        mask.level = level;
        RefineNormalCells(coarse, labels, planes,
                          RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius}, &mask.cells);
        const size_t needed = size_t(std::count(mask.cells.data.begin(), mask.cells.data.end(), 1));
        EXPECT_GT(needed, 0u) << what;
        EXPECT_LT(needed, mask.cells.data.size() / 2) << what << ": most cells need no normal";
        for (Context* c : {&cpu(), &gpu()}) {
          NormalMap masked;
          ComputeNormals(*c, depth_m, kK, Covariance5(), mask, &masked);
          Image<uint16_t> from_masked;
          RefinePlaneLabels(*c, masked, coarse, labels, level, planes,
                            RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius},
                            &from_masked);
          EXPECT_EQ(from_masked.data, (c == &cpu() ? ref_cpu : ref_gpu).data)
              << what << ": refine from masked normals on " << (c == &cpu() ? "cpu" : "vulkan");
          // From the depth image directly (no normal map: on the CPU row by row, on the device
          // one submit): the same labels and moments as the two calls.
          Image<uint16_t> from_depth;
          std::vector<SegmentMoments> depth_moments;
          RefinePlaneLabelsFromDepth(*c, depth_m, kK, Covariance5(), mask, coarse, labels, level,
                                     planes,
                                     RefineParams{tol, Rad(45), Rad(30), Rad(60), 0.03f, radius},
                                     &from_depth, &depth_moments);
          EXPECT_EQ(from_depth.data, from_masked.data) << what << ": from depth";
          const std::vector<SegmentMoments> expected =
              AccumulateSegmentMoments(*c, masked, from_masked, int(planes.size()));
          ASSERT_EQ(depth_moments.size(), expected.size()) << what;
          for (size_t k = 0; k < expected.size(); ++k) {
            EXPECT_EQ(depth_moments[k].count, expected[k].count) << what << " label " << k;
            EXPECT_EQ(depth_moments[k].sum_outer, expected[k].sum_outer) << what << " label " << k;
          }
        }
        std::cout << "[parity] " << what << ": " << planes.size() << " planes, " << labelled
                  << " of " << ref_cpu.data.size() << " px labelled, refine mismatches "
                  << mismatch << "; normals needed in " << needed << " of "
                  << mask.cells.data.size() << " cells\n";
      }
    }
  }
}

}  // namespace
}  // namespace vkslam::testing
