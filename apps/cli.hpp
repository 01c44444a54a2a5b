#pragma once
// Argument parsing shared by the apps: --help prints and exits 0; a bad argument prints CLI11's
// one-line message and exits kBadInput, the status every app uses for bad input.
#include <CLI/CLI.hpp>

#include <optional>

namespace prenav::apps {

inline constexpr int kBadInput = 2;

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

}  // namespace prenav::apps
