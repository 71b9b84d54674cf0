#include "cli_checks.h"

#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <sstream>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace tools {
namespace {

std::string ValueText(double value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

// The path with links and "." / ".." resolved as far as it exists.
std::string Canonical(const std::string& path) {
  std::error_code error;
  const std::filesystem::path p = std::filesystem::weakly_canonical(path, error);
  return error ? path : p.string();
}

// Same file: same canonical path, or (hard links) same device and inode.
bool SameFile(const std::string& a, const std::string& b) {
  if (Canonical(a) == Canonical(b)) return true;
  struct stat sa, sb;
  return stat(a.c_str(), &sa) == 0 && stat(b.c_str(), &sb) == 0 && S_ISREG(sa.st_mode) &&
         sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

}  // namespace

std::string MessageOf(const Error& error) {
  const std::string what = error.what();
  const std::string prefix = std::string("vkslam (") + CategoryName(error.category()) + "): ";
  return what.compare(0, prefix.size(), prefix) == 0 ? what.substr(prefix.size()) : what;
}

void RequireFlag(bool ok, const std::string& flag, double value, const std::string& rule) {
  if (!ok) ThrowInvalidArgument(flag + " = " + ValueText(value) + " " + rule);
}

PinholeIntrinsics ParseIntrinsicsFlag(const std::string& text, const PinholeIntrinsics& fallback) {
  if (text.empty()) return fallback;
  int fields = 1;
  bool empty_field = text.front() == ',' || text.back() == ',';
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] != ',') continue;
    ++fields;
    empty_field = empty_field || (i + 1 < text.size() && text[i + 1] == ',');
  }
  if (fields != 4 || empty_field) {
    ThrowInvalidArgument("--intrinsics '" + text +
                         "' must be four comma-separated numbers fx,fy,cx,cy (pixels)");
  }
  const PinholeIntrinsics intrinsics = PinholeIntrinsics::Parse(text);
  intrinsics.Validate();
  return intrinsics;
}

void CheckInputIsNotDirectory(const std::string& path, const std::string& flag) {
  struct stat info;
  if (stat(path.c_str(), &info) == 0 && S_ISDIR(info.st_mode)) {
    ThrowInvalidArgument(flag + " '" + path + "' is a directory, not a file");
  }
}

OutputFiles::OutputFiles(std::vector<std::string> inputs) : inputs_(std::move(inputs)) {}

OutputFiles::~OutputFiles() {
  if (committed_) return;
  for (const std::string& path : new_outputs_) std::remove(path.c_str());
}

void OutputFiles::Add(const std::string& path, const std::string& flag) {
  if (path.empty()) return;
  const std::string where = flag + " '" + path + "'";
  struct stat info;
  const bool exists = stat(path.c_str(), &info) == 0;
  if (exists && S_ISDIR(info.st_mode)) ThrowInvalidArgument(where + " is a directory");
  std::string folder = std::filesystem::path(path).parent_path().string();
  if (folder.empty()) folder = ".";
  struct stat folder_info;
  if (stat(folder.c_str(), &folder_info) != 0 || !S_ISDIR(folder_info.st_mode)) {
    ThrowInvalidArgument(where + ": folder '" + folder + "' does not exist");
  }
  if (access(folder.c_str(), W_OK | X_OK) != 0 && !(exists && !S_ISREG(info.st_mode))) {
    ThrowInvalidArgument(where + ": folder '" + folder + "' is not writable");
  }
  for (const std::string& input : inputs_) {
    if (!input.empty() && SameFile(path, input)) {
      ThrowInvalidArgument(where + " is an input of this command ('" + input +
                           "'); refusing to overwrite it");
    }
  }
  for (const std::string& output : outputs_) {
    if (SameFile(path, output)) {
      ThrowInvalidArgument(where + " is also given for another output");
    }
  }
  outputs_.push_back(path);
  if (!exists) new_outputs_.push_back(path);
}

}  // namespace tools
}  // namespace vkslam
