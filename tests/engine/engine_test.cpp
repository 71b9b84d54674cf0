// Engine: backend choice, device listing, shader registry and reflection, command streams,
// buffer limits, validation silence.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>

#include "vkslam/tests/support/test_support.h"
#include "vkslam/engine/probe/diagnostics.h"
#include "vkslam/engine/vulkan/command_stream.h"
#include "vkslam/engine/vulkan/shader_registry.h"
#include "vkslam/engine/vulkan/spirv_reflect.h"
#include "vkslam/kernels/image/normals_backends.h"
#include "vkslam/kernels/search/spatial_grid_backends.h"

namespace vkslam::testing {
namespace {

using ::testing::HasSubstr;

TEST(BackendChoice, ParseAndNames) {
  EXPECT_EQ(ParseEnum<Backend>("CPU"), Backend::kCpu);
  EXPECT_EQ(ParseEnum<Backend>("vulkan"), Backend::kVulkan);
  EXPECT_EQ(ParseEnum<Backend>("auto"), Backend::kAuto);
  EXPECT_THROW(ParseEnum<Backend>("cuda"), Error);
  EXPECT_STREQ(EnumName(Backend::kCpu), "cpu");
}

TEST(BackendChoice, CpuContextNeverTouchesVulkan) {
  ContextOptions o;
  o.quiet = true;
  o.cpu_threads = 1;
  Context c(Backend::kCpu, o);
  EXPECT_EQ(c.backend(), Backend::kCpu);
  EXPECT_EQ(c.cpu_threads(), 1);
  EXPECT_EQ(c.vulkan(), nullptr);
  EXPECT_LT(c.last_device_time_ms(), 0);
  EXPECT_THROW(MeasureEmptyDispatchRoundTrip(c), Error);
  EXPECT_THROW(MeasureStreamWrite(c, 64, 64, 1), Error);
}

TEST(BackendChoice, AutoFollowsTheEnvironment) {
  ContextOptions o;
  o.quiet = true;
  const char* old = std::getenv("VKSLAM_BACKEND");
  const std::string saved = old ? old : "";
  setenv("VKSLAM_BACKEND", "cpu", 1);
  Context c(Backend::kAuto, o);
  EXPECT_EQ(c.backend(), Backend::kCpu);
  EXPECT_THAT(c.selection_reason(), HasSubstr("VKSLAM_BACKEND"));
  setenv("VKSLAM_BACKEND", "gpu-please", 1);
  EXPECT_THROW(Context(Backend::kAuto, o), Error);
  if (old) setenv("VKSLAM_BACKEND", saved.c_str(), 1); else unsetenv("VKSLAM_BACKEND");
}

TEST(BackendChoice, AutoPrefersAGpuThenTheCpuDevice) {
  VKSLAM_SKIP_UNLESS(Backend::kVulkan);
  const std::vector<DeviceInfo> devices = ListVulkanDevices();
  ASSERT_FALSE(devices.empty());
  ContextOptions o;
  o.quiet = true;
  Context c(Backend::kVulkan, o);
  int best_rank = -1;
  auto rank = [](const std::string& t) { return t == "discrete" ? 4 : t == "integrated" ? 3 : t == "virtual" ? 2 : t == "cpu" ? 1 : 0; };
  for (const DeviceInfo& d : devices) if (d.usable) best_rank = std::max(best_rank, rank(d.type));
  bool chosen_is_best = false;
  for (const DeviceInfo& d : devices) chosen_is_best |= d.name == c.device_name() && rank(d.type) == best_rank;
  EXPECT_TRUE(chosen_is_best) << c.selection_reason();
  o.device_index = int(devices.size());
  EXPECT_THROW(Context(Backend::kVulkan, o), Error);
}

DeviceInfo FakeDevice(int index, const std::string& name, const std::string& type,
                      bool usable = true) {
  DeviceInfo d;
  d.index = index;
  d.name = name;
  d.type = type;
  d.usable = usable;
  if (!usable) d.unusable_reason = "Vulkan 1.0.0 < 1.1";
  return d;
}

// kAuto's rule on device lists this machine may not have: a real GPU of the best type, never a
// CPU implementation unless asked for (accept_cpu_device) or forced by index.
TEST(BackendChoice, AutoTakesARealGpuButNeverACpuDevice) {
  const DeviceInfo lavapipe = FakeDevice(0, "llvmpipe (LLVM 15.0.6, 256 bits)", "cpu");
  try {
    engine::ChooseDevice({lavapipe}, -1, false);
    ADD_FAILURE() << "auto took the CPU device";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kDevice);
    EXPECT_THAT(e.what(), HasSubstr("the only Vulkan device, llvmpipe (LLVM 15.0.6, 256 bits), is "
                                    "a CPU implementation"));
    EXPECT_THAT(e.what(), HasSubstr("VKSLAM_BACKEND=vulkan"));
  }
  EXPECT_EQ(engine::ChooseDevice({lavapipe}, -1, true), 0);
  EXPECT_EQ(engine::ChooseDevice({lavapipe}, 0, false), 0);  // forced by index
  EXPECT_EQ(engine::ChooseDevice({lavapipe, FakeDevice(1, "gpu", "discrete")}, -1, false), 1);
  EXPECT_EQ(engine::ChooseDevice(
                {FakeDevice(0, "v", "virtual"), lavapipe, FakeDevice(2, "igpu", "integrated")}, -1,
                false),
            2);
  EXPECT_EQ(engine::ChooseDevice({FakeDevice(0, "v", "virtual"), lavapipe}, -1, false), 0);
  EXPECT_EQ(engine::ChooseDevice({lavapipe, FakeDevice(1, "v", "virtual")}, -1, true), 1);
  // An unusable GPU is passed over and named.
  try {
    engine::ChooseDevice({FakeDevice(0, "old gpu", "discrete", false), lavapipe}, -1, false);
    ADD_FAILURE() << "auto took an unusable or CPU device";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("old gpu"));
    EXPECT_THAT(e.what(), HasSubstr("CPU implementation"));
  }
  EXPECT_THROW(engine::ChooseDevice({FakeDevice(0, "old gpu", "discrete", false)}, 0, true), Error);
  try {
    engine::ChooseDevice({lavapipe}, 1, true);
    ADD_FAILURE() << "index 1 of one device";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kInvalidArgument);
    EXPECT_THAT(e.what(), HasSubstr("0 'llvmpipe"));
  }
}

// On this machine: auto opens a Vulkan device only if it is not a CPU implementation, and the
// reason names what it took and why.
TEST(BackendChoice, AutoOnThisMachineSkipsCpuDevices) {
  const char* old = std::getenv("VKSLAM_BACKEND");
  const std::string saved = old ? old : "";
  unsetenv("VKSLAM_BACKEND");
  const char* old_device = std::getenv("VKSLAM_DEVICE");
  const std::string saved_device = old_device ? old_device : "";
  unsetenv("VKSLAM_DEVICE");
  bool has_gpu = false, has_cpu_device = false;
  for (const DeviceInfo& d : ListVulkanDevices()) {
    has_gpu |= d.usable && d.type != "cpu";
    has_cpu_device |= d.usable && d.type == "cpu";
  }
  ContextOptions o;
  o.quiet = true;
  Context c(Backend::kAuto, o);
  if (has_gpu) {
    ASSERT_EQ(c.backend(), Backend::kVulkan) << c.selection_reason();
    EXPECT_NE(c.vulkan()->info().type, "cpu");
    EXPECT_THAT(c.selection_reason(), HasSubstr("auto chose the Vulkan backend"));
  } else {
    EXPECT_EQ(c.backend(), Backend::kCpu) << c.selection_reason();
    EXPECT_THAT(c.selection_reason(), HasSubstr("auto chose the CPU backend"));
    if (has_cpu_device) {
      EXPECT_THAT(c.selection_reason(),
                  ::testing::StartsWith("auto chose the CPU backend: the only Vulkan device, "));
      // Asked for by name, the CPU device is taken.
      setenv("VKSLAM_BACKEND", "vulkan", 1);
      Context asked(Backend::kAuto, o);
      EXPECT_EQ(asked.backend(), Backend::kVulkan);
      EXPECT_EQ(Context(Backend::kVulkan, o).backend(), Backend::kVulkan);
    }
  }
  if (old)
    setenv("VKSLAM_BACKEND", saved.c_str(), 1);
  else
    unsetenv("VKSLAM_BACKEND");
  if (old_device) setenv("VKSLAM_DEVICE", saved_device.c_str(), 1);
}

TEST(BackendChoice, DeviceIndexTextIsParsedStrictly) {
  EXPECT_EQ(engine::ParseDeviceIndex("0", "VKSLAM_DEVICE", 2), 0);
  EXPECT_EQ(engine::ParseDeviceIndex("1", "VKSLAM_DEVICE", 2), 1);
  for (const char* bad :
       {"abc", "0x", "0x1", "-1", "+1", " 1", "1 ", "1.5", "2", "99", "", "99999999999999999999"}) {
    try {
      engine::ParseDeviceIndex(bad, "VKSLAM_DEVICE", 2);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const Error& e) {
      EXPECT_EQ(e.category(), Error::Category::kInvalidArgument);
      EXPECT_THAT(e.what(), HasSubstr("VKSLAM_DEVICE = '" + std::string(bad) + "'"));
      EXPECT_THAT(e.what(), HasSubstr("valid indices are 0 to 1"));
    }
  }
}

// VKSLAM_DEVICE=abc used to mean device 0 (atoi), -1 auto: both now throw, under kAuto too.
TEST(BackendChoice, BadDeviceEnvironmentThrows) {
  VKSLAM_SKIP_UNLESS(Backend::kVulkan);
  const char* old = std::getenv("VKSLAM_DEVICE");
  const std::string saved = old ? old : "";
  ContextOptions o;
  o.quiet = true;
  for (const char* bad : {"abc", "0x", "-1"}) {
    setenv("VKSLAM_DEVICE", bad, 1);
    for (Backend b : {Backend::kVulkan, Backend::kAuto}) {
      try {
        Context c(b, o);
        ADD_FAILURE() << "VKSLAM_DEVICE=" << bad << " accepted (" << c.selection_reason() << ")";
      } catch (const Error& e) {
        EXPECT_EQ(e.category(), Error::Category::kInvalidArgument) << e.what();
        EXPECT_THAT(e.what(), HasSubstr("VKSLAM_DEVICE"));
      }
    }
  }
  setenv("VKSLAM_DEVICE", "0", 1);
  EXPECT_EQ(Context(Backend::kVulkan, o).backend(), Backend::kVulkan);
  if (old)
    setenv("VKSLAM_DEVICE", saved.c_str(), 1);
  else
    unsetenv("VKSLAM_DEVICE");
  o.device_index = -2;
  EXPECT_THROW(Context(Backend::kVulkan, o), Error);
}

// With no ICD the loader finds no driver: Vulkan must fail with the reason, auto must fall back.
TEST(BackendChoice, NoDriverGivesAReasonAndAutoFallsBack) {
  const char* old = std::getenv("VK_ICD_FILENAMES");
  const std::string saved = old ? old : "";
  setenv("VK_ICD_FILENAMES", "/nonexistent/vkslam_no_icd.json", 1);
  ContextOptions o;
  o.quiet = true;
  try {
    Context c(Backend::kVulkan, o);
    ADD_FAILURE() << "expected no Vulkan device";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kDevice);
    EXPECT_THAT(e.what(), ::testing::AnyOf(HasSubstr("ICD"), HasSubstr("no Vulkan physical device")));
  }
  if (BackendFromEnvironment() == Backend::kAuto) {
    Context c(Backend::kAuto, o);
    EXPECT_EQ(c.backend(), Backend::kCpu);
    EXPECT_THAT(c.selection_reason(), HasSubstr("auto chose the CPU backend"));
  }
  if (old) setenv("VK_ICD_FILENAMES", saved.c_str(), 1); else unsetenv("VK_ICD_FILENAMES");
}

TEST(ShaderRegistry, EveryShaderIsEmbeddedAndReflects) {
  const std::vector<std::string> names = engine::ShaderNames();
  for (const char* expected : {"empty", "depth_to_metres", "depth_downsample", "normals_cross", "normals_covariance"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  }
  const engine::EmbeddedShader& s = engine::FindShader(engine::ShaderId::kNormalsCross);
  EXPECT_STREQ(s.name, "normals_cross");
  EXPECT_EQ(&engine::FindShader("normals_cross"), &s);
  // Ids index the table in the enum's order: every shader is found by its own id.
  for (uint32_t id = 0; id < names.size(); ++id) {
    EXPECT_EQ(engine::FindShader(static_cast<engine::ShaderId>(id)).name, names[id]) << id;
  }
  const engine::ShaderInterface i = engine::ReflectShader(s.words, s.word_count);
  EXPECT_EQ(i.storage_buffer_bindings, (std::vector<uint32_t>{0, 1, 2, 3}));
  EXPECT_EQ(i.push_constant_bytes, sizeof(shader::NormalsPushBlock));  // 96: NormalsPush + cells
  EXPECT_THROW(engine::FindShader("no_such_shader"), Error);
  const uint32_t garbage[6] = {1, 2, 3, 4, 5, 6};
  EXPECT_THROW(engine::ReflectShader(garbage, 6), Error);
}

class EngineTest : public ParityTest {};  // needs Vulkan; checks validation on teardown

TEST_F(EngineTest, KernelInterfaceMismatchFailsLoudly) {
  engine::VulkanDevice& d = *gpu().vulkan();
  try {
    d.Kernel(engine::ShaderId::kNormalsCross, 2, 64, d.ImageWorkgroup());
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("host declares 2 buffers and 64 push-constant bytes, SPIR-V has 4 buffers"));
  }
  EXPECT_THROW(d.Kernel(engine::ShaderId::kNormalsCross, 4, 76, d.ImageWorkgroup()), Error);
}

TEST_F(EngineTest, OversizedBufferIsRefusedClearly) {
  engine::VulkanDevice& d = *gpu().vulkan();
  const uint64_t limit = d.limits().maxStorageBufferRange;
  try {
    engine::DeviceBuffer too_big(d, limit + 16, "test.huge");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), Error::Category::kUnsupported);
    EXPECT_THAT(e.what(), HasSubstr("maxStorageBufferRange"));
    EXPECT_THAT(e.what(), HasSubstr("test.huge"));
    EXPECT_THAT(e.what(), HasSubstr("--backend cpu"));
    EXPECT_THAT(e.what(), HasSubstr("Backend::kCpu"));
    EXPECT_THAT(e.what(), ::testing::Not(HasSubstr("picked by Backend::kAuto")));
  }
  // A device auto picked says so (on a GPU, auto's choice; lavapipe only when asked).
  ContextOptions o;
  engine::VulkanDevice picked(o);
  picked.chosen_automatically = true;
  try {
    engine::DeviceBuffer too_big(picked, limit + 16, "test.huge");
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("picked by Backend::kAuto"));
  }
  // Through the public API: a depth image whose vec4 outputs exceed the limit.
  const int side = int(std::sqrt(double(limit) / 16)) + 64;
  const DepthImageU16 huge(side, side, 0);
  EXPECT_THROW(ComputeNormals(gpu(), huge, TumFreiburg1Intrinsics()), Error);
}

TEST_F(EngineTest, ManyDispatchesOneSubmitWithAutomaticBarriers) {
  // A chain of pyramid levels depends on each previous dispatch: wrong barriers would show up
  // as mismatches against the CPU (and as validation messages).
  DepthImageF32 depth(256, 256, 0.f);
  for (int v = 0; v < 256; ++v)
    for (int u = 0; u < 256; ++u) depth.at(u, v) = 1.f + 0.001f * ((u * 7 + v * 13) % 97);
  const auto a = BuildDepthPyramid(cpu(), depth, {9, 0.05f});
  const auto b = BuildDepthPyramid(gpu(), depth, {9, 0.05f});
  for (size_t l = 0; l < a.size(); ++l) {
    for (size_t i = 0; i < a[l].data.size(); ++i) ASSERT_NEAR(a[l].data[i], b[l].data[i], 1e-6f) << l;
  }
  EXPECT_GE(gpu().last_device_time_ms(), 0.0);
}

// The discrete-GPU data path (device-local buffers, staging copies both ways) on a device with
// unified memory: results must be identical to the mapped path.
TEST_F(EngineTest, StagingPathGivesIdenticalResults) {
  ContextOptions o;
  o.quiet = true;
  o.enable_validation = true;
  o.force_staging_buffers = true;
  Context staged(Backend::kVulkan, o);
  const DepthImageU16 depth = ReadDepthPng(BundledTumDepthFrames()[0]);
  NormalOptions pca;
  pca.method = NormalMethod::kCovariance;
  const NormalMap a = ComputeNormals(gpu(), depth, TumFreiburg1Intrinsics(), pca);
  const NormalMap b = ComputeNormals(staged, depth, TumFreiburg1Intrinsics(), pca);
  EXPECT_EQ(a.valid, b.valid);
  EXPECT_TRUE(std::equal(a.normals.begin(), a.normals.end(), b.normals.begin()));
  EXPECT_TRUE(std::equal(a.points.begin(), a.points.end(), b.points.begin()));
  DepthImageF32 metres(depth.width, depth.height);
  for (size_t i = 0; i < depth.data.size(); ++i) metres.data[i] = depth.data[i] / 5000.f;
  const auto pa = BuildDepthPyramid(gpu(), metres, {4, 0.05f});
  const auto pb = BuildDepthPyramid(staged, metres, {4, 0.05f});
  for (size_t l = 0; l < pa.size(); ++l) EXPECT_EQ(pa[l].data, pb[l].data) << "level " << l;
  for (const std::string& m : staged.validation_messages()) ADD_FAILURE() << m;
}

// depth_to_metres on packed uint16 input (odd pixel count, so the last word is half used),
// driven through the engine API directly: every raw value, 0 and the range limits included.
TEST_F(EngineTest, DepthToMetresUnpacksUint16) {
  engine::VulkanDevice& d = *gpu().vulkan();
  const int w = 257, h = 3;
  std::vector<uint16_t> raw(size_t(w) * h);
  for (size_t i = 0; i < raw.size(); ++i) raw[i] = uint16_t(i * 97 % 65536);
  shader::DepthConvertPush push{};
  push.size = shader::ivec2(w, h);
  push.depth_range = shader::vec2(0.5f, 10.0f);
  push.inv_depth_scale = 1.0f / 5000.0f;
  push.input_is_float = 0;
  const engine::Workgroup wg = d.ImageWorkgroup();
  const engine::ComputeKernel& kernel = d.Kernel(engine::ShaderId::kDepthToMetres, 2, sizeof(push), wg);
  engine::DeviceBuffer in(d, raw.size() * 2, "test.raw");
  engine::DeviceBuffer out(d, raw.size() * 4, "test.metres");
  std::vector<float> metres(raw.size());
  engine::CommandStream stream(d);
  stream.Upload(in, raw.data(), raw.size() * 2);
  stream.Dispatch(kernel, {{&in, engine::Access::kRead}, {&out, engine::Access::kWrite}}, push,
                  engine::GroupsFor(w, wg.x), engine::GroupsFor(h, wg.y));
  stream.Download(out, metres.data(), metres.size() * 4);
  stream.Submit();
  for (size_t i = 0; i < raw.size(); ++i) {
    const float z = float(raw[i]) * (1.0f / 5000.0f);  // the shader's rounding
    ASSERT_EQ(metres[i], z >= 0.5f && z <= 10.0f ? z : 0.0f) << i;
  }
}

// An indirect dispatch runs the groups a kernel earlier in the same stream wrote: the nearest
// search's queue counts (300 + 77 invocations, one per group, at most 50 groups in x: 50 x 8)
// sized by nearest_queue_groups, then stream_write dispatched with them writes exactly that
// block of a larger image. A zero count runs nothing; counts outside the buffer are refused.
TEST_F(EngineTest, IndirectDispatchRunsTheGroupsAKernelWrote) {
  engine::VulkanDevice& d = *gpu().vulkan();
  const engine::Workgroup wg = d.ImageWorkgroup();
  const engine::ComputeKernel& groups_kernel =
      d.Kernel(engine::ShaderId::kNearestQueueGroups, 1, sizeof(shader::QueueGroupsPush), engine::Workgroup{});
  const engine::ComputeKernel& write = d.Kernel(engine::ShaderId::kStreamWrite, 3, 16, wg);
  const int width = int(64 * wg.x), height = int(12 * wg.y);
  const size_t pixels = size_t(width) * height;
  engine::DeviceBuffer depth(d, pixels * 2, "test.depth");
  engine::DeviceBuffer first(d, pixels * 16, "test.first");
  engine::DeviceBuffer second(d, pixels * 16, "test.second");
  const uint32_t n = 400;
  engine::DeviceBuffer queue(d, internal::NearestQueueWords(n) * 4, "test.queue");
  const std::vector<uint16_t> raw(pixels, 0x3f80);  // the high half of 1.0f in every odd pixel
  for (const uint32_t queued : {377u, 0u}) {
    const std::vector<float> unwritten(pixels * 4, -1.0f);
    const uint32_t counts[2] = {queued > 0 ? 300u : 0u, queued > 0 ? queued - 300u : 0u};
    shader::QueueGroupsPush push{};
    push.size = shader::ivec4(int(n), 1, 50, 0);
    const int32_t write_push[4] = {width, height, 0, 0};
    std::vector<float> out(pixels * 4);
    uint32_t args[3] = {};
    engine::CommandStream stream(d);
    stream.Upload(depth, raw.data(), pixels * 2);
    stream.Upload(first, unwritten.data(), pixels * 16);
    stream.Upload(queue, counts, sizeof(counts));
    stream.Dispatch(groups_kernel, {{&queue, engine::Access::kReadWrite}}, push, 1);
    stream.DispatchIndirect(write,
                            {{&depth, engine::Access::kRead},
                             {&first, engine::Access::kWrite},
                             {&second, engine::Access::kWrite}},
                            write_push, queue, (n + 2) * 4);
    stream.Download(first, out.data(), out.size() * 4);
    stream.Download(queue, (n + 5) * 4, [&](const void* words) {
      std::memcpy(args, static_cast<const uint32_t*>(words) + n + 2, sizeof(args));
    });
    stream.Submit();
    const uint32_t expect_x = queued > 0 ? 50 : 0, expect_y = queued > 0 ? 8 : 1;
    EXPECT_EQ(args[0], expect_x);
    EXPECT_EQ(args[1], expect_y);
    EXPECT_EQ(args[2], 1u);
    size_t written = 0;
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const bool inside = uint32_t(u) < expect_x * wg.x && uint32_t(v) < expect_y * wg.y;
        const float value = out[4 * (size_t(v) * width + u)];
        ASSERT_EQ(value != -1.0f, inside) << "pixel " << u << ", " << v << ", queued " << queued;
        written += inside;
      }
    }
    EXPECT_EQ(written, size_t(expect_x) * wg.x * expect_y * wg.y);
  }
  engine::CommandStream stream(d);
  const int32_t write_push[4] = {width, height, 0, 0};
  try {
    stream.DispatchIndirect(write,
                            {{&depth, engine::Access::kRead},
                             {&first, engine::Access::kWrite},
                             {&second, engine::Access::kWrite}},
                            write_push, queue, (n + 3) * 4);
    FAIL();
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("do not fit buffer 'test.queue'"));
  }
}

TEST_F(EngineTest, EmptyDispatchRoundTrip) {
  const Context::DeviceTally before = gpu().device_tally();
  const RoundTripStats s = MeasureEmptyDispatchRoundTrip(gpu(), 20);
  // The tally counts every submit (20 timed, 3 warm-up) and the device time they took.
  const Context::DeviceTally after = gpu().device_tally();
  EXPECT_EQ(after.submits - before.submits, 23u);
  EXPECT_GT(after.device_ms, before.device_ms);
  EXPECT_EQ(cpu().device_tally().submits, 0u);
  EXPECT_EQ(s.runs, 20);
  EXPECT_GT(s.min_us, 0);
  EXPECT_LE(s.min_us, s.median_us);
  EXPECT_LE(s.median_us, s.max_us);
}

TEST_F(EngineTest, StreamWriteFloorTimesEveryRun) {
  // An odd size covers the partial workgroups and the last half-used depth word.
  const StreamWriteStats s = MeasureStreamWrite(gpu(), 65, 63, 5, 1);
  EXPECT_EQ(s.device_ms.size(), 5u);
  EXPECT_EQ(s.wall_ms.size(), 5u);
  EXPECT_EQ(s.bytes_moved, 34.0 * 65 * 63);
  for (double ms : s.device_ms) EXPECT_GT(ms, 0.0);
  EXPECT_THROW(MeasureStreamWrite(gpu(), 0, 63, 5), Error);
}

TEST_F(EngineTest, LoadFloorReadsEveryPatternAndTimesEveryRun) {
  // 100 invocations round up to two groups of 64; every read adds 1 * 2 + 3 = 5, so a kernel
  // that skipped or repeated reads, or a wrong address, changes the checksum.
  for (LoadPattern pattern :
       {LoadPattern::kUniform, LoadPattern::kContiguous, LoadPattern::kScattered}) {
    const LoadFloorStats s = MeasureLoadFloor(gpu(), pattern, 4, 100, 33, 1);
    EXPECT_EQ(s.invocations, 128) << EnumName(pattern);
    EXPECT_EQ(s.loads, 33);
    EXPECT_EQ(s.checksum, 128.0 * 33 * 5) << EnumName(pattern);
    ASSERT_EQ(s.device_ms.size(), 4u);
    for (double ms : s.device_ms) EXPECT_GT(ms, 0.0);
    EXPECT_GT(s.NsPerLoad(), 0.0);
  }
  EXPECT_THROW(MeasureLoadFloor(gpu(), LoadPattern::kUniform, 0), Error);
  EXPECT_THROW(MeasureLoadFloor(cpu(), LoadPattern::kUniform, 3), Error);
}

TEST_F(EngineTest, ValidationLayerIsActive) {
  // The layer must be loaded for "no messages" to mean anything: misuse on purpose (a buffer
  // with size 0 is invalid) on a separate context and expect it to be reported.
  ContextOptions o;
  o.quiet = true;
  o.enable_validation = true;
  Context c(Backend::kVulkan, o);
  const engine::VulkanApi& vk = c.vulkan()->api();
  VkBufferCreateInfo info{};
  info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  info.size = 0;
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer = VK_NULL_HANDLE;
  if (vk.vkCreateBuffer(c.vulkan()->device(), &info, nullptr, &buffer) == VK_SUCCESS && buffer) {
    vk.vkDestroyBuffer(c.vulkan()->device(), buffer, nullptr);
  }
  EXPECT_FALSE(c.validation_messages().empty());
}

}  // namespace
}  // namespace vkslam::testing
