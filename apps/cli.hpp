#pragma once
// Argument parsing shared by the apps: --help prints and exits 0; a bad argument prints CLI11's
// one-line message and exits kBadInput, the status every app uses for bad input.
#include <prenav/io/config.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <cstdlib>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace prenav::apps {

inline constexpr int kBadInput = 2;

/// A command-line argument that cannot be used (an output path that cannot be created): the
/// message names the argument; the app exits kBadInput.
class BadArgument : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where the apps look for presets and referenced configs, in order: $PRENAV_CONFIG_DIR, the
/// source tree's config/, the installed one.
inline std::vector<std::string> config_dirs() {
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("PRENAV_CONFIG_DIR"); env != nullptr && *env != '\0') {
    dirs.emplace_back(env);
  }
  dirs.emplace_back(std::string(PRENAV_SOURCE_DIR) + "/config");
  dirs.emplace_back(PRENAV_CONFIG_INSTALL_DIR);
  return dirs;
}

/// Parse argv into `app`. Empty: go on; otherwise the status main() returns.
inline std::optional<int> parse_arguments(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kBadInput;
  }
  return std::nullopt;
}

/// The configuration `read()` returns, or nothing after printing "app: why" on stderr: a
/// ConfigError names its file, line and key itself; any other failure is prefixed with `path`.
/// Either is bad input (kBadInput) for the caller.
template <typename Read>
auto read_config(const char* app, const std::string& path, Read&& read)
    -> std::optional<decltype(read())> {
  try {
    return std::forward<Read>(read)();
  } catch (const io::ConfigError& e) {
    fmt::print(stderr, "{}: {}\n", app, e.what());
  } catch (const std::exception& e) {
    fmt::print(stderr, "{}: {}: {}\n", app, path, e.what());
  }
  return std::nullopt;
}

}  // namespace prenav::apps
