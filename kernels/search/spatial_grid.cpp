// Validates PointGrid's inputs once, builds the grid on the context's backend, and holds the
// helpers both backends share.
#include "vkslam/kernels/search/spatial_grid.h"

#include <cmath>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam {

uint32_t internal::GridSlotsFor(size_t n) {
  uint32_t slots = 64;
  while (slots < 2 * n) slots <<= 1;
  return slots;
}

size_t internal::GridScanWords(size_t count, uint32_t block_words) {
  size_t words = count;
  for (size_t level = count; level > 1;) {
    const size_t blocks = (level + block_words - 1) / block_words;
    words += blocks;
    level = blocks;
  }
  return words + 1;  // the last level's single total
}

void internal::CheckGridCoordinates(const std::vector<Eigen::Vector3f>& points, float cell_size_m,
                                    const char* what) {
  const float inv_cell = 1.0f / cell_size_m;
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (p.cwiseAbs().maxCoeff() * inv_cell >= shader::kGridTargetLimit) {
      std::ostringstream s;
      s << what << ": point " << i << " = (" << p.x() << ", " << p.y() << ", " << p.z()
        << ") is 2^24 or more cells of " << cell_size_m
        << " m from the origin (cell coordinates must stay below 2^24)";
      throw Error(Error::Category::kInvalidArgument, s.str());
    }
  }
}

std::string PointGridOptions::Validate() const {
  return FieldCheck("PointGridOptions").Positive("cell_size_m", cell_size_m).problem();
}

PointGrid::PointGrid(Context& context, const PointCloud& target, const PointGridOptions& options)
    : storage_(std::make_unique<Storage>()) {
  ThrowIfInvalid(options.Validate());
  PointCloudRequirements requirements;
  requirements.min_points = 1;
  CheckPointCloud(target, "target cloud", requirements);
  internal::CheckGridCoordinates(target.points, options.cell_size_m, "target cloud");
  Storage& s = *storage_;
  s.target = target;
  s.intensities = MatchingIntensities(target);
  s.backend = context.backend();
  s.cell_size_m = options.cell_size_m;
  s.slot_count = internal::GridSlotsFor(target.size());
  s.cpu_threads = context.cpu_threads();
  if (s.backend == Backend::kVulkan) {
    s.device = context.vulkan();
    internal::UploadPointGridVulkan(*s.device, &s);
  } else {
    if (target.has_normals()) {
      s.normals.resize(target.size());
      for (size_t i = 0; i < target.size(); ++i) s.normals[i] << target.normals[i], 0.f;
    }
  }
}

PointGrid::~PointGrid() = default;
PointGrid::PointGrid(PointGrid&&) noexcept = default;
PointGrid& PointGrid::operator=(PointGrid&&) noexcept = default;

size_t PointGrid::size() const { return storage_->target.size(); }
float PointGrid::cell_size_m() const { return storage_->cell_size_m; }
size_t PointGrid::occupied_cells() const {
  return storage_->backend == Backend::kCpu ? internal::CellsCpu(*this).occupied
                                            : internal::CellsVulkan(*this).occupied;
}
Backend PointGrid::backend() const { return storage_->backend; }
const PointCloud& PointGrid::target() const { return storage_->target; }

bool NearestSearchWalksTree(const Context& context, DeviceNearestStructure structure) {
  return context.backend() == Backend::kCpu ||
         internal::NearestWalksTreeVulkan(*context.vulkan(), structure);
}

bool internal::NearestWalksTreeVulkan(const engine::VulkanDevice& device,
                                      DeviceNearestStructure structure) {
  return structure == DeviceNearestStructure::kTree ||
         (structure == DeviceNearestStructure::kAuto && device.is_cpu_device());
}

const internal::CpuGrid& internal::CellsCpu(const PointGrid& grid) {
  const PointGrid::Storage& s = grid.storage();
  std::call_once(s.cells_once, [&] {
    internal::BuildGridCpu(s.target.points, s.cell_size_m, s.cpu_threads, &s.cpu);
    internal::BuildSearchLayoutCpu(&s.cpu);
  });
  return s.cpu;
}

const internal::PointTree& internal::NearestTreeCpu(const PointGrid& grid) {
  const PointGrid::Storage& s = grid.storage();
  std::call_once(s.tree_once,
                 [&] { internal::BuildPointTree(s.target.points, s.cpu_threads, &s.tree); });
  return s.tree;
}

}  // namespace vkslam
