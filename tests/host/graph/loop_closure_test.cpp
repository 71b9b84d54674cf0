// Loop candidates and verification (host/graph/loop_closure.h): each gate of the candidate
// search on hand-made keyframes, ranking and the appearance-only path; a true loop between two
// rendered views verified with its true relative pose (both backends) and a wrong place refused;
// bad options named.
#include "vkslam/host/graph/loop_closure.h"

#include <gtest/gtest.h>

#include <cmath>

#include "vkslam/host/odometry/rgbd_odometry.h"
#include "vkslam/host/synthetic/synthetic_scene.h"
#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/tests/support/rgbd_sequence.h"
#include "vkslam/tests/support/test_support.h"

namespace vkslam {
namespace {

using namespace vkslam::testing;

// A signature whose similarity with Reference() is `s` (both halves at NCC s).
KeyframeSignature WithSimilarity(double s) {
  KeyframeSignature k;
  k.intensity[0] = k.depth[0] = float(s);
  k.intensity[1] = k.depth[1] = float(std::sqrt(1.0 - s * s));
  return k;
}
KeyframeSignature Reference() { return WithSimilarity(1.0); }

LoopKeyframe Keyframe(int id, double t, const Eigen::Vector3d& position, double yaw_deg,
                      double similarity) {
  LoopKeyframe k;
  k.id = id;
  k.timestamp_s = t;
  k.T_world_keyframe.translation() = position;
  k.T_world_keyframe.linear() =
      Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  k.signature = WithSimilarity(similarity);
  return k;
}

std::vector<int> Ids(const std::vector<LoopCandidate>& c) {
  std::vector<int> ids;
  for (const LoopCandidate& x : c) ids.push_back(x.id);
  return ids;
}

TEST(LoopCandidatesTest, EachGateExcludesWhatItShould) {
  LoopClosureOptions o;  // 3 s, 10 cm + 5 % of the path, 10 deg + 2 %, similarity 0.5 .. 0.9
  o.max_candidates = 10;
  LoopKeyframe query = Keyframe(100, 10.0, {0, 0, 0}, 0.0, 1.0);
  query.signature = Reference();
  query.path_m = 2.0;
  query.path_deg = 100.0;
  std::vector<LoopKeyframe> history = {
      Keyframe(1, 2.0, {0.05, 0, 0}, 2.0, 0.8),    // near, alike: a candidate
      Keyframe(2, 8.0, {0.01, 0, 0}, 1.0, 0.8),    // 2 s ago: too recent
      Keyframe(3, 2.0, {0.0, 0.30, 0}, 1.0, 0.8),  // 30 cm away, beyond 10 + 5 cm
      Keyframe(4, 2.0, {0.0, 0.14, 0}, 1.0, 0.8),  // 14 cm: inside 10 cm + 5 % of 1 m
      Keyframe(5, 2.0, {0, 0, 0}, 25.0, 0.8),      // 25 deg: beyond 10 + 2 deg
      Keyframe(6, 2.0, {0, 0, 0}, 11.0, 0.8),      // 11 deg: inside 10 deg + 2 % of 100 deg
      Keyframe(7, 2.0, {0.02, 0, 0}, 1.0, 0.3),    // near but unlike
      Keyframe(8, 2.0, {0.02, 0, 0}, 1.0, 0.7),    // near, alike, but turning otherwise
      Keyframe(9, 2.0, {2.0, 0, 0}, 60.0, 0.95),   // far, but very alike: appearance only
  };
  for (LoopKeyframe& k : history) k.path_m = 1.0, k.path_deg = 0.0;
  history[7].angular_velocity_deg_s = {0, 80, 0};
  const std::vector<LoopCandidate> c = FindLoopCandidates(history, query, o);
  // Ranked by similarity: 9 (0.95) first, then 1, 4, 6 (0.8, in their order).
  EXPECT_EQ(Ids(c), (std::vector<int>{9, 1, 4, 6}));
  ASSERT_EQ(c.size(), 4u);
  EXPECT_TRUE(c[0].appearance_only);
  EXPECT_TRUE(c[0].T_query_candidate_guess.isApprox(Eigen::Isometry3d::Identity()));
  EXPECT_TRUE(std::isinf(c[0].gate_m));
  EXPECT_FALSE(c[1].appearance_only);
  EXPECT_NEAR(c[1].gate_m, 0.10 + 0.05 * 1.0, 1e-12);
  EXPECT_NEAR(c[1].gate_deg, 10.0 + 0.02 * 100.0, 1e-12);
  EXPECT_NEAR(c[1].similarity, 0.8, 1e-6);
  // The guess is the estimates' relative pose T_query_candidate.
  const Eigen::Isometry3d expected = query.T_world_keyframe.inverse() * history[0].T_world_keyframe;
  EXPECT_TRUE(c[1].T_query_candidate_guess.isApprox(expected, 1e-12));
  // max_candidates keeps the best.
  o.max_candidates = 2;
  EXPECT_EQ(Ids(FindLoopCandidates(history, query, o)), (std::vector<int>{9, 1}));
  // appearance_only_similarity > 1 turns the appearance-only path off.
  o.appearance_only_similarity = 1.5;
  EXPECT_EQ(Ids(FindLoopCandidates(history, query, o)), (std::vector<int>{1, 4}));
}

TEST(LoopCandidatesTest, BadOptionsAreNamed) {
  LoopClosureOptions o;
  o.max_distance_m = 0.0;
  EXPECT_NE(o.Validate().find("max_distance_m"), std::string::npos);
  o = LoopClosureOptions();
  o.min_similarity = 1.5;
  EXPECT_NE(o.Validate().find("min_similarity"), std::string::npos);
  o = LoopClosureOptions();
  o.max_iterations = {4, -1};
  EXPECT_NE(o.Validate().find("max_iterations"), std::string::npos);
  o = LoopClosureOptions();
  o.sigma_deg = -1.0;
  ExpectError([&] { FindLoopCandidates({}, LoopKeyframe(), o); }, Error::Category::kInvalidArgument,
              "sigma_deg");
  EXPECT_EQ(LoopClosureOptions().Validate(), "");
}

// Two views of one corner of a textured room, 4 cm and 3 deg apart, and a view of the opposite
// wall.
struct Views {
  RgbImage rgb[3];
  DepthImageU16 depth[3];
  Eigen::Isometry3d T_world[3];
  PinholeIntrinsics k{260.f, 260.f, 159.5f, 119.5f};
};

const Views& RoomViews() {
  static const Views views = [] {
    SyntheticScene scene;
    scene.AddRoom({0, 0, 1.25}, {2.0, 1.7, 1.25});
    scene.AddBox({1.2, 0.5, 0.3}, {0.3, 0.25, 0.3});
    Views v;
    RenderOptions o;
    o.width = 320;
    o.height = 240;
    o.depth_noise = DepthNoise::kKinect;
    v.T_world[0] = LookAt({0, 0, 1.2}, {2.0, 0.6, 0.6});
    v.T_world[1] = LookAt({0.03, -0.027, 1.2}, {2.0, 0.5, 0.55});
    v.T_world[2] = LookAt({0, 0, 1.2}, {-2.0, -0.6, 0.6});
    for (int i = 0; i < 3; ++i) {
      const RenderedFrame f = Render(scene, v.T_world[i], v.k, o);
      v.rgb[i] = Grey(f.intensity);
      v.depth[i] = f.depth;
    }
    return v;
  }();
  return views;
}

class LoopVerificationTest : public BackendTest {};

TEST_P(LoopVerificationTest, TrueLoopIsVerifiedWithItsRelativePose) {
  const Views& v = RoomViews();
  const RgbdFrameOptions fo = WideBaselineFrameDefaults(320, 240);
  const RgbdFrame candidate(context(), v.rgb[0], v.depth[0], v.k, fo);
  const RgbdFrame query(context(), v.rgb[1], v.depth[1], v.k, fo);
  const Eigen::Isometry3d truth = v.T_world[0].inverse() * v.T_world[1];  // T_candidate_query
  const PoseError motion = Compare(Eigen::Isometry3d::Identity(), truth);
  EXPECT_GT(motion.translation_m, 0.03);
  EXPECT_GT(motion.rotation_deg, 2.0);
  LoopCandidate c;
  c.gate_m = 0.1;
  c.gate_deg = 10.0;  // guess: identity, the drift of the estimates being unknown here
  DenseRgbdAlignment alignment(context());
  const LoopVerification r = VerifyLoop(alignment, candidate, query, c, LoopClosureOptions());
  EXPECT_TRUE(r.accepted) << "refused: " << r.reason;
  const PoseError e = Compare(truth, r.T_candidate_query);
  EXPECT_LT(e.translation_m, 0.003);
  EXPECT_LT(e.rotation_deg, 0.1);
  EXPECT_LT(r.consistency_m, 0.002);
  EXPECT_GE(r.inlier_ratio, LoopClosureOptions().min_inlier_ratio);
  // The information is the diagonal of the options' deviations.
  EXPECT_TRUE(r.information.isApprox(DiagonalInformation(0.03, 1.0)));
  // Admitted by appearance alone (the estimates drifted past any gate): from the identity with
  // no limit on the update, the same loop.
  c.appearance_only = true;
  c.gate_m = c.gate_deg = INFINITY;
  const LoopVerification a = VerifyLoop(alignment, candidate, query, c, LoopClosureOptions());
  EXPECT_TRUE(a.accepted) << "refused: " << a.reason;
  EXPECT_LT(Compare(truth, a.T_candidate_query).translation_m, 0.003);
}

TEST_P(LoopVerificationTest, WrongPlaceIsRefusedWithTheReason) {
  const Views& v = RoomViews();
  const RgbdFrameOptions fo = WideBaselineFrameDefaults(320, 240);
  const RgbdFrame candidate(context(), v.rgb[0], v.depth[0], v.k, fo);
  const RgbdFrame query(context(), v.rgb[2], v.depth[2], v.k, fo);  // the opposite wall
  LoopCandidate c;
  c.gate_m = 0.1;
  c.gate_deg = 10.0;
  DenseRgbdAlignment alignment(context());
  const LoopVerification r = VerifyLoop(alignment, candidate, query, c, LoopClosureOptions());
  EXPECT_FALSE(r.accepted);
  EXPECT_FALSE(r.reason.empty());
  EXPECT_TRUE(r.information.isZero());
}

VKSLAM_INSTANTIATE_BACKENDS(LoopVerificationTest);

}  // namespace
}  // namespace vkslam
