#include "vkslam/host/io/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <sstream>
#include <vector>

#include "vkslam/engine/error.h"

namespace vkslam {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& step, int error) {
  throw Error(Error::Category::kIo,
              "cannot write '" + path + "': " + step + " failed (" + std::strerror(error) + ")");
}

// A unique temporary beside `path`: mkstemp's pattern in the same folder.
struct Temporary {
  std::string name;
  int fd = -1;
  explicit Temporary(const std::string& path) {
    std::vector<char> pattern(path.begin(), path.end());
    const char suffix[] = ".tmp-XXXXXX";
    pattern.insert(pattern.end(), suffix, suffix + sizeof(suffix));  // with the terminating 0
    fd = mkstemp(pattern.data());
    if (fd < 0) Fail(path, "creating a temporary file beside it", errno);
    name = pattern.data();
    // mkstemp creates 0600; the result gets the mode a plain fopen would have given it.
    const mode_t mask = umask(0);
    umask(mask);
    if (fchmod(fd, 0666 & ~mask) != 0) Fail(path, "setting the temporary file's mode", errno);
  }
  ~Temporary() {
    if (fd >= 0) close(fd);
    if (!name.empty()) unlink(name.c_str());  // no-op after a successful rename
  }
  // Renames over `path`; the temporary no longer exists afterwards.
  void Commit(const std::string& path) {
    if (std::rename(name.c_str(), path.c_str()) != 0)
      Fail(path, "renaming the temporary file", errno);
    name.clear();
  }
};

// Runs `write` on `file`, then flushes and closes it; throws naming the first step that failed.
void WriteAndClose(const std::string& path, std::FILE* file,
                   const std::function<void(std::FILE*)>& write) {
  errno = 0;
  try {
    write(file);
  } catch (...) {
    std::fclose(file);
    throw;
  }
  if (std::ferror(file) != 0) {
    const int error = errno != 0 ? errno : EIO;
    std::fclose(file);
    Fail(path, "writing", error);
  }
  if (std::fflush(file) != 0) {
    const int error = errno;
    std::fclose(file);
    Fail(path, "writing", error);
  }
  if (std::fclose(file) != 0) Fail(path, "closing", errno);
}

}  // namespace

void WriteFileAtomicallyC(const std::string& path, const std::function<void(std::FILE*)>& write) {
  // A device or pipe (/dev/stdout, /dev/null, a FIFO) cannot be replaced by a rename: written
  // in place, with the same checks.
  struct stat existing;
  if (stat(path.c_str(), &existing) == 0 && !S_ISREG(existing.st_mode)) {
    if (S_ISDIR(existing.st_mode)) Fail(path, "opening", EISDIR);
    std::FILE* file = std::fopen(path.c_str(), "wb");
    if (file == nullptr) Fail(path, "opening", errno);
    WriteAndClose(path, file, write);
    return;
  }
  Temporary temporary(path);
  std::FILE* file = fdopen(temporary.fd, "wb");
  if (file == nullptr) Fail(path, "opening the temporary file", errno);
  temporary.fd = -1;  // owned by `file` from here
  WriteAndClose(path, file, write);
  temporary.Commit(path);
}

void WriteFileAtomically(const std::string& path, const void* data, size_t size) {
  WriteFileAtomicallyC(path, [&](std::FILE* file) {
    if (size > 0 && std::fwrite(data, 1, size, file) != size && errno == 0) errno = EIO;
  });
}

void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write) {
  // Formatted output is built in memory (outputs here are at most tens of MB), then written as
  // bytes, so every system error is seen by the C path's checks.
  std::ostringstream text;
  write(text);
  if (!text) throw Error(Error::Category::kIo, "cannot write '" + path + "': formatting failed");
  const std::string bytes = text.str();
  WriteFileAtomically(path, bytes.data(), bytes.size());
}

}  // namespace vkslam
