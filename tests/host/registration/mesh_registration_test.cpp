// Mesh targets: PLY faces (host/io/point_cloud_io.h), Embree normal shooting
// (host/geometry/mesh_raycaster.h) against a brute-force intersection and exact geometry, registration
// onto a mesh (host/registration/mesh_registration.h) with known transforms and on a real TUM pair against
// its ground truth, and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/error.h"
#include "vkslam/host/registration/icp_registration.h"
#include "vkslam/host/io/image_io.h"
#include "vkslam/host/geometry/mesh_raycaster.h"
#include "vkslam/host/registration/mesh_registration.h"
#include "vkslam/host/io/point_cloud_io.h"
#include "vkslam/host/io/trajectory.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/points/voxel_downsample.h"

namespace vkslam {
namespace {

using testing::BackendTest;
using testing::Compare;
using testing::PoseError;
using Triangle = std::array<uint32_t, 3>;

std::vector<uint8_t> Bytes(const std::string& text) { return {text.begin(), text.end()}; }

TriangleMesh ParseText(const std::string& text) {
  const std::vector<uint8_t> b = Bytes(text);
  return ParsePlyMesh(b.data(), b.size(), "mesh.ply");
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseText(text);
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kAsciiMesh =
    "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
    "property float z\nelement face 2\nproperty uchar red\nproperty list uchar int "
    "vertex_indices\nelement edge 1\nproperty int a\nend_header\n"
    "0 0 0\n1 0 0\n1 1 0\n0 1 0\n0.5 0.5 1\n"
    "7 3 0 1 4\n9 4 0 1 2 3\n"
    "0\n";

// The same mesh as kAsciiMesh, binary, with ushort counts and uint indices.
std::vector<uint8_t> BinaryMesh(bool big_endian) {
  std::string header = std::string("ply\nformat ") +
                       (big_endian ? "binary_big_endian" : "binary_little_endian") +
                       " 1.0\nelement vertex 5\nproperty float x\nproperty float y\n"
                       "property float z\nelement face 2\nproperty uchar red\nproperty list "
                       "ushort uint vertex_indices\nend_header\n";
  std::vector<uint8_t> out(header.begin(), header.end());
  const auto put = [&](const void* p, size_t n) {
    const uint8_t* b = static_cast<const uint8_t*>(p);
    for (size_t i = 0; i < n; ++i) out.push_back(b[big_endian ? n - 1 - i : i]);
  };
  const float v[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 1}};
  for (const auto& p : v) {
    for (float c : p) put(&c, 4);
  }
  const std::vector<std::vector<uint32_t>> faces = {{0, 1, 4}, {0, 1, 2, 3}};
  for (const auto& f : faces) {
    const uint8_t red = 7;
    put(&red, 1);
    const uint16_t n = uint16_t(f.size());
    put(&n, 2);
    for (uint32_t i : f) put(&i, 4);
  }
  return out;
}

TEST(PlyMeshTest, ReadsTrianglesAndFansPolygonsInEveryEncoding) {
  const std::vector<Triangle> expected = {{0, 1, 4}, {0, 1, 2}, {0, 2, 3}};
  const TriangleMesh ascii = ParseText(kAsciiMesh);
  EXPECT_EQ(ascii.triangles, expected);
  ASSERT_EQ(ascii.vertices.size(), 5u);
  EXPECT_EQ(ascii.vertices.points[4], Eigen::Vector3f(0.5f, 0.5f, 1.f));
  for (bool big : {false, true}) {
    const std::vector<uint8_t> b = BinaryMesh(big);
    const TriangleMesh binary = ParsePlyMesh(b.data(), b.size(), "mesh.ply");
    EXPECT_EQ(binary.triangles, expected) << (big ? "big endian" : "little endian");
    EXPECT_EQ(binary.vertices.points, ascii.vertices.points);
    // The point-cloud reader still reads the vertices of a mesh file.
    EXPECT_EQ(ParsePly(b.data(), b.size(), "mesh.ply").points, ascii.vertices.points);
  }
}

TEST(PlyMeshTest, NamesTheProblem) {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\n";
  const std::string body = "0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_NE(ErrorOf(head + "end_header\n" + body).find("line 7: no 'element face'"),
            std::string::npos);
  const std::string faces = "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  EXPECT_NE(ErrorOf(head + faces + body + "3 0 1 3\n")
                .find("line 13: face 0: vertex index 3 is out of range (the file has 3"),
            std::string::npos)
      << ErrorOf(head + faces + body + "3 0 1 3\n");
  EXPECT_NE(ErrorOf(head + faces + body + "3 0 -1 2\n").find("vertex index -1 is out of range"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + faces + body + "2 0 1\n").find("face 0 has 2 vertex indices"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + faces + body).find("file ends after 0 of the 1 faces"),
            std::string::npos);
  EXPECT_NE(ErrorOf(head + "element face 1\nproperty list uchar float vertex_indices\n"
                           "end_header\n" + body + "3 0 1 2\n")
                .find("line 8: face property 'vertex_indices' must be a list of an integer type"),
            std::string::npos);
  EXPECT_NE(ErrorOf("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int "
                    "vertex_indices\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nend_header\n3 0 1 2\n" + body)
                .find("line 3: element face comes before element vertex"),
            std::string::npos);
  // A binary face list cut short names the byte where the face starts.
  std::vector<uint8_t> b = BinaryMesh(false);
  b.resize(b.size() - 3);
  try {
    ParsePlyMesh(b.data(), b.size(), "cut.ply");
    ADD_FAILURE() << "no error for a truncated face list";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("PLY 'cut.ply', byte "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("of face 1"), std::string::npos) << e.what();
  }
}

// ------------------------------------------------------------------------------------------
// Ray casts

// Ray-triangle intersection in double (Moller & Trumbore 1997): t along the unit direction,
// or -1 when it misses.
double Intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                 const Eigen::Vector3d& b, const Eigen::Vector3d& c, double* min_bary) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return -1.0;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det;
  const double t = e2.dot(q) / det;
  *min_bary = std::min({u, v, 1.0 - u - v});
  return (u >= 0 && v >= 0 && u + v <= 1 && t >= 0) ? t : -1.0;
}

TriangleMesh RandomSoup(int triangles, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f), small(-0.15f, 0.15f);
  TriangleMesh mesh;
  for (int i = 0; i < triangles; ++i) {
    const Eigen::Vector3f c(u(rng), u(rng), u(rng));
    for (int k = 0; k < 3; ++k) {
      mesh.vertices.points.push_back(c + Eigen::Vector3f(small(rng), small(rng), small(rng)));
    }
    mesh.triangles.push_back({uint32_t(3 * i), uint32_t(3 * i + 1), uint32_t(3 * i + 2)});
  }
  mesh.vertices.width = int(mesh.vertices.points.size());
  return mesh;
}

TEST(MeshRaycasterTest, HitsEqualABruteForceIntersection) {
  const TriangleMesh mesh = RandomSoup(400, 11);
  const MeshRaycaster raycaster(mesh);
  std::mt19937 rng(12);
  std::normal_distribution<float> g(0.f, 1.f);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  PointCloud source;
  for (int i = 0; i < 3000; ++i) {
    source.points.emplace_back(u(rng), u(rng), u(rng));
    source.normals.push_back(Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized());
  }
  source.width = int(source.points.size());
  const PointCloud before = source;
  const Eigen::Isometry3d T = Eigen::Translation3d(0.02, -0.01, 0.03) *
                              Eigen::AngleAxisd(0.1, Eigen::Vector3d(1, 2, 3).normalized());
  MeshShootingOptions options;
  options.max_distance_m = 0.2f;
  const MeshCorrespondences c = raycaster.ShootNormals(source, T, options);
  EXPECT_EQ(source.points, before.points);
  EXPECT_EQ(source.normals, before.normals);
  int checked = 0, ambiguous = 0, mismatched = 0;
  double worst_distance = 0.0, worst_point = 0.0;
  for (size_t i = 0; i < source.size(); ++i) {
    const Eigen::Vector3d q = T * source.points[i].cast<double>();
    const Eigen::Vector3d d = (T.linear() * source.normals[i].cast<double>()).normalized();
    double best = std::numeric_limits<double>::infinity(), second = best;
    int best_tri = -1;
    double signed_t = 0.0;
    bool near_edge = false;
    for (size_t k = 0; k < mesh.triangles.size(); ++k) {
      const Triangle& t = mesh.triangles[k];
      const Eigen::Vector3d a = mesh.vertices.points[t[0]].cast<double>();
      const Eigen::Vector3d b = mesh.vertices.points[t[1]].cast<double>();
      const Eigen::Vector3d cc = mesh.vertices.points[t[2]].cast<double>();
      for (double sign : {1.0, -1.0}) {
        double bary = 0.0;
        const double hit = Intersect(q, sign * d, a, b, cc, &bary);
        if (std::abs(bary) < 1e-5) near_edge = true;
        if (hit < 0 || hit > options.max_distance_m) continue;
        if (hit < best) {
          second = best;
          best = hit;
          best_tri = int(k);
          signed_t = sign * hit;
        } else if (hit < second) {
          second = hit;
        }
      }
    }
    // Float ray casts may pick either side of a near-tie, an edge or the range limit.
    if (near_edge || second - best < 1e-5 || std::abs(best - options.max_distance_m) < 1e-5) {
      ++ambiguous;
      continue;
    }
    ++checked;
    if (c.triangle_index[i] != best_tri) {
      ++mismatched;
      continue;
    }
    if (best_tri < 0) continue;
    worst_distance = std::max(worst_distance, std::abs(double(c.distance_m[i]) - signed_t));
    worst_point = std::max(worst_point, (c.points[i].cast<double>() - (q + signed_t * d)).norm());
    EXPECT_NEAR(std::abs(c.normals[i].norm()), 1.0, 1e-5);
    EXPECT_GE(c.normals[i].cast<double>().dot(d), 0.0);
  }
  std::printf("[ mesh ray casts ] %d checked, %d near ties / edges skipped, %d mismatched, %zu "
              "hits; worst |distance - truth| %.2e m, worst hit point %.2e m\n",
              checked, ambiguous, mismatched, c.found(), worst_distance, worst_point);
  EXPECT_GT(checked, 2800);
  EXPECT_GT(c.found(), 500u);
  EXPECT_EQ(mismatched, 0);
  EXPECT_LT(worst_distance, 2e-6);
  EXPECT_LT(worst_point, 2e-6);
}

TEST(MeshRaycasterTest, ShootsBothWaysOntoAPlaneAndTestsTheAngle) {
  TriangleMesh plane;  // z = 0, x and y in [-1, 1], wound clockwise seen from +z
  plane.vertices = MakePointCloud({{-1, -1, 0}, {-1, 1, 0}, {1, 1, 0}, {1, -1, 0}});
  plane.triangles = {{0, 1, 2}, {0, 2, 3}};
  const MeshRaycaster raycaster(plane);
  PointCloud source = MakePointCloud({{0.1f, 0.2f, 0.03f}, {0.3f, -0.2f, -0.02f},
                                      {0.f, 0.f, 0.5f}, {0.2f, 0.2f, 0.01f}});
  const float s = std::sqrt(0.5f);
  source.normals = {{0, 0, 1}, {0, s, s}, {0, 0, 1}, {0, 0, 0}};
  MeshShootingOptions o;
  o.max_distance_m = 0.1f;
  const MeshCorrespondences c = raycaster.ShootNormals(source, Eigen::Isometry3d::Identity(), o);
  EXPECT_GE(c.triangle_index[0], 0);  // behind the point: -0.03 along +z
  EXPECT_NEAR(c.distance_m[0], -0.03f, 1e-7f);
  EXPECT_NEAR((c.points[0] - Eigen::Vector3f(0.1f, 0.2f, 0.f)).norm(), 0.f, 1e-7f);
  EXPECT_EQ(c.normals[0], Eigen::Vector3f(0, 0, 1));  // turned to face the source normal
  EXPECT_GE(c.triangle_index[1], 0);  // ahead, along the 45 degree normal
  EXPECT_NEAR(c.distance_m[1], 0.02f * std::sqrt(2.f), 1e-6f);
  EXPECT_NEAR((c.points[1] - Eigen::Vector3f(0.3f, -0.18f, 0.f)).norm(), 0.f, 1e-6f);
  EXPECT_EQ(c.triangle_index[2], -1);  // 0.5 m away: out of range
  EXPECT_EQ(c.triangle_index[3], -1);  // zero normal
  EXPECT_EQ(c.found(), 2u);
  o.max_normal_angle_deg = 30.f;  // the 45 degree normal is now incompatible
  const MeshCorrespondences narrow =
      raycaster.ShootNormals(source, Eigen::Isometry3d::Identity(), o);
  EXPECT_GE(narrow.triangle_index[0], 0);
  EXPECT_EQ(narrow.triangle_index[1], -1);
}

TEST(MeshRaycasterTest, NamesBadInput) {
  const auto message = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  };
  TriangleMesh mesh;
  mesh.vertices = MakePointCloud({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  EXPECT_NE(message([&] { MeshRaycaster r(mesh); }).find("target mesh has no triangles"),
            std::string::npos);
  mesh.triangles = {{0, 1, 3}};
  EXPECT_NE(message([&] { MeshRaycaster r(mesh); })
                .find("triangle 0 uses vertex 3, but the mesh has 3 vertices"),
            std::string::npos);
  mesh.triangles = {{0, 1, 2}};
  mesh.vertices.points[1].x() = NAN;
  EXPECT_NE(message([&] { MeshRaycaster r(mesh); }).find("uses vertex 1, which is not finite"),
            std::string::npos);
  mesh.vertices.points[1].x() = 1.f;
  const MeshRaycaster r(mesh);
  const PointCloud no_normals = MakePointCloud({{0.1f, 0.1f, 0.01f}});
  EXPECT_NE(message([&] { r.ShootNormals(no_normals, Eigen::Isometry3d::Identity()); })
                .find("source cloud"),
            std::string::npos);
  PointCloud with_normals = no_normals;
  with_normals.normals = {{0, 0, 1}};
  MeshShootingOptions o;
  o.max_distance_m = -1.f;
  EXPECT_NE(message([&] { r.ShootNormals(with_normals, Eigen::Isometry3d::Identity(), o); })
                .find("max_distance_m"),
            std::string::npos);
  Eigen::Isometry3d nan_pose = Eigen::Isometry3d::Identity();
  nan_pose.translation().x() = NAN;
  EXPECT_NE(message([&] { r.ShootNormals(with_normals, nan_pose); }).find("not finite"),
            std::string::npos);
  // A non-finite source point gets no pair rather than an error.
  PointCloud partly_nan = with_normals;
  partly_nan.points.push_back({NAN, 0, 0});
  partly_nan.normals.push_back({0, 0, 1});
  partly_nan.width = 2;
  const MeshCorrespondences c = r.ShootNormals(partly_nan, Eigen::Isometry3d::Identity());
  EXPECT_GE(c.triangle_index[0], 0);
  EXPECT_EQ(c.triangle_index[1], -1);
}

TEST(TriangleMeshTest, TriangulatesAnOrganizedCloudWithoutBridgingGaps) {
  PointCloud grid;
  grid.width = 3;
  grid.height = 2;
  grid.points = {{0, 0, 1}, {0.01f, 0, 1}, {0.02f, 0, 2}, {0, 0.01f, 1}, {0.01f, 0.01f, 1},
                 {NAN, NAN, NAN}};
  const TriangleMesh mesh = TriangulateOrganizedCloud(grid, 0.05f);
  // Left block: both triangles; right block: the jump to z = 2 and the missing point cut it.
  const std::vector<Triangle> expected = {{0, 1, 3}, {1, 4, 3}};
  EXPECT_EQ(mesh.triangles, expected);
  PointCloud flat = MakePointCloud({{0, 0, 0}, {1, 0, 0}});
  EXPECT_THROW(TriangulateOrganizedCloud(flat, 0.05f), Error);
  EXPECT_THROW(TriangulateOrganizedCloud(grid, 0.f), Error);
}

// ------------------------------------------------------------------------------------------
// Registration onto a mesh


// A room corner (floor, two walls), a box and a pyramid: every degree of freedom is constrained.
TriangleMesh RoomCorner() {
  TriangleMesh m;
  std::vector<Eigen::Vector3f>& v = m.vertices.points;
  const auto quad = [&](Eigen::Vector3f a, Eigen::Vector3f b, Eigen::Vector3f c, Eigen::Vector3f d) {
    const uint32_t i = uint32_t(v.size());
    v.insert(v.end(), {a, b, c, d});
    m.triangles.push_back({i, i + 1, i + 2});
    m.triangles.push_back({i, i + 2, i + 3});
  };
  quad({0, 0, 0}, {2, 0, 0}, {2, 2, 0}, {0, 2, 0});            // floor
  quad({0, 0, 0}, {0, 0, 0.75f}, {2, 0, 0.75f}, {2, 0, 0});    // wall y = 0
  quad({0, 0, 0}, {0, 2, 0}, {0, 2, 0.75f}, {0, 0, 0.75f});    // wall x = 0
  const Eigen::Vector3f lo(1.1f, 0.4f, 0.f), hi(1.5f, 0.9f, 0.6f);
  quad({lo.x(), lo.y(), 0}, {lo.x(), lo.y(), hi.z()}, {lo.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), 0});
  quad({hi.x(), lo.y(), 0}, {hi.x(), hi.y(), 0}, {hi.x(), hi.y(), hi.z()}, {hi.x(), lo.y(), hi.z()});
  quad({lo.x(), lo.y(), 0}, {hi.x(), lo.y(), 0}, {hi.x(), lo.y(), hi.z()}, {lo.x(), lo.y(), hi.z()});
  quad({lo.x(), hi.y(), 0}, {lo.x(), hi.y(), hi.z()}, {hi.x(), hi.y(), hi.z()}, {hi.x(), hi.y(), 0});
  quad({lo.x(), lo.y(), hi.z()}, {hi.x(), lo.y(), hi.z()}, {hi.x(), hi.y(), hi.z()}, {lo.x(), hi.y(), hi.z()});
  const uint32_t apex = uint32_t(v.size());
  v.push_back({0.6f, 1.3f, 0.5f});
  const Eigen::Vector3f base[4] = {{0.35f, 1.05f, 0}, {0.85f, 1.05f, 0}, {0.85f, 1.55f, 0}, {0.35f, 1.55f, 0}};
  for (int k = 0; k < 4; ++k) {
    v.push_back(base[k]);
    m.triangles.push_back({apex, apex + 1 + uint32_t(k), apex + 1 + uint32_t((k + 1) % 4)});
  }
  m.vertices.width = int(v.size());
  return m;
}

// Area-weighted samples of the mesh surface with Gaussian noise, seen from T^-1.
PointCloud SampleMesh(const TriangleMesh& m, int count, float noise, const Eigen::Isometry3d& T,
                      unsigned seed) {
  std::vector<double> cumulative;
  double total = 0.0;
  for (const Triangle& t : m.triangles) {
    const Eigen::Vector3f& a = m.vertices.points[t[0]];
    total += 0.5 * double((m.vertices.points[t[1]] - a).cross(m.vertices.points[t[2]] - a).norm());
    cumulative.push_back(total);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<float> g(0.f, noise);
  std::vector<Eigen::Vector3f> points;
  const Eigen::Isometry3d T_inv = T.inverse();
  for (int i = 0; i < count; ++i) {
    const size_t k = size_t(std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total) -
                            cumulative.begin());
    const Triangle& t = m.triangles[std::min(k, m.triangles.size() - 1)];
    double a = u(rng), b = u(rng);
    if (a + b > 1.0) {
      a = 1.0 - a;
      b = 1.0 - b;
    }
    const Eigen::Vector3f p = m.vertices.points[t[0]] +
                              float(a) * (m.vertices.points[t[1]] - m.vertices.points[t[0]]) +
                              float(b) * (m.vertices.points[t[2]] - m.vertices.points[t[0]]);
    const Eigen::Vector3f noisy = p + Eigen::Vector3f(g(rng), g(rng), g(rng));
    points.push_back((T_inv * noisy.cast<double>()).cast<float>());
  }
  return MakePointCloud(std::move(points));
}

Eigen::Isometry3d Pose(const Eigen::Vector3d& axis, double deg, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

class MeshRegistrationTest : public BackendTest {};

TEST_P(MeshRegistrationTest, RecoversKnownTransformsOntoAMesh) {
  const TriangleMesh mesh = RoomCorner();
  const MeshRaycaster raycaster(mesh);
  const Eigen::Isometry3d T_true = Pose({0.2, 1, 0.3}, 8.0, {0.1, -0.05, 0.08});
  const PointCloud source = SampleMesh(mesh, 20000, 0.002f, T_true, 5);
  const PointCloud source_copy = source;
  const Eigen::Isometry3d T_init = Pose({1, 0, 1}, 6.0, {0.06, 0.04, -0.05}) * T_true;
  for (RegistrationMethod method : {RegistrationMethod::kPointToPlane,
                                    RegistrationMethod::kPointToPoint, RegistrationMethod::kAffine}) {
    RegistrationOptions o;
    o.method = method;
    o.correspondence = CorrespondenceMode::kNormalShooting;
    o.scales = {{0.05f, 0.3f, 40}, {0.02f, 0.08f, 40}};
    const RegistrationResult r = RegisterToMesh(context(), source, raycaster, T_init, o);
    const PoseError e = Compare(T_true, r.T_target_source);
    std::printf(
        "[ mesh %s %s ] rotation error %.4f deg, translation error %.3f mm, %d "
        "iterations, fitness %.3f, RMSE %.2f mm: %s\n",
        EnumName(GetParam()), EnumName(method), e.rotation_deg, e.translation_m * 1e3, r.iterations,
        r.fitness, r.inlier_rmse * 1e3, r.termination.c_str());
    EXPECT_FALSE(r.failed) << r.termination;
    EXPECT_GT(r.fitness, 0.9);
    EXPECT_LT(e.rotation_deg, 0.05) << EnumName(method);
    EXPECT_LT(e.translation_m, 0.0005) << EnumName(method);
  }
  EXPECT_EQ(source.points, source_copy.points);
  RegistrationOptions gicp;
  gicp.method = RegistrationMethod::kGicp;
  gicp.correspondence = CorrespondenceMode::kNormalShooting;
  EXPECT_THROW(RegisterToMesh(context(), source, raycaster, T_init, gicp), Error);
  RegistrationOptions nearest;
  EXPECT_THROW(RegisterToMesh(context(), source, raycaster, T_init, nearest), Error);
  RegistrationOptions ok;
  ok.correspondence = CorrespondenceMode::kNormalShooting;
  EXPECT_THROW(RegisterToMesh(context(), PointCloud{}, raycaster, T_init, ok), Error);
}

// The TUM pair the bench aligns: the source frame (voxels of 1 cm) onto the target frame's depth
// image as a mesh, against the mocap ground truth and against point-to-plane ICP onto the
// target's points.
TEST_P(MeshRegistrationTest, TumFrameOntoTheOtherFramesDepthMesh) {
  const std::string dir = testing::DataPath("tum_fr1_xyz/");
  const double t_target = 1305031102.160407, t_source = 1305031102.262886;
  const PinholeIntrinsics k = TumFreiburg1Intrinsics();
  const auto organized = [&](const std::string& file) {
    const DepthImageU16 depth = ReadDepthPng(dir + "depth/" + file);
    PointCloud cloud;
    cloud.width = depth.width;
    cloud.height = depth.height;
    for (int v = 0; v < depth.height; ++v) {
      for (int u = 0; u < depth.width; ++u) {
        const uint16_t d = depth.data[size_t(v) * size_t(depth.width) + size_t(u)];
        const float z = float(d) / 5000.f;
        cloud.points.push_back(d == 0 ? Eigen::Vector3f(NAN, NAN, NAN)
                                      : Eigen::Vector3f((float(u) - k.cx) * z / k.fx,
                                                        (float(v) - k.cy) * z / k.fy, z));
      }
    }
    return cloud;
  };
  const PointCloud target_grid = organized("1305031102.160407.png");
  const PointCloud source_grid = organized("1305031102.262886.png");
  const TriangleMesh mesh = TriangulateOrganizedCloud(target_grid, 0.03f);
  const MeshRaycaster raycaster(mesh);
  const auto finite = [](const PointCloud& grid) {
    std::vector<Eigen::Vector3f> points;
    for (const Eigen::Vector3f& p : grid.points) {
      if (p.allFinite()) points.push_back(p);
    }
    return MakePointCloud(std::move(points));
  };
  const PointCloud source = VoxelDownsample(context(), finite(source_grid), 0.01f);
  const PointCloud target = VoxelDownsample(context(), finite(target_grid), 0.01f);
  const Trajectory gt = ReadTumTrajectory(dir + "groundtruth.txt");
  Eigen::Isometry3d T_wt, T_ws;
  ASSERT_TRUE(InterpolatePose(gt, t_target, 0.05, &T_wt));
  ASSERT_TRUE(InterpolatePose(gt, t_source, 0.05, &T_ws));
  const Eigen::Isometry3d T_true = T_wt.inverse() * T_ws;

  RegistrationOptions o;
  o.method = RegistrationMethod::kPointToPlane;
  o.scales = {{0.f, 0.05f, 30}};
  o.normal_radius_m = 0.03f;
  const RegistrationResult points = Register(context(), source, target, Eigen::Isometry3d::Identity(), o);
  o.correspondence = CorrespondenceMode::kNormalShooting;
  const RegistrationResult on_mesh =
      RegisterToMesh(context(), source, raycaster, Eigen::Isometry3d::Identity(), o);
  const PoseError start = Compare(T_true, Eigen::Isometry3d::Identity());
  const PoseError e_points = Compare(T_true, points.T_target_source);
  const PoseError e_mesh = Compare(T_true, on_mesh.T_target_source);
  std::printf(
      "[ TUM %s ] start %.3f deg / %.2f mm; onto points: %.3f deg / %.2f mm, %d it, "
      "%.0f ms; onto the %zu-triangle mesh: %.3f deg / %.2f mm, %d it, fitness %.3f, "
      "%.0f ms\n",
      EnumName(GetParam()), start.rotation_deg, start.translation_m * 1e3, e_points.rotation_deg,
      e_points.translation_m * 1e3, points.iterations, points.time_ms, mesh.triangles.size(),
      e_mesh.rotation_deg, e_mesh.translation_m * 1e3, on_mesh.iterations, on_mesh.fitness,
      on_mesh.time_ms);
  EXPECT_FALSE(on_mesh.failed) << on_mesh.termination;
  EXPECT_LT(e_mesh.rotation_deg, 0.5 * start.rotation_deg);
  EXPECT_LT(e_mesh.rotation_deg, e_points.rotation_deg + 0.1);
  EXPECT_LT(e_mesh.translation_m, e_points.translation_m + 0.002);
}

VKSLAM_INSTANTIATE_BACKENDS(MeshRegistrationTest);

}  // namespace
}  // namespace vkslam
