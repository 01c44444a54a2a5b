// prenav_probe: the image update alone, frame by frame, against ground truth. For each frame
// of a recorded dataset (prenav_sim --write-dataset, or a real one with ground truth) it
// starts the scenario's image update from the true relative pose moved by a draw from a
// tracking prior, and prints what the update returned: status, the measurement's error
// against the truth pose per axis, R's sigmas, the residual, the occlusion check. The
// summary gives the error statistics and e^T R^-1 e (expected 6 for an honest R) with and
// without the consider parameters' share B P_cc B^T (the scenario's filter.consider): how
// good the search is apart from the filter. A frame that cannot be used (missing, undecodable,
// the wrong size or format) is named with its cam0/data.csv line on stderr, counted in the
// totals, and the rest are probed; the exit status is then 2 (bad input), else 0.
// --export DIR writes what another tracker needs to run on the very same frames from the very
// same starts (scripts/peer-m3t.sh): DIR/frames/<k>.png, the undistorted frame the update saw;
// DIR/poses.csv, per probed frame its index, time, the true and the start pose (s_c in m,
// C_L_c row-major), prenav's status and latency; DIR/camera.csv, the undistorted camera.
#include <prenav/filter/config.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/atomic_file.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/undistort.hpp>

#include <CLI/CLI.hpp>
#include <Eigen/Cholesky>
#include <fmt/core.h>
#include <opencv2/imgcodecs.hpp>

#include "cli.hpp"
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using prenav::geo::kDegToRad;
using prenav::geo::kRadToDeg;
using prenav::geo::Mat6;
using prenav::geo::Vec6;

const prenav::io::TruthRecord* truth_at(const prenav::io::Dataset& d, std::int64_t t_ns) {
  auto it =
      std::lower_bound(d.truth.begin(), d.truth.end(), t_ns,
                       [](const prenav::io::TruthRecord& r, std::int64_t t) { return r.t_ns < t; });
  if (it == d.truth.end()) return nullptr;
  if (it != d.truth.begin() && std::abs(std::prev(it)->t_ns - t_ns) < std::abs(it->t_ns - t_ns)) {
    --it;
  }
  return std::abs(it->t_ns - t_ns) <= 5'000'000 ? &*it : nullptr;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace prenav;
  CLI::App app{"The image update alone against ground truth, frame by frame"};
  std::string scenario_path, dataset_dir;
  int first = 0, count = 1000000;
  double prior_m = 0.05, prior_deg = 0.1, offset = 1.0;
  std::uint64_t seed = 1;
  bool quiet = false;
  std::string export_dir;
  app.add_option("scenario", scenario_path, "scenario YAML (its sensor.image and filter)")
      ->required();
  app.add_option("dataset", dataset_dir, "dataset folder with ground truth")->required();
  app.add_option("--first", first, "first frame index")->check(apps::nonnegative_integer());
  app.add_option("--count", count, "frames")->check(apps::positive_integer());
  app.add_option("--prior-sigma-m", prior_m, "prior position sigma per axis (m)")
      ->check(apps::positive_number());
  app.add_option("--prior-sigma-deg", prior_deg, "prior attitude sigma per axis (deg)")
      ->check(apps::positive_number());
  app.add_option("--offset", offset, "start error, in prior sigmas (0: start at the truth)")
      ->check(apps::nonnegative_number());
  app.add_option("--seed", seed, "start-error seed");
  app.add_flag("--quiet", quiet, "summary only");
  app.add_option("--export", export_dir,
                 "write the undistorted frames, true and start poses here (peer comparison)");
  if (auto rc = apps::parse_arguments(app, argc, argv)) return *rc;

  const auto scenario = apps::read_config("prenav_probe", scenario_path, [&] {
    return sim::read_scenario(scenario_path, apps::config_dirs());
  });
  if (!scenario) return apps::kBadInput;
  const auto data =
      apps::read_config("prenav_probe", dataset_dir, [&] { return io::load_dataset(dataset_dir); });
  if (!data) return apps::kBadInput;
  if (!data->has_truth() || !data->camera) {
    std::cerr << "prenav_probe: " << dataset_dir << " has no ground truth or no camera\n";
    return apps::kBadInput;
  }
  const sim::ImageSensorConfig& ic = scenario->image;
  const render::Mesh mesh = render::load_model(ic.model_path);
  render::RendererConfig rc = ic.renderer;
  rc.geometry_outputs = ic.update.needs_geometry();
  update::RendererPyramid pyramid(rc, mesh, ic.update.required_downscales());
  update::ImageUpdater updater(ic.update, pyramid.levels());
  vision::Undistorter undistort(ic.renderer.camera);
  const filter::CameraMount& mount = scenario->filter.camera;
  const filter::MatC Pcc = scenario->filter.consider.covariance();

  Mat6 P = Mat6::Zero();
  P.diagonal() << prior_m * prior_m, prior_m * prior_m, prior_m * prior_m,
      std::pow(prior_deg * kDegToRad, 2), std::pow(prior_deg * kDegToRad, 2),
      std::pow(prior_deg * kDegToRad, 2);
  const Eigen::LLT<Mat6> Lp(P);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;

  if (!quiet) {
    fmt::print("{:>4} {:>8} {:>14} {:>38} {:>38} {:>6} {:>6} {:>5} {:>6}\n", "k", "t_s", "status",
               "error x y z (mm), r p y (mdeg)", "sigma (R)", "res", "unexp", "iter", "ms");
  }
  Vec6 sq = Vec6::Zero(), sum = Vec6::Zero();
  double nees_r = 0.0, nees_c = 0.0;
  int ok = 0, tried = 0, unusable = 0, no_truth = 0;
  std::vector<double> lat, ren;
  std::vector<int> iters;
  // The part separation (update.direct.part_separation): its statistics over the frames where
  // parts were tested, the exclusions per part, and the frames refused as parts_disagree.
  std::vector<double> part_q;
  std::array<int, 4> excluded{};
  int disagree = 0;
  // The export's table, committed (renamed into place) only when every frame is written.
  std::unique_ptr<io::AtomicFile> poses;
  if (!export_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(export_dir + "/frames", ec);
    if (ec) {
      std::cerr << "prenav_probe: --export " << export_dir << ": " << ec.message() << "\n";
      return apps::kBadInput;
    }
    const render::CameraIntrinsics& c = ic.renderer.camera;
    try {
      io::write_file_atomically(export_dir + "/camera.csv",
                                fmt::format("fx_px,fy_px,cx_px,cy_px,width_px,height_px\n"
                                            "{:.9g},{:.9g},{:.9g},{:.9g},{},{}\n",
                                            c.fx, c.fy, c.cx, c.cy, c.width, c.height));
      poses = std::make_unique<io::AtomicFile>(export_dir + "/poses.csv");
      poses->write(
          "k,t_ns,truth s_c_x,y,z (m),truth C_L_c row-major (9),start s_c_x,y,z,start C_L_c "
          "(9),status,latency_ms\n");
    } catch (const std::exception& e) {
      std::cerr << "prenav_probe: --export " << export_dir << ": " << e.what() << "\n";
      return apps::kBadInput;
    }
  }
  const auto pose_text = [](const geo::RelativePose& p) {
    std::string t = fmt::format("{:.9g},{:.9g},{:.9g}", p.s_c(0), p.s_c(1), p.s_c(2));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) t += fmt::format(",{:.12g}", p.C_L_c(i, j));
    }
    return t;
  };
  for (int k = first; k < static_cast<int>(data->images.size()) && k < first + count; ++k) {
    const io::ImageRecord& im = data->images[static_cast<std::size_t>(k)];
    const io::TruthRecord* tr = truth_at(*data, im.t_ns);
    if (tr == nullptr) {
      ++no_truth;  // nothing to compare with: counted, not probed
      continue;
    }
    const filter::NominalState x = filter::nominal_from(tr->wing.nav, tr->lead.nav);
    const geo::RelativePose truth = filter::relative_pose(x.wing, x.lead, mount);
    Vec6 d;
    for (int i = 0; i < 6; ++i) d(i) = n01(rng);
    const Vec6 dx = Lp.matrixL() * d;
    const geo::RelativePose start = truth.boxplus(offset * dx);
    io::DataIssue issue;
    const cv::Mat frame =
        io::read_image(im, data->root + "/cam0/data.csv", updater.frame_size(), &issue);
    if (frame.empty()) {
      // Bad input: said where it is, counted in the totals, and the exit status says so.
      fmt::print(stderr, "prenav_probe: {}\n", issue.text());
      ++unusable;
      continue;
    }
    ++tried;
    const cv::Mat undistorted = undistort.apply(frame);
    const update::UpdateResult r = updater.update(start, P, undistorted, io::to_s(im.t_ns));
    if (poses) {
      const std::string png = fmt::format("{}/frames/{:06d}.png", export_dir, k);
      if (!cv::imwrite(png, undistorted)) {
        std::cerr << "prenav_probe: --export: cannot write " << png << "\n";
        return apps::kBadInput;
      }
      poses->write(fmt::format("{},{},{},{},{},{:.3f}\n", k, im.t_ns, pose_text(truth),
                               pose_text(start), update::status_name(r.status), 1e3 * r.latency_s));
    }
    lat.push_back(1e3 * r.latency_s);
    if (r.parts_tested > 0) part_q.push_back(r.part_statistic);
    if (r.excluded_part >= 0 && r.ok()) ++excluded[static_cast<std::size_t>(r.excluded_part)];
    disagree += r.status == update::UpdateStatus::kPartsDisagree;
    ren.push_back(1e3 * (r.render_s + r.readback_s));
    iters.push_back(r.iterations);
    if (!r.ok()) {
      if (!quiet) {
        fmt::print("{:>4} {:>8.2f} {:>14} {}\n", k, io::to_s(im.t_ns),
                   update::status_name(r.status), r.reason);
      }
      continue;
    }
    ++ok;
    const Vec6 e = r.measurement.pose.boxminus(truth);
    const Mat6 R = r.measurement.R;
    const Mat6 Rc = R + r.measurement.B * Pcc * r.measurement.B.transpose();
    nees_r += e.dot(R.ldlt().solve(e));
    nees_c += e.dot(Rc.ldlt().solve(e));
    sq += e.cwiseAbs2();
    sum += e;
    if (!quiet) {
      const Vec6 s = Rc.diagonal().cwiseSqrt();
      fmt::print(
          "{:>4} {:>8.2f} {:>14} {:>6.0f} {:>6.0f} {:>6.0f} {:>6.0f} {:>6.0f} {:>6.0f} {:>6.0f} "
          "{:>6.0f} "
          "{:>6.0f} {:>6.0f} {:>6.0f} {:>6.0f} {:>6.1f} {:>6.3f} {:>5} {:>6.1f}\n",
          k, io::to_s(im.t_ns), "ok", 1e3 * e(0), 1e3 * e(1), 1e3 * e(2), 1e3 * kRadToDeg * e(3),
          1e3 * kRadToDeg * e(4), 1e3 * kRadToDeg * e(5), 1e3 * s(0), 1e3 * s(1), 1e3 * s(2),
          1e3 * kRadToDeg * s(3), 1e3 * kRadToDeg * s(4), 1e3 * kRadToDeg * s(5), r.residual_sigma,
          r.unexplained_fraction, r.iterations, 1e3 * r.latency_s);
    }
  }
  if (poses) poses->commit();
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? NAN : v[v.size() / 2];
  };
  const double med = median(lat);
  std::vector<double> it_d(iters.begin(), iters.end());
  const Vec6 rms = ok > 0 ? Vec6((sq / ok).cwiseSqrt()) : Vec6::Constant(NAN);
  const Vec6 mean = ok > 0 ? Vec6(sum / ok) : Vec6::Constant(NAN);
  fmt::print("accepted {} / {}; latency median {:.1f} ms (renderer {:.1f} ms), {:.0f} iterations\n",
             ok, tried, med, median(ren), median(it_d));
  if (unusable > 0 || no_truth > 0) {
    fmt::print(
        "frames: {} probed, {} unusable (bad input, named above), {} without ground truth "
        "within 5 ms\n",
        tried, unusable, no_truth);
  }
  fmt::print("error RMS   x y z {:.4f} {:.4f} {:.4f} m, r p y {:.4f} {:.4f} {:.4f} deg\n", rms(0),
             rms(1), rms(2), rms(3) * kRadToDeg, rms(4) * kRadToDeg, rms(5) * kRadToDeg);
  fmt::print("error mean  x y z {:.4f} {:.4f} {:.4f} m, r p y {:.4f} {:.4f} {:.4f} deg\n", mean(0),
             mean(1), mean(2), mean(3) * kRadToDeg, mean(4) * kRadToDeg, mean(5) * kRadToDeg);
  fmt::print("mean e^T R^-1 e {:.2f}; with B P_cc B^T {:.2f} (chi2(6): 6)\n",
             ok > 0 ? nees_r / ok : NAN, ok > 0 ? nees_c / ok : NAN);
  if (!part_q.empty()) {
    std::sort(part_q.begin(), part_q.end());
    const auto at = [&](double f) {
      return part_q[std::min(part_q.size() - 1, static_cast<std::size_t>(f * part_q.size()))];
    };
    fmt::print(
        "parts tested in {} frames: largest separation chi2 median {:.2f}, p90 {:.2f}, max "
        "{:.2f}; excluded fore {} aft {} left {} right {}; parts_disagree {}\n",
        part_q.size(), at(0.5), at(0.9), part_q.back(), excluded[0], excluded[1], excluded[2],
        excluded[3], disagree);
  }
  if (unusable > 0) {
    fmt::print(stderr, "prenav_probe: {} frame(s) could not be used (bad input)\n", unusable);
    return apps::kBadInput;
  }
  return 0;
}
