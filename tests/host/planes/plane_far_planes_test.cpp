// ExtractPlanes on far surfaces with Kinect v1 noise and disparity quantisation
// (DepthNoise::kKinectQuantised): a wall at 3, 4.5 and 6 m turned away from the camera, with
// the floor seen obliquely up to it. Quantisation turns such surfaces into staircases of depth
// steps of about 2.9e-3 z^2 m (2.6 cm at 3 m, 10 cm at 6 m) with tread normals along the ray;
// each physical plane must still come out as one label: one label covers >= 90% of its
// measured pixels and no second label holds >= 5% of them.
#include <gtest/gtest.h>

#include <cstdio>
#include <map>
#include <vector>

#include "vkslam/host/planes/plane_extraction.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using testing::BackendTest;

constexpr double kMinCover = 0.9;
constexpr double kMaxSecondCover = 0.05;
constexpr int64_t kMinScoredPixels = 5000;  // planes smaller than this in view are not scored

struct FarScene {
  SyntheticScene scene;
  uint16_t wall = 0, floor = 0;
};

// A floor (z = 0) and a wall whose nearest point, along the view axis, lies `distance_m` ahead,
// turned by yaw_rad about the vertical; the camera stands 1.2 m above the floor at the origin
// looking along +y, slightly down.
FarScene MakeFarScene(double distance_m, double yaw_rad) {
  FarScene s;
  const double c = std::cos(yaw_rad), sn = std::sin(yaw_rad);
  const Eigen::Vector3d centre(0.0, distance_m, 0.0);
  const Eigen::Vector3d along(c, sn, 0.0);  // the wall's horizontal direction
  const double half = 3.0 * distance_m;     // wide enough to fill the view
  const Eigen::Vector3d up(0.0, 0.0, 1.0);
  s.wall = s.scene.AddQuad(centre - half * along, centre - half * along + 4.0 * up,
                           centre + half * along + 4.0 * up, centre + half * along);
  const double reach = 2.0 * distance_m;
  s.floor = s.scene.AddQuad({-reach, 0.3, 0.0}, {reach, 0.3, 0.0}, {reach, reach * 2, 0.0},
                            {-reach, reach * 2, 0.0});
  return s;
}

class PlaneFarPlanesTest : public BackendTest {};

TEST_P(PlaneFarPlanesTest, QuantisedFarPlanesAreOneLabelEach) {
  int scored = 0;
  for (const double distance : {3.0, 4.5, 6.0}) {
    for (const double yaw : {0.5, -0.8}) {
      const FarScene far = MakeFarScene(distance, yaw);
      RenderOptions render;
      render.depth_noise = DepthNoise::kKinectQuantised;
      render.max_depth_m = 8.0;
      render.seed = 23;
      const RenderedFrame f = Render(far.scene, LookAt({0.0, 0.0, 1.2}, {0.0, distance, 0.8}),
                                     TumFreiburg1Intrinsics(), render);
      const PlaneSegmentation s = ExtractPlanes(context(), f.depth, f.intrinsics);
      std::map<int, std::map<int, int64_t>> per_plane;  // plane id -> our label -> pixels
      std::map<int, int64_t> visible;
      for (size_t i = 0; i < f.depth.data.size(); ++i) {
        if (f.depth.data[i] == 0 || f.plane_id.data[i] == 0) continue;
        ++visible[f.plane_id.data[i]];
        if (s.labels.data[i] != 0) ++per_plane[f.plane_id.data[i]][s.labels.data[i]];
      }
      for (const uint16_t id : {far.wall, far.floor}) {
        if (visible[id] < kMinScoredPixels) continue;
        ++scored;
        int64_t first = 0, second = 0;
        for (const auto& [label, n] : per_plane[id]) {
          if (n > first) {
            second = first;
            first = n;
          } else if (n > second) {
            second = n;
          }
        }
        const double cover = double(first) / double(visible[id]);
        const double second_cover = double(second) / double(visible[id]);
        std::printf("[far] %.1f m, yaw %+.1f, %-5s %6lld px: cover %.3f, second %.3f, %zu labels\n",
                    distance, yaw, id == far.wall ? "wall" : "floor",
                    static_cast<long long>(visible[id]), cover, second_cover, per_plane[id].size());
        EXPECT_GE(cover, kMinCover)
            << (id == far.wall ? "wall" : "floor") << " at " << distance << " m, yaw " << yaw;
        EXPECT_LT(second_cover, kMaxSecondCover) << (id == far.wall ? "wall" : "floor") << " at "
                                                 << distance << " m, yaw " << yaw << " is split";
      }
    }
  }
  EXPECT_GE(scored, 9) << "most walls and floors should be in view with >= " << kMinScoredPixels
                       << " pixels";
}

VKSLAM_INSTANTIATE_BACKENDS(PlaneFarPlanesTest);

}  // namespace
}  // namespace vkslam
