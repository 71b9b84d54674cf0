// Vulkan path of the plane-extraction pixel stages (kernels/image/planes.h): each call uploads the
// NormalMap (and the stage's small vec4 tables), runs one shader, reads the result back: one
// submit per call, into device buffers kept by device.Workspace between frames.
//
// Packing: the shaders index pixels linearly (one invocation per 32-bit word of the narrow
// output), so uint8 images (valid flags, modes) travel 4 pixels per word and uint16 images
// (classes, labels) 2 per word, little-endian in raster order: exactly the host vectors'
// bytes. Uploads and downloads are plain byte copies; nothing is widened or narrowed.
// Histograms are zeroed by uploading the zero-filled result vector they are read back into.
#include <algorithm>
#include <cstring>

#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/error.h"
#include "vkslam/kernels/core/dispatch_internal.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/image/planes_backends.h"

namespace vkslam {
namespace internal {
namespace {

using engine::Access;
using engine::DeviceBuffer;

static_assert(sizeof(Eigen::Vector4f) == 16, "NormalMap elements must be 4 packed floats");
static_assert(sizeof(shader::vec4) == 16, "vec4 tables must match std430");

// Vulkan refuses zero-sized buffers; an empty table still needs something to bind.
size_t AtLeastOneWord(size_t bytes) { return std::max<size_t>(bytes, 16); }
size_t WordBytes(size_t bytes) { return (bytes + 3) / 4 * 4; }

// 1-D kernels: as many invocations per group as an image kernel on this device.
engine::Workgroup LinearWorkgroup(const engine::VulkanDevice& device) {
  const engine::Workgroup image = device.ImageWorkgroup();
  return {image.x * image.y, 1, 1};
}

// The NormalMap's three arrays on the device (only those a stage reads are uploaded).
using NormalBuffers = DeviceNormalMap;

NormalBuffers UploadNormalMap(engine::VulkanDevice& device, engine::CommandStream& stream,
                              const NormalMap& map, bool with_normals) {
  const size_t n = map.valid.size();
  NormalBuffers b;
  b.points = &device.Workspace("planes.points", n * 16);
  stream.Upload(*b.points, map.points.data(), n * 16);
  if (with_normals) {
    b.normals = &device.Workspace("planes.normals", n * 16);
    b.valid = &device.Workspace("planes.valid", WordBytes(n));
    stream.Upload(*b.normals, map.normals.data(), n * 16);
    stream.Upload(*b.valid, map.valid.data(), n);
  }
  return b;
}

DeviceBuffer& UploadTable(engine::VulkanDevice& device, engine::CommandStream& stream,
                          const std::string& name, const std::vector<shader::vec4>& table) {
  DeviceBuffer& buffer = device.Workspace(name, AtLeastOneWord(table.size() * 16));
  if (!table.empty()) stream.Upload(buffer, table.data(), table.size() * 16);
  return buffer;
}

// Slots of one moments dispatch: h x chunk x 64 bytes, at most 32 MiB (a quarter of the
// storage buffer limit lavapipe has); more labels take more dispatches.
int MomentChunk(int h, int count) {
  constexpr size_t kMaxSlotBytes = size_t(32) << 20;
  return int(std::clamp<size_t>(kMaxSlotBytes / (size_t(h) * 64), 1, size_t(std::max(count, 1))));
}

// Records, into `stream`, the moments dispatch for labels first + 1 .. first + chunk over the
// device's points and labels (uint16 pairs or uint32) and the download that appends its
// occupied slots to *slots, in row order.
void RecordMomentChunk(engine::VulkanDevice& device, engine::CommandStream& stream,
                       DeviceBuffer& points, DeviceBuffer& labels, bool labels32, int w, int h,
                       int count, int first, int chunk, DeviceBuffer& error_word,
                       std::vector<MomentRowSlot>* slots) {
  static_assert(sizeof(MomentRowSlot::s) == 64, "a slot is 4 packed vec4");
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& kernel =
      device.Kernel(engine::ShaderId::kPlanesMoments, 4, sizeof(shader::MomentsPush), wg);
  const FoldedGroups g = FoldedGroupsFor(size_t(h), wg.x);
  // One buffer per chunk of a stream: a download from a host-visible buffer reads it after the
  // fence, so a later chunk must not write the same one.
  DeviceBuffer& slot_buffer = device.Workspace(
      "planes.moment_slots." + std::to_string(first / chunk), size_t(h) * size_t(chunk) * 64);
  shader::MomentsPush push{};
  push.size = shader::ivec4(w, h, chunk, first);
  push.shape = shader::ivec4(labels32 ? 1 : 0, count, 0, 0);
  stream.Dispatch(kernel, {{&points, Access::kRead}, {&labels, Access::kRead},
                           {&slot_buffer, Access::kReadWrite}, {&error_word, Access::kReadWrite}},
                  push, g.x, g.y);
  const int labels_here = std::min(chunk, std::max(count - first, 0));
  stream.Download(slot_buffer, size_t(h) * size_t(chunk) * 64, [=](const void* data) {
    const shader::vec4* all = static_cast<const shader::vec4*>(data);
    for (int v = 0; v < h; ++v) {
      for (int k = 0; k < labels_here; ++k) {
        const shader::vec4* s = all + (size_t(v) * size_t(chunk) + size_t(k)) * 4;
        if (s[0].w == 0.0f) continue;
        MomentRowSlot slot;
        slot.v = v;
        slot.label = first + k + 1;
        std::copy(s, s + 4, slot.s);
        slots->push_back(slot);
      }
    }
  });
}

}  // namespace

void VoteNormalSphereVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const shader::SphereGridPush& push, std::vector<uint32_t>* counts) {
  const size_t n = normals.valid.size();
  const size_t bins = size_t(push.size_grid.z) * size_t(push.size_grid.w);
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& vote =
      device.Kernel(engine::ShaderId::kPlanesVote, 3, sizeof(shader::SphereGridPush), wg);

  engine::CommandStream stream(device);
  const NormalBuffers in = UploadNormalMap(device, stream, normals, true);
  DeviceBuffer& hist = device.Workspace("planes.sphere_counts", bins * 4);
  counts->assign(bins, 0u);
  stream.Upload(hist, counts->data(), bins * 4);
  const FoldedGroups g = FoldedGroupsFor((n + 3) / 4, wg.x);
  stream.Dispatch(vote, {{in.normals, Access::kRead}, {in.valid, Access::kRead},
                         {&hist, Access::kReadWrite}},
                  push, g.x, g.y);
  stream.Download(hist, counts->data(), bins * 4);
  stream.Submit();
}

void AssignNormalModesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                             const std::vector<shader::vec4>& modes,
                             const shader::ClusterPush& push, ModeAssignment* out) {
  const size_t n = normals.valid.size();
  const size_t cells = size_t(push.size_modes.z) * size_t(push.size_modes.w);
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& assign =
      device.Kernel(engine::ShaderId::kPlanesAssignModes, 7, sizeof(shader::ClusterPush), wg);

  out->mode = Image<uint8_t>(normals.width, normals.height, 0);
  out->offset_counts.assign(cells, 0u);
  out->offset_depth_cm.assign(cells, 0u);
  engine::CommandStream stream(device);
  const NormalBuffers in = UploadNormalMap(device, stream, normals, true);
  DeviceBuffer& mode_table = UploadTable(device, stream, "planes.modes", modes);
  DeviceBuffer& mode_image = device.Workspace("planes.mode", WordBytes(n));
  DeviceBuffer& hist = device.Workspace("planes.offset_counts", AtLeastOneWord(cells * 4));
  DeviceBuffer& hist_cm = device.Workspace("planes.offset_depth_cm", AtLeastOneWord(cells * 4));
  if (cells > 0) {
    stream.Upload(hist, out->offset_counts.data(), cells * 4);
    stream.Upload(hist_cm, out->offset_depth_cm.data(), cells * 4);
  }
  const FoldedGroups g = FoldedGroupsFor((n + 3) / 4, wg.x);
  stream.Dispatch(assign, {{in.points, Access::kRead}, {in.normals, Access::kRead},
                           {in.valid, Access::kRead}, {&mode_table, Access::kRead},
                           {&mode_image, Access::kWrite}, {&hist, Access::kReadWrite},
                           {&hist_cm, Access::kReadWrite}},
                  push, g.x, g.y);
  stream.Download(mode_image, out->mode.data.data(), n);
  if (cells > 0) {
    stream.Download(hist, out->offset_counts.data(), cells * 4);
    stream.Download(hist_cm, out->offset_depth_cm.data(), cells * 4);
  }
  stream.Submit();
}

void AssignOffsetClassesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                               const Image<uint8_t>& mode, const std::vector<shader::vec4>& modes,
                               const std::vector<shader::vec4>& peaks,
                               const shader::OffsetClassPush& push, Image<uint16_t>* classes) {
  const size_t n = normals.valid.size();
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& assign =
      device.Kernel(engine::ShaderId::kPlanesOffsetClasses, 5, sizeof(shader::OffsetClassPush), wg);

  *classes = Image<uint16_t>(normals.width, normals.height, 0);
  engine::CommandStream stream(device);
  const NormalBuffers in = UploadNormalMap(device, stream, normals, false);
  DeviceBuffer& mode_image = device.Workspace("planes.mode", WordBytes(n));
  stream.Upload(mode_image, mode.data.data(), n);
  DeviceBuffer& mode_table = UploadTable(device, stream, "planes.modes", modes);
  DeviceBuffer& peak_table = UploadTable(device, stream, "planes.peaks", peaks);
  DeviceBuffer& out = device.Workspace("planes.classes", WordBytes(n * 2));
  const FoldedGroups g = FoldedGroupsFor((n + 1) / 2, wg.x);
  stream.Dispatch(assign, {{in.points, Access::kRead}, {&mode_image, Access::kRead},
                           {&mode_table, Access::kRead}, {&peak_table, Access::kRead},
                           {&out, Access::kWrite}},
                  push, g.x, g.y);
  stream.Download(out, classes->data.data(), n * 2);
  stream.Submit();
}

void ReassignToPlanesVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                            const Image<uint16_t>& labels,
                            const std::vector<shader::vec4>& planes,
                            const shader::ReassignPush& push, Image<uint16_t>* out) {
  const size_t n = normals.valid.size();
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& reassign =
      device.Kernel(engine::ShaderId::kPlanesReassign, 6, sizeof(shader::ReassignPush), wg);

  *out = Image<uint16_t>(normals.width, normals.height, 0);
  engine::CommandStream stream(device);
  const NormalBuffers in = UploadNormalMap(device, stream, normals, true);
  DeviceBuffer& label_image = device.Workspace("planes.labels", WordBytes(n * 2));
  stream.Upload(label_image, labels.data.data(), n * 2);
  DeviceBuffer& plane_table = UploadTable(device, stream, "planes.planes", planes);
  DeviceBuffer& result = device.Workspace("planes.reassigned", WordBytes(n * 2));
  const FoldedGroups g = FoldedGroupsFor((n + 1) / 2, wg.x);
  stream.Dispatch(reassign, {{in.points, Access::kRead}, {in.normals, Access::kRead},
                             {in.valid, Access::kRead}, {&label_image, Access::kRead},
                             {&plane_table, Access::kRead}, {&result, Access::kWrite}},
                  push, g.x, g.y);
  stream.Download(result, out->data.data(), n * 2);
  stream.Submit();
}

namespace {

// Records stage 7 over a full-resolution map already in device buffers (w x h), the download
// of its labels into *out and, if slots, the moments of those labels in every chunk.
void RecordRefine(engine::VulkanDevice& device, engine::CommandStream& stream,
                  const NormalBuffers& full, int w, int h, const NormalMap& coarse,
                  const Image<uint16_t>& coarse_labels, const std::vector<shader::vec4>& planes,
                  const shader::RefinePush& push, Image<uint16_t>* out,
                  std::vector<MomentRowSlot>* slots) {
  const size_t n = size_t(w) * size_t(h), nc = coarse.valid.size();
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& refine =
      device.Kernel(engine::ShaderId::kPlanesRefine, 8, sizeof(shader::RefinePush), wg);
  *out = Image<uint16_t>(w, h, 0);
  DeviceBuffer& coarse_normals = device.Workspace("planes.coarse_normals", nc * 16);
  DeviceBuffer& coarse_valid = device.Workspace("planes.coarse_valid", WordBytes(nc));
  DeviceBuffer& label_image = device.Workspace("planes.coarse_labels", WordBytes(nc * 2));
  stream.Upload(coarse_normals, coarse.normals.data(), nc * 16);
  stream.Upload(coarse_valid, coarse.valid.data(), nc);
  stream.Upload(label_image, coarse_labels.data.data(), nc * 2);
  DeviceBuffer& plane_table = UploadTable(device, stream, "planes.planes", planes);
  DeviceBuffer& result = device.Workspace("planes.refined", WordBytes(n * 2));
  const FoldedGroups g = FoldedGroupsFor((n + 1) / 2, wg.x);
  stream.Dispatch(refine, {{full.points, Access::kRead}, {full.normals, Access::kRead},
                           {full.valid, Access::kRead}, {&coarse_normals, Access::kRead},
                           {&coarse_valid, Access::kRead}, {&label_image, Access::kRead},
                           {&plane_table, Access::kRead}, {&result, Access::kWrite}},
                  push, g.x, g.y);
  stream.Download(result, out->data.data(), n * 2);
  if (slots == nullptr) return;
  // The moments of the labels just written, from the buffers already on the device.
  slots->clear();
  const int count = push.shape.z;
  const int chunk = MomentChunk(h, count);
  DeviceBuffer& error_word = device.Workspace("planes.moment_error", 16);
  const uint32_t zero = 0;
  stream.Upload(error_word, &zero, 4);
  for (int first = 0; first < std::max(count, 1); first += chunk) {
    RecordMomentChunk(device, stream, *full.points, result, false, w, h, count, first, chunk,
                      error_word, slots);
  }
}

}  // namespace

void RefinePlaneLabelsVulkan(engine::VulkanDevice& device, const NormalMap& full,
                             const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                             const std::vector<shader::vec4>& planes,
                             const shader::RefinePush& push, Image<uint16_t>* out,
                             std::vector<MomentRowSlot>* slots) {
  engine::CommandStream stream(device);
  const NormalBuffers in = UploadNormalMap(device, stream, full, true);
  RecordRefine(device, stream, in, full.width, full.height, coarse, coarse_labels, planes, push,
               out, slots);
  stream.Submit();
}

void RefineFromDepthVulkan(engine::VulkanDevice& device, const RawDepth& depth,
                           const shader::NormalsPush& normals_push,
                           const shader::NormalsCellPush& mask, const uint8_t* cells,
                           NormalMethod method, const NormalMap& coarse,
                           const Image<uint16_t>& coarse_labels,
                           const std::vector<shader::vec4>& planes,
                           const shader::RefinePush& push, Image<uint16_t>* out,
                           std::vector<MomentRowSlot>* slots) {
  engine::CommandStream stream(device);
  const DeviceNormalMap full =
      RecordNormalsVulkan(device, stream, depth, normals_push, mask, cells, method, true);
  RecordRefine(device, stream, full, depth.width, depth.height, coarse, coarse_labels, planes,
               push, out, slots);
  stream.Submit();
}

template <typename Label>
void AccumulateMomentRowsVulkan(engine::VulkanDevice& device, const NormalMap& normals,
                                const Image<Label>& labels, int count,
                                std::vector<MomentRowSlot>* slots, bool* bad_label) {
  const size_t n = normals.valid.size();
  const int h = normals.height;
  const int chunk = MomentChunk(h, count);
  DeviceBuffer& points = device.Workspace("planes.points", n * 16);
  DeviceBuffer& label_image = device.Workspace("planes.moment_labels", WordBytes(n * sizeof(Label)));
  DeviceBuffer& error_word = device.Workspace("planes.moment_error", 16);
  slots->clear();
  uint32_t error = 0;
  engine::CommandStream stream(device);
  stream.Upload(points, normals.points.data(), n * 16);
  stream.Upload(label_image, labels.data.data(), n * sizeof(Label));
  stream.Upload(error_word, &error, 4);
  for (int first = 0; first < std::max(count, 1); first += chunk) {
    RecordMomentChunk(device, stream, points, label_image, sizeof(Label) == 4, normals.width, h,
                      count, first, chunk, error_word, slots);
  }
  stream.Download(error_word, &error, 4);
  stream.Submit();
  *bad_label = error != 0;
}

template void AccumulateMomentRowsVulkan(engine::VulkanDevice&, const NormalMap&,
                                         const Image<uint16_t>&, int, std::vector<MomentRowSlot>*,
                                         bool*);
template void AccumulateMomentRowsVulkan(engine::VulkanDevice&, const NormalMap&,
                                         const Image<uint32_t>&, int, std::vector<MomentRowSlot>*,
                                         bool*);

void LabelConnectedComponentsVulkan(engine::VulkanDevice& device, const Image<uint16_t>& classes,
                                    ComponentLabels* out) {
  const size_t n = classes.data.size();
  // Row segments of 32 pixels: enough invocations for a device (9600 at 640x480), and runs
  // long enough that few contacts need a union.
  constexpr int kSegment = 32;
  constexpr uint32_t kNone = 0xffffffffu;
  const engine::Workgroup wg = LinearWorkgroup(device);
  const engine::ComputeKernel& kernel =
      device.Kernel(engine::ShaderId::kPlanesComponents, 2, sizeof(shader::ComponentsPush), wg);
  const size_t segments =
      size_t(classes.height) * ((size_t(classes.width) + kSegment - 1) / kSegment);
  const FoldedGroups g = FoldedGroupsFor(segments, wg.x);

  engine::CommandStream stream(device);
  DeviceBuffer& class_image = device.Workspace("planes.component_classes", WordBytes(n * 2));
  stream.Upload(class_image, classes.data.data(), n * 2);
  DeviceBuffer& parents = device.Workspace("planes.component_parents", n * 4);
  shader::ComponentsPush push{};
  for (int pass = 0; pass < 2; ++pass) {
    push.size = shader::ivec4(classes.width, classes.height, kSegment, pass);
    stream.Dispatch(kernel, {{&class_image, Access::kRead}, {&parents, Access::kReadWrite}},
                    push, g.x, g.y);
  }
  // Numbering in raster order straight from the downloaded forest: a root (its own parent) is
  // a component's first pixel and takes the next number; any other pixel's parent lies before
  // it in the same component, so its number is already known.
  out->labels = Image<uint32_t>(classes.width, classes.height, 0u);
  out->count = 0;
  size_t bad = n;
  stream.Download(parents, n * 4, [&](const void* data) {
    const uint32_t* parent = static_cast<const uint32_t*>(data);
    uint32_t* labels = out->labels.data.data();
    uint32_t count = 0;
    for (uint32_t i = 0; i < uint32_t(n); ++i) {
      const uint32_t r = parent[i];
      if (r == kNone) continue;
      if (r == i) {
        labels[i] = ++count;
      } else if (r < i && labels[r] != 0) {
        labels[i] = labels[r];
      } else {
        bad = i;
        break;
      }
    }
    out->count = int(count);
  });
  stream.Submit();
  if (bad != n) {
    throw Error(Error::Category::kDevice,
                "LabelConnectedComponents: the device's forest gives pixel " + std::to_string(bad) +
                    " a parent that is not a labelled pixel before it");
  }
}

}  // namespace internal
}  // namespace vkslam
