// Internal: the implementations behind kernels/image/planes.h, called by kernels/image/planes.cpp after it
// validated the inputs. Modes, peaks and planes arrive as the shaders' vec4 arrays.
#pragma once

#include <algorithm>
#include <vector>

#include "vkslam/engine/vulkan/vulkan_device.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/image/planes.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
#include "vkslam/shaders/common/planes_layout.h"
}  // namespace shader
namespace internal {

void VoteNormalSphereCpu(const NormalMap& normals, const shader::SphereGridPush& push,
                         int threads, std::vector<uint32_t>* counts);
void AssignNormalModesCpu(const NormalMap& normals, const std::vector<shader::vec4>& modes,
                          const shader::ClusterPush& push, int threads, ModeAssignment* out);
void AssignOffsetClassesCpu(const NormalMap& normals, const Image<uint8_t>& mode,
                            const std::vector<shader::vec4>& modes,
                            const std::vector<shader::vec4>& peaks,
                            const shader::OffsetClassPush& push, int threads,
                            Image<uint16_t>* classes);
void ReassignToPlanesCpu(const NormalMap& normals, const Image<uint16_t>& labels,
                         const std::vector<shader::vec4>& planes,
                         const shader::ReassignPush& push, int threads, Image<uint16_t>* out);
// The labels (1 .. 63: labels.data below 64) of the (2 radius + 1)^2 pixels around each pixel
// of row v, clipped to the image, as bit sets (bit l for label l, label 0 left out), into
// sets[0 .. width - 1].
void NeighbourLabelSets(const Image<uint16_t>& labels, int v, int radius, uint64_t* sets);
// moments (may be null): per-thread sums of the labels written (RowMoments), one vector of
// planes.size() + 1 per thread, thread order = row order.
void RefinePlaneLabelsCpu(const NormalMap& full, const NormalMap& coarse,
                          const Image<uint16_t>& coarse_labels,
                          const std::vector<shader::vec4>& planes, const shader::RefinePush& push,
                          int threads, Image<uint16_t>* out,
                          std::vector<std::vector<SegmentMoments>>* moments);
// The rows thread t of n takes under OpenMP's static schedule (libgomp's split: the first
// h % n threads one row more), so loops that split rows by hand sum in the same order as
// `omp for schedule(static)` ones.
struct RowRange {
  int begin, end;
};
// Segment moments are summed in double over this many fixed row bands, then band by band: the
// same bits for any thread count (the CPU backend may change its count between calls) and on
// any machine. Two threads take alternate bands.
constexpr int kMomentBands = 16;
inline RowRange StaticRows(int h, int t, int n) {
  const int q = h / n, r = h % n;
  const int begin = t < r ? t * (q + 1) : t * q + r;
  return {begin, begin + q + (t < r ? 1 : 0)};
}

// The CPU's segment moments along one image row (AccumulateSegmentMoments, and
// RefinePlaneLabels when it sums as it labels): pixels arrive in increasing u; a run of one
// label (unlabelled pixels inside it do not end it) is summed in double in registers and added
// to the thread's per-label sums when the label changes and at the end of the row, so both
// callers give the same bits.
class RowMoments {
 public:
  RowMoments(std::vector<SegmentMoments>* sums, int v) : sums_(sums), v_(v) {}
  ~RowMoments() { Flush(); }
  void Add(int u, size_t label, const Eigen::Vector4f& point) {
    if (label != label_) {
      Flush();
      label_ = label;
      u_first_ = u;
    }
    Accumulate(u, point);
  }
  // Add(u, label, point(u)) for each u in [u_begin, u_end) in turn where labels[u] != 0 (each
  // such labels[u] is `label`), with the label test done once.
  template <typename PointAt>
  void AddSpan(int u_begin, int u_end, size_t label, const uint16_t* labels, const PointAt& point) {
    int u = u_begin;
    while (u < u_end && labels[u] == 0) ++u;
    if (u == u_end) return;
    if (label != label_) {
      Flush();
      label_ = label;
      u_first_ = u;
    }
    for (; u < u_end; ++u) {
      if (labels[u] != 0) Accumulate(u, point(u));
    }
  }

 private:
  void Accumulate(int u, const Eigen::Vector4f& point) {
    const double x = point.x(), y = point.y(), z = point.z();
    ++count_;
    u_last_ = u;
    x_ += x, y_ += y, z_ += z;
    xx_ += x * x, xy_ += x * y, xz_ += x * z;
    yy_ += y * y, yz_ += y * z, zz_ += z * z;
    z3_ += z * z * z;
  }
  void Flush() {
    if (count_ > 0) {
      SegmentMoments& m = (*sums_)[label_];
      if (m.count == 0) m.u_min = u_first_, m.u_max = u_last_, m.v_min = m.v_max = v_;
      m.u_min = std::min(m.u_min, u_first_), m.u_max = std::max(m.u_max, u_last_);
      m.v_min = std::min(m.v_min, v_), m.v_max = std::max(m.v_max, v_);
      m.count += count_;
      m.sum += Eigen::Vector3d(x_, y_, z_);
      Eigen::Matrix3d outer;
      outer << xx_, xy_, xz_, xy_, yy_, yz_, xz_, yz_, zz_;
      m.sum_outer += outer;
      m.sum_z_cubed += z3_;
    }
    count_ = 0;
    x_ = y_ = z_ = xx_ = xy_ = xz_ = yy_ = yz_ = zz_ = z3_ = 0.0;
  }

  std::vector<SegmentMoments>* sums_;
  int v_;
  size_t label_ = 0;
  int64_t count_ = 0;
  double x_ = 0, y_ = 0, z_ = 0, xx_ = 0, xy_ = 0, xz_ = 0, yy_ = 0, yz_ = 0, zz_ = 0, z3_ = 0;
  int u_first_ = 0, u_last_ = 0;
};

// One (row, label) slot of AccumulateSegmentMoments: s as planes.glsl's MomentSlot* lay out.
struct MomentRowSlot {
  int v = 0;
  int label = 0;
  shader::vec4 s[4];
};

// Stage 7 from the depth image on the CPU: the normals twin's rows (normals_backends.h) go
// straight into the refinement, as RefinePlaneLabelsCpu on ComputeNormalsCpu's map would take
// them, so labels and moments are the same.
void RefineFromDepthCpu(const RawDepth& depth, const shader::NormalsPush& normals_push,
                        const shader::NormalsCellPush& mask, const uint8_t* cells,
                        NormalMethod method, const NormalMap& coarse,
                        const Image<uint16_t>& coarse_labels,
                        const std::vector<shader::vec4>& planes, const shader::RefinePush& p,
                        int threads, Image<uint16_t>* out,
                        std::vector<std::vector<SegmentMoments>>* moments);

void VoteNormalSphereVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const shader::SphereGridPush& push, std::vector<uint32_t>* counts);
void AssignNormalModesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                             const std::vector<shader::vec4>& modes,
                             const shader::ClusterPush& push, ModeAssignment* out);
void AssignOffsetClassesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                               const Image<uint8_t>& mode, const std::vector<shader::vec4>& modes,
                               const std::vector<shader::vec4>& peaks,
                               const shader::OffsetClassPush& push, Image<uint16_t>* classes);
void ReassignToPlanesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const Image<uint16_t>& labels,
                            const std::vector<shader::vec4>& planes,
                            const shader::ReassignPush& push, Image<uint16_t>* out);

// slots (may be null): the moments' row slots of the labels written, as
// AccumulateMomentRowsVulkan gives them, from the same submit.
void RefinePlaneLabelsVulkan(engine::VulkanDevice& device, const NormalMap& full,
                             const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                             const std::vector<shader::vec4>& planes,
                             const shader::RefinePush& push, Image<uint16_t>* out,
                             std::vector<MomentRowSlot>* slots);
// Stage 7 from the depth image in one submit: masked normals (normals_backends.h), their valid
// flags, refinement and moments; only the labels and the slots come back.
void RefineFromDepthVulkan(engine::VulkanDevice& device, const RawDepth& depth,
                           const shader::NormalsPush& normals_push,
                           const shader::NormalsCellPush& mask, const uint8_t* cells,
                           NormalMethod method, const NormalMap& coarse,
                           const Image<uint16_t>& coarse_labels,
                           const std::vector<shader::vec4>& planes,
                           const shader::RefinePush& push, Image<uint16_t>* out,
                           std::vector<MomentRowSlot>* slots);
// Row slots of AccumulateSegmentMoments in label chunks, each chunk's in row order (so each
// label's in row order); only slots with points. *bad_label: a pixel with a point has a label
// above count.
template <typename Label>
void AccumulateMomentRowsVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                                const Image<Label>& labels, int count,
                                std::vector<MomentRowSlot>* slots, bool* bad_label);
// Components as kernels/image/planes.h specifies them (numbered on the host from the device's forest).
void LabelConnectedComponentsVulkan(engine::VulkanDevice& device, const Image<uint16_t>& classes,
                                    ComponentLabels* out);

}  // namespace internal
}  // namespace vkslam

namespace vkslam::shader {
static_assert(sizeof(SphereGridPush) == 16);
static_assert(sizeof(ComponentsPush) == 16);
static_assert(sizeof(MomentsPush) == 32);
static_assert(sizeof(ClusterPush) == 32 && offsetof(ClusterPush, cluster_range) == 16);
static_assert(sizeof(OffsetClassPush) == 48 && offsetof(OffsetClassPush, tolerance_min) == 32);
static_assert(sizeof(ReassignPush) == 48 && offsetof(ReassignPush, limits) == 32);
static_assert(sizeof(RefinePush) == 80 && offsetof(RefinePush, edge) == 64);
}  // namespace vkslam::shader
