#include "vkslam/engine/error.h"

namespace vkslam {

const char* CategoryName(Error::Category category) {
  switch (category) {
    case Error::Category::kInvalidArgument: return "invalid argument";
    case Error::Category::kIo: return "I/O";
    case Error::Category::kDevice: return "device";
    case Error::Category::kUnsupported: return "unsupported";
  }
  return "unknown";
}

Error::Error(Category category, const std::string& message)
    : std::runtime_error(std::string("vkslam (") + CategoryName(category) + "): " + message),
      category_(category) {}

void ThrowInvalidArgument(const std::string& message) {
  throw Error(Error::Category::kInvalidArgument, message);
}

}  // namespace vkslam
