#!/usr/bin/env bash
# The region-based peer (issue 23): M3T (DLR-RM/3DObjectTracking, Stoiber et al., region
# modality, CPU) and prenav's image update on the same recorded `_realistic` frames, frame for
# frame, from the same start poses; prints both latency medians and both error RMS in one
# table. Not in CI: it clones and builds M3T (minutes) in a scratch folder, which nothing of
# this repository keeps (nothing of M3T is committed).
#
#   scripts/peer-m3t.sh [SCRATCH]          (default SCRATCH: /tmp/prenav-peer-m3t)
#
# Needs, beyond scripts/install-deps.sh: git, network access to github.com (or M3T_SOURCE=DIR,
# a checkout of DLR-RM/3DObjectTracking), M3T's build dependencies (Debian: libglfw3-dev
# libglew-dev libopencv-contrib-dev) and an X server for its OpenGL silhouette renders
# (xvfb-run from the xvfb package is used when DISPLAY is unset). prenav's build in build/
# (prenav_sim, prenav_probe).
#
# What is compared. prenav_sim --write-dataset records run 1 of each scenario (the truth
# pipeline's frames: deformed airframe, true camera and lens, detector noise, clouds);
# prenav_probe starts its update on every frame from the true pose moved by a draw from a
# tracking prior (5 cm / 0.1 deg per axis, seed 1) and exports the undistorted frames, the
# true and start poses (--export); the M3T driver below starts M3T's tracker on each frame
# from that same start pose and runs one tracking step (its default 5 correspondence x 2
# update iterations). Both get the same undistorted frame and camera; M3T gets the model's
# jig shape (the OBJ file as stored; prenav's loader adds the sidecar's 1-g wing bend), grey
# levels as three equal colour channels, and a viewpoint sphere at the scenario's range.
# Latency: wall time of the update (prenav_probe's own figure; the driver times M3T's
# StartModalities + ExecuteTrackingStep, the histogram start included, as a per-frame restart
# needs it). Error: RMS over the frames of the position error norm (m) and the attitude error
# angle (deg) against the truth.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
scratch="${1:-/tmp/prenav-peer-m3t}"
build="${PRENAV_BUILD:-$here/build}"
jobs="${JOBS:-2}"
for exe in prenav_sim prenav_probe; do
  if [[ ! -x "$build/apps/$exe" ]]; then
    echo "peer-m3t.sh: $build/apps/$exe missing: build prenav first (README, Quick start)" >&2
    exit 2
  fi
done
mkdir -p "$scratch"

# ---- M3T from its public source
src="${M3T_SOURCE:-$scratch/3DObjectTracking}"
if [[ ! -d "$src/M3T" ]]; then
  if ! git clone --depth 1 https://github.com/DLR-RM/3DObjectTracking "$src"; then
    echo "peer-m3t.sh: cannot clone github.com/DLR-RM/3DObjectTracking (set M3T_SOURCE)" >&2
    exit 2
  fi
fi

# ---- the driver: M3T's tracker on prenav_probe's export (this script's own code), built with
# M3T's library target (no cameras, no tests)
drv="$scratch/driver"
mkdir -p "$drv"
cat >"$drv/CMakeLists.txt" <<EOF
cmake_minimum_required(VERSION 3.16)
project(m3t_probe CXX)
set(CMAKE_CXX_STANDARD 17)
set(USE_AZURE_KINECT OFF CACHE BOOL "" FORCE)
set(USE_REALSENSE OFF CACHE BOOL "" FORCE)
set(USE_GTEST OFF CACHE BOOL "" FORCE)
add_subdirectory("$src/M3T" m3t EXCLUDE_FROM_ALL)
add_executable(m3t_probe m3t_probe.cpp)
target_link_libraries(m3t_probe PRIVATE m3t)
EOF
cat >"$drv/m3t_probe.cpp" <<'EOF'
// M3T on prenav_probe --export output: per frame, start from the exported start pose, one
// tracking step, the error against the exported truth. Prints one line: frames, latency median
// (ms), position RMS (m), attitude RMS (deg).
#include <m3t/body.h>
#include <m3t/camera.h>
#include <m3t/link.h>
#include <m3t/optimizer.h>
#include <m3t/region_modality.h>
#include <m3t/region_model.h>
#include <m3t/renderer_geometry.h>
#include <m3t/tracker.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

// A colour camera whose image is set from outside (the exported frame).
class FrameCamera : public m3t::ColorCamera {
 public:
  FrameCamera(const m3t::Intrinsics& in) : m3t::ColorCamera("frames") { intrinsics_ = in; }
  bool SetUp() override {
    set_up_ = true;
    return true;
  }
  bool UpdateImage(bool) override { return true; }
  void set(const cv::Mat& grey) { cv::cvtColor(grey, image_, cv::COLOR_GRAY2BGR); }
};

std::vector<double> numbers(const std::string& line) {
  std::vector<double> v;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) {
    try {
      v.push_back(std::stod(cell));
    } catch (...) {
      v.push_back(NAN);
    }
  }
  return v;
}

m3t::Transform3fA pose_at(const std::vector<double>& v, int at) {  // s_c, C_L_c row-major
  m3t::Transform3fA T = m3t::Transform3fA::Identity();
  for (int i = 0; i < 3; ++i) {
    T.translation()(i) = static_cast<float>(v[at + i]);
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = static_cast<float>(v[at + 3 + 3 * i + j]);
  }
  return T;
}

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: m3t_probe EXPORT_DIR MODEL_OBJ RANGE_M TEMP_DIR\n";
    return 2;
  }
  const std::string dir = argv[1], obj = argv[2], tmp = argv[4];
  const float range_m = std::stof(argv[3]);
  std::ifstream cam_file(dir + "/camera.csv"), pose_file(dir + "/poses.csv");
  std::string line;
  std::getline(cam_file, line);
  std::getline(cam_file, line);
  const std::vector<double> c = numbers(line);
  const m3t::Intrinsics in{float(c[0]), float(c[1]), float(c[2]), float(c[3]), int(c[4]),
                           int(c[5])};
  auto camera = std::make_shared<FrameCamera>(in);
  // The OBJ's axes to the lead body frame (assets/kc135r.yaml: x_L = -X, y_L = Y, z_L = -Z).
  m3t::Transform3fA geometry2body = m3t::Transform3fA::Identity();
  geometry2body.linear() = Eigen::Vector3f(-1.0f, 1.0f, -1.0f).asDiagonal();
  auto body = std::make_shared<m3t::Body>("tanker", obj, 1.0f, true, true, geometry2body);
  auto renderer_geometry = std::make_shared<m3t::RendererGeometry>("geometry");
  renderer_geometry->AddBody(body);
  // The viewpoint sphere at the formation's range; depth offsets scaled from M3T's defaults
  // (0.05 m and 2 mm for objects seen from 0.8 m) by the range.
  const float k = range_m / 0.8f;
  auto model = std::make_shared<m3t::RegionModel>("region_model", body, tmp + "/region_model.bin",
                                                  range_m, 4, 200, 0.05f * k, 0.002f * k);
  auto modality = std::make_shared<m3t::RegionModality>("region", body, camera, model);
  auto link = std::make_shared<m3t::Link>("link", body);
  link->AddModality(modality);
  auto optimizer = std::make_shared<m3t::Optimizer>("optimizer", link);
  auto tracker = std::make_shared<m3t::Tracker>("tracker");
  tracker->AddOptimizer(optimizer);
  if (!tracker->SetUp()) return 1;

  std::getline(pose_file, line);  // header
  std::vector<double> ms, e_m, e_deg;
  int iteration = 0;
  while (std::getline(pose_file, line)) {
    const std::vector<double> v = numbers(line);
    if (v.size() < 28) continue;  // k, t_ns, truth (12), start (12), status, latency
    char png[32];
    std::snprintf(png, sizeof png, "/frames/%06d.png", int(v[0]));
    const cv::Mat grey = cv::imread(dir + png, cv::IMREAD_GRAYSCALE);
    if (grey.empty()) {
      std::cerr << "m3t_probe: cannot read " << dir << png << "\n";
      return 2;
    }
    camera->set(grey);
    const m3t::Transform3fA truth = pose_at(v, 2), start = pose_at(v, 14);
    optimizer->root_link_ptr()->set_link2world_pose(start);
    body->set_body2world_pose(start);
    optimizer->CalculateConsistentPoses();
    const auto t0 = std::chrono::steady_clock::now();
    tracker->StartTracking();
    if (!tracker->ExecuteStartingStep(iteration) || !tracker->ExecuteTrackingStep(iteration)) {
      return 1;
    }
    const auto t1 = std::chrono::steady_clock::now();
    ++iteration;
    ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    const m3t::Transform3fA est = body->body2world_pose();
    e_m.push_back((est.translation() - truth.translation()).norm());
    const Eigen::AngleAxisf d(est.linear() * truth.linear().transpose());
    e_deg.push_back(std::abs(d.angle()) * 180.0 / M_PI);
  }
  if (ms.empty()) return 2;
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  const auto rms = [](const std::vector<double>& x) {
    double s = 0.0;
    for (double a : x) s += a * a;
    return std::sqrt(s / x.size());
  };
  std::printf("%zu %.3f %.4f %.4f\n", ms.size(), sorted[sorted.size() / 2], rms(e_m), rms(e_deg));
  return 0;
}
EOF
cmake -S "$drv" -B "$drv/build" -DCMAKE_BUILD_TYPE=Release >"$scratch/driver-configure.log"
cmake --build "$drv/build" -j"$jobs" --target m3t_probe >"$scratch/driver-build.log"

run_x() {  # M3T's silhouette renders need an X server
  if [[ -n "${DISPLAY:-}" ]]; then "$@"; else xvfb-run -a -s "-screen 0 640x480x24" "$@"; fi
}

# ---- both on each realistic scenario's recorded frames
printf '%-26s %6s | %-28s | %-28s\n' "" "" "prenav (median ms, m, deg)" "M3T (median ms, m, deg)"
for sc in precontact_nav_realistic contact_nav_realistic; do
  yaml="$here/config/scenarios/$sc.yaml"
  data="$scratch/$sc-dataset"
  exp="$scratch/$sc-export"
  [[ -d "$data/cam0" ]] || "$build/apps/prenav_sim" "$yaml" --runs 1 --no-plots \
    --out "$scratch/$sc-sim" --write-dataset "$data" >"$scratch/$sc-sim.log"
  "$build/apps/prenav_probe" "$yaml" "$data" --quiet --export "$exp" >"$scratch/$sc-probe.txt"
  # prenav's figures from the same export: its latency column, its errors from the summary.
  p_ms=$(awk -F, 'NR > 1 && $27 == "ok" { print $28 }' "$exp/poses.csv" | sort -g |
    awk '{ a[NR] = $1 } END { print a[int(NR / 2) + 1] }')
  p_err=$(awk '/^error RMS/ { printf "%.4f %.4f", sqrt($6*$6 + $7*$7 + $8*$8), \
    sqrt($13*$13 + $14*$14 + $15*$15) }' "$scratch/$sc-probe.txt")
  range=$(awk -F, 'NR == 2 { printf "%.1f", sqrt($3*$3 + $4*$4 + $5*$5) }' "$exp/poses.csv")
  obj="$here/assets/kc135r.obj"
  read -r n m_ms m_m m_deg < <(run_x "$drv/build/m3t_probe" "$exp" "$obj" "$range" "$scratch")
  printf '%-26s %6s | %8s ms %7s %7s | %8s ms %7s %7s\n' "$sc" "$n fr" "$p_ms" $p_err \
    "$m_ms" "$m_m" "$m_deg"
done
echo "($(date -u +%F), $(nproc) cores, $(uname -m); latencies are wall time on this machine)"
