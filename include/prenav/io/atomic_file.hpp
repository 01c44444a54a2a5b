#pragma once
// Result files are replaced whole: the new contents go to a temporary file in the same folder,
// which is renamed over the old one only once completely written. A reader sees the old file
// or the new one, never a part; a failed write (a full disk, an unwritable folder, a bad
// value caught while formatting) leaves the old file as it was.
#include <string>

namespace prenav::io {

/// Write `contents` to `path` atomically (see above). std::runtime_error naming the path and
/// the system's reason when it cannot; the temporary file is removed then.
void write_file_atomically(const std::string& path, const std::string& contents);

/// The whole file as a string; std::runtime_error naming the path when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace prenav::io
