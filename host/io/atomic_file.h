// Atomic file output: every writer of the library and the CLI goes through these, so a failed
// write never leaves a half-written file and never destroys the file that was there before.
//
// The content goes to a temporary file beside `path` (same folder, so the final rename stays on
// one file system), is flushed and closed, and every step's status is checked; only then is the
// temporary renamed over `path`. On any failure the temporary is removed, `path` is left exactly
// as it was, and Error (kIo) names `path`, the step that failed and the system's reason
// (strerror), e.g. "No space left on device".
#pragma once

#include <cstdio>
#include <functional>
#include <ostream>
#include <string>

namespace vkslam {

// `write` fills the stream; a stream left in a failed state fails the write.
void WriteFileAtomically(const std::string& path, const std::function<void(std::ostream&)>& write);

// For C writers (libpng, fwrite loops): `write` fills the FILE*; ferror or a failed fclose
// fails the write. An exception thrown by `write` removes the temporary and propagates.
void WriteFileAtomicallyC(const std::string& path, const std::function<void(std::FILE*)>& write);

// Bytes already in memory.
void WriteFileAtomically(const std::string& path, const void* data, size_t size);

}  // namespace vkslam
