// Embree device and triangle scene set-up shared by the renderer and the mesh ray casts.
#include "vkslam/host/geometry/embree_triangles_internal.h"

#include "vkslam/engine/error.h"

namespace vkslam {
namespace internal {

std::string RtcErrorName(RTCError e) {
  switch (e) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "code " + std::to_string(int(e));
}

EmbreeTriangles::EmbreeTriangles(const std::vector<std::array<float, 3>>& vertices,
                                 const std::vector<std::array<uint32_t, 3>>& triangles) {
  const auto fail = [&](const std::string& step) {
    const RTCError e = rtcGetDeviceError(device_);
    if (scene_) rtcReleaseScene(scene_);
    if (device_) rtcReleaseDevice(device_);
    scene_ = nullptr;
    device_ = nullptr;
    throw Error(Error::Category::kDevice, "Embree " + step + " failed: " + RtcErrorName(e));
  };
  device_ = rtcNewDevice(nullptr);
  if (!device_) {
    throw Error(Error::Category::kDevice,
                "Embree rtcNewDevice failed: " + RtcErrorName(rtcGetDeviceError(nullptr)));
  }
  scene_ = rtcNewScene(device_);
  if (!scene_) fail("rtcNewScene");
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
  if (!geom) fail("rtcNewGeometry");
  // Embree's own buffers are padded for its SIMD loads; shared ones would need the caller to pad.
  auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), vertices.size()));
  auto* ib = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
      geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), triangles.size()));
  if (!vb || !ib) {
    rtcReleaseGeometry(geom);
    fail("rtcSetNewGeometryBuffer");
  }
  for (size_t i = 0; i < vertices.size(); ++i) {
    for (size_t k = 0; k < 3; ++k) vb[3 * i + k] = vertices[i][k];
  }
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (size_t k = 0; k < 3; ++k) ib[3 * i + k] = triangles[i][k];
  }
  rtcCommitGeometry(geom);
  rtcAttachGeometry(scene_, geom);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene_);
  if (rtcGetDeviceError(device_) != RTC_ERROR_NONE) fail("scene build");
}

EmbreeTriangles::~EmbreeTriangles() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

RTCRayHit MakeRayHit(const float origin[3], const float direction[3], float tfar) {
  RTCRayHit rh;
  rh.ray.org_x = origin[0];
  rh.ray.org_y = origin[1];
  rh.ray.org_z = origin[2];
  rh.ray.dir_x = direction[0];
  rh.ray.dir_y = direction[1];
  rh.ray.dir_z = direction[2];
  rh.ray.tnear = 0.f;
  rh.ray.tfar = tfar;
  rh.ray.time = 0.f;
  rh.ray.mask = 0xffffffffu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

}  // namespace internal
}  // namespace vkslam
