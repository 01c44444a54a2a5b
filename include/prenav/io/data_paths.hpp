#pragma once
// Where this copy of prenav finds its data (share/prenav/{config,shaders,assets}): beside the
// binary that holds the library's code, so that an installed tree still works after it is
// moved (`cmake --install build --prefix P`, a Python wheel in any venv). The binary is found
// with dladdr(): the shared library P/lib/libprenav.so, or the program or Python extension a
// static copy is linked into.
#include <string>
#include <vector>

namespace prenav::io {

/// The share/prenav folders of the tree this code was loaded from that exist, in order:
/// <binary dir>/../share/prenav (an installed prefix: lib/ or bin/) and <binary dir>/share/prenav
/// (the Python package's layout), for the binary holding the library's code and then the
/// running program (/proc/self/exe). In the build tree: build/share/prenav (the shaders' copy).
std::vector<std::string> installed_data_dirs();

/// Folders searched for presets (imu/<name>.yaml) and referenced configs, in order:
/// $PRENAV_CONFIG_DIR (when set and not empty), each installed_data_dirs()/config, the source
/// tree's config/ (the build tree), the configured install prefix's. Folders that do not exist
/// are left out, but for $PRENAV_CONFIG_DIR (a user's setting is reported when it is wrong).
std::vector<std::string> config_dirs();

/// The same for the shaders, after `explicit_dir` when not empty: $PRENAV_SHADER_DIR, each
/// installed_data_dirs()/shaders, the configured install prefix's, the build tree's copy.
std::vector<std::string> shader_dirs(const std::string& explicit_dir);

}  // namespace prenav::io
