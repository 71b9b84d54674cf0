// Voxel-block TSDF fusion and mesh extraction, CPU backend (tsdf_volume.h).
#include "vkslam/kernels/volume/tsdf_volume.h"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "vkslam/engine/error.h"
#include "vkslam/engine/field_check.h"
#include "vkslam/kernels/core/rigid_transform.h"
#include "vkslam/shaders/common/glsl_cpp.h"

namespace vkslam {
namespace shader {
namespace {
#include "vkslam/shaders/common/tsdf.glsl"
}  // namespace
}  // namespace shader

namespace {

constexpr int kSide = TsdfVolume::kBlockSide;
constexpr int kTile = 8;  // pixels per side of the allocation tiles

// Block coordinates packed into one key: 21 bits per axis, offset so that negatives fit.
constexpr int64_t kKeyOffset = int64_t(1) << 20;
uint64_t BlockKey(const Eigen::Vector3i& b) {
  return (uint64_t(b.x() + kKeyOffset) << 42) | (uint64_t(b.y() + kKeyOffset) << 21) |
         uint64_t(b.z() + kKeyOffset);
}
Eigen::Vector3i BlockOfKey(uint64_t key) {
  const int64_t mask = (int64_t(1) << 21) - 1;
  return {int(int64_t(key >> 42) - kKeyOffset), int(int64_t((key >> 21) & mask) - kKeyOffset),
          int(int64_t(key & mask) - kKeyOffset)};
}
int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

}  // namespace

std::string TsdfOptions::Validate() const {
  return FieldCheck("TsdfOptions")
      .Positive("voxel_size_m", voxel_size_m)
      .Rule(std::isfinite(truncation_m) && truncation_m >= voxel_size_m, "truncation_m",
            truncation_m, "must be finite and at least voxel_size_m")
      .Positive("depth_scale", depth_scale)
      .NonNegative("min_depth_m", min_depth_m)
      .Above("max_depth_m", max_depth_m, "min_depth_m", min_depth_m)
      .Rule(std::isfinite(max_weight) && max_weight >= 1.0f, "max_weight", max_weight,
            "must be finite and >= 1")
      .Rule(max_blocks >= 1, "max_blocks", double(max_blocks), "must be >= 1")
      .problem();
}

struct TsdfVolume::Impl {
  Context* context = nullptr;
  TsdfOptions options;
  std::unordered_map<uint64_t, uint32_t> index;  // block key -> block number
  std::vector<uint64_t> keys;                    // block number -> key
  // Per voxel, block-major (block * kBlockVoxels + (z * 8 + y) * 8 + x).
  std::vector<float> tsdf, weight;
  std::vector<Eigen::Vector3f> colour;

  // Voxel-centre index of the block-local (x, y, z).
  static int Local(int x, int y, int z) { return (z * kSide + y) * kSide + x; }

  // The blocks a frame's surface band can reach (see tsdf_volume.h), sorted, without repeats.
  std::vector<uint64_t> BandBlocks(const DepthImageU16& depth, const PinholeIntrinsics& k,
                                   const Eigen::Isometry3d& T_world_camera, int threads) const {
    const float inv_scale = 1.0f / options.depth_scale;
    const double block_m = double(options.voxel_size_m) * kSide;
    const double trunc = options.truncation_m;
    const int tiles_x = (depth.width + kTile - 1) / kTile;
    const int tiles_y = (depth.height + kTile - 1) / kTile;
    std::vector<std::vector<uint64_t>> found(static_cast<size_t>(threads));
#pragma omp parallel num_threads(threads)
    {
      std::vector<uint64_t>& mine = found[size_t(omp_get_thread_num())];
      std::vector<int> slabs;  // reused from tile to tile
#pragma omp for schedule(dynamic, 4)
      for (int t = 0; t < tiles_x * tiles_y; ++t) {
        const int u0 = (t % tiles_x) * kTile, v0 = (t / tiles_x) * kTile;
        const int u1 = std::min(u0 + kTile, depth.width), v1 = std::min(v0 + kTile, depth.height);
        // Depth slabs one block deep that the tile's band [d - trunc, d + trunc] reaches.
        slabs.clear();
        for (int v = v0; v < v1; ++v) {
          for (int u = u0; u < u1; ++u) {
            const float d = float(depth.at(u, v)) * inv_scale;
            if (!(d >= options.min_depth_m && d <= options.max_depth_m && d > 0.0f)) continue;
            const int first = int(std::floor(std::max(0.0, d - trunc) / block_m));
            const int last = int(std::floor((d + trunc) / block_m));
            for (int s = first; s <= last; ++s) slabs.push_back(s);
          }
        }
        std::sort(slabs.begin(), slabs.end());
        slabs.erase(std::unique(slabs.begin(), slabs.end()), slabs.end());
        for (int s : slabs) {
          // The slab's 8 corners: the tile's corner rays at its near and far depth.
          Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
          for (int c = 0; c < 8; ++c) {
            const double z = std::max(1e-3, (s + ((c >> 2) & 1)) * block_m);
            const double u = (c & 1 ? u1 : u0) - 0.5, v = (c & 2 ? v1 : v0) - 0.5;
            const Eigen::Vector3d p =
                T_world_camera * Eigen::Vector3d((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z);
            lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
          }
          const Eigen::Vector3i b0 = (lo / block_m).array().floor().cast<int>();
          const Eigen::Vector3i b1 = (hi / block_m).array().floor().cast<int>();
          for (int bz = b0.z(); bz <= b1.z(); ++bz)
            for (int by = b0.y(); by <= b1.y(); ++by)
              for (int bx = b0.x(); bx <= b1.x(); ++bx) mine.push_back(BlockKey({bx, by, bz}));
        }
      }
    }
    std::vector<uint64_t> all;
    for (const std::vector<uint64_t>& f : found) all.insert(all.end(), f.begin(), f.end());
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    return all;
  }

  // Allocates the missing blocks of `wanted` (sorted); Error when the budget would be exceeded.
  std::vector<uint32_t> Allocate(const std::vector<uint64_t>& wanted) {
    int64_t missing = 0;
    for (uint64_t key : wanted) missing += index.count(key) == 0 ? 1 : 0;
    if (int64_t(keys.size()) + missing > options.max_blocks) {
      throw Error(Error::Category::kUnsupported,
                  "TsdfVolume: the frame needs " + std::to_string(missing) + " new blocks beside " +
                      std::to_string(keys.size()) + ", more than TsdfOptions::max_blocks = " +
                      std::to_string(options.max_blocks) +
                      " (10 KiB each): raise it, or use larger voxels or a shorter max_depth_m");
    }
    std::vector<uint32_t> blocks;
    blocks.reserve(wanted.size());
    for (uint64_t key : wanted) {
      auto [it, added] = index.emplace(key, uint32_t(keys.size()));
      if (added) keys.push_back(key);
      blocks.push_back(it->second);
    }
    const size_t voxels = keys.size() * size_t(kBlockVoxels);
    tsdf.resize(voxels, 0.0f);
    weight.resize(voxels, 0.0f);
    colour.resize(voxels, Eigen::Vector3f::Zero());
    return blocks;
  }

  void Fuse(const RgbImage& rgb, const DepthImageU16& depth, const PinholeIntrinsics& k,
            const Eigen::Isometry3d& T_world_camera, float w) {
    if (rgb.width != depth.width || rgb.height != depth.height || rgb.width < 1 || rgb.height < 1 ||
        rgb.data.size() != size_t(rgb.width) * rgb.height || depth.data.size() != rgb.data.size()) {
      ThrowInvalidArgument("TsdfVolume: colour " + std::to_string(rgb.width) + "x" +
                           std::to_string(rgb.height) + " and depth " +
                           std::to_string(depth.width) + "x" + std::to_string(depth.height) +
                           " must have one size with all pixels");
    }
    k.Validate();
    CheckRigidTransform(T_world_camera.matrix(), "TsdfVolume: T_world_camera");
    const int threads = std::max(1, context->cpu_threads());
    const std::vector<uint32_t> blocks = Allocate(BandBlocks(depth, k, T_world_camera, threads));
    const Eigen::Isometry3f T_camera_world = T_world_camera.inverse().cast<float>();
    const Eigen::Matrix3f R = T_camera_world.linear();
    const Eigen::Vector3f t = T_camera_world.translation();
    const float voxel = options.voxel_size_m, inv_scale = 1.0f / options.depth_scale;
    const float trunc = options.truncation_m, cap = options.max_weight;
#pragma omp parallel for schedule(dynamic, 8) num_threads(threads)
    for (int64_t n = 0; n < int64_t(blocks.size()); ++n) {
      const uint32_t block = blocks[size_t(n)];
      const Eigen::Vector3i origin = BlockOfKey(keys[block]) * kSide;
      for (int z = 0; z < kSide; ++z) {
        for (int y = 0; y < kSide; ++y) {
          for (int x = 0; x < kSide; ++x) {
            const Eigen::Vector3f p =
                ((origin + Eigen::Vector3i(x, y, z)).cast<float>().array() + 0.5f).matrix() * voxel;
            const Eigen::Vector3f c = R * p + t;
            if (!(c.z() > 0.0f)) continue;
            const float uf = k.fx * c.x() / c.z() + k.cx, vf = k.fy * c.y() / c.z() + k.cy;
            const int u = int(std::lround(uf)), v = int(std::lround(vf));
            if (u < 0 || v < 0 || u >= depth.width || v >= depth.height) continue;
            const float d = float(depth.at(u, v)) * inv_scale;
            if (!(d > 0.0f && d >= options.min_depth_m && d <= options.max_depth_m)) continue;
            const float observation = shader::TsdfObservation(d, c.z(), trunc);
            if (!shader::TsdfObserved(observation)) continue;
            const size_t i = size_t(block) * kBlockVoxels + size_t(Local(x, y, z));
            const Rgb8 px = rgb.at(u, v);
            const shader::vec3 seen(px.r / 255.0f, px.g / 255.0f, px.b / 255.0f);
            const shader::vec3 mean = shader::TsdfColourMean(
                shader::vec3(colour[i].x(), colour[i].y(), colour[i].z()), weight[i], seen, w);
            const shader::vec2 next =
                shader::TsdfRunningMean(tsdf[i], weight[i], observation, w, cap);
            colour[i] = {mean.x, mean.y, mean.z};
            tsdf[i] = next.x;
            weight[i] = next.y;
          }
        }
      }
    }
  }

  // The voxel (TSDF, weight, colour) at global integer coordinates; weight 0 if unallocated.
  bool At(const Eigen::Vector3i& g, float* value, float* w, Eigen::Vector3f* rgb) const {
    const Eigen::Vector3i b(FloorDiv(g.x(), kSide), FloorDiv(g.y(), kSide), FloorDiv(g.z(), kSide));
    const auto it = index.find(BlockKey(b));
    if (it == index.end()) return false;
    const Eigen::Vector3i l = g - b * kSide;
    const size_t i = size_t(it->second) * kBlockVoxels + size_t(Local(l.x(), l.y(), l.z()));
    *value = tsdf[i], *w = weight[i];
    if (rgb != nullptr) *rgb = colour[i];
    return true;
  }
};

namespace {

// Grid edges carry the mesh's vertices: the voxel the edge starts from (20 bits per axis,
// offset so that negatives fit) and the step to its other end (3 bits: dx, dy, dz in {0, 1}).
constexpr int64_t kVoxelOffset = int64_t(1) << 19;
uint64_t EdgeKey(const Eigen::Vector3i& from, int step) {
  return (uint64_t(from.x() + kVoxelOffset) << 43) | (uint64_t(from.y() + kVoxelOffset) << 23) |
         (uint64_t(from.z() + kVoxelOffset) << 3) | uint64_t(step);
}

// The 6 tetrahedra of a cube around its diagonal from corner 0 to corner 7 (corner c has the
// offset (c & 1, c >> 1 & 1, c >> 2 & 1)): one per order of the axes, along the path 0, one axis,
// two axes, 7. Every edge then joins a corner to one whose offset contains it.
constexpr int kTetrahedra[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                   {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

struct MeshBuilder {
  TsdfMesh mesh;
  std::unordered_map<uint64_t, uint32_t> vertex_of_edge;
  std::vector<Eigen::Vector3f> normal_sums;
  float voxel = 0.01f;

  // The vertex on the edge from voxel a (value va) to voxel b = a + step (value vb).
  uint32_t Vertex(const Eigen::Vector3i& a, int step, float va, float vb, const Eigen::Vector3f& ca,
                  const Eigen::Vector3f& cb) {
    const auto [it, added] =
        vertex_of_edge.emplace(EdgeKey(a, step), uint32_t(mesh.vertices.size()));
    if (added) {
      const Eigen::Vector3i b = a + Eigen::Vector3i(step & 1, (step >> 1) & 1, (step >> 2) & 1);
      const float t = va / (va - vb);
      const Eigen::Vector3f pa = (a.cast<float>().array() + 0.5f).matrix() * voxel;
      const Eigen::Vector3f pb = (b.cast<float>().array() + 0.5f).matrix() * voxel;
      mesh.vertices.push_back(pa + t * (pb - pa));
      mesh.colours.push_back(ca + t * (cb - ca));
      normal_sums.push_back(Eigen::Vector3f::Zero());
    }
    return it->second;
  }

  // A triangle, turned to face `outwards` (towards growing TSDF).
  void Triangle(uint32_t i, uint32_t j, uint32_t k, const Eigen::Vector3f& outwards) {
    if (i == j || j == k || i == k) return;
    Eigen::Vector3f n =
        (mesh.vertices[j] - mesh.vertices[i]).cross(mesh.vertices[k] - mesh.vertices[i]);
    if (n.dot(outwards) < 0.0f) std::swap(j, k), n = -n;
    mesh.triangles.push_back({i, j, k});
    normal_sums[i] += n, normal_sums[j] += n, normal_sums[k] += n;
  }
};

}  // namespace

TsdfMesh TsdfVolume::ExtractMesh() const {
  const Impl& m = *impl_;
  std::vector<std::pair<uint64_t, uint32_t>> order;
  order.reserve(m.keys.size());
  for (uint32_t b = 0; b < uint32_t(m.keys.size()); ++b) order.push_back({m.keys[b], b});
  std::sort(order.begin(), order.end());
  MeshBuilder builder;
  builder.voxel = m.options.voxel_size_m;
  constexpr int kPad = kSide + 1;
  std::vector<float> value(kPad * kPad * kPad), w(kPad * kPad * kPad);
  std::vector<Eigen::Vector3f> rgb(kPad * kPad * kPad);
  for (const auto& [key, block] : order) {
    const Eigen::Vector3i origin = BlockOfKey(key) * kSide;
    // The block's voxels and the first layer of its +x, +y, +z neighbours (weight 0 where absent).
    for (int z = 0; z < kPad; ++z) {
      for (int y = 0; y < kPad; ++y) {
        for (int x = 0; x < kPad; ++x) {
          const int p = (z * kPad + y) * kPad + x;
          if (x < kSide && y < kSide && z < kSide) {
            const size_t i = size_t(block) * kBlockVoxels + size_t(Impl::Local(x, y, z));
            value[p] = m.tsdf[i], w[p] = m.weight[i], rgb[p] = m.colour[i];
          } else if (!m.At(origin + Eigen::Vector3i(x, y, z), &value[p], &w[p], &rgb[p])) {
            w[p] = 0.0f;
          }
        }
      }
    }
    for (int z = 0; z < kSide; ++z) {
      for (int y = 0; y < kSide; ++y) {
        for (int x = 0; x < kSide; ++x) {
          float v[8];
          int p[8];
          bool usable = true;
          for (int c = 0; c < 8 && usable; ++c) {
            p[c] = ((z + (c >> 2 & 1)) * kPad + (y + (c >> 1 & 1))) * kPad + (x + (c & 1));
            v[c] = value[size_t(p[c])];
            // Unobserved, or a full truncation behind a surface (the far side of objects and
            // what their fronts hide: no surface of their own).
            usable = w[size_t(p[c])] > 0.0f && v[c] > -0.999f;
          }
          if (!usable) continue;
          bool any_in = false, any_out = false;
          for (float value_c : v) any_in |= value_c < 0.0f, any_out |= value_c >= 0.0f;
          if (!(any_in && any_out)) continue;
          const Eigen::Vector3i cube = origin + Eigen::Vector3i(x, y, z);
          for (const int* t : kTetrahedra) {
            int in[4], out[4], n_in = 0, n_out = 0;
            for (int q = 0; q < 4; ++q) (v[t[q]] < 0.0f ? in[n_in++] : out[n_out++]) = t[q];
            if (n_in == 0 || n_out == 0) continue;
            Eigen::Vector3f centre_in = Eigen::Vector3f::Zero(),
                            centre_out = Eigen::Vector3f::Zero();
            auto offset = [](int c) { return Eigen::Vector3i(c & 1, c >> 1 & 1, c >> 2 & 1); };
            for (int q = 0; q < n_in; ++q) centre_in += offset(in[q]).cast<float>() / float(n_in);
            for (int q = 0; q < n_out; ++q)
              centre_out += offset(out[q]).cast<float>() / float(n_out);
            const Eigen::Vector3f outwards = centre_out - centre_in;
            // The vertex on the edge between corners a and b (one offset contains the other).
            auto vertex = [&](int a, int b) {
              if ((a & b) != a) std::swap(a, b);
              return builder.Vertex(cube + offset(a), b ^ a, v[a], v[b], rgb[size_t(p[a])],
                                    rgb[size_t(p[b])]);
            };
            if (n_in == 1 || n_out == 1) {
              const int lone = n_in == 1 ? in[0] : out[0];
              const int* others = n_in == 1 ? out : in;
              builder.Triangle(vertex(lone, others[0]), vertex(lone, others[1]),
                               vertex(lone, others[2]), outwards);
            } else {  // two in, two out: the quad around them, as two triangles
              const uint32_t a = vertex(in[0], out[0]), b = vertex(in[0], out[1]);
              const uint32_t c = vertex(in[1], out[1]), d = vertex(in[1], out[0]);
              builder.Triangle(a, b, c, outwards);
              builder.Triangle(a, c, d, outwards);
            }
          }
        }
      }
    }
  }
  TsdfMesh& mesh = builder.mesh;
  mesh.normals.resize(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const float norm = builder.normal_sums[i].norm();
    mesh.normals[i] = norm > 0.0f ? Eigen::Vector3f(builder.normal_sums[i] / norm)
                                  : Eigen::Vector3f(0.0f, 0.0f, 1.0f);
  }
  return mesh;
}

namespace {

// Reads voxels of a volume by global coordinates, remembering the last block it looked up (a ray
// stays in one block for several samples).
class VoxelReader {
 public:
  explicit VoxelReader(const TsdfVolume::Impl& m) : m_(m) {}
  // Nearest-voxel value and weight at integer coordinates; false where no block is allocated.
  bool Get(const Eigen::Vector3i& g, float* value, float* weight, Eigen::Vector3f* rgb = nullptr) {
    const Eigen::Vector3i b(FloorDiv(g.x(), kSide), FloorDiv(g.y(), kSide), FloorDiv(g.z(), kSide));
    if (b != block_ || !have_block_) {
      block_ = b, have_block_ = true;
      const auto it = m_.index.find(BlockKey(b));
      base_ = it == m_.index.end() ? -1 : int64_t(it->second) * TsdfVolume::kBlockVoxels;
    }
    if (base_ < 0) return false;
    const Eigen::Vector3i l = g - b * kSide;
    const size_t i = size_t(base_) + size_t((l.z() * kSide + l.y()) * kSide + l.x());
    *value = m_.tsdf[i], *weight = m_.weight[i];
    if (rgb != nullptr) *rgb = m_.colour[i];
    return true;
  }
  // The TSDF interpolated trilinearly between the 8 voxel centres around p (world, metres);
  // false unless all 8 are observed.
  bool Trilinear(const Eigen::Vector3f& p, float voxel, float* value) {
    const Eigen::Vector3f q = p / voxel - Eigen::Vector3f::Constant(0.5f);
    const Eigen::Vector3f f = q.array().floor();
    const Eigen::Vector3i base = f.cast<int>();
    const Eigen::Vector3f a = q - f;
    float sum = 0.0f;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3i o(c & 1, c >> 1 & 1, c >> 2 & 1);
      float v, w;
      if (!Get(base + o, &v, &w) || !(w > 0.0f)) return false;
      const float weight =
          (o.x() ? a.x() : 1 - a.x()) * (o.y() ? a.y() : 1 - a.y()) * (o.z() ? a.z() : 1 - a.z());
      sum += weight * v;
    }
    *value = sum;
    return true;
  }

 private:
  const TsdfVolume::Impl& m_;
  Eigen::Vector3i block_ = Eigen::Vector3i::Zero();
  bool have_block_ = false;
  int64_t base_ = -1;
};

}  // namespace

TsdfRayCast TsdfVolume::RayCast(const PinholeIntrinsics& k, int width, int height,
                                const Eigen::Isometry3d& T_world_camera) const {
  if (width < 1 || height < 1) {
    ThrowInvalidArgument("TsdfVolume::RayCast: size " + std::to_string(width) + "x" +
                         std::to_string(height) + " must be at least 1x1");
  }
  k.Validate();
  CheckRigidTransform(T_world_camera.matrix(), "TsdfVolume::RayCast: T_world_camera");
  const Impl& m = *impl_;
  TsdfRayCast out;
  out.width = width, out.height = height;
  const size_t n = size_t(width) * size_t(height);
  out.depth_m.assign(n, 0.0f);
  out.points.assign(n, Eigen::Vector3f::Zero());
  out.normals.assign(n, Eigen::Vector3f::Zero());
  out.colours.assign(n, Eigen::Vector3f::Zero());
  const float voxel = m.options.voxel_size_m, trunc = m.options.truncation_m;
  const float block_m = voxel * kSide;
  const Eigen::Matrix3f R = T_world_camera.linear().cast<float>();
  const Eigen::Vector3f centre = T_world_camera.translation().cast<float>();
  const int threads = std::max(1, m.context->cpu_threads());
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
  for (int v = 0; v < height; ++v) {
    VoxelReader reader(m);
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3f ray((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0f);  // z = 1
      const Eigen::Vector3f step_dir = R * ray;  // world, per metre of camera z
      auto voxel_of = [&](float z) {
        return Eigen::Vector3i(((centre + z * step_dir) / voxel).array().floor().cast<int>());
      };
      float z = m.options.min_depth_m, z_prev = 0.0f, v_prev = 0.0f;
      bool have_prev = false;
      const float dz_per_m = 1.0f / step_dir.norm();  // camera z per metre along the ray
      while (z <= m.options.max_depth_m) {
        float value, w;
        if (!reader.Get(voxel_of(z), &value, &w)) {
          have_prev = false;
          z += 0.5f * block_m * dz_per_m;
          continue;
        }
        if (!(w > 0.0f)) {
          have_prev = false;
          z += voxel * dz_per_m;
          continue;
        }
        if (value < 0.0f) {
          if (!have_prev) break;  // started inside or behind a surface
          // The crossing between z_prev and z, from the trilinear TSDF at both ends.
          float f0 = v_prev, f1 = value;
          reader.Trilinear(centre + z_prev * step_dir, voxel, &f0);
          reader.Trilinear(centre + z * step_dir, voxel, &f1);
          const float t = f0 > f1 ? std::clamp(f0 / (f0 - f1), 0.0f, 1.0f) : 0.5f;
          const float z_hit = z_prev + t * (z - z_prev);
          const Eigen::Vector3f hit = centre + z_hit * step_dir;
          Eigen::Vector3f gradient;
          bool ok = true;
          for (int a = 0; a < 3 && ok; ++a) {
            Eigen::Vector3f d = Eigen::Vector3f::Zero();
            d[a] = 2.0f * voxel;  // two voxels each way: one gave 8 deg of noise on Kinect depth
            float plus = 0.0f, minus = 0.0f;
            ok =
                reader.Trilinear(hit + d, voxel, &plus) && reader.Trilinear(hit - d, voxel, &minus);
            gradient[a] = plus - minus;
          }
          const size_t i = size_t(v) * size_t(width) + size_t(u);
          Eigen::Vector3f rgb = Eigen::Vector3f::Zero();  // stays black off the allocated blocks
          float unused_v, unused_w;
          reader.Get(Eigen::Vector3i((hit / voxel).array().floor().cast<int>()), &unused_v,
                     &unused_w, &rgb);
          out.depth_m[i] = z_hit;
          out.points[i] = ray * z_hit;
          out.colours[i] = rgb;
          if (ok && gradient.norm() > 0.0f) {
            Eigen::Vector3f normal = (R.transpose() * gradient).normalized();
            if (normal.dot(out.points[i]) > 0.0f) normal = -normal;
            out.normals[i] = normal;
          }
          break;
        }
        have_prev = true, z_prev = z, v_prev = value;
        z += std::max(voxel, 0.8f * value * trunc) * dz_per_m;
      }
    }
  }
  return out;
}

TsdfVolume::TsdfVolume(Context& context, const TsdfOptions& options)
    : impl_(std::make_unique<Impl>()) {
  ThrowIfInvalid(options.Validate());
  if (context.backend() != Backend::kCpu) {
    throw Error(
        Error::Category::kUnsupported,
        "TsdfVolume: the Vulkan backend of TSDF fusion is not built yet; use a CPU context");
  }
  impl_->context = &context;
  impl_->options = options;
}
TsdfVolume::~TsdfVolume() = default;
TsdfVolume::TsdfVolume(TsdfVolume&&) noexcept = default;
TsdfVolume& TsdfVolume::operator=(TsdfVolume&&) noexcept = default;

void TsdfVolume::Integrate(const RgbImage& rgb, const DepthImageU16& depth,
                           const PinholeIntrinsics& intrinsics,
                           const Eigen::Isometry3d& T_world_camera) {
  impl_->Fuse(rgb, depth, intrinsics, T_world_camera, 1.0f);
}

void TsdfVolume::Deintegrate(const RgbImage& rgb, const DepthImageU16& depth,
                             const PinholeIntrinsics& intrinsics,
                             const Eigen::Isometry3d& T_world_camera) {
  impl_->Fuse(rgb, depth, intrinsics, T_world_camera, -1.0f);
}

bool TsdfVolume::Voxel(const Eigen::Vector3i& ijk, float* tsdf, float* weight) const {
  return impl_->At(ijk, tsdf, weight, nullptr);
}
int64_t TsdfVolume::blocks() const { return int64_t(impl_->keys.size()); }
int64_t TsdfVolume::memory_bytes() const {
  return blocks() * kBlockVoxels * int64_t(2 * sizeof(float) + sizeof(Eigen::Vector3f));
}
const TsdfOptions& TsdfVolume::options() const { return impl_->options; }

}  // namespace vkslam
