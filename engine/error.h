// vkslam::Error — the one exception type the library throws.
//
// Every failure the caller can act on is reported as an Error with a category and a message
// that names the offending input, its value and the rule it broke. Nothing aborts the process.
#pragma once

#include <stdexcept>
#include <string>

namespace vkslam {

class Error : public std::runtime_error {
 public:
  enum class Category {
    kInvalidArgument,  // the caller passed something that breaks a documented rule
    kIo,               // a file could not be read or written
    kDevice,           // no usable Vulkan device, device lost, out of device memory
    kUnsupported,      // valid request the backend or device cannot do (e.g. too large)
  };

  Error(Category category, const std::string& message);

  Category category() const { return category_; }

 private:
  Category category_;
};

const char* CategoryName(Error::Category category);

// Throws Error (kInvalidArgument) with `message`: the one spelling of "the caller broke a
// documented rule" across the library.
[[noreturn]] void ThrowInvalidArgument(const std::string& message);

}  // namespace vkslam
