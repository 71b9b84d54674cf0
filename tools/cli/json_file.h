// Writing a command's --json output.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace vkslam {
namespace tools {

// Writes `json` (indented) to `path` atomically (atomic_file.h); throws a kIo vkslam::Error
// naming the path, the system's reason and `option` (the command-line option that asked for the
// file) when it cannot be written.
void WriteJsonFile(const std::string& path, const nlohmann::ordered_json& json,
                   const std::string& option = "--json");

}  // namespace tools
}  // namespace vkslam
