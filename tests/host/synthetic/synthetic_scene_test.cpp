// Synthetic scene renderer: analytic ground truth (wall, room, staircase, sphere), the noise
// model's statistics, photometric view consistency, determinism and bad input.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <set>
#include <string>
#include <thread>

#include "vkslam/engine/error.h"
#include "vkslam/host/synthetic/synthetic_scene.h"

namespace vkslam {
namespace {

constexpr double kPi = 3.14159265358979323846;

// 160 x 120 with a ~67 degree horizontal field of view: small enough to keep the file fast.
RenderOptions SmallOptions() {
  RenderOptions o;
  o.width = 160;
  o.height = 120;
  return o;
}
PinholeIntrinsics SmallIntrinsics() { return {120.f, 120.f, 79.5f, 59.5f}; }

// Camera-frame point of pixel (u, v) at depth z, unprojected as kernels/core/camera.h says.
Eigen::Vector3d Unproject(const PinholeIntrinsics& k, int u, int v, double z) {
  return {(u - double(k.cx)) * z / k.fx, (v - double(k.cy)) * z / k.fy, z};
}

// Wall y = 2 facing -y (towards a camera at the origin looking along +y), 20 m x 20 m.
uint16_t AddWallAtY2(SyntheticScene* scene) {
  return scene->AddQuad({-10, 2, -10}, {10, 2, -10}, {10, 2, 10}, {-10, 2, 10});
}

// Checks that every hit pixel's unprojected point lies on its labelled plane and that the
// ground-truth normal is that plane's, facing the camera. Returns the number of hit pixels.
int ExpectHitsOnLabelledPlanes(const SyntheticScene& scene, const RenderedFrame& f,
                               double tolerance_m) {
  int hits = 0, first_failures = 0;
  for (int v = 0; v < f.depth_m_true.height; ++v) {
    for (int u = 0; u < f.depth_m_true.width; ++u) {
      const double z = f.depth_m_true.at(u, v);
      const uint16_t id = f.plane_id.at(u, v);
      if (z == 0.0) continue;
      ++hits;
      if (id == 0) continue;
      const GroundTruthPlane& plane = scene.plane(id);
      const Eigen::Vector3d x_cam = Unproject(f.intrinsics, u, v, z);
      const Eigen::Vector3d x_world = f.T_world_camera * x_cam;
      const double distance = plane.normal.dot(x_world) + plane.offset;
      Eigen::Vector3d n_cam = f.T_world_camera.linear().transpose() * plane.normal;
      if (n_cam.dot(x_cam) > 0.0) n_cam = -n_cam;
      const double normal_error = (f.normals_true.at(u, v).head<3>().cast<double>() - n_cam).norm();
      if ((std::abs(distance) > tolerance_m || normal_error > 1e-5) && first_failures++ < 5) {
        ADD_FAILURE() << "pixel (" << u << ", " << v << ") plane " << id << ": point "
                      << x_world.transpose() << " is " << distance << " m off (tolerance "
                      << tolerance_m << "), normal error " << normal_error << " (tolerance 1e-5)";
      }
    }
  }
  return hits;
}

TEST(SyntheticScene, WallTwoMetresAheadHasExactDepthLabelAndNormal) {
  SyntheticScene scene;
  const uint16_t wall = AddWallAtY2(&scene);
  EXPECT_EQ(scene.num_planes(), 1);
  EXPECT_NEAR((scene.plane(wall).normal - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, 1e-15);
  EXPECT_NEAR(scene.plane(wall).offset, 2.0, 1e-15);
  EXPECT_NEAR(scene.plane(wall).area_m2, 400.0, 1e-9);

  // Looking straight at the wall, then rolled about the optical axis: depth stays 2 m.
  for (const Eigen::Vector3d& up : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.4, 0, 1)}) {
    SCOPED_TRACE("up = " + std::to_string(up.x()));
    const Eigen::Isometry3d T_world_camera = LookAt({0.3, 0, -0.2}, {0.3, 1, -0.2}, up);
    const RenderedFrame f = Render(scene, T_world_camera, SmallIntrinsics(), SmallOptions());
    ASSERT_EQ(f.depth.width, 160);
    ASSERT_EQ(f.depth.height, 120);
    float min_i = 1.f, max_i = 0.f;
    int failures = 0;
    for (int v = 0; v < 120; ++v) {
      for (int u = 0; u < 160; ++u) {
        const float z = f.depth_m_true.at(u, v);
        const Eigen::Vector4f n = f.normals_true.at(u, v);
        const bool ok = std::abs(z - 2.0) <= 1e-6 && f.depth.at(u, v) == 10000 &&
                        f.plane_id.at(u, v) == wall &&
                        (n - Eigen::Vector4f(0, 0, -1, 0)).norm() <= 1e-6f;
        if (!ok && failures++ < 5) {
          ADD_FAILURE() << "pixel (" << u << ", " << v << "): z " << z
                        << " (want 2 +- 1e-6), depth " << f.depth.at(u, v)
                        << " (want 10000), plane " << f.plane_id.at(u, v) << " (want " << wall
                        << "), normal " << n.transpose() << " (want 0 0 -1 0 +- 1e-6)";
        }
        min_i = std::min(min_i, f.intensity.at(u, v));
        max_i = std::max(max_i, f.intensity.at(u, v));
      }
    }
    EXPECT_GE(min_i, 0.f);
    EXPECT_LE(max_i, 1.f);
    EXPECT_GT(max_i - min_i, 0.1f) << "the texture should give photometric gradients";
  }
}

TEST(SyntheticScene, RoomFromInsideHasNoHolesAndEveryPointLiesOnItsPlane) {
  SyntheticScene scene;
  const Eigen::Matrix3d yaw = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d centre(0.5, -0.2, 1.25), half(2.5, 2.0, 1.25);
  const BoxFaceIds room = scene.AddRoom(centre, half, yaw);
  const std::array<uint16_t, 6> ids = room.all();
  EXPECT_EQ(std::set<uint16_t>(ids.begin(), ids.end()).size(), 6u);
  EXPECT_NEAR((scene.plane(room.neg_z).normal - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12)
      << "the floor's normal points up, into the room";
  EXPECT_NEAR(scene.plane(room.neg_z).offset, 0.0, 1e-12);
  EXPECT_NEAR(scene.plane(room.pos_z).offset, 2.5, 1e-12);

  const Eigen::Vector3d eye = centre + Eigen::Vector3d(0.3, -0.4, 0.2);
  std::vector<Eigen::Isometry3d> poses;
  // Straight into a corner (rays through the shared edges of three faces), along the floor
  // edge, straight up and down.
  poses.push_back(LookAt(eye, centre + yaw * half));
  poses.push_back(LookAt(eye, centre + yaw * Eigen::Vector3d(-half.x(), half.y(), -half.z())));
  poses.push_back(LookAt(eye, centre + yaw * Eigen::Vector3d(half.x(), 0, -half.z())));
  poses.push_back(LookAt(eye, eye + Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX()));
  poses.push_back(LookAt(eye, eye - Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitY()));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (int i = 0; i < 3; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(unit(rng), unit(rng), unit(rng), unit(rng))
                     .normalized()
                     .toRotationMatrix();
    T.translation() = centre + Eigen::Vector3d(unit(rng), unit(rng), 0.5 * unit(rng));
    poses.push_back(T);
  }
  const RenderOptions options = SmallOptions();
  for (size_t p = 0; p < poses.size(); ++p) {
    SCOPED_TRACE("pose " + std::to_string(p));
    const RenderedFrame f = Render(scene, poses[p], SmallIntrinsics(), options);
    int holes = 0;
    for (int v = 0; v < options.height; ++v) {
      for (int u = 0; u < options.width; ++u) {
        const uint16_t id = f.plane_id.at(u, v);
        const bool ok = f.depth_m_true.at(u, v) > 0.f && f.depth.at(u, v) > 0 &&
                        std::find(ids.begin(), ids.end(), id) != ids.end();
        if (!ok && holes++ < 5) {
          ADD_FAILURE() << "hole at pixel (" << u << ", " << v << "): z " << f.depth_m_true.at(u, v)
                        << ", depth " << f.depth.at(u, v) << ", plane " << id;
        }
      }
    }
    EXPECT_EQ(ExpectHitsOnLabelledPlanes(scene, f, 1e-4), options.width * options.height);
  }
}

TEST(SyntheticScene, KinectNoiseHasTheModelSigmaAtTwoMetresAndIsReproducible) {
  SyntheticScene scene;
  AddWallAtY2(&scene);
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  options.depth_noise = DepthNoise::kKinect;
  const PinholeIntrinsics k{240.f, 240.f, 159.5f, 119.5f};
  const Eigen::Isometry3d T = LookAt({0, 0, 0}, {0, 1, 0});
  const RenderedFrame f = Render(scene, T, k, options);

  // sigma(2 m) = 0.0012 + 0.0019 * 1.6^2 = 6.06 mm (Nguyen et al. 2012, axial fit); rounding to
  // 0.2 mm units adds a variance of 0.2^2 / 12 mm^2, under 0.01 % of it.
  const double sigma = options.kinect.SigmaM(2.0);
  EXPECT_NEAR(sigma, 0.006064, 1e-9);
  double sum = 0.0, sum2 = 0.0;
  std::set<uint16_t> values;
  for (uint16_t d : f.depth.data) {
    ASSERT_GT(d, 0);
    const double e = d / options.depth_scale - 2.0;
    sum += e;
    sum2 += e * e;
    values.insert(d);
  }
  const double n = double(f.depth.size());
  const double mean = sum / n;
  const double stddev = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(stddev, sigma, 0.1 * sigma) << "axial noise sigma at 2 m";
  EXPECT_NEAR(mean, 0.0, 5.0 * sigma / std::sqrt(n)) << "the noise is unbiased";
  EXPECT_GT(values.size(), 30u) << "noise spreads over many sensor units";
  for (float z : f.depth_m_true.data) ASSERT_EQ(z, 2.f) << "ground truth stays noiseless";

  // Same seed, same bits; another seed, another noise field.
  const RenderedFrame again = Render(scene, T, k, options);
  EXPECT_EQ(again.depth.data, f.depth.data);
  options.seed += 1;
  const RenderedFrame other = Render(scene, T, k, options);
  EXPECT_NE(other.depth.data, f.depth.data);
}

TEST(SyntheticScene, DepthIsQuantisedToSensorUnitsAndCutToRange) {
  SyntheticScene scene;
  scene.AddQuad({-10, 1, -10}, {10, 4, -10}, {10, 4, 10}, {-10, 1, 10});  // slanted wall
  const Eigen::Isometry3d T = LookAt({0, 0, 0}, {0, 1, 0});
  for (double scale : {5000.0, 1000.0}) {
    RenderOptions options = SmallOptions();
    options.depth_scale = scale;
    const RenderedFrame f = Render(scene, T, SmallIntrinsics(), options);
    double max_error = 0.0;
    for (size_t i = 0; i < f.depth.size(); ++i) {
      ASSERT_GT(f.depth.data[i], 0);
      max_error = std::max(max_error, std::abs(f.depth.data[i] / scale - f.depth_m_true.data[i]));
    }
    EXPECT_LE(max_error, 0.5 / scale + 1e-6) << "rounding to the nearest of 1/" << scale << " m";
    EXPECT_GT(max_error, 0.25 / scale) << "values really are quantised";
  }
  RenderOptions options = SmallOptions();
  options.min_depth_m = 2.0;
  options.max_depth_m = 2.5;
  const RenderedFrame f = Render(scene, T, SmallIntrinsics(), options);
  int in_range = 0;
  for (size_t i = 0; i < f.depth.size(); ++i) {
    const float z = f.depth_m_true.data[i];
    ASSERT_GT(z, 0.f) << "ground truth is kept outside the sensor range";
    if (z >= 2.0f && z <= 2.5f) {
      ++in_range;
    } else if (z < 1.999f || z > 2.501f) {
      ASSERT_EQ(f.depth.data[i], 0) << "z " << z << " is outside [2, 2.5]";
    }
  }
  EXPECT_GT(in_range, 100);
}

// Kinect v1 disparity quantisation: every depth lies on the grid fb / k (fb = 8 f b), within
// rounding to sensor units, and a far slanted wall shows steps of about 2.9e-3 z^2.
TEST(SyntheticScene, KinectQuantisedDepthLiesOnTheDisparityGrid) {
  SyntheticScene scene;
  scene.AddQuad({-20, 3, -10}, {20, 6, -10}, {20, 6, 10}, {-20, 3, 10});  // slanted, 3-6 m
  const Eigen::Isometry3d T = LookAt({0, 0, 0}, {0, 1, 0});
  RenderOptions options = SmallOptions();
  options.depth_noise = DepthNoise::kKinectQuantised;
  const RenderedFrame f = Render(scene, T, SmallIntrinsics(), options);
  const KinectDisparity& q = options.disparity;
  const double fb = q.subpixels * q.focal_px * q.baseline_m;
  int checked = 0;
  for (size_t i = 0; i < f.depth.size(); ++i) {
    if (f.depth.data[i] == 0) continue;
    const double z = f.depth.data[i] / options.depth_scale;
    const double k = std::round(fb / z);
    // One sensor unit of rounding moves fb / z by about fb / z^2 / depth_scale.
    ASSERT_NEAR(fb / z, k, fb / (z * z) / options.depth_scale + 1e-9) << "pixel " << i;
    ++checked;
  }
  EXPECT_GT(checked, 100);
  EXPECT_NEAR(q.Quantise(4.0) - fb / (std::round(fb / 4.0) + 1), 2.87e-3 * 16, 2e-3)
      << "a step at 4 m is about 4.6 cm";
  EXPECT_EQ(Render(scene, T, SmallIntrinsics(), options).depth.data, f.depth.data);
}

TEST(SyntheticScene, IntensityOfAWorldPointDoesNotDependOnTheView) {
  // Pure translation by an integer-pixel shift in front of a wall: u' = u - fx tx / Z.
  {
    SyntheticScene scene;
    AddWallAtY2(&scene);
    const PinholeIntrinsics k = SmallIntrinsics();
    const Eigen::Isometry3d T1 = LookAt({0, 0, 0}, {0, 1, 0});
    Eigen::Isometry3d T2 = T1;
    const int shift = 7;
    T2.translation() += T1.linear().col(0) * (shift * 2.0 / k.fx);
    const RenderedFrame f1 = Render(scene, T1, k, SmallOptions());
    const RenderedFrame f2 = Render(scene, T2, k, SmallOptions());
    double max_diff = 0.0;
    for (int v = 0; v < 120; ++v) {
      for (int u = shift; u < 160; ++u) {
        max_diff = std::max(
            max_diff, double(std::abs(f1.intensity.at(u, v) - f2.intensity.at(u - shift, v))));
      }
    }
    EXPECT_LE(max_diff, 1e-3);
  }
  // General second pose: each sampled point of view 1 is looked at through a 1x1 camera whose
  // principal point puts it exactly on that pixel's centre.
  SyntheticScene scene;
  scene.AddRoom({0, 0, 1.25}, {2.5, 2.0, 1.25});
  scene.AddBox({1.2, 0.8, 0.4}, {0.3, 0.25, 0.4},
               Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix());
  scene.AddSphere({-1.0, 1.0, 0.8}, 0.4, 24);
  const Eigen::Isometry3d T1 = LookAt({-1.5, -1.5, 1.6}, {1.0, 1.0, 0.5});
  const Eigen::Isometry3d T2 = LookAt({0.5, -1.8, 2.0}, {0.0, 1.0, 0.6}, {0.2, 0, 1});
  const RenderedFrame f1 = Render(scene, T1, SmallIntrinsics(), SmallOptions());
  RenderOptions one_pixel;
  one_pixel.width = one_pixel.height = 1;
  std::mt19937 rng(3);
  int compared = 0;
  for (int s = 0; s < 200; ++s) {
    const int u = int(rng() % 160), v = int(rng() % 120);
    const Eigen::Vector3d x_world = T1 * Unproject(f1.intrinsics, u, v, f1.depth_m_true.at(u, v));
    const Eigen::Vector3d x2 = T2.inverse() * x_world;
    if (x2.z() < 0.2) continue;
    const PinholeIntrinsics k2{100.f, 100.f, float(-100.0 * x2.x() / x2.z()),
                               float(-100.0 * x2.y() / x2.z())};
    const RenderedFrame f2 = Render(scene, T2, k2, one_pixel);
    if (f2.plane_id.data[0] != f1.plane_id.at(u, v) ||
        std::abs(f2.depth_m_true.data[0] - x2.z()) > 1e-3) {
      continue;  // occluded from view 2
    }
    ++compared;
    EXPECT_NEAR(f2.intensity.data[0], f1.intensity.at(u, v), 1e-3)
        << "pixel (" << u << ", " << v << ") world point " << x_world.transpose();
  }
  EXPECT_GT(compared, 120);
}

TEST(SyntheticScene, BoxFacesAreSeparateOutwardPlanes) {
  SyntheticScene scene;
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const Eigen::Vector3d centre(1, 2, 3), half(0.5, 0.3, 0.2);
  const BoxFaceIds box = scene.AddBox(centre, half, r);
  const std::array<uint16_t, 6> ids = box.all();
  for (int face = 0; face < 6; ++face) {
    const int axis = face / 2;
    const double sign = face % 2 == 0 ? 1.0 : -1.0;
    const Eigen::Vector3d normal = sign * r.col(axis);
    const GroundTruthPlane& plane = scene.plane(ids[face]);
    EXPECT_EQ(plane.id, ids[face]);
    EXPECT_NEAR((plane.normal - normal).norm(), 0.0, 1e-12) << "face " << face;
    EXPECT_NEAR(plane.normal.dot(centre + half[axis] * normal) + plane.offset, 0.0, 1e-12);
    EXPECT_NEAR(plane.area_m2, 4.0 * half[(axis + 1) % 3] * half[(axis + 2) % 3], 1e-12);
  }
  // Two boxes whose tops share one infinite plane still have two plane ids.
  const BoxFaceIds a = scene.AddBox({0, 0, 0.5}, {0.5, 0.5, 0.5});
  const BoxFaceIds b = scene.AddBox({3, 0, 0.5}, {0.5, 0.5, 0.5});
  EXPECT_NE(a.pos_z, b.pos_z);
  EXPECT_NEAR(scene.plane(a.pos_z).offset, scene.plane(b.pos_z).offset, 1e-15);
  EXPECT_EQ(scene.num_planes(), 18);
  EXPECT_EQ(scene.num_triangles(), 36u);
  ASSERT_EQ(scene.planes().size(), 18u);
  for (size_t i = 0; i < scene.planes().size(); ++i) EXPECT_EQ(scene.planes()[i].id, i + 1);

  // Both tops are seen, each labelled with its own id.
  const RenderedFrame f =
      Render(scene, LookAt({1.5, -3, 3}, {1.5, 0, 0.5}), SmallIntrinsics(), SmallOptions());
  std::set<uint16_t> seen(f.plane_id.data.begin(), f.plane_id.data.end());
  EXPECT_TRUE(seen.count(a.pos_z) && seen.count(b.pos_z));
  ExpectHitsOnLabelledPlanes(scene, f, 1e-4);
}

TEST(SyntheticScene, StaircaseAndSlabLabelsMatchTheirPlanes) {
  SyntheticScene scene;
  Eigen::Isometry3d T_world_stairs = Eigen::Isometry3d::Identity();
  T_world_stairs.linear() = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_world_stairs.translation() = Eigen::Vector3d(2, 0, 0);
  const double rise = 0.18, run = 0.28;
  const StaircasePlaneIds stairs = scene.AddStaircase(T_world_stairs, 5, rise, run, 1.0);
  ASSERT_EQ(stairs.treads.size(), 5u);
  ASSERT_EQ(stairs.risers.size(), 5u);
  const Eigen::Vector3d back = -T_world_stairs.linear().col(0);
  for (int i = 0; i < 5; ++i) {
    const GroundTruthPlane& tread = scene.plane(stairs.treads[i]);
    EXPECT_NEAR((tread.normal - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(tread.offset, -(i + 1) * rise, 1e-12);
    const GroundTruthPlane& riser = scene.plane(stairs.risers[i]);
    EXPECT_NEAR((riser.normal - back).norm(), 0.0, 1e-12);
    EXPECT_NEAR(riser.normal.dot(T_world_stairs * Eigen::Vector3d(i * run, 0, 0)) + riser.offset,
                0.0, 1e-12);
  }
  const double tilt = 0.35;
  const BoxFaceIds slab = scene.AddTiltedSlab({1.0, 0.3, 0.4}, {0.6, 0.4, 0.02}, tilt);
  EXPECT_NEAR(
      (scene.plane(slab.pos_z).normal - Eigen::Vector3d(-std::sin(tilt), 0, std::cos(tilt))).norm(),
      0.0, 1e-12)
      << "the +x end rises, so the top faces up and back";

  const RenderedFrame f =
      Render(scene, LookAt({0.2, -2.5, 1.8}, {2.0, 0.6, 0.5}), SmallIntrinsics(), SmallOptions());
  std::set<uint16_t> seen(f.plane_id.data.begin(), f.plane_id.data.end());
  for (int i = 0; i < 5; ++i) {
    EXPECT_TRUE(seen.count(stairs.treads[i])) << "tread " << i;
    EXPECT_TRUE(seen.count(stairs.risers[i])) << "riser " << i;
  }
  EXPECT_TRUE(seen.count(slab.pos_z));
  EXPECT_GT(ExpectHitsOnLabelledPlanes(scene, f, 1e-4), 1000);
}

TEST(SyntheticScene, SphereIsUnlabelledAndCloseToTheAnalyticSurface) {
  SyntheticScene scene;
  const Eigen::Vector3d c(0.1, -0.05, 2.0);
  const double r = 0.5;
  const int segments = 64;
  scene.AddSphere(c, r, segments);
  EXPECT_EQ(scene.num_planes(), 0);
  // Identity pose: the world frame is the camera frame.
  const PinholeIntrinsics k = SmallIntrinsics();
  const RenderedFrame f = Render(scene, Eigen::Isometry3d::Identity(), k, SmallOptions());
  // A facet's farthest point from the sphere is ~2 sagittas in (its circumradius spans two
  // half-steps of pi / segments); along an oblique ray the gap grows by 1 / cos(incidence).
  const double sagitta = r * (1.0 - std::cos(kPi / segments));
  int checked = 0;
  for (int v = 0; v < 120; ++v) {
    for (int u = 0; u < 160; ++u) {
      const Eigen::Vector3d ray = Unproject(k, u, v, 1.0);
      // Analytic ray-sphere hit: |t ray - c| = r, nearest root.
      const double a = ray.squaredNorm(), b = -2.0 * ray.dot(c), cc = c.squaredNorm() - r * r;
      const double disc = b * b - 4 * a * cc;
      if (disc <= 0.0) {
        EXPECT_EQ(f.depth_m_true.at(u, v), 0.f) << "pixel (" << u << ", " << v << ")";
        continue;
      }
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      const Eigen::Vector3d n = (t * ray - c).normalized();
      const double cos_incidence = -n.dot(ray.normalized());
      if (cos_incidence < 0.5) continue;  // near the silhouette facets deviate more
      ++checked;
      EXPECT_EQ(f.plane_id.at(u, v), 0);
      const double z = f.depth_m_true.at(u, v);
      EXPECT_GE(z, t - 1e-6) << "the mesh lies inside the sphere";
      EXPECT_LE(z, t + 3.0 * sagitta / cos_incidence) << "pixel (" << u << ", " << v << ")";
      const Eigen::Vector3d n_true = f.normals_true.at(u, v).head<3>().cast<double>();
      EXPECT_NEAR(n_true.norm(), 1.0, 1e-6);
      EXPECT_LT(std::acos(std::min(1.0, n_true.dot(n))), 2.0 * kPi / segments);
    }
  }
  EXPECT_GT(checked, 1000);
}

TEST(SyntheticScene, RebuildsAfterAChangeAndRendersConcurrently) {
  SyntheticScene scene;
  scene.AddRoom({0, 0, 1.25}, {2.5, 2.0, 1.25});
  const Eigen::Isometry3d T = LookAt({-1.5, -1.5, 1.6}, {1.0, 1.0, 0.5});
  const RenderedFrame before = Render(scene, T, SmallIntrinsics(), SmallOptions());
  const BoxFaceIds box = scene.AddBox({0.5, 0.5, 0.5}, {0.4, 0.4, 0.5});
  const RenderedFrame after = Render(scene, T, SmallIntrinsics(), SmallOptions());
  std::set<uint16_t> seen(after.plane_id.data.begin(), after.plane_id.data.end());
  EXPECT_TRUE(seen.count(box.pos_z) || seen.count(box.neg_x)) << "the added box is rendered";
  EXPECT_NE(before.plane_id.data, after.plane_id.data);

  // Copies rebuild their own Embree scene; concurrent first renders build it once.
  const SyntheticScene copy = scene;
  RenderOptions options = SmallOptions();
  options.depth_noise = DepthNoise::kKinect;
  options.intensity_noise_sigma = 0.02;
  RenderedFrame a, b;
  std::thread ta([&] { a = Render(copy, T, SmallIntrinsics(), options); });
  std::thread tb([&] { b = Render(copy, T, SmallIntrinsics(), options); });
  ta.join();
  tb.join();
  const RenderedFrame serial = Render(scene, T, SmallIntrinsics(), options);
  EXPECT_EQ(a.depth.data, serial.depth.data);
  EXPECT_EQ(b.depth.data, serial.depth.data);
  EXPECT_EQ(a.intensity.data, serial.intensity.data);
  EXPECT_EQ(b.plane_id.data, serial.plane_id.data);
}

// Expects `fn` to throw Error(kInvalidArgument) whose message contains `needle`.
void ExpectInvalid(const std::function<void()>& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "no exception; expected one naming '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos)
        << "message '" << e.what() << "' should name '" << needle << "'";
  }
}

TEST(SyntheticScene, BadInputThrowsNamingTheProblem) {
  SyntheticScene scene;
  const PinholeIntrinsics k = SmallIntrinsics();
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  ExpectInvalid([&] { Render(scene, T, k, SmallOptions()); }, "empty");
  AddWallAtY2(&scene);
  auto with = [&](const std::function<void(RenderOptions&)>& edit) {
    RenderOptions o = SmallOptions();
    edit(o);
    return o;
  };
  ExpectInvalid([&] { Render(scene, T, k, with([](RenderOptions& o) { o.width = 0; })); }, "width");
  ExpectInvalid([&] { Render(scene, T, k, with([](RenderOptions& o) { o.height = -3; })); },
                "height");
  ExpectInvalid([&] { Render(scene, T, {0.f, 120.f, 80.f, 60.f}, SmallOptions()); }, "fx");
  ExpectInvalid([&] { Render(scene, T, {120.f, 120.f, NAN, 60.f}, SmallOptions()); }, "cx");
  Eigen::Isometry3d nan_pose = T;
  nan_pose.translation().y() = NAN;
  ExpectInvalid([&] { Render(scene, nan_pose, k, SmallOptions()); },
                "T_world_camera is not a rigid transform: not finite");
  nan_pose = T;
  nan_pose.linear()(1, 2) = NAN;
  ExpectInvalid([&] { Render(scene, nan_pose, k, SmallOptions()); },
                "T_world_camera is not a rigid transform: not finite");
  Eigen::Isometry3d scaled = T;
  scaled.linear() *= 1.1;
  ExpectInvalid([&] { Render(scene, scaled, k, SmallOptions()); },
                "T_world_camera is not a rigid transform: max |R^T R - I|");
  ExpectInvalid([&] { Render(scene, T, k, with([](RenderOptions& o) { o.depth_scale = 0; })); },
                "depth_scale");
  ExpectInvalid([&] { Render(scene, T, k, with([](RenderOptions& o) { o.max_depth_m = 0.05; })); },
                "max_depth_m");
  ExpectInvalid(
      [&] { Render(scene, T, k, with([](RenderOptions& o) { o.intensity_noise_sigma = -1; })); },
      "intensity_noise_sigma");
  ExpectInvalid(
      [&] {
        Render(scene, T, k, with([](RenderOptions& o) {
                 o.depth_noise = DepthNoise::kKinect;
                 o.kinect.b = NAN;
               }));
      },
      "kinect");
  ExpectInvalid(
      [&] {
        Render(scene, T, k, with([](RenderOptions& o) {
                 o.depth_noise = DepthNoise::kKinectQuantised;
                 o.disparity.baseline_m = 0;
               }));
      },
      "RenderOptions::disparity.baseline_m");
  ExpectInvalid(
      [&] {
        Render(scene, T, k, with([](RenderOptions& o) { o.light_direction_world.setZero(); }));
      },
      "light_direction_world");

  const int planes = scene.num_planes();
  ExpectInvalid([&] { scene.AddQuad({0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}); }, "degenerate");
  ExpectInvalid([&] { scene.AddQuad({0, 0, 0}, {1, 0, 0}, {1, 1, 0.1}, {0, 1, 0}); }, "non-planar");
  ExpectInvalid([&] { scene.AddQuad({0, 0, 0}, {1, 1.5, 0}, {2, 2, 0}, {0, 2, 0}); }, "not convex");
  ExpectInvalid([&] { scene.AddQuad({0, 0, 0}, {1, 0, NAN}, {1, 1, 0}, {0, 1, 0}); }, "p1");
  ExpectInvalid([&] { scene.AddBox({0, 0, 0}, {1, -1, 1}); }, "half_sizes.y");
  ExpectInvalid(
      [&] {
        scene.AddRoom({0, 0, 0}, {1, 1, 1}, 2.0 * Eigen::Matrix3d::Identity());
      },
      "rotation");
  ExpectInvalid([&] { scene.AddStaircase(T, 0, 0.2, 0.3, 1.0); }, "num_steps");
  ExpectInvalid([&] { scene.AddStaircase(T, 3, 0.2, -0.3, 1.0); }, "run_m");
  ExpectInvalid([&] { scene.AddTiltedSlab({0, 0, 0}, {1, 1, 0.1}, 2.0); }, "tilt_rad");
  ExpectInvalid([&] { scene.AddSphere({0, 0, 0}, 0.0); }, "radius_m");
  ExpectInvalid([&] { scene.AddSphere({0, 0, 0}, 1.0, 4); }, "segments");
  ExpectInvalid([&] { scene.AddMesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 3}}); }, "index 3");
  ExpectInvalid(
      [&] {
        scene.AddMesh({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}});
      },
      "zero area");
  ExpectInvalid([&] { scene.plane(0); }, "id 0");
  ExpectInvalid([&] { scene.plane(uint16_t(planes + 1)); }, "id 2");
  ExpectInvalid([&] { LookAt({0, 0, 0}, {0, 0, 1}, {0, 0, 2}); }, "parallel");
  ExpectInvalid([&] { LookAt({1, 1, 1}, {1, 1, 1}); }, "eye == target");
  EXPECT_EQ(scene.num_planes(), planes) << "a builder that throws leaves the scene unchanged";
  EXPECT_EQ(scene.num_triangles(), 2u);
}

}  // namespace
}  // namespace vkslam
