#pragma once
// Result files are replaced whole: the new contents go to a temporary file in the same folder,
// which is renamed over the old one only once completely written. A reader sees the old file
// or the new one, never a part; a failed write (a full disk, an unwritable folder, a bad
// value caught while formatting) leaves the old file as it was.
#include <cstdio>
#include <string>
#include <string_view>

namespace prenav::io {

/// Write `contents` to `path` atomically (see above). std::runtime_error naming the path and
/// the system's reason when it cannot; the temporary file is removed then.
void write_file_atomically(const std::string& path, const std::string& contents);

/// The same for a file written piece by piece (a stream of lines, a dataset's CSV): the pieces
/// go to `path`.tmp.<pid> as they come, every write checked; commit() renames it over `path`.
/// Destroyed or abandon()ed without commit(), the temporary is removed and `path` is as it
/// was. std::runtime_error naming `path` and the system's reason for any failure.
class AtomicFile {
 public:
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(std::string_view text);
  /// To the temporary (a process that dies keeps what it wrote there; `path` is untouched).
  void flush();
  /// Flush, sync, close and rename over `path`. Once only; a failure removes the temporary.
  void commit();
  /// Remove the temporary; `path` stays as it was.
  void abandon() noexcept;
  bool open() const { return f_ != nullptr; }
  const std::string& path() const { return path_; }

 private:
  [[noreturn]] void fail(const char* what, int error);
  std::string path_, tmp_;
  std::FILE* f_ = nullptr;
};

/// The whole file as a string; std::runtime_error naming the path when it cannot be read.
std::string read_file(const std::string& path);

}  // namespace prenav::io
