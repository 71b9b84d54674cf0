// Normal shooting against a triangle mesh with Embree ray casts (issue 5: "Embree ray casts where
// a mesh is given").
//
// For each source point p with normal n (source frame), q = T p and d = R n / |R n| (target
// frame, T = T_target_source), two rays leave q, along d and along -d, each up to
// max_distance_m; the nearer hit is the point's correspondence (Chen & Medioni's line
// intersection, both ways so that a surface behind the point is found as well; a tie goes to
// +d). The answer is where the line meets the surface, not the nearest vertex: a coarse mesh
// gives exact planes where a point cloud target gives its sample spacing.
//
// Results (MeshCorrespondences), one entry per source point; where there is no hit (nothing
// within max_distance_m either way, a zero source normal, a non-finite point or normal, or a
// hit face at more than max_normal_angle_deg to d), triangle_index is -1 and the rest zero:
//   triangle_index  index into the mesh's triangles;
//   points          the hit, from the triangle's barycentric coordinates (target frame);
//   normals         the triangle's unit normal, turned to face d (winding does not matter);
//   distance_m      signed distance from q to the hit along d (negative: behind the point).
// The normal-angle test compares lines, not orientations: |n_face . d| >= cos(angle).
//
// Backends: Embree is a CPU ray tracer; both vkslam backends use this one path (OpenMP over the
// source points). The per-ray work is Embree's BVH traversal, so there is no device twin.
//
// Errors (vkslam::Error): kInvalidArgument for a mesh failing CheckTriangleMesh, a source
// failing CheckPointCloud(source, "source cloud", {min_points = 0, finite_points = false,
// normals = true}), a non-finite T, max_distance_m not finite and > 0, max_normal_angle_deg not in
// [0, 180]; kDevice when Embree fails (e.g. out of memory while building).
// Threads: ShootNormals may run concurrently on one raycaster (the scene is read-only).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/host/geometry/triangle_mesh.h"
#include "vkslam/kernels/core/point_cloud.h"

namespace vkslam {

namespace internal {
class EmbreeTriangles;
}

struct MeshShootingOptions {
  float max_distance_m = 0.05f;        // ray length each way, metres
  float max_normal_angle_deg = 180.f;  // 180: no angle test

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct MeshCorrespondences {
  std::vector<int32_t> triangle_index;
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;
  std::vector<float> distance_m;
  size_t found() const;  // entries with a hit
};

class MeshRaycaster {
 public:
  // Checks the mesh and builds Embree's BVH over it once (a copy: the caller's mesh may go).
  explicit MeshRaycaster(const TriangleMesh& mesh);
  ~MeshRaycaster();
  MeshRaycaster(MeshRaycaster&&) noexcept;
  MeshRaycaster& operator=(MeshRaycaster&&) noexcept;

  MeshCorrespondences ShootNormals(const PointCloud& source,
                                   const Eigen::Isometry3d& T_target_source,
                                   const MeshShootingOptions& options = {}) const;

  size_t triangles() const;
  // The triangle's unit normal from its winding, (b - a) x (c - a) (zero if degenerate).
  Eigen::Vector3f TriangleNormal(size_t triangle) const;

 private:
  std::vector<Eigen::Vector3f> vertices_;
  std::vector<std::array<uint32_t, 3>> triangles_;
  std::unique_ptr<internal::EmbreeTriangles> embree_;
};

}  // namespace vkslam
