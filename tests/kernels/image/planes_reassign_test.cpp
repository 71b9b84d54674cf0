// Plane stage 6 (kernels/image/planes.h), reassignment to the nearest plane around a pixel: a
// synthetic neighbourhood (both backends) and CPU vs Vulkan for any number of labels.
#include "vkslam/tests/kernels/image/planes_test_support.h"

#include <Eigen/Eigenvalues>

namespace vkslam::testing {
namespace {

// Two parallel fronto-parallel planes 3 mm apart (labels 1 and 2, split at column 8) and a
// duplicate of plane 2 (label 3); all pixels' points lie 0.5 mm in front of plane 2.
TEST_P(PlaneStagesTest, ReassignPicksTheNearerPlaneInTheNeighbourhood) {
  const int w = 16, h = 3, radius = 2;
  const float z = 2.0025f;
  NormalMap m;
  m.width = w;
  m.height = h;
  m.points.assign(w * h, Eigen::Vector4f::Zero());
  m.normals.assign(w * h, Eigen::Vector4f(0, 0, -1, 0));
  m.valid.assign(w * h, 1);
  Image<uint16_t> labels(w, h, 0);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      m.points[v * w + u] << (u - kK.cx) / kK.fx * z, (v - kK.cy) / kK.fy * z, z, 1.f;
      labels.at(u, v) = u < 8 ? 1 : (u < 14 ? 2 : 3);
    }
  }
  // (u=1, v=1): no point -> 0. (u=4, v=1): normal along +x, facing neither plane -> 0.
  // (u=5, v=1): the same normal but flagged invalid: placed by distance alone.
  m.points[1 * w + 1] = Eigen::Vector4f::Zero();
  m.normals[1 * w + 1] = Eigen::Vector4f::Zero();
  m.valid[1 * w + 1] = 0;
  m.normals[1 * w + 4] = Eigen::Vector4f(1, 0, 0, 0);
  m.normals[1 * w + 5] = Eigen::Vector4f::Zero();
  m.valid[1 * w + 5] = 0;
  const std::vector<Eigen::Vector4f> planes = {
      {0, 0, -1, 2.0f}, {0, 0, -1, 2.003f}, {0, 0, -1, 2.003f}};
  const Image<uint16_t> out =
      ReassignToPlanes(context(), m, labels, planes, DepthTolerance{}, Rad(20), radius);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      // Within 2 columns of a label-2 pixel the nearer plane 2 wins; columns 0..5 see only
      // label 1, which is within tolerance, so they keep it. Labels 2 and 3 are the same plane:
      // the tie goes to the lower label, so no pixel becomes 3.
      int expected = u + radius >= 8 ? 2 : 1;
      if (v == 1 && u == 1) expected = 0;
      if (v == 1 && u == 4) expected = 0;
      ASSERT_EQ(int(out.at(u, v)), expected) << "pixel (u=" << u << ", v=" << v << ")";
    }
  }
  EXPECT_EQ(out.at(5, 1), 1) << "a pixel without a normal is placed by distance alone";
}

// Reassignment keeps a window's labels as a bit set of one, two or four 64-bit words, or, past
// 255 labels, as a list that slides with the window: the same labels moved up by 0, 70, 200 or
// 400 (unused planes in front) must give the same labels, moved up, on every path and backend.
TEST_F(PlaneStagesParityTest, ReassignIsTheSameForAnyNumberOfLabels) {
  const LevelClasses level = ClassesAtLevel(BundledTumDepthFrames()[0], 2);
  const DepthTolerance tol;
  uint16_t classes = 0;
  for (uint16_t c : level.classes.data) classes = std::max(classes, c);
  ASSERT_GE(classes, 2);
  // One plane per class: the least-squares plane of its pixels, so most pixels qualify for one
  // and pixels near borders choose between several.
  const std::vector<SegmentMoments> moments =
      AccumulateSegmentMoments(cpu(), level.map, level.classes, classes);
  std::vector<Eigen::Vector4f> planes;
  for (size_t k = 1; k < moments.size(); ++k) {
    const SegmentMoments& m = moments[k];
    Eigen::Vector4f plane(0, 0, -1, 100.f);  // far away: a class too small to fit
    if (m.count >= 3) {
      const Eigen::Vector3d c = m.sum / double(m.count);
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> e(m.sum_outer / double(m.count) -
                                                       c * c.transpose());
      Eigen::Vector3d n = e.eigenvectors().col(0);
      if (n.dot(c) > 0) n = -n;
      plane << float(n.x()), float(n.y()), float(n.z()), float(-n.dot(c));
    }
    planes.push_back(plane);
  }
  const Image<uint16_t> base =
      ReassignToPlanes(cpu(), level.map, level.classes, planes, tol, Rad(20), 2);
  size_t labelled = 0, changed = 0;
  for (size_t i = 0; i < base.data.size(); ++i) {
    labelled += base.data[i] != 0;
    changed += base.data[i] != level.classes.data[i];
  }
  EXPECT_GT(labelled, base.data.size() / 4);
  EXPECT_GT(changed, 0u) << "the test should exercise windows with several labels";
  for (int shift : {70, 200, 400}) {
    Image<uint16_t> moved = level.classes;
    for (uint16_t& c : moved.data) c = c == 0 ? 0 : uint16_t(c + shift);
    std::vector<Eigen::Vector4f> padded(size_t(shift), Eigen::Vector4f(0, 0, -1, 100.f));
    padded.insert(padded.end(), planes.begin(), planes.end());
    Image<uint16_t> expected = base;
    for (uint16_t& c : expected.data) c = c == 0 ? 0 : uint16_t(c + shift);
    const std::string what = std::to_string(classes + shift) + " labels";
    EXPECT_EQ(ReassignToPlanes(cpu(), level.map, moved, padded, tol, Rad(20), 2).data,
              expected.data)
        << what;
    EXPECT_EQ(Mismatches(ReassignToPlanes(gpu(), level.map, moved, padded, tol, Rad(20), 2),
                         expected, what + " reassign"),
              0u)
        << what;
  }
  std::cout << "[reassign] " << int(classes) << " classes, " << labelled << " px labelled, "
            << changed << " changed\n";
}

}  // namespace
}  // namespace vkslam::testing
