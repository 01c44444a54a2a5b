// libFuzzer target: the dataset CSV readers (io::load_dataset) on arbitrary file contents.
//
// Input layout: byte 0 selects the files and the policy (bit 0: an initial_state.yaml,
// bit 1: a camera, bit 2: ground truth, bit 3: BadInputPolicy::kSkip instead of kFail); the
// rest is split at lines "%%" into imu0/data.csv, cam0/data.csv and the wing and lead truth
// CSVs. The sensor descriptions are fixed and valid (the YAML readers are config_fuzz's job).
//
// Contract checked: load_dataset returns or throws io::DatasetError; what it returns holds
// strictly increasing, finite records. Anything else - a crash, a sanitizer report, another
// exception escaping (std::terminate -> abort), a broken invariant (abort) - is a bug.
#include <prenav/io/dataset.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;

namespace {

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

std::vector<std::string> split_parts(const std::string& s) {
  std::vector<std::string> parts(1);
  std::size_t pos = 0;
  while (pos <= s.size()) {
    const std::size_t nl = s.find('\n', pos);
    const std::string line = s.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos);
    if (line == "%%" && parts.size() < 4) {
      parts.emplace_back();
    } else {
      parts.back() += line;
      if (nl != std::string::npos) parts.back() += '\n';
    }
    if (nl == std::string::npos) break;
    pos = nl + 1;
  }
  parts.resize(4);
  return parts;
}

const fs::path& root_dir() {
  static const fs::path root = [] {
    const char* tmp = std::getenv("TMPDIR");
    const fs::path r = fs::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
                       ("prenav_fuzz_dataset_" + std::to_string(::getpid()));
    return r;
  }();
  return root;
}

void check(bool ok) {
  if (!ok) std::abort();  // an invariant load_dataset documents was broken
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const unsigned flags = data[0];
  const std::vector<std::string> parts =
      split_parts(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
  const fs::path root = root_dir();
  std::error_code ec;
  fs::remove_all(root, ec);
  fs::create_directories(root / "imu0", ec);
  write(root / "imu0/sensor.yaml", "sensor_type: imu\nrate_hz: 100\n");
  write(root / "imu0/data.csv", parts[0]);
  if (flags & 1u) {
    write(root / "initial_state.yaml",
          "t_ns: 0\n"
          "wing: {C_b_e: [1, 0, 0, 0, 1, 0, 0, 0, 1], v_eb_e_m_per_s: [0, 0, 0],\n"
          "       p_eb_e_m: [6378137, 0, 0], accel_bias_m_per_s2: [0, 0, 0],\n"
          "       gyro_bias_rad_per_s: [0, 0, 0]}\n"
          "lead: {p_L_e_m: [6378137, 0, 30], v_L_L_m_per_s: [200, 0, 0], rpy_rad: [0, 0, 0]}\n");
  }
  if (flags & 2u) {
    fs::create_directories(root / "cam0/data", ec);
    write(root / "cam0/sensor.yaml",
          "rate_hz: 1\nresolution: [64, 48]\nintrinsics: [60, 60, 31.5, 23.5]\n"
          "T_BS: {rows: 4, cols: 4, data: [1, 0, 0, 5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}\n");
    write(root / "cam0/data/1.png", "");  // listed images must exist (decoded only later)
    write(root / "cam0/data.csv", parts[1]);
  }
  if (flags & 4u) {
    fs::create_directories(root / "state_groundtruth_estimate0", ec);
    fs::create_directories(root / "leader_groundtruth0", ec);
    write(root / "state_groundtruth_estimate0/data.csv", parts[2]);
    write(root / "leader_groundtruth0/data.csv", parts[3]);
  }
  prenav::io::DatasetOptions options;
  options.policy =
      (flags & 8u) ? prenav::io::BadInputPolicy::kSkip : prenav::io::BadInputPolicy::kFail;
  try {
    const prenav::io::Dataset d = prenav::io::load_dataset(root.string(), options);
    for (std::size_t i = 0; i < d.imu_records.size(); ++i) {
      const auto& r = d.imu_records[i];
      check(r.omega_ib_b.allFinite() && r.f_ib_b.allFinite());
      if (i > 0) check(r.t_ns > d.imu_records[i - 1].t_ns);
    }
    for (std::size_t i = 1; i < d.images.size(); ++i)
      check(d.images[i].t_ns > d.images[i - 1].t_ns);
    for (std::size_t i = 0; i < d.truth.size(); ++i) {
      check(d.truth[i].wing.nav.p_eb_e.allFinite() && d.truth[i].lead.nav.C_b_e.allFinite());
      if (i > 0) check(d.truth[i].t_ns > d.truth[i - 1].t_ns);
    }
  } catch (const prenav::io::DatasetError&) {
  }
  return 0;
}
