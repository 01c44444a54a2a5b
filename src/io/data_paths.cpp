#include <prenav/io/data_paths.hpp>

#include <cstdlib>
#include <dlfcn.h>
#include <filesystem>
#include <system_error>

namespace prenav::io {
namespace fs = std::filesystem;

namespace {

std::string env_or_empty(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr ? std::string(v) : std::string();
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

void add_unique(std::vector<std::string>& out, const fs::path& p) {
  std::error_code ec;
  fs::path norm = fs::weakly_canonical(p, ec);
  if (ec) norm = p.lexically_normal();
  const std::string s = norm.string();
  for (const auto& o : out) {
    if (o == s) return;
  }
  out.push_back(s);
}

}  // namespace

std::vector<std::string> installed_data_dirs() {
  std::vector<fs::path> binaries;
  Dl_info info{};
  // Any function of the library names the binary its code was loaded from.
  if (dladdr(reinterpret_cast<void*>(&installed_data_dirs), &info) != 0 &&
      info.dli_fname != nullptr && info.dli_fname[0] == '/') {  // the program: a relative name
    binaries.emplace_back(info.dli_fname);
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) binaries.push_back(exe);
  std::vector<std::string> dirs;
  for (const auto& b : binaries) {
    const fs::path dir = b.parent_path();
    for (const fs::path& root : {dir / ".." / "share" / "prenav", dir / "share" / "prenav"}) {
      if (is_dir(root)) add_unique(dirs, root);
    }
  }
  return dirs;
}

std::vector<std::string> config_dirs() {
  std::vector<std::string> dirs;
  if (const std::string env = env_or_empty("PRENAV_CONFIG_DIR"); !env.empty()) {
    dirs.push_back(env);
  }
  for (const auto& root : installed_data_dirs()) {
    if (is_dir(fs::path(root) / "config")) add_unique(dirs, fs::path(root) / "config");
  }
  for (const char* d : {PRENAV_CONFIG_SOURCE_DIR, PRENAV_CONFIG_INSTALL_DIR}) {
    if (is_dir(d)) add_unique(dirs, d);
  }
  return dirs;
}

std::vector<std::string> shader_dirs(const std::string& explicit_dir) {
  std::vector<std::string> dirs;
  if (!explicit_dir.empty()) dirs.push_back(explicit_dir);
  if (const std::string env = env_or_empty("PRENAV_SHADER_DIR"); !env.empty()) {
    dirs.push_back(env);
  }
  for (const auto& root : installed_data_dirs()) {
    if (is_dir(fs::path(root) / "shaders")) add_unique(dirs, fs::path(root) / "shaders");
  }
  for (const char* d : {PRENAV_SHADER_INSTALL_DIR, PRENAV_SHADER_BUILD_DIR}) {
    if (is_dir(d)) add_unique(dirs, d);
  }
  return dirs;
}

}  // namespace prenav::io
