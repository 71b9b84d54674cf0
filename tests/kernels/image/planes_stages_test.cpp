// The plane stages together (kernels/image/planes.h): bad input of stages 1-6, CPU vs Vulkan
// parity of the chained stages on real TUM frames and at edge sizes, and the staging path and
// repeated calls. Instantiates PlaneStagesTest, whose TEST_Ps are spread over the planes_*_test
// files.
#include "vkslam/tests/kernels/image/planes_test_support.h"

namespace vkslam::testing {
namespace {

TEST_P(PlaneStagesTest, BadInputIsRejectedWithAClearMessage) {
  Context& c = context();
  const TwoPlanes s = MakeTwoPlanes(8, 6);
  const std::vector<Eigen::Vector3f> modes = {s.n_left, s.n_right};
  const Image<uint8_t> mode(8, 6, 1);
  const DepthTolerance tol;
  ExpectInvalid([&] { VoteNormalSphere(c, NormalMap{}, {}); }, "normal map is empty (0x0)");
  NormalMap short_map = s.map;
  short_map.normals.resize(10);
  ExpectInvalid([&] { VoteNormalSphere(c, short_map, {}); }, "holds 48 points, 10 normals");
  ExpectInvalid(
      [&] {
        VoteNormalSphere(c, s.map, SphereGrid{1, 128});
      },
      "SphereGrid::rows = 1 must be in [2, 1024]");
  ExpectInvalid([&] { AssignNormalModes(c, s.map, {Eigen::Vector3f(1, 1, 0)}, 0.1f, {}); },
                "mode 0 (1 1 0) is not a finite unit vector");
  ExpectInvalid(
      [&] { AssignNormalModes(c, s.map, std::vector<Eigen::Vector3f>(256, s.n_left), 0.1f, {}); },
      "256 modes, at most 255");
  ExpectInvalid([&] { AssignNormalModes(c, s.map, modes, 4.f, {}); }, "max_angle_rad = 4");
  ExpectInvalid(
      [&] {
        AssignNormalModes(c, s.map, modes, 0.1f, {0.f, 0.f, 16});
      },
      "OffsetHistogramRange::bin_m = 0 must be finite and > 0");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, Image<uint8_t>(8, 5, 1), modes, {}, tol); },
                "mode image is 8x5 (40 pixels) but the normal map is 8x6");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, Image<uint8_t>(8, 6, 3), modes, {}, tol); },
                "mode image holds mode 3 but only 2 modes");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {{3, 1.f}}, tol); },
                "peak 0 has mode 3 (1..2)");
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {{1, NAN}}, tol); },
                "non-finite offset");
  DepthTolerance negative;
  negative.k_sigma = -1.f;
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {}, negative); },
                "DepthTolerance::k_sigma = -1 must be finite and >= 0");
  DepthTolerance negative_step;
  negative_step.step_per_z2 = -1e-3f;
  ExpectInvalid([&] { AssignOffsetClasses(c, s.map, mode, modes, {}, negative_step); },
                "DepthTolerance::step_per_z2 = -0.001 must be finite and >= 0");
  const std::vector<Eigen::Vector4f> planes = {{0, 0, -1, 1.5f}, {0, 0, -1, 2.f}};
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 5), planes, tol, 0.3f, 1); },
                "label image holds label 5 but only 2 planes");
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(6, 8, 0), planes, tol, 0.3f, 1); },
                "label image is 6x8");
  ExpectInvalid(
      [&] {
        ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 0), {{0, 0, -2, 1.f}}, tol, 0.3f, 1);
      },
      "plane 0 is not finite with a unit normal");
  ExpectInvalid([&] { ReassignToPlanes(c, s.map, Image<uint16_t>(8, 6, 0), planes, tol, 0.3f, 9); },
                "radius 9 not in [0, 8]");
  ExpectInvalid([&] { LabelConnectedComponents(c, Image<uint16_t>()); }, "class image 0x0");
  Image<uint16_t> short_classes(3, 2, 1);
  short_classes.data.pop_back();
  ExpectInvalid([&] { LabelConnectedComponents(c, short_classes); },
                "class image 3x2 with 5 pixels");
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneStagesTest);

TEST_F(PlaneStagesParityTest, RealTumFrames) {
  for (const std::string& path : BundledTumDepthFrames()) {
    if (path.find("tum_fr1_xyz") == std::string::npos) continue;
    const NormalMap map = ComputeNormals(cpu(), ReadDepthPng(path), kK, Covariance5());
    CompareStages(map, path.substr(path.rfind('/') + 1));
  }
}

// Sizes that leave partial words (4 uint8 or 2 uint16 pixels per word) and partial groups,
// cut from a real frame's normal map.
TEST_F(PlaneStagesParityTest, EdgeSizes) {
  const NormalMap full =
      ComputeNormals(cpu(), ReadDepthPng(BundledTumDepthFrames()[0]), kK, Covariance5());
  for (auto [w, h] : {std::pair{1, 1}, {3, 1}, {63, 63}, {65, 65}, {641, 479}}) {
    NormalMap crop;
    crop.width = w;
    crop.height = h;
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        // Offset into the frame so that the 1x1 and 3x1 crops hold valid normals.
        const size_t i =
            size_t((v + 200) % full.height) * full.width + size_t((u + 300) % full.width);
        crop.points.push_back(full.points[i]);
        crop.normals.push_back(full.normals[i]);
        crop.valid.push_back(full.valid[i]);
      }
    }
    CompareStages(crop, std::to_string(w) + "x" + std::to_string(h));
  }
}

// The discrete-GPU data path (device-local buffers, staging copies both ways) and repeated
// calls into the kept workspaces (histograms re-zeroed, images fully rewritten) give results
// identical to one call on the mapped path.
TEST_F(PlaneStagesParityTest, StagingPathAndRepeatCallsAgreeExactly) {
  ContextOptions o;
  o.quiet = true;
  o.enable_validation = true;
  o.force_staging_buffers = true;
  Context staged(Backend::kVulkan, o);
  const NormalMap map =
      ComputeNormals(cpu(), ReadDepthPng(BundledTumDepthFrames()[1]), kK, Covariance5());
  const SphereGrid grid;
  const OffsetHistogramRange range;
  const DepthTolerance tol;
  const std::vector<uint32_t> sphere = VoteNormalSphere(gpu(), map, grid);
  EXPECT_EQ(VoteNormalSphere(gpu(), map, grid), sphere) << "second call, kept workspace";
  EXPECT_EQ(VoteNormalSphere(staged, map, grid), sphere) << "staging path";
  const std::vector<Eigen::Vector3f> modes = ModesFrom(sphere, grid, 8);
  ASSERT_FALSE(modes.empty());
  const ModeAssignment a = AssignNormalModes(gpu(), map, modes, Rad(15), range);
  for (Context* c : {&gpu(), &staged}) {
    const ModeAssignment b = AssignNormalModes(*c, map, modes, Rad(15), range);
    EXPECT_EQ(a.mode.data, b.mode.data);
    EXPECT_EQ(a.offset_counts, b.offset_counts);
  }
  const std::vector<OffsetPeak> peaks = PeaksFrom(a, range);
  ASSERT_FALSE(peaks.empty());
  const Image<uint16_t> classes = AssignOffsetClasses(gpu(), map, a.mode, modes, peaks, tol);
  EXPECT_EQ(AssignOffsetClasses(staged, map, a.mode, modes, peaks, tol).data, classes.data);
  std::vector<Eigen::Vector4f> planes;
  for (const OffsetPeak& p : peaks) {
    const Eigen::Vector3f& n = modes[p.mode - 1];
    planes.emplace_back(n.x(), n.y(), n.z(), p.offset_m);
  }
  const Image<uint16_t> re = ReassignToPlanes(gpu(), map, classes, planes, tol, Rad(20), 2);
  EXPECT_EQ(ReassignToPlanes(staged, map, classes, planes, tol, Rad(20), 2).data, re.data);
  const ComponentLabels components = LabelConnectedComponents(gpu(), classes);
  const ComponentLabels components_staged = LabelConnectedComponents(staged, classes);
  EXPECT_EQ(components_staged.count, components.count);
  EXPECT_EQ(components_staged.labels.data, components.labels.data);
  for (const std::string& m : staged.validation_messages()) ADD_FAILURE() << m;
}

}  // namespace
}  // namespace vkslam::testing
