// Checks the subcommands make before any work: input and output paths, flag values.
//
// Every error names the command-line flag (not the library field it feeds), the value and the
// rule, e.g. "--min-plane-pixels = -5 must be >= 3".
#pragma once

#include <string>
#include <vector>

#include "vkslam/engine/enum_names.h"
#include "vkslam/engine/error.h"
#include "vkslam/kernels/core/camera.h"

namespace vkslam {
namespace tools {

// A flag's allowed words from the library's name table: "cpu, vulkan or auto".
template <typename E>
std::string Alternatives() {
  return internal::JoinAlternatives(EnumNameList<E>());
}

// An error's message without the "vkslam (<category>): " that what() starts with, for messages
// that quote it (warnings, "unavailable (...)").
std::string MessageOf(const Error& error);

// Throws Error (kInvalidArgument) "<flag> = <value> <rule>" unless `ok`.
void RequireFlag(bool ok, const std::string& flag, double value, const std::string& rule);

// `--intrinsics` text: exactly four comma-separated numbers "fx,fy,cx,cy" (no empty field, no
// trailing comma), then PinholeIntrinsics::Parse and Validate. Empty text gives `fallback`.
PinholeIntrinsics ParseIntrinsicsFlag(const std::string& text, const PinholeIntrinsics& fallback);

// An input file given by `flag` must not be a directory (readers would report it as an empty
// or malformed file). A missing file is left to the reader, whose message names it.
void CheckInputIsNotDirectory(const std::string& path, const std::string& flag);

// The outputs of one command. Add() checks each path before any work is done: its folder must
// exist, it must not be a directory, and it must be neither one of `inputs` (same file, also
// through links) nor another output. Files are written later (atomically, atomic_file.h); when
// the command fails before Commit(), the destructor removes every output that did not exist
// before the command, so a failure leaves no new output behind (existing ones are replaced
// only by complete files).
class OutputFiles {
 public:
  explicit OutputFiles(std::vector<std::string> inputs);
  ~OutputFiles();
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;

  // An empty path (output not requested) is ignored.
  void Add(const std::string& path, const std::string& flag);
  void Commit() { committed_ = true; }

 private:
  std::vector<std::string> inputs_;
  std::vector<std::string> outputs_;
  std::vector<std::string> new_outputs_;
  bool committed_ = false;
};

}  // namespace tools
}  // namespace vkslam
