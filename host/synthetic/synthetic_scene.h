// Synthetic ground-truth scenes and an RGB-D sensor renderer for tests and benchmarks.
//
// A SyntheticScene is a set of triangles in the world frame, each tagged with a ground-truth
// plane id. Render() ray-traces it (Embree 3, one primary ray through each pixel centre) into
// what a structured-light RGB-D sensor would deliver plus the ground truth behind it: sensor
// depth with optional Kinect noise, noiseless depth, intensity, plane labels and normals.
//
// Conventions
//  - World frame: metres, right-handed. The builders describe each object in a local frame
//    with +z up (floors and treads are horizontal in it); with the default identity
//    rotation, world +z is up. Nothing else assumes a gravity direction.
//  - Camera frame and pixels as in kernels/core/camera.h: x right, y down, z forward; pixel
//    (u, v) = (column, row), (0, 0) the centre of the top-left pixel. T_world_camera maps
//    camera points into the world: X_world = T_world_camera * X_camera.
//  - Depth is z along the optical axis, not the length of the ray.
//  - Plane ids: 1..num_planes(), one per planar face, assigned in the order faces are
//    added; 0 means "not part of a plane" (spheres, AddMesh). Every face gets its own id,
//    so two faces on the same infinite plane that do not touch (two box tops at the same
//    height) are two planes, as a plane segmentation should report them.
//  - A plane is stored as n . X + d = 0 in the world frame, n unit length, pointing to the
//    face's front side: outward for boxes, slabs and staircases, into the room for rooms,
//    (p1 - p0) x (p2 - p0) for quads. Rendering is two-sided: back faces are hit too.
//
// Errors: every function throws vkslam::Error (kInvalidArgument) naming the parameter and
// its value when an input breaks a documented rule (non-finite numbers, non-positive sizes,
// non-rotation matrices, non-planar or degenerate quads, ...), and kUnsupported when more
// than 65535 planes are added. A builder that throws leaves the scene unchanged.
// kDevice reports an Embree failure (e.g. out of memory while building).
//
// Threads: building (Add*) is not thread-safe. Render() may be called concurrently from
// several threads on the same scene as long as nobody modifies it meanwhile; the Embree
// acceleration structure is (re)built lazily, under a lock, by the first Render() after a
// change. Each Render() itself runs an OpenMP loop over rows.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"
#include "vkslam/kernels/core/camera.h"
#include "vkslam/kernels/core/image.h"

namespace vkslam {

// Ground-truth plane n . X + d = 0 (world frame, metres).
struct GroundTruthPlane {
  uint16_t id = 0;                                   // 1..num_planes()
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit, towards the face's front side
  double offset = 0.0;                               // d, metres
  double area_m2 = 0.0;                              // area of the face's triangles
};

// Plane ids of the six faces of a box, named by the local axis of their normal (for AddBox
// and AddTiltedSlab the outward normal; for AddRoom the faces are named by where they are:
// neg_z is the floor, pos_z the ceiling, and their normals point into the room).
struct BoxFaceIds {
  uint16_t pos_x = 0, neg_x = 0, pos_y = 0, neg_y = 0, pos_z = 0, neg_z = 0;
  std::array<uint16_t, 6> all() const { return {pos_x, neg_x, pos_y, neg_y, pos_z, neg_z}; }
};

// Plane ids of a staircase: treads[i] and risers[i] belong to step i (0 = lowest).
struct StaircasePlaneIds {
  std::vector<uint16_t> treads;
  std::vector<uint16_t> risers;
};

enum class DepthNoise {
  kNone,    // depth = round(z * depth_scale)
  kKinect,  // axial Gaussian noise (KinectNoiseModel), then rounding to sensor units
  // As kKinect, then Kinect v1's disparity quantisation (KinectDisparity): depth comes in
  // steps of about z^2 / (subpixels f b), 3.5 cm at 3.5 m, so a far oblique wall is a staircase.
  kKinectQuantised,
};
template <>
struct EnumNames<DepthNoise> {
  static constexpr const char* kWhat = "depth noise";
  static constexpr NamedValue<DepthNoise> kTable[] = {
      {DepthNoise::kNone, "none"},
      {DepthNoise::kKinect, "kinect"},
      {DepthNoise::kKinectQuantised, "kinect-quantised"}};
};

// Axial noise of a structured-light sensor, sigma_z(z) = a + b (z - c)^2 metres: the axial
// fit of Nguyen, Izadi, Lovell, "Modeling Kinect Sensor Noise for Improved 3D Reconstruction
// and Tracking", 3DIMPVT 2012 (valid for surface angles up to about 60 degrees; their angular
// and lateral terms are not modelled). Defaults are the paper's coefficients.
struct KinectNoiseModel {
  double a = 0.0012;  // metres
  double b = 0.0019;  // 1 / metre
  double c = 0.4;     // metres
  double SigmaM(double z_m) const { return a + b * (z_m - c) * (z_m - c); }

  // Empty when every field is in range (all finite, a, b >= 0), else the first broken rule
  // naming the field.
  std::string Validate() const;
};

// Kinect v1's depth from disparity: the sensor matches in 1 / subpixels pixel steps, so depth
// takes the values z = subpixels f b / k for integers k (Khoshelham and Elberink, Sensors
// 2012: f about 580 px, baseline about 7.5 cm, 1/8 pixel), a step of about
// z^2 / (subpixels f b) = 2.87e-3 z^2 m with the defaults.
struct KinectDisparity {
  double focal_px = 580.0;    // > 0
  double baseline_m = 0.075;  // > 0
  double subpixels = 8.0;     // disparity steps per pixel, > 0
  // The quantised depth nearest to z_m in disparity (z_m > 0).
  double Quantise(double z_m) const {
    const double fb = subpixels * focal_px * baseline_m;
    const double k = std::max(1.0, std::round(fb / z_m));
    return fb / k;
  }

  // Empty when every field is in range, else the first broken rule naming the field.
  std::string Validate() const;
};

struct RenderOptions {
  int width = 640;   // pixels, 1..16384
  int height = 480;  // pixels, 1..16384
  // Sensor units per metre of `RenderedFrame::depth` (TUM / Kinect: 5000), finite, > 0.
  double depth_scale = 5000.0;
  // Sensor range on the noiseless z: pixels with z outside [min_depth_m, max_depth_m] get
  // depth 0. 0 <= min_depth_m < max_depth_m, both finite.
  double min_depth_m = 0.1;
  double max_depth_m = 10.0;
  DepthNoise depth_noise = DepthNoise::kNone;
  KinectNoiseModel kinect;    // used when depth_noise is kKinect or kKinectQuantised; a, b >= 0
  KinectDisparity disparity;  // used when depth_noise == kKinectQuantised
  // Standard deviation of additive Gaussian noise on intensity (then clamped to [0, 1]);
  // 0 = none. Finite, >= 0.
  double intensity_noise_sigma = 0.0;
  // Seed of the noise. Each row draws from its own std::mt19937 seeded from (seed, row), one
  // draw per pixel whether or not it hits, so a render is reproducible bit for bit whatever
  // the number of threads, and the noise field does not depend on the scene.
  uint32_t seed = 20120801;
  // World-frame direction towards a distant light for the Lambertian term of the intensity
  // (normalised internally; must be finite and non-zero).
  Eigen::Vector3d light_direction_world = Eigen::Vector3d(0.3, -0.4, 0.866);

  // Empty when every field is in range, else the first broken rule naming the field (kinect
  // only when depth_noise is kKinect or kKinectQuantised, disparity only with the latter).
  std::string Validate() const;
};

// One rendered view. All images are options.width x options.height.
struct RenderedFrame {
  // Sensor depth, metres = value / depth_scale; 0 where the ray hits nothing, the noiseless
  // z is outside [min_depth_m, max_depth_m], or the (noisy) value rounds to 0 or > 65535.
  DepthImageU16 depth;
  // Noiseless z in metres where the ray hits a surface (whatever the sensor range); 0 where
  // it hits nothing. The ground-truth layers below are filled at every hit pixel too.
  DepthImageF32 depth_m_true;
  // Intensity in [0, 1]; 0 where nothing is hit (before intensity noise). A function of the
  // hit surface and world point only (never of the pixel or the pose): albedo =
  // per-plane base + three sinusoids of the world coordinates (wavelengths 1.1, 0.37 and
  // 0.13 m along oblique directions), times ambient + Lambertian shading 0.4 + 0.6 |n . l|.
  // So the same world point has the same intensity from any view (photometric consistency).
  Image<float> intensity;
  // Ground-truth plane id of the hit face; 0 for non-planar surfaces and where nothing is hit.
  Image<uint16_t> plane_id;
  // Camera-frame unit normal (nx, ny, nz, 0) of the hit triangle, oriented toward the camera
  // (n . ray <= 0); (0, 0, 0, 0) where nothing is hit. w = 0: curvature of a flat triangle.
  Vec4Image normals_true;

  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
  PinholeIntrinsics intrinsics;
  double depth_scale = 0.0;
};

class SyntheticScene {
 public:
  SyntheticScene();
  ~SyntheticScene();
  // Copies the geometry; the copy builds its own Embree scene when first rendered.
  SyntheticScene(const SyntheticScene& other);
  SyntheticScene& operator=(const SyntheticScene& other);
  // A moved-from scene may only be destroyed or assigned to.
  SyntheticScene(SyntheticScene&& other) noexcept;
  SyntheticScene& operator=(SyntheticScene&& other) noexcept;

  // Planar quadrilateral p0 p1 p2 p3 (in order around its boundary), as the two triangles
  // (p0, p1, p2) and (p0, p2, p3). Front side: (p1 - p0) x (p2 - p0). Throws when a corner is
  // non-finite, the quad has (near) zero area, a corner is off the plane of the others by
  // more than 1e-9 * (1 + diameter) metres, or the two triangles face opposite ways (corners
  // out of order, or not convex with the diagonal p0-p2 outside). Returns the new plane id.
  uint16_t AddQuad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                   const Eigen::Vector3d& p3);

  // Closed box, outward-facing: local frame centred at `centre`, axes = columns of
  // `rotation` (a rotation matrix: orthonormal within 1e-6, det +1), half extents
  // `half_sizes` (metres, each > 0) along them. Six new planes.
  BoxFaceIds AddBox(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_sizes,
                    const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());

  // Box seen from inside (floor, ceiling, four walls), normals pointing into the room; same
  // parameters and rules as AddBox. The room is closed, so a camera inside it sees a
  // surface at every pixel.
  BoxFaceIds AddRoom(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_sizes,
                     const Eigen::Matrix3d& rotation = Eigen::Matrix3d::Identity());

  // Staircase of `num_steps` (1..1000) steps of height `rise_m`, depth `run_m` and width
  // `width_m` (each > 0). In the local frame T_world_stairs maps into the world (rigid,
  // finite): it climbs along +x from the origin, spans y in [-width/2, width/2] and has +z
  // up. Step i has riser x = i * run, z in [i * rise, (i + 1) * rise] (normal -x) and tread
  // z = (i + 1) * rise, x in [i * run, (i + 1) * run] (normal +z). Only treads and risers
  // are modelled: sides, back and bottom are open. 2 * num_steps new planes.
  StaircasePlaneIds AddStaircase(const Eigen::Isometry3d& T_world_stairs, int num_steps,
                                 double rise_m, double run_m, double width_m);

  // Thin box (a ramp or tilted table top) with half extents `half_sizes`, centred at
  // `centre`, first turned about its local y axis so that its +x end rises by `tilt_rad`
  // (|tilt_rad| < pi / 2), then about world z by `yaw_rad`. Six new planes, as AddBox.
  BoxFaceIds AddTiltedSlab(const Eigen::Vector3d& centre, const Eigen::Vector3d& half_sizes,
                           double tilt_rad, double yaw_rad = 0.0);

  // Sphere tessellated with `segments` (6..4096) steps in longitude and segments / 2 in
  // latitude, vertices on the exact sphere (so the mesh lies inside it, by at most about
  // radius * (1 - cos(pi / segments))). Plane id 0.
  void AddSphere(const Eigen::Vector3d& centre, double radius_m, int segments = 48);

  // Arbitrary triangle mesh, plane id 0. `triangles` index into `vertices`; throws on an
  // out-of-range index, a non-finite vertex or a zero-area triangle.
  void AddMesh(const std::vector<Eigen::Vector3d>& vertices,
               const std::vector<Eigen::Vector3i>& triangles);

  int num_planes() const;
  size_t num_triangles() const;
  bool empty() const { return num_triangles() == 0; }
  // planes()[k] is the plane with id k + 1.
  const std::vector<GroundTruthPlane>& planes() const;
  // The plane with id `id` (1..num_planes(); throws otherwise).
  const GroundTruthPlane& plane(uint16_t id) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  friend RenderedFrame Render(const SyntheticScene&, const Eigen::Isometry3d&,
                              const PinholeIntrinsics&, const RenderOptions&);
};

// Renders `scene` seen from T_world_camera with `intrinsics`. Deterministic: the same
// inputs give the same bits. Throws Error (kInvalidArgument) for: width / height out of
// range, intrinsics failing PinholeIntrinsics::Validate, an empty scene, a non-finite pose or
// one whose rotation is not orthonormal within 1e-6 (det +1), or options breaking the rules
// stated in RenderOptions.
RenderedFrame Render(const SyntheticScene& scene, const Eigen::Isometry3d& T_world_camera,
                     const PinholeIntrinsics& intrinsics, const RenderOptions& options = {});

// T_world_camera of a camera at `eye` looking at `target` (camera +z towards it), with
// camera -y (image up) as close to `up_world` as possible. Throws Error (kInvalidArgument)
// when eye == target, an input is non-finite, or up_world is parallel to the view direction.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up_world = Eigen::Vector3d::UnitZ());

}  // namespace vkslam
