// TriangleMesh checks and the triangulation of organized clouds.
#include "vkslam/host/geometry/triangle_mesh.h"

#include <cmath>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

constexpr float kMaxAbsCoordinate = 1.0e6f;

bool Usable(const Eigen::Vector3f& p) {
  return p.allFinite() && p.cwiseAbs().maxCoeff() <= kMaxAbsCoordinate;
}

}  // namespace

void CheckTriangleMesh(const TriangleMesh& mesh, const std::string& what) {
  PointCloudRequirements layout;
  layout.min_points = 0;
  layout.finite_points = false;
  layout.max_abs_coordinate = INFINITY;
  CheckPointCloud(mesh.vertices, what + " vertices", layout);
  if (mesh.triangles.empty()) ThrowInvalidArgument(what + " has no triangles");
  const size_t n = mesh.vertices.size();
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int c = 0; c < 3; ++c) {
      const uint32_t v = mesh.triangles[t][size_t(c)];
      if (v >= n) {
        ThrowInvalidArgument(what + ": triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) +
                ", but the mesh has " + std::to_string(n) + " vertices");
      }
      if (!Usable(mesh.vertices.points[v])) {
        ThrowInvalidArgument(what + ": triangle " + std::to_string(t) + " uses vertex " + std::to_string(v) +
                ", which is not finite or beyond 1e6 in a coordinate");
      }
    }
  }
}

TriangleMesh TriangulateOrganizedCloud(const PointCloud& organized, float max_edge_m) {
  PointCloudRequirements layout;
  layout.min_points = 0;
  layout.finite_points = false;
  layout.max_abs_coordinate = INFINITY;
  CheckPointCloud(organized, "organized cloud", layout);
  if (!organized.organized()) {
    ThrowInvalidArgument("TriangulateOrganizedCloud: the cloud is not organized (height " +
            std::to_string(organized.height) + "; needs a width x height grid, height >= 2)");
  }
  if (!(max_edge_m > 0.f) || !std::isfinite(max_edge_m)) {
    ThrowInvalidArgument("TriangulateOrganizedCloud: max_edge_m = " + std::to_string(max_edge_m) +
            " must be finite and > 0");
  }
  TriangleMesh mesh;
  mesh.vertices = organized;
  const float max2 = max_edge_m * max_edge_m;
  const std::vector<Eigen::Vector3f>& p = organized.points;
  const auto usable = [&](uint32_t i) { return Usable(p[i]); };
  const auto close = [&](uint32_t a, uint32_t b) { return (p[a] - p[b]).squaredNorm() <= max2; };
  const auto add = [&](uint32_t a, uint32_t b, uint32_t c) {
    if (usable(a) && usable(b) && usable(c) && close(a, b) && close(b, c) && close(c, a)) {
      mesh.triangles.push_back({a, b, c});
    }
  };
  const uint32_t w = uint32_t(organized.width);
  for (uint32_t v = 0; v + 1 < uint32_t(organized.height); ++v) {
    for (uint32_t u = 0; u + 1 < w; ++u) {
      const uint32_t i00 = v * w + u, i10 = i00 + 1, i01 = i00 + w, i11 = i01 + 1;
      add(i00, i10, i01);
      add(i10, i11, i01);
    }
  }
  return mesh;
}

}  // namespace vkslam
