#include "vkslam/engine/vulkan/spirv_reflect.h"

#include <algorithm>
#include <functional>
#include <map>

#include "vkslam/engine/error.h"

namespace vkslam::engine {
namespace {

// SPIR-V opcodes and enums used here (SPIR-V specification, section 3).
constexpr uint32_t kMagic = 0x07230203;
constexpr uint32_t kOpTypeInt = 21, kOpTypeFloat = 22, kOpTypeVector = 23, kOpTypeMatrix = 24,
                   kOpTypeArray = 28, kOpTypeStruct = 30, kOpTypePointer = 32,
                   kOpConstant = 43, kOpVariable = 59, kOpDecorate = 71,
                   kOpMemberDecorate = 72;
constexpr uint32_t kDecorationArrayStride = 6, kDecorationMatrixStride = 7,
                   kDecorationBinding = 33, kDecorationDescriptorSet = 34,
                   kDecorationOffset = 35;
constexpr uint32_t kStorageUniform = 2, kStoragePushConstant = 9, kStorageStorageBuffer = 12;

struct Type {
  uint32_t opcode = 0;
  std::vector<uint32_t> operands;
};

}  // namespace

ShaderInterface ReflectShader(const uint32_t* words, size_t word_count) {
  if (word_count < 5 || words[0] != kMagic) {
    throw Error(Error::Category::kDevice, "embedded shader is not SPIR-V (bad magic number)");
  }
  std::map<uint32_t, Type> types;
  std::map<uint32_t, uint32_t> constants, binding, set, array_stride;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> member_offset;
  std::vector<std::pair<uint32_t, uint32_t>> variables;  // (pointer type, id)
  std::map<uint32_t, uint32_t> variable_storage;
  for (size_t i = 5; i < word_count;) {
    const uint32_t count = words[i] >> 16, opcode = words[i] & 0xffff;
    if (count == 0 || i + count > word_count) {
      throw Error(Error::Category::kDevice, "embedded SPIR-V is truncated");
    }
    const uint32_t* op = words + i + 1;
    const uint32_t n = count - 1;
    switch (opcode) {
      case kOpTypeInt: case kOpTypeFloat: case kOpTypeVector: case kOpTypeMatrix:
      case kOpTypeArray: case kOpTypeStruct: case kOpTypePointer:
        types[op[0]] = Type{opcode, std::vector<uint32_t>(op + 1, op + n)};
        break;
      case kOpConstant:
        if (n >= 3) constants[op[1]] = op[2];
        break;
      case kOpVariable:
        variables.emplace_back(op[0], op[1]);
        variable_storage[op[1]] = op[2];
        break;
      case kOpDecorate:
        if (n >= 3 && op[1] == kDecorationBinding) binding[op[0]] = op[2];
        if (n >= 3 && op[1] == kDecorationDescriptorSet) set[op[0]] = op[2];
        if (n >= 3 && op[1] == kDecorationArrayStride) array_stride[op[0]] = op[2];
        break;
      case kOpMemberDecorate:
        if (n >= 4 && op[2] == kDecorationOffset) member_offset[{op[0], op[1]}] = op[3];
        break;
      default: break;
    }
    i += count;
  }

  // Size of a type as laid out in a push-constant block (explicit offsets and strides).
  std::function<uint32_t(uint32_t)> size_of = [&](uint32_t id) -> uint32_t {
    const Type& t = types.at(id);
    switch (t.opcode) {
      case kOpTypeInt: case kOpTypeFloat: return t.operands.at(0) / 8;
      case kOpTypeVector: return size_of(t.operands.at(0)) * t.operands.at(1);
      case kOpTypeMatrix: return size_of(t.operands.at(0)) * t.operands.at(1);
      case kOpTypeArray: {
        const uint32_t stride = array_stride.count(id) ? array_stride[id] : size_of(t.operands[0]);
        return stride * constants.at(t.operands.at(1));
      }
      case kOpTypeStruct: {
        uint32_t end = 0;
        for (uint32_t m = 0; m < t.operands.size(); ++m) {
          auto off = member_offset.find({id, m});
          const uint32_t start = off != member_offset.end() ? off->second : end;
          end = std::max(end, start + size_of(t.operands[m]));
        }
        return end;
      }
      default:
        throw Error(Error::Category::kDevice, "unsupported type in push-constant block");
    }
  };

  ShaderInterface out;
  for (const auto& [pointer_type, id] : variables) {
    const uint32_t storage = variable_storage[id];
    if (storage == kStoragePushConstant) {
      out.push_constant_bytes = size_of(types.at(pointer_type).operands.at(1));
    } else if (storage == kStorageStorageBuffer || storage == kStorageUniform) {
      if (set.count(id) && set[id] != 0) out.has_other_descriptor_sets = true;
      if (binding.count(id)) out.storage_buffer_bindings.push_back(binding[id]);
    }
  }
  std::sort(out.storage_buffer_bindings.begin(), out.storage_buffer_bindings.end());
  return out;
}

}  // namespace vkslam::engine
