#include <prenav/io/atomic_file.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace prenav::io {

AtomicFile::AtomicFile(std::string path)
    : path_(std::move(path)), tmp_(path_ + ".tmp." + std::to_string(::getpid())) {
  f_ = std::fopen(tmp_.c_str(), "wb");
  if (f_ == nullptr) {
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  }
}

AtomicFile::~AtomicFile() { abandon(); }

void AtomicFile::abandon() noexcept {
  if (f_ == nullptr) return;
  std::fclose(f_);
  f_ = nullptr;
  std::remove(tmp_.c_str());
}

void AtomicFile::fail(const char* what, int error) {
  abandon();
  throw std::runtime_error(std::string(what) + " " + path_ + ": " + std::strerror(error));
}

void AtomicFile::write(std::string_view text) {
  if (f_ == nullptr) throw std::logic_error("AtomicFile::write after commit: " + path_);
  if (std::fwrite(text.data(), 1, text.size(), f_) != text.size()) fail("error writing", errno);
}

void AtomicFile::flush() {
  if (f_ != nullptr && std::fflush(f_) != 0) fail("error writing", errno);
}

void AtomicFile::commit() {
  if (f_ == nullptr) throw std::logic_error("AtomicFile::commit twice: " + path_);
  if (std::fflush(f_) != 0 || ::fsync(::fileno(f_)) != 0) fail("error writing", errno);
  std::FILE* f = f_;
  f_ = nullptr;
  if (std::fclose(f) != 0) {
    const int e = errno;
    std::remove(tmp_.c_str());
    throw std::runtime_error("error writing " + path_ + ": " + std::strerror(e));
  }
  if (std::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp_.c_str());
    throw std::runtime_error("cannot replace " + path_ + ": " + std::strerror(e));
  }
}

void write_file_atomically(const std::string& path, const std::string& contents) {
  AtomicFile f(path);
  f.write(contents);
  f.commit();
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace prenav::io
