#include "json_file.h"

#include "vkslam/engine/error.h"
#include "vkslam/host/io/atomic_file.h"

namespace vkslam {
namespace tools {

void WriteJsonFile(const std::string& path, const nlohmann::ordered_json& json,
                   const std::string& option) {
  try {
    WriteFileAtomically(path, [&](std::ostream& file) { file << json.dump(2) << "\n"; });
  } catch (const Error& e) {
    throw Error(e.category(), std::string(e.what()) + " (" + option + ")");
  }
}

}  // namespace tools
}  // namespace vkslam
