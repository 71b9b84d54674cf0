#include "vkslam/host/synthetic/synthetic_scene.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <random>
#include <sstream>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/geometry/embree_triangles_internal.h"
#include "vkslam/kernels/core/rigid_transform.h"

namespace vkslam {
namespace {

constexpr int kMaxPlanes = std::numeric_limits<uint16_t>::max();
constexpr int kMaxImageSide = 16384;
constexpr double kPi = 3.14159265358979323846;

[[noreturn]] void Fail(Error::Category category, const std::string& message) {
  throw Error(category, message);
}

template <typename T>
std::string Str(const T& value) {
  std::ostringstream s;
  s.precision(17);
  s << value;
  return s.str();
}

std::string Str(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s.precision(17);
  s << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

void RequireFinite(const char* where, const char* name, const Eigen::Vector3d& p) {
  if (!p.allFinite()) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": " + name + " = " + Str(p) + " must be finite");
  }
}

void RequirePositive(const char* where, const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": " + name + " = " + Str(value) + " must be finite and > 0");
  }
}

void RequireRotation(const char* where, const char* name, const Eigen::Matrix3d& r) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = r;
  CheckRigidTransform(m, std::string(where) + ": " + name);
}

void RequireRigid(const char* where, const char* name, const Eigen::Isometry3d& T) {
  CheckRigidTransform(T.matrix(), std::string(where) + ": " + name);
}

// Standard normal variate from two 32-bit draws (Box-Muller): std::normal_distribution's
// algorithm is implementation-defined, this one gives the same noise with any library.
double StandardNormal(std::mt19937& rng) {
  const double u1 = (double(rng()) + 0.5) * (1.0 / 4294967296.0);  // (0, 1)
  const double u2 = (double(rng()) + 0.5) * (1.0 / 4294967296.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

// Base albedo of a plane id: a fixed hash so neighbouring faces differ in brightness.
double BaseAlbedo(uint16_t plane_id) {
  uint32_t h = uint32_t(plane_id) * 2654435761u;
  h ^= h >> 15;
  h *= 2246822519u;
  h ^= h >> 13;
  return 0.35 + 0.25 * double(h & 0xffffu) / 65535.0;
}

// Albedo texture: three plane waves of the world point along oblique directions, so every
// plane orientation sees gradients in two independent directions.
double TextureAlbedo(const Eigen::Vector3d& x, uint16_t plane_id) {
  static const Eigen::Vector3d k1 = (2.0 * kPi / 1.1) * Eigen::Vector3d(1.0, 0.6, 0.3).normalized();
  static const Eigen::Vector3d k2 =
      (2.0 * kPi / 0.37) * Eigen::Vector3d(-0.4, 1.0, 0.7).normalized();
  static const Eigen::Vector3d k3 =
      (2.0 * kPi / 0.13) * Eigen::Vector3d(0.5, -0.3, 1.0).normalized();
  return BaseAlbedo(plane_id) + 0.12 * std::sin(k1.dot(x) + 0.3) +
         0.08 * std::sin(k2.dot(x) + 1.7) + 0.05 * std::sin(k3.dot(x) + 4.1);
}

struct Geometry {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<uint32_t, 3>> triangles;
  std::vector<uint16_t> triangle_plane_id;
  // Per triangle: unit normal (from its winding) and offset, n . X + d = 0, in double, used to
  // refine Embree's single-precision hit distance and for shading.
  std::vector<Eigen::Vector4d> triangle_plane;
  std::vector<GroundTruthPlane> planes;

  void AppendTriangle(uint32_t a, uint32_t b, uint32_t c, uint16_t plane_id) {
    const Eigen::Vector3d n =
        (vertices[b] - vertices[a]).cross(vertices[c] - vertices[a]).normalized();
    triangles.push_back({a, b, c});
    triangle_plane_id.push_back(plane_id);
    triangle_plane.emplace_back(n.x(), n.y(), n.z(), -n.dot(vertices[a]));
  }

  // A validated planar convex quad as a new plane. The plane's normal comes from the
  // diagonals, which is the best-conditioned cross product of a quad.
  uint16_t AppendQuad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                      const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
    const uint16_t id = uint16_t(planes.size() + 1);
    const Eigen::Vector3d diag_cross = (p2 - p0).cross(p3 - p1);
    GroundTruthPlane plane;
    plane.id = id;
    plane.normal = diag_cross.normalized();
    plane.offset = -plane.normal.dot(0.25 * (p0 + p1 + p2 + p3));
    plane.area_m2 = 0.5 * diag_cross.norm();
    planes.push_back(plane);

    const uint32_t base = uint32_t(vertices.size());
    vertices.insert(vertices.end(), {p0, p1, p2, p3});
    AppendTriangle(base, base + 1, base + 2, id);
    AppendTriangle(base, base + 2, base + 3, id);
    // Both triangles lie on the face's plane; give them its exact equation so every pixel of
    // the face is refined against the same plane the ground truth reports.
    const Eigen::Vector4d eq(plane.normal.x(), plane.normal.y(), plane.normal.z(), plane.offset);
    triangle_plane[triangle_plane.size() - 1] = eq;
    triangle_plane[triangle_plane.size() - 2] = eq;
    return id;
  }

  // The six faces of a box from its eight corners, outward (or inward for a room). Corners
  // are computed once and shared, so adjacent faces meet on bit-identical edges (no cracks).
  BoxFaceIds AppendBox(const Eigen::Vector3d& centre, const Eigen::Vector3d& half,
                       const Eigen::Matrix3d& rotation, bool inward) {
    Eigen::Vector3d c[8];  // bit i of the index: sign of local axis i (1 = +)
    for (int i = 0; i < 8; ++i) {
      const Eigen::Vector3d local((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(),
                                  (i & 4) ? half.z() : -half.z());
      c[i] = centre + rotation * local;
    }
    // Each face listed counter-clockwise seen from outside.
    auto face = [&](int a, int b, int d, int e) {
      return inward ? AppendQuad(c[a], c[e], c[d], c[b]) : AppendQuad(c[a], c[b], c[d], c[e]);
    };
    BoxFaceIds ids;
    ids.pos_x = face(1, 3, 7, 5);
    ids.neg_x = face(0, 4, 6, 2);
    ids.pos_y = face(2, 6, 7, 3);
    ids.neg_y = face(0, 1, 5, 4);
    ids.pos_z = face(4, 5, 7, 6);
    ids.neg_z = face(0, 2, 3, 1);
    return ids;
  }
};

void RequirePlaneCapacity(const char* where, const Geometry& g, size_t more) {
  if (g.planes.size() + more > size_t(kMaxPlanes)) {
    Fail(Error::Category::kUnsupported, std::string(where) + ": adding " + Str(more) +
                                            " planes to " + Str(g.planes.size()) + " exceeds the " +
                                            Str(kMaxPlanes) + " plane ids a uint16 label holds");
  }
}

void RequireVertexCapacity(const char* where, const Geometry& g, size_t more_vertices,
                           size_t more_triangles) {
  const size_t limit = std::numeric_limits<uint32_t>::max();
  if (g.vertices.size() + more_vertices > limit || g.triangles.size() + more_triangles > limit) {
    Fail(Error::Category::kUnsupported,
         std::string(where) + ": the scene would exceed 2^32 - 1 vertices or triangles");
  }
}

// Checks a quad as AddQuad documents it.
void ValidateQuad(const char* where, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                  const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  RequireFinite(where, "p0", p0);
  RequireFinite(where, "p1", p1);
  RequireFinite(where, "p2", p2);
  RequireFinite(where, "p3", p3);
  const Eigen::Vector3d p[4] = {p0, p1, p2, p3};
  double diameter = 0.0;
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j) diameter = std::max(diameter, (p[i] - p[j]).norm());
  const Eigen::Vector3d diag_cross = (p2 - p0).cross(p3 - p1);
  const std::string corners =
      " (corners " + Str(p0) + ", " + Str(p1) + ", " + Str(p2) + ", " + Str(p3) + ")";
  if (!(diag_cross.norm() > 1e-12 * diameter * diameter) || diameter == 0.0) {
    Fail(Error::Category::kInvalidArgument, std::string(where) + ": degenerate quad" + corners);
  }
  const Eigen::Vector3d n = diag_cross.normalized();
  const Eigen::Vector3d centroid = 0.25 * (p0 + p1 + p2 + p3);
  for (int i = 0; i < 4; ++i) {
    const double off = std::abs(n.dot(p[i] - centroid));
    if (off > 1e-9 * (1.0 + diameter)) {
      Fail(Error::Category::kInvalidArgument, std::string(where) + ": non-planar quad, corner p" +
                                                  Str(i) + " is " + Str(off) +
                                                  " m off the plane of the others" + corners);
    }
  }
  // Both triangles of the split must face the side of n, else the quad folds over itself.
  if (!((p1 - p0).cross(p2 - p0).dot(n) > 0.0) || !((p2 - p0).cross(p3 - p0).dot(n) > 0.0)) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) +
             ": the triangles (p0, p1, p2) and (p0, p2, p3) face opposite ways (corners out "
             "of boundary order, or not convex with diagonal p0-p2 outside)" +
             corners);
  }
}

void ValidateBox(const char* where, const Eigen::Vector3d& centre,
                 const Eigen::Vector3d& half_sizes, const Eigen::Matrix3d& rotation) {
  RequireFinite(where, "centre", centre);
  RequirePositive(where, "half_sizes.x", half_sizes.x());
  RequirePositive(where, "half_sizes.y", half_sizes.y());
  RequirePositive(where, "half_sizes.z", half_sizes.z());
  RequireRotation(where, "rotation", rotation);
}

// Embree objects built from the geometry on first use after a change.
struct EmbreeState {
  std::mutex mutex;
  std::unique_ptr<internal::EmbreeTriangles> triangles;
  bool dirty = true;

  // Builds the scene if the geometry changed since the last build; returns the committed
  // scene. The lock makes concurrent first renders build once.
  RTCScene Committed(const Geometry& g) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!dirty && triangles) return triangles->scene();
    triangles.reset();
    std::vector<std::array<float, 3>> vertices(g.vertices.size());
    for (size_t i = 0; i < g.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) vertices[i][size_t(k)] = float(g.vertices[i][k]);
    }
    triangles = std::make_unique<internal::EmbreeTriangles>(vertices, g.triangles);
    dirty = false;
    return triangles->scene();
  }
};

}  // namespace

struct SyntheticScene::Impl {
  Geometry geometry;
  EmbreeState embree;

  Impl() = default;
  explicit Impl(const Geometry& g) : geometry(g) {}
  void Changed() { embree.dirty = true; }
};

SyntheticScene::SyntheticScene() : impl_(std::make_unique<Impl>()) {}
SyntheticScene::~SyntheticScene() = default;
SyntheticScene::SyntheticScene(const SyntheticScene& other)
    : impl_(std::make_unique<Impl>(other.impl_->geometry)) {}
SyntheticScene& SyntheticScene::operator=(const SyntheticScene& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(other.impl_->geometry);
  return *this;
}
SyntheticScene::SyntheticScene(SyntheticScene&& other) noexcept = default;
SyntheticScene& SyntheticScene::operator=(SyntheticScene&& other) noexcept = default;

int SyntheticScene::num_planes() const { return int(impl_->geometry.planes.size()); }
size_t SyntheticScene::num_triangles() const { return impl_->geometry.triangles.size(); }
const std::vector<GroundTruthPlane>& SyntheticScene::planes() const {
  return impl_->geometry.planes;
}
const GroundTruthPlane& SyntheticScene::plane(uint16_t id) const {
  if (id == 0 || id > impl_->geometry.planes.size()) {
    Fail(Error::Category::kInvalidArgument,
         "SyntheticScene::plane: id " + Str(id) + " must be in [1, " + Str(num_planes()) + "]");
  }
  return impl_->geometry.planes[id - 1];
}

uint16_t SyntheticScene::AddQuad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                 const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  ValidateQuad("AddQuad", p0, p1, p2, p3);
  RequirePlaneCapacity("AddQuad", impl_->geometry, 1);
  RequireVertexCapacity("AddQuad", impl_->geometry, 4, 2);
  impl_->Changed();
  return impl_->geometry.AppendQuad(p0, p1, p2, p3);
}

BoxFaceIds SyntheticScene::AddBox(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_sizes,
                                  const Eigen::Matrix3d& rotation) {
  ValidateBox("AddBox", centre, half_sizes, rotation);
  RequirePlaneCapacity("AddBox", impl_->geometry, 6);
  RequireVertexCapacity("AddBox", impl_->geometry, 24, 12);
  impl_->Changed();
  return impl_->geometry.AppendBox(centre, half_sizes, rotation, /*inward=*/false);
}

BoxFaceIds SyntheticScene::AddRoom(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_sizes,
                                   const Eigen::Matrix3d& rotation) {
  ValidateBox("AddRoom", centre, half_sizes, rotation);
  RequirePlaneCapacity("AddRoom", impl_->geometry, 6);
  RequireVertexCapacity("AddRoom", impl_->geometry, 24, 12);
  impl_->Changed();
  return impl_->geometry.AppendBox(centre, half_sizes, rotation, /*inward=*/true);
}

StaircasePlaneIds SyntheticScene::AddStaircase(const Eigen::Isometry3d& T_world_stairs,
                                               int num_steps, double rise_m, double run_m,
                                               double width_m) {
  const char* where = "AddStaircase";
  RequireRigid(where, "T_world_stairs", T_world_stairs);
  if (num_steps < 1 || num_steps > 1000) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": num_steps = " + Str(num_steps) + " must be in [1, 1000]");
  }
  RequirePositive(where, "rise_m", rise_m);
  RequirePositive(where, "run_m", run_m);
  RequirePositive(where, "width_m", width_m);
  RequirePlaneCapacity(where, impl_->geometry, 2 * size_t(num_steps));
  RequireVertexCapacity(where, impl_->geometry, 8 * size_t(num_steps), 4 * size_t(num_steps));
  impl_->Changed();

  // Edge points are computed by the same expression for the riser and the tread that share
  // them, so the two meet on bit-identical vertices.
  const double y0 = -0.5 * width_m, y1 = 0.5 * width_m;
  auto at = [&](int ix, double y, int iz) {
    return Eigen::Vector3d(T_world_stairs * Eigen::Vector3d(ix * run_m, y, iz * rise_m));
  };
  StaircasePlaneIds ids;
  Geometry& g = impl_->geometry;
  for (int i = 0; i < num_steps; ++i) {
    // Riser faces -x: counter-clockwise seen from -x.
    ids.risers.push_back(
        g.AppendQuad(at(i, y0, i), at(i, y0, i + 1), at(i, y1, i + 1), at(i, y1, i)));
    // Tread faces +z.
    ids.treads.push_back(g.AppendQuad(at(i, y0, i + 1), at(i + 1, y0, i + 1), at(i + 1, y1, i + 1),
                                      at(i, y1, i + 1)));
  }
  return ids;
}

BoxFaceIds SyntheticScene::AddTiltedSlab(const Eigen::Vector3d& centre,
                                         const Eigen::Vector3d& half_sizes, double tilt_rad,
                                         double yaw_rad) {
  const char* where = "AddTiltedSlab";
  if (!(std::isfinite(tilt_rad) && std::abs(tilt_rad) < 0.5 * kPi)) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": tilt_rad = " + Str(tilt_rad) + " must be finite, |tilt| < pi/2");
  }
  if (!std::isfinite(yaw_rad)) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": yaw_rad = " + Str(yaw_rad) + " must be finite");
  }
  // A rotation about +y by -tilt lifts the +x end (z' = sin(tilt) x).
  const Eigen::Matrix3d rotation = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(-tilt_rad, Eigen::Vector3d::UnitY()))
                                       .toRotationMatrix();
  ValidateBox(where, centre, half_sizes, rotation);
  RequirePlaneCapacity(where, impl_->geometry, 6);
  RequireVertexCapacity(where, impl_->geometry, 24, 12);
  impl_->Changed();
  return impl_->geometry.AppendBox(centre, half_sizes, rotation, /*inward=*/false);
}

void SyntheticScene::AddSphere(const Eigen::Vector3d& centre, double radius_m, int segments) {
  const char* where = "AddSphere";
  RequireFinite(where, "centre", centre);
  RequirePositive(where, "radius_m", radius_m);
  if (segments < 6 || segments > 4096) {
    Fail(Error::Category::kInvalidArgument,
         std::string(where) + ": segments = " + Str(segments) + " must be in [6, 4096]");
  }
  const int rings = segments / 2;
  const size_t num_vertices = 2 + size_t(rings - 1) * size_t(segments);
  const size_t num_triangles = 2 * size_t(segments) * size_t(rings - 1);
  RequireVertexCapacity(where, impl_->geometry, num_vertices, num_triangles);
  impl_->Changed();

  Geometry& g = impl_->geometry;
  const uint32_t north = uint32_t(g.vertices.size());
  g.vertices.push_back(centre + Eigen::Vector3d(0, 0, radius_m));
  for (int r = 1; r < rings; ++r) {
    const double theta = kPi * r / rings;
    for (int s = 0; s < segments; ++s) {
      const double phi = 2.0 * kPi * s / segments;
      g.vertices.push_back(centre + radius_m * Eigen::Vector3d(std::sin(theta) * std::cos(phi),
                                                               std::sin(theta) * std::sin(phi),
                                                               std::cos(theta)));
    }
  }
  const uint32_t south = uint32_t(g.vertices.size());
  g.vertices.push_back(centre - Eigen::Vector3d(0, 0, radius_m));
  auto ring = [&](int r, int s) { return north + 1 + uint32_t((r - 1) * segments + s % segments); };
  for (int s = 0; s < segments; ++s) {  // outward winding throughout
    g.AppendTriangle(north, ring(1, s), ring(1, s + 1), 0);
    for (int r = 1; r + 1 < rings; ++r) {
      g.AppendTriangle(ring(r, s), ring(r + 1, s), ring(r + 1, s + 1), 0);
      g.AppendTriangle(ring(r, s), ring(r + 1, s + 1), ring(r, s + 1), 0);
    }
    g.AppendTriangle(south, ring(rings - 1, s + 1), ring(rings - 1, s), 0);
  }
}

void SyntheticScene::AddMesh(const std::vector<Eigen::Vector3d>& vertices,
                             const std::vector<Eigen::Vector3i>& triangles) {
  const char* where = "AddMesh";
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite()) {
      Fail(Error::Category::kInvalidArgument, std::string(where) + ": vertices[" + Str(i) +
                                                  "] = " + Str(vertices[i]) + " must be finite");
    }
  }
  for (size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3i& tri = triangles[t];
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || size_t(tri[k]) >= vertices.size()) {
        Fail(Error::Category::kInvalidArgument,
             std::string(where) + ": triangles[" + Str(t) + "] index " + Str(tri[k]) +
                 " out of range [0, " + Str(vertices.size()) + ")");
      }
    }
    const Eigen::Vector3d cross =
        (vertices[tri[1]] - vertices[tri[0]]).cross(vertices[tri[2]] - vertices[tri[0]]);
    if (!(cross.norm() > 0.0)) {
      Fail(Error::Category::kInvalidArgument,
           std::string(where) + ": triangles[" + Str(t) + "] has zero area");
    }
  }
  RequireVertexCapacity(where, impl_->geometry, vertices.size(), triangles.size());
  impl_->Changed();
  Geometry& g = impl_->geometry;
  const uint32_t base = uint32_t(g.vertices.size());
  g.vertices.insert(g.vertices.end(), vertices.begin(), vertices.end());
  for (const Eigen::Vector3i& tri : triangles) {
    g.AppendTriangle(base + uint32_t(tri[0]), base + uint32_t(tri[1]), base + uint32_t(tri[2]), 0);
  }
}

std::string KinectNoiseModel::Validate() const {
  return FieldCheck("KinectNoiseModel")
      .NonNegative("a", a)
      .NonNegative("b", b)
      .Rule(std::isfinite(c), "c", c, "must be finite")
      .problem();
}

std::string KinectDisparity::Validate() const {
  return FieldCheck("KinectDisparity")
      .Positive("focal_px", focal_px)
      .Positive("baseline_m", baseline_m)
      .Positive("subpixels", subpixels)
      .problem();
}

std::string RenderOptions::Validate() const {
  const bool kinect =
      depth_noise == DepthNoise::kKinect || depth_noise == DepthNoise::kKinectQuantised;
  return FieldCheck("RenderOptions")
      .InRange("width", width, 1, kMaxImageSide)
      .InRange("height", height, 1, kMaxImageSide)
      .Positive("depth_scale", depth_scale)
      .NonNegative("min_depth_m", min_depth_m)
      .Above("max_depth_m", max_depth_m, "min_depth_m", min_depth_m)
      .NamedValue("depth_noise", depth_noise, "DepthNoise")
      .Nested("kinect", kinect ? this->kinect.Validate() : std::string())
      .Nested("disparity",
              depth_noise == DepthNoise::kKinectQuantised ? disparity.Validate() : std::string())
      .NonNegative("intensity_noise_sigma", intensity_noise_sigma)
      .Rule(light_direction_world.allFinite() && light_direction_world.norm() > 0.0,
            "light_direction_world", Str(light_direction_world), "must be finite and non-zero")
      .problem();
}

namespace {

void ValidateRender(const SyntheticScene& scene, const Eigen::Isometry3d& T_world_camera,
                    const PinholeIntrinsics& intrinsics, const RenderOptions& o) {
  auto fail = [](const std::string& what) {
    Fail(Error::Category::kInvalidArgument, "Render: " + what);
  };
  ThrowIfInvalid(o.Validate());
  intrinsics.Validate();
  if (scene.empty()) fail("the scene is empty (add geometry before rendering)");
  RequireRigid("Render", "T_world_camera", T_world_camera);
}

}  // namespace

RenderedFrame Render(const SyntheticScene& scene, const Eigen::Isometry3d& T_world_camera,
                     const PinholeIntrinsics& intrinsics, const RenderOptions& options) {
  ValidateRender(scene, T_world_camera, intrinsics, options);
  const Geometry& g = scene.impl_->geometry;
  const RTCScene rtc_scene = scene.impl_->embree.Committed(g);

  const int w = options.width, h = options.height;
  RenderedFrame f;
  f.depth = DepthImageU16(w, h, 0);
  f.depth_m_true = DepthImageF32(w, h, 0.f);
  f.intensity = Image<float>(w, h, 0.f);
  f.plane_id = Image<uint16_t>(w, h, 0);
  f.normals_true = Vec4Image(w, h, Eigen::Vector4f::Zero());
  f.T_world_camera = T_world_camera;
  f.intrinsics = intrinsics;
  f.depth_scale = options.depth_scale;

  const Eigen::Matrix3d R = T_world_camera.linear();
  const Eigen::Vector3d origin = T_world_camera.translation();
  const Eigen::Vector3d light = options.light_direction_world.normalized();
  const double fx = intrinsics.fx, fy = intrinsics.fy, cx = intrinsics.cx, cy = intrinsics.cy;
  const bool quantised = options.depth_noise == DepthNoise::kKinectQuantised;
  const bool kinect = options.depth_noise == DepthNoise::kKinect || quantised;
  const bool intensity_noise = options.intensity_noise_sigma > 0.0;

  // Tiny images (1x1 probes) are traced serially: waking a thread team costs more than them.
  const bool parallel = size_t(w) * size_t(h) >= 4096;
#pragma omp parallel for schedule(dynamic, 4) if (parallel)
  for (int v = 0; v < h; ++v) {
    std::seed_seq depth_seed{options.seed, uint32_t(v), 0u};
    std::seed_seq intensity_seed{options.seed, uint32_t(v), 1u};
    std::mt19937 depth_rng(depth_seed), intensity_rng(intensity_seed);
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    for (int u = 0; u < w; ++u) {
      // Camera-frame direction with z = 1, so the hit distance along it is the depth z.
      const Eigen::Vector3d dir = R * Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0);
      const float org[3] = {float(origin.x()), float(origin.y()), float(origin.z())};
      const float dir_f[3] = {float(dir.x()), float(dir.y()), float(dir.z())};
      RTCRayHit rh = internal::MakeRayHit(org, dir_f, std::numeric_limits<float>::infinity());
      rtcIntersect1(rtc_scene, &context, &rh);
      const double depth_noise = kinect ? StandardNormal(depth_rng) : 0.0;
      const double intensity_noise_draw = intensity_noise ? StandardNormal(intensity_rng) : 0.0;
      const size_t i = size_t(v) * size_t(w) + size_t(u);
      double shade = 0.0;
      if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
        const uint32_t tri = rh.hit.primID;
        const Eigen::Vector4d& eq = g.triangle_plane[tri];
        const Eigen::Vector3d n = eq.head<3>();
        const double denom = n.dot(dir);
        // Re-intersect the hit triangle's plane in double: Embree's float t is good to ~1e-7
        // relative, the ground truth wants the exact surface.
        double z = -(n.dot(origin) + eq.w()) / denom;
        if (!(std::isfinite(z) && z > 0.0) || std::abs(z - rh.ray.tfar) > 1e-3 * (1.0 + z)) {
          z = rh.ray.tfar;  // grazing ray: keep Embree's distance
        }
        const Eigen::Vector3d x = origin + z * dir;
        const uint16_t id = g.triangle_plane_id[tri];
        const Eigen::Vector3d n_cam = R.transpose() * (denom > 0.0 ? -n : n);

        f.depth_m_true.data[i] = float(z);
        f.plane_id.data[i] = id;
        f.normals_true.data[i] =
            Eigen::Vector4f(float(n_cam.x()), float(n_cam.y()), float(n_cam.z()), 0.f);
        // Two-sided Lambertian with a fixed world light: independent of the viewpoint.
        shade = std::clamp(TextureAlbedo(x, id) * (0.4 + 0.6 * std::abs(n.dot(light))), 0.0, 1.0);

        if (z >= options.min_depth_m && z <= options.max_depth_m) {
          double z_meas = kinect ? z + options.kinect.SigmaM(z) * depth_noise : z;
          if (quantised && z_meas > 0.0) z_meas = options.disparity.Quantise(z_meas);
          const double units = std::round(z_meas * options.depth_scale);
          if (units >= 1.0 && units <= 65535.0) f.depth.data[i] = uint16_t(units);
        }
      }
      if (intensity_noise) {
        shade = std::clamp(shade + options.intensity_noise_sigma * intensity_noise_draw, 0.0, 1.0);
      }
      f.intensity.data[i] = float(shade);
    }
  }
  return f;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up_world) {
  RequireFinite("LookAt", "eye", eye);
  RequireFinite("LookAt", "target", target);
  RequireFinite("LookAt", "up_world", up_world);
  const Eigen::Vector3d forward = target - eye;
  if (!(forward.norm() > 0.0)) {
    Fail(Error::Category::kInvalidArgument, "LookAt: eye == target = " + Str(eye));
  }
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d x = z.cross(up_world);  // camera right = forward x up
  if (!(x.norm() > 1e-9 * up_world.norm())) {
    Fail(Error::Category::kInvalidArgument,
         "LookAt: up_world = " + Str(up_world) + " is parallel to the view direction " + Str(z));
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x.normalized();
  T.linear().col(2) = z;
  T.linear().col(1) = z.cross(T.linear().col(0));  // y = z x x, pointing down
  T.translation() = eye;
  return T;
}

}  // namespace vkslam
