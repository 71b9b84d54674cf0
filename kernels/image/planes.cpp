// Validates the plane stages' inputs once and dispatches to the chosen backend; the
// connected-component and moment stages (integer and double bookkeeping over labels) live here.
#include "vkslam/kernels/image/planes.h"

#include <omp.h>

#include <cmath>
#include <numeric>
#include <sstream>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/image/planes_backends.h"

namespace vkslam {
namespace shader {
namespace {  // for SphereBin and the grid's axes; the rest of the file is the twin's business
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#include "vkslam/shaders/common/planes.glsl"
#pragma GCC diagnostic pop
}  // namespace
}  // namespace shader
namespace {

std::string Size(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

void CheckNormalMap(const NormalMap& m, const char* stage) {
  const size_t n = size_t(std::max(m.width, 0)) * size_t(std::max(m.height, 0));
  if (m.width <= 0 || m.height <= 0) {
    ThrowInvalidArgument(std::string(stage) + ": normal map is empty (" + Size(m.width, m.height) + ")");
  }
  if (m.points.size() != n || m.normals.size() != n || m.valid.size() != n) {
    ThrowInvalidArgument(std::string(stage) + ": normal map " + Size(m.width, m.height) + " holds " +
            std::to_string(m.points.size()) + " points, " + std::to_string(m.normals.size()) +
            " normals, " + std::to_string(m.valid.size()) + " valid flags; each must be " +
            std::to_string(n));
  }
}

template <typename T>
void CheckSameSize(const NormalMap& m, const Image<T>& image, const char* what, const char* stage) {
  if (image.width != m.width || image.height != m.height ||
      image.data.size() != size_t(m.width) * size_t(m.height)) {
    ThrowInvalidArgument(std::string(stage) + ": " + what + " is " + Size(image.width, image.height) + " (" +
            std::to_string(image.data.size()) + " pixels) but the normal map is " +
            Size(m.width, m.height));
  }
}

void CheckGrid(const SphereGrid& g) { ThrowIfInvalid(g.Validate()); }

void CheckAngle(float angle_rad, const char* what) {
  if (!(angle_rad >= 0.f && angle_rad <= float(M_PI))) {
    ThrowInvalidArgument(std::string(what) + " = " + std::to_string(angle_rad) + " rad must be in [0, pi]");
  }
}

std::vector<shader::vec4> UnitVectors(const std::vector<Eigen::Vector3f>& modes, const char* stage) {
  if (modes.size() > size_t(kMaxPlaneModes)) {
    ThrowInvalidArgument(std::string(stage) + ": " + std::to_string(modes.size()) + " modes, at most " +
            std::to_string(kMaxPlaneModes));
  }
  std::vector<shader::vec4> out;
  for (size_t k = 0; k < modes.size(); ++k) {
    const Eigen::Vector3f& m = modes[k];
    if (!m.allFinite() || std::abs(m.norm() - 1.f) > 1e-4f) {
      std::ostringstream s;
      s << stage << ": mode " << k << " (" << m.transpose() << ") is not a finite unit vector";
      ThrowInvalidArgument(s.str());
    }
    out.emplace_back(m.x(), m.y(), m.z(), 0.f);
  }
  return out;
}

shader::vec4 ToleranceModel(const DepthTolerance& t) { return {t.a, t.b, t.c, t.k_sigma}; }

bool OnVulkan(Context& c) { return c.backend() == Backend::kVulkan; }

// Planes as the shaders' vec4 table, after checking each is finite with a unit normal and that
// every label of the image names one of them.
std::vector<shader::vec4> PlaneTable(const std::vector<Eigen::Vector4f>& planes,
                                     const Image<uint16_t>& labels, const char* stage) {
  if (planes.size() > size_t(kMaxOffsetPeaks)) ThrowInvalidArgument(std::string(stage) + ": too many planes");
  std::vector<shader::vec4> p;
  for (size_t k = 0; k < planes.size(); ++k) {
    const Eigen::Vector4f& q = planes[k];
    if (!q.allFinite() || std::abs(q.head<3>().norm() - 1.f) > 1e-4f) {
      ThrowInvalidArgument(std::string(stage) + ": plane " + std::to_string(k) + " is not finite with a unit normal");
    }
    p.emplace_back(q.x(), q.y(), q.z(), q.w());
  }
  for (uint16_t l : labels.data) {
    if (l > p.size()) {
      ThrowInvalidArgument(std::string(stage) + ": label image holds label " + std::to_string(l) + " but only " +
              std::to_string(p.size()) + " planes were given");
    }
  }
  return p;
}

}  // namespace

std::string SphereGrid::Validate() const {
  return FieldCheck("SphereGrid")
      .InRange("rows", rows, 2, 1024)
      .InRange("cols", cols, 2, 2048)
      .problem();
}

std::string OffsetHistogramRange::Validate() const {
  return FieldCheck("OffsetHistogramRange")
      .Rule(std::isfinite(lowest_m), "lowest_m", lowest_m, "must be finite")
      .Positive("bin_m", bin_m)
      .InRange("bins", bins, 1, 65536)
      .problem();
}

float DepthTolerance::AtDepth(float z_m) const {
  return shader::DepthToleranceM(z_m, shader::vec4(a, b, c, k_sigma), min_m, step_per_z2);
}

std::string DepthTolerance::Validate() const {
  return FieldCheck("DepthTolerance")
      .NonNegative("a", a)
      .NonNegative("b", b)
      .Rule(std::isfinite(c), "c", c, "must be finite")
      .NonNegative("k_sigma", k_sigma)
      .NonNegative("step_per_z2", step_per_z2)
      .Rule(std::isfinite(min_m) && min_m > 0.f, "min_m", min_m,
            "must be finite and > 0 (a zero tolerance divides by zero)")
      .problem();
}

std::string RefineParams::Validate() const {
  auto angle = [](float rad) { return rad >= 0.f && rad <= float(M_PI); };
  return FieldCheck("RefineParams")
      .Nested("tolerance", tolerance.Validate())
      .Rule(angle(max_angle_rad), "max_angle_rad", max_angle_rad, "must be in [0, pi] rad")
      .Rule(angle(max_disagreement_rad), "max_disagreement_rad", max_disagreement_rad,
            "must be in [0, pi] rad")
      .Rule(angle(max_edge_angle_rad), "max_edge_angle_rad", max_edge_angle_rad,
            "must be in [0, pi] rad")
      .Rule(edge_min_curvature >= 0.f, "edge_min_curvature", edge_min_curvature, "must be >= 0")
      .InRange("radius", radius, 0, 4)
      .problem();
}

Eigen::Vector3f SphereBinCentre(const SphereGrid& grid, int bin) {
  CheckGrid(grid);
  if (bin < 0 || bin >= grid.bins()) ThrowInvalidArgument("SphereBinCentre: bin " + std::to_string(bin) + " out of range");
  const int row = bin / grid.cols, col = bin % grid.cols;
  const double t = -1.0 + (row + 0.5) * 2.0 / grid.rows;
  const double azimuth = -M_PI + (col + 0.5) * 2.0 * M_PI / grid.cols;
  const double s = std::sqrt(std::max(0.0, 1.0 - t * t));
  const shader::vec3 a = shader::SphereAxisA(), b = shader::SphereAxisB(), p = shader::SpherePole();
  const Eigen::Vector3d v = s * std::cos(azimuth) * Eigen::Vector3d(a.x, a.y, a.z) +
                            s * std::sin(azimuth) * Eigen::Vector3d(b.x, b.y, b.z) +
                            t * Eigen::Vector3d(p.x, p.y, p.z);
  return v.normalized().cast<float>();
}

Eigen::Vector3f SphereGridPole() {
  const shader::vec3 p = shader::SpherePole();
  return Eigen::Vector3f(p.x, p.y, p.z);
}

int SphereBinOf(const SphereGrid& grid, const Eigen::Vector3f& n) {
  CheckGrid(grid);
  return shader::SphereBin(shader::vec3(n.x(), n.y(), n.z()), grid.rows, grid.cols);
}

std::vector<uint32_t> VoteNormalSphere(Context& context, const NormalMap& normals,
                                       const SphereGrid& grid) {
  CheckNormalMap(normals, "VoteNormalSphere");
  CheckGrid(grid);
  shader::SphereGridPush push{};
  push.size_grid = shader::ivec4(normals.width, normals.height, grid.rows, grid.cols);
  std::vector<uint32_t> counts;
  if (OnVulkan(context)) {
    internal::VoteNormalSphereVulkan(*context.vulkan(), normals, push, &counts);
  } else {
    internal::VoteNormalSphereCpu(normals, push, context.cpu_threads(), &counts);
  }
  return counts;
}

ModeAssignment AssignNormalModes(Context& context, const NormalMap& normals,
                                 const std::vector<Eigen::Vector3f>& modes, float max_angle_rad,
                                 const OffsetHistogramRange& range) {
  ModeAssignment out;
  AssignNormalModes(context, normals, modes, max_angle_rad, range, &out);
  return out;
}

void AssignNormalModes(Context& context, const NormalMap& normals,
                       const std::vector<Eigen::Vector3f>& modes, float max_angle_rad,
                       const OffsetHistogramRange& range, ModeAssignment* out) {
  CheckNormalMap(normals, "AssignNormalModes");
  CheckAngle(max_angle_rad, "AssignNormalModes: max_angle_rad");
  ThrowIfInvalid(range.Validate());
  const std::vector<shader::vec4> m = UnitVectors(modes, "AssignNormalModes");
  shader::ClusterPush push{};
  push.size_modes = shader::ivec4(normals.width, normals.height, int(m.size()), range.bins);
  push.cluster_range = shader::vec4(std::cos(max_angle_rad), range.bin_m, range.lowest_m, 0.f);
  if (OnVulkan(context)) {
    internal::AssignNormalModesVulkan(*context.vulkan(), normals, m, push, out);
  } else {
    internal::AssignNormalModesCpu(normals, m, push, context.cpu_threads(), out);
  }
}

Image<uint16_t> AssignOffsetClasses(Context& context, const NormalMap& normals,
                                    const Image<uint8_t>& mode,
                                    const std::vector<Eigen::Vector3f>& modes,
                                    const std::vector<OffsetPeak>& peaks,
                                    const DepthTolerance& tolerance) {
  const char* stage = "AssignOffsetClasses";
  CheckNormalMap(normals, stage);
  CheckSameSize(normals, mode, "mode image", stage);
  ThrowIfInvalid(tolerance.Validate());
  const std::vector<shader::vec4> m = UnitVectors(modes, stage);
  if (peaks.size() > size_t(kMaxOffsetPeaks)) {
    ThrowInvalidArgument(std::string(stage) + ": " + std::to_string(peaks.size()) + " peaks, at most " +
            std::to_string(kMaxOffsetPeaks));
  }
  for (uint8_t k : mode.data) {
    if (k > m.size()) {
      ThrowInvalidArgument(std::string(stage) + ": mode image holds mode " + std::to_string(k) + " but only " +
              std::to_string(m.size()) + " modes were given");
    }
  }
  std::vector<shader::vec4> p;
  for (size_t j = 0; j < peaks.size(); ++j) {
    if (peaks[j].mode < 1 || peaks[j].mode > int(m.size()) || !std::isfinite(peaks[j].offset_m)) {
      ThrowInvalidArgument(std::string(stage) + ": peak " + std::to_string(j) + " has mode " +
              std::to_string(peaks[j].mode) + " (1.." + std::to_string(m.size()) +
              ") or a non-finite offset");
    }
    p.emplace_back(float(peaks[j].mode), peaks[j].offset_m, 0.f, 0.f);
  }
  shader::OffsetClassPush push{};
  push.size_peaks = shader::ivec4(normals.width, normals.height, int(p.size()), 0);
  push.tolerance = ToleranceModel(tolerance);
  push.tolerance_min = shader::vec4(tolerance.min_m, tolerance.step_per_z2, 0.f, 0.f);
  Image<uint16_t> classes;
  if (OnVulkan(context)) {
    internal::AssignOffsetClassesVulkan(*context.vulkan(), normals, mode, m, p, push, &classes);
  } else {
    internal::AssignOffsetClassesCpu(normals, mode, m, p, push, context.cpu_threads(), &classes);
  }
  return classes;
}

namespace {

// Union-find over pixels, the root of a set being its smallest pixel index, so numbering the
// roots in raster order numbers components by their first pixel whatever the merge order.
void ComponentLabelsCpu(const Image<uint16_t>& classes, ComponentLabels* out) {
  const int w = classes.width, h = classes.height;
  const size_t n = classes.data.size();
  std::vector<uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t i) {
    while (parent[i] != i) {
      parent[i] = parent[parent[i]];  // path halving
      i = parent[i];
    }
    return i;
  };
  auto unite = [&](uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a < b) parent[b] = a;
    else if (b < a) parent[a] = b;
  };
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const uint32_t i = uint32_t(size_t(v) * size_t(w) + size_t(u));
      const uint16_t c = classes.data[i];
      if (c == 0) continue;
      if (u > 0 && classes.data[i - 1] == c) unite(i, i - 1);
      if (v > 0 && classes.data[i - w] == c) unite(i, i - uint32_t(w));
    }
  }
  out->labels = Image<uint32_t>(w, h, 0u);
  out->count = 0;
  for (size_t i = 0; i < n; ++i) {
    if (classes.data[i] == 0) continue;
    const uint32_t root = find(uint32_t(i));
    out->labels.data[i] = root == i ? uint32_t(++out->count) : out->labels.data[root];
  }
}

}  // namespace

ComponentLabels LabelConnectedComponents(Context& context, const Image<uint16_t>& classes) {
  if (classes.width <= 0 || classes.height <= 0 ||
      classes.data.size() != size_t(classes.width) * size_t(classes.height)) {
    ThrowInvalidArgument("LabelConnectedComponents: class image " + Size(classes.width, classes.height) +
            " with " + std::to_string(classes.data.size()) + " pixels");
  }
  if (classes.data.size() >= size_t(0xffffffffu)) {
    throw Error(Error::Category::kUnsupported,
                "LabelConnectedComponents: class image " + Size(classes.width, classes.height) +
                    " has too many pixels for 32-bit pixel indices");
  }
  ComponentLabels out;
  if (OnVulkan(context)) {
    internal::LabelConnectedComponentsVulkan(*context.vulkan(), classes, &out);
  } else {
    ComponentLabelsCpu(classes, &out);
  }
  return out;
}

void SegmentMoments::Add(const SegmentMoments& o) {
  if (o.count == 0) return;
  if (count == 0) {
    u_min = o.u_min, v_min = o.v_min, u_max = o.u_max, v_max = o.v_max;
  } else {
    u_min = std::min(u_min, o.u_min), v_min = std::min(v_min, o.v_min);
    u_max = std::max(u_max, o.u_max), v_max = std::max(v_max, o.v_max);
  }
  count += o.count;
  sum += o.sum;
  sum_outer += o.sum_outer;
  sum_z_cubed += o.sum_z_cubed;
}

namespace {

// Adds a row slot (planes.glsl, MomentSlot*: float sums about the row's first point p0 of the
// label) to m in double, moved to the origin: with q = p - p0 and n points,
//   sum p = sum q + n p0,  sum p p^T = sum q q^T + sum q p0^T + p0 sum q^T + n p0 p0^T,
//   sum z^3 = sum qz^3 + 3 z0 sum qz^2 + 3 z0^2 sum qz + n z0^3.
void AddRowSlot(const internal::MomentRowSlot& r, SegmentMoments* m) {
  const shader::vec4* s = r.s;
  const double n = double(s[0].w);
  const Eigen::Vector3d p0(s[0].x, s[0].y, s[0].z);
  const Eigen::Vector3d q(s[1].x, s[1].y, s[1].z);
  Eigen::Matrix3d qq;
  qq << s[2].x, s[2].y, s[2].z, s[2].y, s[2].w, s[3].x, s[2].z, s[3].x, s[3].y;
  const int u_first = int(s[3].z), u_last = int(s[3].w);
  if (m->count == 0) m->u_min = u_first, m->u_max = u_last, m->v_min = m->v_max = r.v;
  m->u_min = std::min(m->u_min, u_first), m->u_max = std::max(m->u_max, u_last);
  m->v_min = std::min(m->v_min, r.v), m->v_max = std::max(m->v_max, r.v);
  m->count += int64_t(s[0].w);
  m->sum += q + n * p0;
  m->sum_outer += qq + q * p0.transpose() + p0 * q.transpose() + n * p0 * p0.transpose();
  const double z0 = p0.z();
  m->sum_z_cubed += double(s[1].w) + 3.0 * z0 * qq(2, 2) + 3.0 * z0 * z0 * q.z() + n * z0 * z0 * z0;
}

}  // namespace

template <typename Label>
std::vector<SegmentMoments> AccumulateSegmentMoments(Context& context, const NormalMap& normals,
                                                     const Image<Label>& labels, int count) {
  const char* stage = "AccumulateSegmentMoments";
  CheckNormalMap(normals, stage);
  CheckSameSize(normals, labels, "label image", stage);
  if (count < 0) ThrowInvalidArgument(std::string(stage) + ": negative label count");
  std::vector<SegmentMoments> out(size_t(count) + 1);
  if (OnVulkan(context)) {
    // The device sums (row, label) slots in float (planes.glsl, MomentSlot*); here each
    // label's slots are added in row order in double.
    std::vector<internal::MomentRowSlot> slots;
    bool bad_label = false;
    internal::AccumulateMomentRowsVulkan(*context.vulkan(), normals, labels, count, &slots,
                                         &bad_label);
    if (bad_label)
      ThrowInvalidArgument(std::string(stage) +
                           ": a label exceeds count = " + std::to_string(count));
    for (const internal::MomentRowSlot& r : slots) AddRowSlot(r, &out[size_t(r.label)]);
    return out;
  }
  const int w = normals.width, h = normals.height;
  // Partial moments over fixed row bands, summed in band order (double sums: the order matters
  // in the last bits, so it depends on the label count only, never on the thread count). Many
  // labels take fewer bands, to bound the memory.
  const int bands = std::min(count <= 4096    ? internal::kMomentBands
                             : count <= 65536 ? 2
                                              : 1,
                             std::max(1, h));
  std::vector<std::vector<SegmentMoments>> partial(size_t(bands),
                                                   std::vector<SegmentMoments>(size_t(count) + 1));
  bool bad_label = false;
#pragma omp parallel for num_threads(context.cpu_threads()) schedule(static, 1) \
    reduction(||                                                                \
              : bad_label)
  for (int b = 0; b < bands; ++b) {
    std::vector<SegmentMoments>& mine = partial[size_t(b)];
    const internal::RowRange band = internal::StaticRows(h, b, bands);
    for (int v = band.begin; v < band.end; ++v) {
      internal::RowMoments row(&mine, v);
      for (int u = 0; u < w; ++u) {
        const size_t i = size_t(v) * size_t(w) + size_t(u);
        const int64_t label = int64_t(labels.data[i]);
        if (label == 0 || normals.points[i].w() == 0.f) continue;
        if (label > count) {
          bad_label = true;
          continue;
        }
        row.Add(u, size_t(label), normals.points[i]);
      }
    }
  }
  if (bad_label)
    ThrowInvalidArgument(std::string(stage) + ": a label exceeds count = " + std::to_string(count));
  for (const auto& part : partial) {
    for (size_t k = 0; k < out.size(); ++k) out[k].Add(part[k]);
  }
  return out;
}

template std::vector<SegmentMoments> AccumulateSegmentMoments(Context&, const NormalMap&,
                                                              const Image<uint16_t>&, int);
template std::vector<SegmentMoments> AccumulateSegmentMoments(Context&, const NormalMap&,
                                                              const Image<uint32_t>&, int);

Image<uint16_t> ReassignToPlanes(Context& context, const NormalMap& normals,
                                 const Image<uint16_t>& labels,
                                 const std::vector<Eigen::Vector4f>& planes,
                                 const DepthTolerance& tolerance, float max_angle_rad,
                                 int radius) {
  const char* stage = "ReassignToPlanes";
  CheckNormalMap(normals, stage);
  CheckSameSize(normals, labels, "label image", stage);
  ThrowIfInvalid(tolerance.Validate());
  CheckAngle(max_angle_rad, "ReassignToPlanes: max_angle_rad");
  if (radius < 0 || radius > 8) ThrowInvalidArgument(std::string(stage) + ": radius " + std::to_string(radius) + " not in [0, 8]");
  const std::vector<shader::vec4> p = PlaneTable(planes, labels, stage);
  shader::ReassignPush push{};
  push.size_planes = shader::ivec4(normals.width, normals.height, int(p.size()), radius);
  push.tolerance = ToleranceModel(tolerance);
  push.limits = shader::vec4(tolerance.min_m, std::cos(max_angle_rad), tolerance.step_per_z2, 0.f);
  Image<uint16_t> out;
  if (OnVulkan(context)) {
    internal::ReassignToPlanesVulkan(*context.vulkan(), normals, labels, p, push, &out);
  } else {
    internal::ReassignToPlanesCpu(normals, labels, p, push, context.cpu_threads(), &out);
  }
  return out;
}

void RefineNormalCells(const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                       const std::vector<Eigen::Vector4f>& planes, const RefineParams& params,
                       Image<uint8_t>* cells, int threads) {
  const char* stage = "RefineNormalCells";
  const float max_angle_rad = params.max_angle_rad;
  const float edge_min_curvature = params.edge_min_curvature;
  const int radius = params.radius;
  CheckNormalMap(coarse, stage);
  CheckSameSize(coarse, coarse_labels, "coarse label image", stage);
  ThrowIfInvalid(params.Validate());
  const std::vector<shader::vec4> p = PlaneTable(planes, coarse_labels, stage);
  const float cos_max = std::cos(max_angle_rad);  // as RefinePlaneLabels pushes it
  const int cw = coarse.width, ch = coarse.height;
  cells->width = cw;
  cells->height = ch;
  cells->data.assign(size_t(cw) * size_t(ch), 0);
  const bool few_labels = p.size() + 1 <= 64;
#pragma omp parallel num_threads(std::max(1, threads))
  {
    std::vector<uint64_t> sets(few_labels ? size_t(cw) : 0);
#pragma omp for schedule(static)
    for (int cv = 0; cv < ch; ++cv) {
      if (few_labels) internal::NeighbourLabelSets(coarse_labels, cv, radius, sets.data());
      for (int cu = 0; cu < cw; ++cu) {
        const size_t c = size_t(cv) * size_t(cw) + size_t(cu);
        if (!coarse.valid[c]) continue;
        const Eigen::Vector4f& n = coarse.normals[c];
        const shader::vec3 normal(n.x(), n.y(), n.z());
        bool any = false, all_facing = true;
        auto face = [&](uint16_t label) {
          any = true;
          all_facing =
              all_facing && shader::PlaneFacing(normal, 1.0f, p[size_t(label) - 1], cos_max);
        };
        if (few_labels) {  // each distinct label once, from a bit set
          for (uint64_t set = sets[size_t(cu)]; set != 0; set &= set - 1) {
            face(uint16_t(__builtin_ctzll(set)));
          }
        } else {
          for (int y = std::max(0, cv - radius); y <= std::min(ch - 1, cv + radius); ++y) {
            for (int x = std::max(0, cu - radius); x <= std::min(cw - 1, cu + radius); ++x) {
              const uint16_t label = coarse_labels.data[size_t(y) * size_t(cw) + size_t(x)];
              if (label != 0) face(label);
            }
          }
        }
        cells->data[c] = any && (!all_facing || n.w() >= edge_min_curvature);
      }
    }
  }
}

Image<uint16_t> RefinePlaneLabels(Context& context, const NormalMap& full, const NormalMap& coarse,
                                  const Image<uint16_t>& coarse_labels, int level,
                                  const std::vector<Eigen::Vector4f>& planes,
                                  const RefineParams& params) {
  Image<uint16_t> out;
  RefinePlaneLabels(context, full, coarse, coarse_labels, level, planes, params, &out);
  return out;
}

// Stage 7's checks for a full-resolution map of w x h, and its push constants and plane table.
shader::RefinePush PrepareRefine(int w, int h, const NormalMap& coarse,
                                 const Image<uint16_t>& coarse_labels, int level,
                                 const std::vector<Eigen::Vector4f>& planes,
                                 const RefineParams& params, std::vector<shader::vec4>* table) {
  const DepthTolerance& tolerance = params.tolerance;
  const float max_angle_rad = params.max_angle_rad;
  const float max_disagreement_rad = params.max_disagreement_rad;
  const float max_edge_angle_rad = params.max_edge_angle_rad;
  const float edge_min_curvature = params.edge_min_curvature;
  const int radius = params.radius;
  const char* stage = "RefinePlaneLabels";
  CheckNormalMap(coarse, stage);
  CheckSameSize(coarse, coarse_labels, "coarse label image", stage);
  ThrowIfInvalid(params.Validate());
  if (level < 0 || level > 4)
    ThrowInvalidArgument(std::string(stage) + ": level " + std::to_string(level) +
                         " not in [0, 4]");
  // The coarse map must be the pyramid level of the full one: each dimension halved `level`
  // times, rounding up or down (kernels/image/pyramid.h rounds down; odd sizes are accepted).
  auto fits_level = [&](int full_size, int coarse_size) {
    return coarse_size >= std::max(1, full_size >> level) &&
           coarse_size <= std::max(1, (full_size + (1 << level) - 1) >> level);
  };
  if (!fits_level(w, coarse.width) || !fits_level(h, coarse.height)) {
    ThrowInvalidArgument(std::string(stage) + ": coarse map " + Size(coarse.width, coarse.height) +
            " is not level " + std::to_string(level) + " of " + Size(w, h));
  }
  *table = PlaneTable(planes, coarse_labels, stage);
  const std::vector<shader::vec4>& p = *table;
  shader::RefinePush push{};
  push.size = shader::ivec4(w, h, coarse.width, coarse.height);
  push.shape = shader::ivec4(level, radius, int(p.size()), 0);
  push.tolerance = ToleranceModel(tolerance);
  push.limits = shader::vec4(tolerance.min_m, std::cos(max_angle_rad),
                             std::cos(max_disagreement_rad), std::cos(max_edge_angle_rad));
  push.edge = shader::vec4(edge_min_curvature, tolerance.step_per_z2, 0.f, 0.f);
  return push;
}

void RefinePlaneLabels(Context& context, const NormalMap& full, const NormalMap& coarse,
                       const Image<uint16_t>& coarse_labels, int level,
                       const std::vector<Eigen::Vector4f>& planes, const RefineParams& params,
                       Image<uint16_t>* out, std::vector<SegmentMoments>* moments) {
  CheckNormalMap(full, "RefinePlaneLabels");
  std::vector<shader::vec4> p;
  const shader::RefinePush push =
      PrepareRefine(full.width, full.height, coarse, coarse_labels, level, planes, params, &p);
  if (OnVulkan(context)) {
    std::vector<internal::MomentRowSlot> slots;
    internal::RefinePlaneLabelsVulkan(*context.vulkan(), full, coarse, coarse_labels, p, push, out,
                                      moments != nullptr ? &slots : nullptr);
    if (moments != nullptr) {
      moments->assign(p.size() + 1, SegmentMoments());
      for (const internal::MomentRowSlot& r : slots) AddRowSlot(r, &(*moments)[size_t(r.label)]);
    }
  } else {
    std::vector<std::vector<SegmentMoments>> partial;
    internal::RefinePlaneLabelsCpu(full, coarse, coarse_labels, p, push, context.cpu_threads(), out,
                                   moments != nullptr ? &partial : nullptr);
    if (moments != nullptr) {
      moments->assign(p.size() + 1, SegmentMoments());
      for (const auto& part : partial) {
        for (size_t k = 0; k < moments->size(); ++k) (*moments)[k].Add(part[k]);
      }
    }
  }
}

void RefinePlaneLabelsFromDepth(Context& context, const DepthImageF32& depth_m,
                                const PinholeIntrinsics& intrinsics,
                                const NormalOptions& normal_options, const NormalCellMask& cells,
                                const NormalMap& coarse, const Image<uint16_t>& coarse_labels,
                                int level, const std::vector<Eigen::Vector4f>& planes,
                                const RefineParams& params, Image<uint16_t>* out,
                                std::vector<SegmentMoments>* moments) {
  const bool cpu = !OnVulkan(context);
  CheckDepthImage(depth_m, normal_options.non_finite_depth, cpu ? context.cpu_threads() : 1);
  const internal::RawDepth raw{depth_m.data.data(), true, depth_m.width, depth_m.height};
  const internal::PreparedNormals normals =
      internal::PrepareNormals(raw, intrinsics, normal_options, &cells);
  std::vector<shader::vec4> p;
  const shader::RefinePush push =
      PrepareRefine(depth_m.width, depth_m.height, coarse, coarse_labels, level, planes, params, &p);
  if (cpu) {
    std::vector<std::vector<SegmentMoments>> partial;
    internal::RefineFromDepthCpu(raw, normals.push, normals.mask, normals.cells,
                                 normal_options.method, coarse, coarse_labels, p, push,
                                 context.cpu_threads(), out,
                                 moments != nullptr ? &partial : nullptr);
    if (moments != nullptr) {
      moments->assign(p.size() + 1, SegmentMoments());
      for (const auto& part : partial) {
        for (size_t k = 0; k < moments->size(); ++k) (*moments)[k].Add(part[k]);
      }
    }
    return;
  }
  std::vector<internal::MomentRowSlot> slots;
  internal::RefineFromDepthVulkan(*context.vulkan(), raw, normals.push, normals.mask, normals.cells,
                                  normal_options.method, coarse, coarse_labels, p, push, out,
                                  moments != nullptr ? &slots : nullptr);
  if (moments != nullptr) {
    moments->assign(p.size() + 1, SegmentMoments());
    for (const internal::MomentRowSlot& r : slots) AddRowSlot(r, &(*moments)[size_t(r.label)]);
  }
}

}  // namespace vkslam
