#pragma once
// Argument parsing shared by the apps: --help prints and exits 0; a bad argument prints CLI11's
// one-line message and exits kBadInput, the status every app uses for bad input.
#include <prenav/io/config.hpp>
#include <prenav/io/data_paths.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <utility>
#include <vector>

namespace prenav::apps {

inline constexpr int kBadInput = 2;

// Set by SIGINT / SIGTERM once std::signal installs on_signal (a lock-free atomic is
// async-signal-safe): prenav_sim stops starting runs and abandons those in flight,
// prenav_replay stops before its next IMU sample; both write what they computed and exit
// 128 + the signal.
inline std::atomic<bool> g_interrupted{false};
inline volatile std::sig_atomic_t g_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free);

inline const char* signal_name() {
  return g_signal == SIGINT ? "SIGINT" : (g_signal == SIGTERM ? "SIGTERM" : "signal");
}

}  // namespace prenav::apps

extern "C" inline void prenav_apps_on_signal(int signo) {
  prenav::apps::g_signal = signo;
  prenav::apps::g_interrupted.store(true);
}

namespace prenav::apps {

/// A command-line argument that cannot be used (an output path that cannot be created): the
/// message names the argument; the app exits kBadInput.
class BadArgument : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where the apps look for presets and referenced configs (io::config_dirs): $PRENAV_CONFIG_DIR,
/// the installed tree's config/, the source tree's, the configured install prefix's.
inline std::vector<std::string> config_dirs() { return io::config_dirs(); }

/// Argument checks that say what is allowed ("--runs: must be a positive integer, got 0"),
/// where CLI11's own ranges print their bounds as 309-digit numbers.
namespace detail {
inline CLI::Validator integer_at_least(long long lowest, const char* what) {
  return CLI::Validator(
      [lowest, what](std::string& text) -> std::string {
        std::size_t used = 0;
        long long v = 0;
        try {
          v = std::stoll(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != text.size() || v < lowest || v > 1000000000LL) {
          return fmt::format("must be {} (at most 1e9), got '{}'", what, text);
        }
        return {};
      },
      what);
}
inline CLI::Validator number_above(double lowest, bool inclusive, const char* what) {
  return CLI::Validator(
      [=](std::string& text) -> std::string {
        std::size_t used = 0;
        double v = 0.0;
        try {
          v = std::stod(text, &used);
        } catch (const std::exception&) {
          used = 0;
        }
        if (used == 0 || used != text.size() || !std::isfinite(v) ||
            (inclusive ? v < lowest : v <= lowest)) {
          return fmt::format("must be {}, got '{}'", what, text);
        }
        return {};
      },
      what);
}
}  // namespace detail
inline CLI::Validator positive_integer() {
  return detail::integer_at_least(1, "a positive integer");
}
inline CLI::Validator nonnegative_integer() {
  return detail::integer_at_least(0, "an integer >= 0");
}
inline CLI::Validator positive_number() {
  return detail::number_above(0.0, false, "a finite number > 0");
}
inline CLI::Validator nonnegative_number() {
  return detail::number_above(0.0, true, "a finite number >= 0");
}

/// Parse argv into `app`. Empty: go on; otherwise the status main() returns. A bad argument
/// is one line, "program: what (see --help)", and kBadInput.
inline std::optional<int> parse_arguments(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string program = argc > 0 ? argv[0] : "prenav";
    if (const auto slash = program.rfind('/'); slash != std::string::npos) {
      program = program.substr(slash + 1);
    }
    fmt::print(stderr, "{}: {} (see --help)\n", program, e.what());
    return kBadInput;
  }
  return std::nullopt;
}

/// Make an output folder (and its parents) named by `option` and check that a file can be
/// created in it: empty when it can, else "OPTION: cannot create the folder 'F': why" or
/// "OPTION: cannot write in the folder 'F': why" (a file in the way, /sys, /proc, a read-only
/// file system). The apps check their outputs with it before any run: a bad argument.
inline std::optional<std::string> prepare_output_folder(const char* option,
                                                        const std::filesystem::path& folder) {
  std::error_code ec;
  std::filesystem::create_directories(folder, ec);
  if (ec || !std::filesystem::is_directory(folder)) {
    return fmt::format("{}: cannot create the folder '{}': {}", option, folder.string(),
                       ec ? ec.message() : "a file of that name is in the way");
  }
  const std::string probe =
      (folder / (".prenav_write_test." + std::to_string(::getpid()))).string();
  std::FILE* f = std::fopen(probe.c_str(), "w");
  if (f == nullptr) {
    return fmt::format("{}: cannot write in the folder '{}': {}", option, folder.string(),
                       std::strerror(errno));
  }
  std::fclose(f);
  std::remove(probe.c_str());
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
