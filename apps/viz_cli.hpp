#pragma once
// The display options prenav_replay and prenav_sim share (--overlay, --overlay-png,
// --overlay-fps, --mcap, --mcap-python), their checks before any work, and the MCAP step.
// The MCAP file is written by scripts/write_mcap.py with the Python `mcap` library, in the venv
// scripts/make-viz-venv.sh makes (.venv-viz/ at the source root, or $PRENAV_VIZ_PYTHON).
#include <prenav/viz/visualiser.hpp>

#include <CLI/CLI.hpp>
#include <fmt/core.h>

#include "cli.hpp"
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>

namespace prenav::apps {

struct VizCli {
  viz::VizOptions options;
  std::string python;  // the interpreter with `mcap` (default below)
  std::string script = std::string(PRENAV_SOURCE_DIR) + "/scripts/write_mcap.py";
};

inline std::string shell_quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline void add_viz_options(CLI::App& app, VizCli& v) {
  app.add_option("--overlay", v.options.overlay_dir,
                 "write DIR/overlay.mp4: every frame with the model's edges at the prior and the "
                 "fitted pose, the down-weighted pixels and a status line (off by default)");
  app.add_flag("--overlay-png", v.options.overlay_pngs,
               "--overlay: also one PNG per frame (DIR/frame_NNNNNN.png)");
  app.add_option("--overlay-fps", v.options.overlay_fps, "--overlay: video frames per second (4)")
      ->check(positive_number());
  app.add_option("--mcap", v.options.mcap_path,
                 "write an MCAP file (Foxglove schemas): frames, overlay, poses with covariance, "
                 "transforms, the tanker's mesh, per-frame status, the summary");
  app.add_option("--mcap-python", v.python,
                 "the Python with the `mcap` package (default: $PRENAV_VIZ_PYTHON, else "
                 ".venv-viz/bin/python of the source tree: scripts/make-viz-venv.sh)");
}

/// Checks before any work: the folders can be written, the MCAP writer can run. A message
/// naming the option when not (a bad argument).
inline std::optional<std::string> check_viz(VizCli& v) {
  namespace fs = std::filesystem;
  if (!v.options.overlay_dir.empty()) {
    if (auto why = prepare_output_folder("--overlay", v.options.overlay_dir)) return why;
  }
  if (v.options.mcap_path.empty()) return std::nullopt;
  const fs::path parent = fs::absolute(v.options.mcap_path).parent_path();
  if (auto why = prepare_output_folder("--mcap", parent)) return why;
  if (fs::is_directory(v.options.mcap_path)) {
    return fmt::format("--mcap: '{}' is a folder; give a file name", v.options.mcap_path);
  }
  if (v.python.empty()) {
    const char* env = std::getenv("PRENAV_VIZ_PYTHON");
    v.python = env != nullptr && *env != '\0'
                   ? std::string(env)
                   : std::string(PRENAV_SOURCE_DIR) + "/.venv-viz/bin/python";
  }
  if (!fs::exists(v.script)) return fmt::format("--mcap: no MCAP script at {}", v.script);
  const std::string probe = shell_quoted(v.python) + " -c 'import mcap' >/dev/null 2>&1";
  if (std::system(probe.c_str()) != 0) {
    return fmt::format(
        "--mcap: '{}' cannot import the Python package mcap (run scripts/make-viz-venv.sh, or "
        "name a Python that has it with --mcap-python or PRENAV_VIZ_PYTHON)",
        v.python);
  }
  return std::nullopt;
}

/// Turns the bundle into the MCAP file (written to a temporary and renamed by the script);
/// the bundle is removed when it worked. False (said on stderr) when it did not.
inline bool write_mcap(const char* app, const VizCli& v, const std::string& summary_json) {
  const std::string bundle = viz::mcap_bundle_dir(v.options.mcap_path);
  const std::string cmd = shell_quoted(v.python) + " " + shell_quoted(v.script) + " " +
                          shell_quoted(bundle) + " --summary " + shell_quoted(summary_json) +
                          " --out " + shell_quoted(v.options.mcap_path);
  if (std::system(cmd.c_str()) != 0) {
    fmt::print(stderr, "{}: writing the MCAP file failed ({}); its input is kept in {}\n", app, cmd,
               bundle);
    return false;
  }
  std::error_code ec;
  std::filesystem::remove_all(bundle, ec);
  return true;
}

}  // namespace prenav::apps
