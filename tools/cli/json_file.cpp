#include "json_file.h"

#include <fstream>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace tools {

void WriteJsonFile(const std::string& path, const nlohmann::ordered_json& json,
                   const std::string& option) {
  std::ofstream file(path);
  if (!file) throw Error(Error::Category::kIo, "cannot open '" + path + "' for writing (" + option + ")");
  file << json.dump(2) << "\n";
  file.close();
  if (!file) throw Error(Error::Category::kIo, "writing '" + path + "' failed (" + option + ")");
}

}  // namespace tools
}  // namespace vkslam
