// Internal: an Embree 3 device and a committed triangle scene, as the synthetic renderer and the
// mesh ray casts both build them. Not installed.
#pragma once

#include <embree3/rtcore.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace vkslam {
namespace internal {

// Owns an Embree device and one scene of float triangles. Built once; rtcIntersect1 on scene()
// may then run from any number of threads.
class EmbreeTriangles {
 public:
  // vertices: x y z per vertex; triangles: indices below vertices.size(). The scene uses
  // RTC_SCENE_FLAG_ROBUST (the watertight triangle test): rays through the shared edge of two
  // faces do not slip through. Throws vkslam::Error kDevice naming the Embree step that failed.
  EmbreeTriangles(const std::vector<std::array<float, 3>>& vertices,
                  const std::vector<std::array<uint32_t, 3>>& triangles);
  ~EmbreeTriangles();
  EmbreeTriangles(const EmbreeTriangles&) = delete;
  EmbreeTriangles& operator=(const EmbreeTriangles&) = delete;

  RTCScene scene() const { return scene_; }

 private:
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

std::string RtcErrorName(RTCError e);

// A ray from `origin` along `direction` over [0, tfar], no hit yet.
RTCRayHit MakeRayHit(const float origin[3], const float direction[3], float tfar);

}  // namespace internal
}  // namespace vkslam
