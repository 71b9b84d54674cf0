// 4x4 matrix files (matrix_io.h).
#include "vkslam/host/io/matrix_io.h"

#include <cmath>
#include <cstdlib>
#include <vector>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {

Eigen::Matrix4d ParseMatrix4(const uint8_t* data, size_t size,
                             const std::string& name_for_messages) {
  const std::string prefix = "matrix file '" + name_for_messages + "': ";
  const std::string text(reinterpret_cast<const char*>(data), size);
  Eigen::Matrix4d m;
  int n = 0;
  size_t at = 0;
  while (true) {
    at = text.find_first_not_of(" \t\r\n\f\v", at);
    if (at == std::string::npos) break;
    size_t end = text.find_first_of(" \t\r\n\f\v", at);
    if (end == std::string::npos) end = text.size();
    const std::string token = text.substr(at, end - at);
    at = end;
    if (n == 16) ThrowInvalidArgument(prefix + "more than 16 numbers ('" + token + "')");
    char* stop = nullptr;
    const double v = std::strtod(token.c_str(), &stop);
    if (stop != token.c_str() + token.size() || token.empty()) {
      ThrowInvalidArgument(prefix + "number " + std::to_string(n + 1) + " '" + token +
                           "' is not a number");
    }
    if (!std::isfinite(v)) {
      ThrowInvalidArgument(prefix + "number " + std::to_string(n + 1) + " '" + token +
                           "' is not finite");
    }
    m(n / 4, n % 4) = v;
    ++n;
  }
  if (n == 0) {
    ThrowInvalidArgument("matrix file '" + name_for_messages +
                         "' is empty; expected 16 numbers (4x4 row-major)");
  }
  if (n < 16) {
    ThrowInvalidArgument(prefix + "expected 16 numbers (4x4 row-major), read " + std::to_string(n));
  }
  return m;
}

Eigen::Matrix4d ReadMatrix4(const std::string& path) {
  const std::vector<uint8_t> bytes = internal::ReadFileBytes(path, "matrix file");
  return ParseMatrix4(bytes.data(), bytes.size(), path);
}

}  // namespace vkslam
