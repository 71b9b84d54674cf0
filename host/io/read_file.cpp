#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include "vkslam/engine/error.h"
#include "vkslam/host/io/read_file_internal.h"

namespace vkslam {
namespace internal {
namespace {

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};

}  // namespace

std::vector<uint8_t> ReadFileBytes(const std::string& path, const std::string& what) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "rb"));
  if (file == nullptr) {
    throw Error(Error::Category::kIo,
                "cannot open " + what + " '" + path + "': " + std::strerror(errno));
  }
  struct stat status;
  if (fstat(fileno(file.get()), &status) == 0 && S_ISDIR(status.st_mode)) {
    throw Error(Error::Category::kIo, what + " '" + path + "' is a directory, not a file (" +
                                          std::strerror(EISDIR) + ")");
  }
  std::vector<uint8_t> bytes;
  constexpr size_t kChunk = size_t(1) << 20;
  while (true) {
    const size_t old_size = bytes.size();
    bytes.resize(old_size + kChunk);
    errno = 0;
    const size_t got = std::fread(bytes.data() + old_size, 1, kChunk, file.get());
    bytes.resize(old_size + got);
    if (got == kChunk) continue;
    if (std::ferror(file.get())) {
      const int error = errno;
      throw Error(Error::Category::kIo, "cannot read " + what + " '" + path +
                                            "': " + std::strerror(error != 0 ? error : EIO));
    }
    break;
  }
  return bytes;
}

}  // namespace internal
}  // namespace vkslam
