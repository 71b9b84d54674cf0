// Whole-file input for the readers of host/io (point clouds, PNG, TUM lists). Not installed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vkslam {
namespace internal {

// The bytes of `path`. `what` names the input in messages ("PLY file", "depth PNG"). Throws
// Error kIo: "cannot open <what> '<path>': <errno text>", "<what> '<path>' is a directory, not a
// file (Is a directory)"
// (a folder opens and reads as empty or EISDIR on Linux, which would hide the mistake), or
// "cannot read <what> '<path>': <errno text>".
std::vector<uint8_t> ReadFileBytes(const std::string& path, const std::string& what);

}  // namespace internal
}  // namespace vkslam
