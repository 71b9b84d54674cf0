// MeshRaycaster: Embree ray casts along the source normals, both ways.
#include "vkslam/host/geometry/mesh_raycaster.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <string>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/host/geometry/embree_triangles_internal.h"

namespace vkslam {
namespace {

// Embree vertices: the used ones as given, unused (possibly NaN) ones at the origin.
std::vector<std::array<float, 3>> EmbreeVertices(const TriangleMesh& mesh) {
  std::vector<std::array<float, 3>> out(mesh.vertices.size(), {0.f, 0.f, 0.f});
  for (const std::array<uint32_t, 3>& t : mesh.triangles) {
    for (const uint32_t v : t) {
      const Eigen::Vector3f& p = mesh.vertices.points[v];
      out[v] = {p.x(), p.y(), p.z()};
    }
  }
  return out;
}

}  // namespace

size_t MeshCorrespondences::found() const {
  return size_t(std::count_if(triangle_index.begin(), triangle_index.end(),
                              [](int32_t t) { return t >= 0; }));
}

MeshRaycaster::MeshRaycaster(const TriangleMesh& mesh) {
  CheckTriangleMesh(mesh, "target mesh");
  if (mesh.triangles.size() > size_t(INT32_MAX)) ThrowInvalidArgument("target mesh: more than 2^31 - 1 triangles");
  vertices_ = mesh.vertices.points;
  triangles_ = mesh.triangles;
  embree_ = std::make_unique<internal::EmbreeTriangles>(EmbreeVertices(mesh), triangles_);
}

MeshRaycaster::~MeshRaycaster() = default;
MeshRaycaster::MeshRaycaster(MeshRaycaster&&) noexcept = default;
MeshRaycaster& MeshRaycaster::operator=(MeshRaycaster&&) noexcept = default;

size_t MeshRaycaster::triangles() const { return triangles_.size(); }

Eigen::Vector3f MeshRaycaster::TriangleNormal(size_t triangle) const {
  const std::array<uint32_t, 3>& t = triangles_.at(triangle);
  const Eigen::Vector3f n =
      (vertices_[t[1]] - vertices_[t[0]]).cross(vertices_[t[2]] - vertices_[t[0]]);
  const float length = n.norm();
  return length > 0.f ? Eigen::Vector3f(n / length) : Eigen::Vector3f::Zero();
}

std::string MeshShootingOptions::Validate() const {
  return FieldCheck("MeshShootingOptions")
      .Positive("max_distance_m", max_distance_m)
      .InClosed("max_normal_angle_deg", max_normal_angle_deg, 0.0, 180.0)
      .problem();
}

MeshCorrespondences MeshRaycaster::ShootNormals(const PointCloud& source,
                                                const Eigen::Isometry3d& T,
                                                const MeshShootingOptions& options) const {
  PointCloudRequirements req;
  req.min_points = 0;
  req.finite_points = false;
  req.normals = true;
  req.max_abs_coordinate = INFINITY;
  CheckPointCloud(source, "source cloud", req);
  if (!T.matrix().allFinite()) ThrowInvalidArgument("ShootNormals: T_target_source is not finite");
  ThrowIfInvalid(options.Validate());
  const size_t n = source.size();
  MeshCorrespondences out;
  out.triangle_index.assign(n, -1);
  out.points.assign(n, Eigen::Vector3f::Zero());
  out.normals.assign(n, Eigen::Vector3f::Zero());
  out.distance_m.assign(n, 0.f);
  const bool angle_test = options.max_normal_angle_deg < 180.f;
  const float min_cos = float(std::cos(double(options.max_normal_angle_deg) * M_PI / 180.0));
  const Eigen::Matrix3f R = T.linear().cast<float>();
  const Eigen::Vector3f t = T.translation().cast<float>();
  const RTCScene scene = embree_->scene();
#pragma omp parallel for schedule(dynamic, 256) if (n >= 4096)
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f q = R * source.points[i] + t;
    Eigen::Vector3f d = R * source.normals[i];
    const float length = d.norm();
    if (!q.allFinite() || !d.allFinite() || !(length > 0.f)) continue;
    d /= length;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    const float origin[3] = {q.x(), q.y(), q.z()};
    const float forward[3] = {d.x(), d.y(), d.z()};
    const float backward[3] = {-d.x(), -d.y(), -d.z()};
    RTCRayHit ahead = internal::MakeRayHit(origin, forward, options.max_distance_m);
    RTCRayHit behind = internal::MakeRayHit(origin, backward, options.max_distance_m);
    rtcIntersect1(scene, &context, &ahead);
    // The backward ray only needs to beat the forward hit (a tie keeps the forward one).
    if (ahead.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      behind.ray.tfar = std::nextafter(ahead.ray.tfar, 0.f);
    }
    rtcIntersect1(scene, &context, &behind);
    const bool back = behind.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    const RTCRayHit& hit = back ? behind : ahead;
    if (hit.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    const uint32_t tri = hit.hit.primID;
    Eigen::Vector3f normal = TriangleNormal(tri);
    const float c = normal.dot(d);
    if (angle_test && !(std::abs(c) >= min_cos)) continue;
    if (c < 0.f) normal = -normal;
    const std::array<uint32_t, 3>& v = triangles_[tri];
    const float u = hit.hit.u, w = hit.hit.v;
    out.triangle_index[i] = int32_t(tri);
    out.points[i] = (1.f - u - w) * vertices_[v[0]] + u * vertices_[v[1]] + w * vertices_[v[2]];
    out.normals[i] = normal;
    out.distance_m[i] = back ? -hit.ray.tfar : hit.ray.tfar;
  }
  return out;
}

}  // namespace vkslam
