// 4x4 matrix files.
//
// A matrix file holds 16 numbers separated by white space (line breaks as the user likes),
// read row-major: m(0,0) m(0,1) ... m(3,3). Anything else (fewer or more than 16 tokens, a token
// that is not a number, a non-finite value) is a kInvalidArgument Error naming the file, the
// token's position and the rule; an unreadable file, a directory or an empty file are errors
// naming the path.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>

namespace vkslam {

// Parses a matrix file's bytes (need not be 0-terminated). `name_for_messages` names the input
// in errors, e.g. the file's path.
Eigen::Matrix4d ParseMatrix4(const uint8_t* data, size_t size,
                             const std::string& name_for_messages);

// Reads and parses the matrix file at `path`.
Eigen::Matrix4d ReadMatrix4(const std::string& path);

}  // namespace vkslam
