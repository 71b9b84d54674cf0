// Internal: the little SPIR-V reflection the engine needs to check a kernel's declared
// interface against its shader: which storage-buffer bindings exist and how large the
// push-constant block is.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace vkslam::engine {

struct ShaderInterface {
  std::vector<uint32_t> storage_buffer_bindings;  // set 0, sorted
  uint32_t push_constant_bytes = 0;               // 0 when the shader has none
  bool has_other_descriptor_sets = false;
};

// Throws Error (kDevice) on malformed SPIR-V.
ShaderInterface ReflectShader(const uint32_t* words, size_t word_count);

}  // namespace vkslam::engine
