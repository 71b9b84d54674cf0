#include "vkslam/kernels/core/camera.h"

#include <cmath>
#include <sstream>
#include <vector>

#include "vkslam/engine/error.h"

namespace vkslam {

void PinholeIntrinsics::Validate() const {
  auto fail = [](const char* field, float value, const char* rule) {
    std::ostringstream s;
    s << "intrinsics " << field << " = " << value << " " << rule;
    throw Error(Error::Category::kInvalidArgument, s.str());
  };
  if (!(std::isfinite(fx) && fx > 0.f)) fail("fx", fx, "must be finite and > 0");
  if (!(std::isfinite(fy) && fy > 0.f)) fail("fy", fy, "must be finite and > 0");
  if (!std::isfinite(cx)) fail("cx", cx, "must be finite");
  if (!std::isfinite(cy)) fail("cy", cy, "must be finite");
}

PinholeIntrinsics PinholeIntrinsics::AtLevel(int level) const {
  if (level < 0) {
    throw Error(Error::Category::kInvalidArgument,
                "pyramid level " + std::to_string(level) + " must be >= 0");
  }
  PinholeIntrinsics k = *this;
  for (int l = 0; l < level; ++l) {
    k.fx *= 0.5f;
    k.fy *= 0.5f;
    k.cx = (k.cx + 0.5f) * 0.5f - 0.5f;
    k.cy = (k.cy + 0.5f) * 0.5f - 0.5f;
  }
  return k;
}

PinholeIntrinsics PinholeIntrinsics::Parse(const std::string& text) {
  std::vector<float> values;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    try {
      size_t used = 0;
      values.push_back(std::stof(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw Error(Error::Category::kInvalidArgument,
                  "intrinsics '" + text + "': '" + item + "' is not a number");
    }
  }
  if (values.size() != 4) {
    throw Error(Error::Category::kInvalidArgument,
                "intrinsics '" + text + "' must be four numbers fx,fy,cx,cy");
  }
  PinholeIntrinsics k{values[0], values[1], values[2], values[3]};
  k.Validate();
  return k;
}

}  // namespace vkslam
