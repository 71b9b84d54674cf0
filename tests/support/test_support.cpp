#include "vkslam/tests/support/test_support.h"

#include <cmath>
#include <cstdlib>
#include <map>
#include <mutex>

namespace vkslam::testing {
namespace {

struct SharedState {
  std::unique_ptr<Context> cpu;
  std::unique_ptr<Context> vulkan;
  std::string vulkan_error;
  bool vulkan_tried = false;
  size_t messages_seen = 0;
};

SharedState& State() {
  static SharedState state;
  return state;
}

// Destroys the shared contexts when the test program ends but before exit handlers run: the
// Vulkan driver and layers tear down their own globals at exit, and a device destroyed after
// that crashes inside them (seen with GPU-assisted validation on lavapipe).
class SharedContextsEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    ExpectNoValidationMessages();
    State().vulkan.reset();
    State().cpu.reset();
  }
};
const auto* const kRegisterEnvironment =
    ::testing::AddGlobalTestEnvironment(new SharedContextsEnvironment);

}  // namespace

std::string SkipReason(Backend backend) {
  if (backend != Backend::kVulkan) return "";
  if (BackendFromEnvironment() == Backend::kCpu) {
    return "VKSLAM_BACKEND=cpu: Vulkan tests are skipped in this run";
  }
  SharedContext(Backend::kVulkan);
  return State().vulkan ? "" : "no Vulkan device: " + State().vulkan_error;
}

Context& SharedContext(Backend backend) {
  SharedState& s = State();
  if (backend == Backend::kCpu) {
    if (!s.cpu) {
      ContextOptions o;
      o.quiet = true;
      s.cpu = std::make_unique<Context>(Backend::kCpu, o);
    }
    return *s.cpu;
  }
  if (!s.vulkan_tried) {
    s.vulkan_tried = true;
    try {
      ContextOptions o;
      o.quiet = true;
      o.enable_validation = true;
      s.vulkan = std::make_unique<Context>(Backend::kVulkan, o);
    } catch (const Error& e) {
      s.vulkan_error = e.what();
    }
  }
  if (!s.vulkan) throw std::runtime_error("Vulkan context unavailable: " + s.vulkan_error);
  return *s.vulkan;
}

void ExpectNoValidationMessages() {
  SharedState& s = State();
  if (!s.vulkan) return;
  const std::vector<std::string> messages = s.vulkan->validation_messages();
  for (size_t i = s.messages_seen; i < messages.size(); ++i) {
    ADD_FAILURE() << "Vulkan validation message: " << messages[i];
  }
  s.messages_seen = messages.size();
}

std::string BackendParamName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kCpu ? "Cpu" : "Vulkan";
}

std::string DataPath(const std::string& relative) {
  return std::string(VKSLAM_TEST_DATA_DIR) + "/" + relative;
}

std::string SharedDataFolder(const std::string& name) {
  const char* env = std::getenv("VKSLAM_SHARED_DATA");
  return std::string(env != nullptr ? env : VKSLAM_SHARED_DATA_DIR) + "/" + name;
}

void ExpectError(const std::function<void()>& call, Error::Category category,
                 const std::string& fragment) {
  try {
    call();
    ADD_FAILURE() << "expected an error containing '" << fragment << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.category(), category) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos)
        << "'" << e.what() << "' should contain '" << fragment << "'";
  }
}

std::vector<std::string> BundledTumDepthFrames() {
  return {DataPath("tum_fr1_xyz/depth/1305031102.160407.png"),
          DataPath("tum_fr1_xyz/depth/1305031102.262886.png"),
          DataPath("tum_fr1_rpy/depth/1305031229.528784.png"),
          DataPath("tum_fr1_rpy/depth/1305031230.831757.png")};
}

std::vector<std::string> TumDepthFramesForThisBuild() {
  const std::vector<std::string> all = BundledTumDepthFrames();
  if (kSanitizerBuild) return {all[0], all[2]};
  return all;
}

namespace {
Eigen::Vector3d Ray(const PinholeIntrinsics& k, int u, int v) {
  return {(u - double(k.cx)) / k.fx, (v - double(k.cy)) / k.fy, 1.0};
}
}  // namespace

DepthImageF32 RenderPlane(int width, int height, const PinholeIntrinsics& k,
                          const Eigen::Vector3f& normal, float offset) {
  DepthImageF32 depth(width, height, 0.f);
  const Eigen::Vector3d n = normal.cast<double>().normalized();
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const double denom = n.dot(Ray(k, u, v));  // z of the hit: n . (z ray) = offset
      if (std::abs(denom) < 1e-9) continue;
      const double z = offset / denom;
      if (z > 0) depth.at(u, v) = float(z);
    }
  }
  return depth;
}

DepthImageF32 RenderSphere(int width, int height, const PinholeIntrinsics& k,
                           const Eigen::Vector3f& centre, float radius) {
  DepthImageF32 depth(width, height, 0.f);
  const Eigen::Vector3d c = centre.cast<double>();
  for (int v = 0; v < height; ++v) {
    for (int u = 0; u < width; ++u) {
      const Eigen::Vector3d d = Ray(k, u, v);  // point = z d, |z d - c| = r
      const double a = d.dot(d), b = -2 * d.dot(c), cc = c.dot(c) - double(radius) * radius;
      const double disc = b * b - 4 * a * cc;
      if (disc < 0) continue;
      const double z = (-b - std::sqrt(disc)) / (2 * a);
      if (z > 0) depth.at(u, v) = float(z);
    }
  }
  return depth;
}

double AngleRad(const Eigen::Vector4f& a, const Eigen::Vector4f& b) {
  const Eigen::Vector3d x = a.head<3>().cast<double>(), y = b.head<3>().cast<double>();
  return std::atan2(x.cross(y).norm(), x.dot(y));
}

}  // namespace vkslam::testing
