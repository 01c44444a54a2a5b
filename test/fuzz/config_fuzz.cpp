// libFuzzer target: arbitrary text through io::ConfigNode and every YAML reader of prenav.
//
// Contract checked: on any input, a reader returns or throws io::ConfigError (which names
// file:line and the key path). Anything else - a crash, a sanitizer report, a hang, or any
// other exception escaping (std::terminate -> abort) - is a bug the fuzzer reports.
//
// Readers that load files (sim::read_scenario, the model sidecar) get the input through a
// temporary file; the model sidecar's model is not imported (render::load_model would parse
// a mesh with assimp per input, which is not what this target tests).
#include <prenav/dynamics/config.hpp>
#include <prenav/filter/config.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/io/config.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/camera.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/vision/metrics.hpp>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <unistd.h>

namespace {

using prenav::io::ConfigError;
using prenav::io::ConfigNode;

const std::vector<std::string> kConfigDirs{PRENAV_SOURCE_DIR "/config"};

// Runs `read` on a fresh parse of `text` (readers mark keys as used; a fresh root keeps the
// readers independent). ConfigError is the documented outcome for bad input.
void with_root(const std::string& text, const std::function<void(const ConfigNode&)>& read) {
  try {
    const ConfigNode root = ConfigNode::load_string(text, "fuzz.yaml");
    read(root);
  } catch (const ConfigError&) {
  }
}

// The same through a named child mapping, as the project's files hold them.
void with_child(const std::string& text, const char* key,
                const std::function<void(const ConfigNode&)>& read) {
  with_root(text, [&](const ConfigNode& root) {
    if (root.has(key)) read(root.child(key));
  });
}

std::string temp_file() {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/prenav_fuzz_config_" +
         std::to_string(::getpid()) + ".yaml";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);

  // The loader, and the generic getters with finish() (keys(), suggestions).
  with_root(text, [](const ConfigNode& root) {
    for (const std::string& k : root.keys()) {
      if (root.has(k)) (void)root.line();
    }
    root.finish();
  });
  with_root(text, [](const ConfigNode& root) { (void)prenav::ins::imu_model_from_config(root); });
  with_child(text, "filter",
             [](const ConfigNode& n) { (void)prenav::filter::load_filter_config(n, kConfigDirs); });
  with_child(text, "integrity",
             [](const ConfigNode& n) { (void)prenav::filter::load_integrity_config(n); });
  with_child(text, "camera",
             [](const ConfigNode& n) { (void)prenav::render::CameraIntrinsics::from_config(n); });
  with_root(text, [](const ConfigNode& root) {
    if (root.has("camera")) (void)prenav::render::RendererConfig::from_config(root);
  });
  with_child(text, "metric",
             [](const ConfigNode& n) { (void)prenav::vision::MetricConfig::from_config(n); });
  with_child(text, "update",
             [](const ConfigNode& n) { (void)prenav::update::UpdateConfig::from_config(n); });
  with_child(text, "trajectory",
             [](const ConfigNode& n) { (void)prenav::dynamics::read_level_flight_config(n); });
  with_child(text, "formation",
             [](const ConfigNode& n) { (void)prenav::dynamics::read_formation_config(n); });

  // A whole scenario file (only when it looks like one: writing a file per input is slow).
  if (text.find("scenario") != std::string::npos) {
    static const std::string path = temp_file();
    {
      std::ofstream out(path, std::ios::binary | std::ios::trunc);
      out << text;
    }
    try {
      (void)prenav::sim::read_scenario(path, kConfigDirs);
    } catch (const ConfigError&) {
    }
  }
  return 0;
}
