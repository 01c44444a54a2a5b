#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/health.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/update/health.hpp>
#include <prenav/update/image_update.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/frame_history.hpp>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

namespace prenav::sim {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

// Independent streams of one run: IMU errors, initial errors, sensor noise.
enum Stream : std::uint64_t {
  kImuStream = 1,
  kInitialStream = 2,
  kSensorStream = 3,
  kFaultStream = 4
};
std::uint64_t stream_seed(std::uint64_t run_seed, Stream s) {
  return splitmix64(run_seed ^ (s << 56));
}

double wrap_deg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0.0) a += 360.0;
  return a - 180.0;
}

}  // namespace

std::uint64_t run_seed(std::uint64_t seed, int run_index) {
  return splitmix64(splitmix64(seed) ^ static_cast<std::uint64_t>(run_index));
}

std::vector<int> shard_runs(int runs, int shard, int shards) {
  if (shards < 1 || shard < 0 || shard >= shards) {
    throw std::invalid_argument("shard must be I/N with 0 <= I < N");
  }
  std::vector<int> r;
  for (int i = shard; i < runs; i += shards) r.push_back(i);
  return r;
}

// ---- truth -------------------------------------------------------------------------------

struct Epoch {
  long step = 0;        // IMU step index (time t0 + step dt)
  bool sensor = false;  // a sensor update happens here
};

class TruthTables {
 public:
  explicit TruthTables(const Scenario& s) {
    auto lead = std::make_shared<dynamics::LevelFlight>(s.trajectory);
    const dynamics::Formation wing(lead, s.formation.geometry, s.formation.schedule);
    dt_s = s.filter.imu.sample_interval_s;
    t0_s = s.trajectory.t0_s;
    const long steps = static_cast<long>(std::floor(s.duration_s / dt_s + 1e-9));
    ideal.reserve(static_cast<std::size_t>(steps));
    for (long i = 1; i <= steps; ++i) ideal.push_back(dynamics::ideal_imu(wing, t(i), dt_s));

    // Epochs: the union of the log and sensor grids, t0 included.
    std::vector<char> is_log(static_cast<std::size_t>(steps + 1), 0);
    std::vector<char> is_sensor(static_cast<std::size_t>(steps + 1), 0);
    for (long k = 0;; ++k) {
      const long i = epoch_step(k, s.log_rate_hz, dt_s);
      if (i > steps) break;
      is_log[static_cast<std::size_t>(i)] = 1;
    }
    if (s.sensor != SensorKind::kNone) {
      for (long k = 1;; ++k) {
        const long i = epoch_step(k, s.sensor_rate_hz, dt_s);
        if (i > steps) break;
        is_sensor[static_cast<std::size_t>(i)] = 1;
      }
    }
    for (long i = 0; i <= steps; ++i) {
      const auto u = static_cast<std::size_t>(i);
      if (!is_log[u] && !is_sensor[u]) continue;
      epochs.push_back(Epoch{i, is_sensor[u] != 0});
      const filter::NominalState x =
          filter::nominal_from(wing.at(t(i)).nav_state(), lead->at(t(i)).nav_state());
      nominal.push_back(x);
      solution.push_back(filter::relative_solution(x));
      pose.push_back(filter::relative_pose(x.wing, x.lead, s.filter.camera));
    }
    initial = filter::nominal_from(wing.at(t0_s).nav_state(), lead->at(t0_s).nav_state());
  }
  double t(long step) const { return t0_s + static_cast<double>(step) * dt_s; }

  double dt_s = 0.01;
  double t0_s = 0.0;
  std::vector<ins::ImuSample> ideal;  // ideal[i - 1] ends at step i
  std::vector<Epoch> epochs;
  std::vector<filter::NominalState> nominal;          // truth at the epochs
  std::vector<filter::RelativeNavSolution> solution;  // ...
  std::vector<geo::RelativePose> pose;                // lead in the camera, truth
  filter::NominalState initial;
};

// ---- sensors -----------------------------------------------------------------------------

struct MonteCarlo::Meshes {
  render::Mesh predicted;
  render::Mesh truth;
};

class SensorRig {
 public:
  SensorRig(const ImageSensorConfig& c, const render::Mesh& predicted, const render::Mesh& truth)
      : pyramid_(c.renderer, predicted, c.update.required_downscales()),
        updater_(c.update, pyramid_.levels()) {
    render::RendererConfig tc = c.renderer;
    tc.downscale = 1;
    tc.max_tiles = 1;
    truth_renderer_ = std::make_unique<render::BatchRenderer>(tc, truth);
  }
  cv::Mat render_truth(const geo::RelativePose& pose) {
    return truth_renderer_->render({pose}).tile(0).clone();
  }
  update::ImageUpdater& updater() { return updater_; }

 private:
  update::RendererPyramid pyramid_;
  update::ImageUpdater updater_;
  std::unique_ptr<render::BatchRenderer> truth_renderer_;
};

// ---- Monte Carlo ---------------------------------------------------------------------------

MonteCarlo::MonteCarlo(Scenario scenario)
    : scenario_(std::move(scenario)), truth_(std::make_unique<TruthTables>(scenario_)) {
  if (scenario_.sensor == SensorKind::kImage) {
    meshes_ = std::make_unique<Meshes>();
    meshes_->predicted = render::load_model(scenario_.image.model_path);
    meshes_->truth = scenario_.image.truth_model_path == scenario_.image.model_path
                         ? meshes_->predicted
                         : render::load_model(scenario_.image.truth_model_path);
  }
}

MonteCarlo::~MonteCarlo() = default;

std::unique_ptr<SensorRig> MonteCarlo::make_rig() const {
  if (scenario_.sensor != SensorKind::kImage) return nullptr;
  return std::make_unique<SensorRig>(scenario_.image, meshes_->predicted, meshes_->truth);
}

namespace {

// A run abandoned because the ensemble was interrupted (never escapes run_all).
struct Interrupted {};

}  // namespace

RunResult MonteCarlo::run(int run_index) const {
  const std::unique_ptr<SensorRig> rig = make_rig();
  return run_with(run_index, rig.get());
}

RunResult MonteCarlo::run(int run_index, io::DatasetWriter& dataset) const {
  const std::unique_ptr<SensorRig> rig = make_rig();
  return run_with(run_index, rig.get(), nullptr, &dataset);
}

RunResult MonteCarlo::run_with(int run_index, SensorRig* rig, const std::atomic<bool>* interrupt,
                               io::DatasetWriter* dataset) const {
  const Scenario& s = scenario_;
  const TruthTables& T = *truth_;
  RunResult out;
  out.run_index = run_index;
  out.run_seed = run_seed(s.seed, run_index);
  // One distribution per stream: libstdc++'s caches a second draw, which must not cross streams.
  std::normal_distribution<double> normal(0.0, 1.0);
  std::normal_distribution<double> sensor_normal(0.0, 1.0);

  // Initial estimate: the truth, moved by the configured random lead errors (section 4.2.2).
  filter::Mat24 P0 = s.filter.initial_covariance();
  filter::Vec24 dx0 = filter::Vec24::Zero();
  {
    std::mt19937_64 rng(stream_seed(out.run_seed, kInitialStream));
    for (int k = 0; k < 3; ++k) {
      const double sp = s.initial_error.lead_position_ned_sigma_m(k);
      const double sa = s.initial_error.lead_rpy_sigma_rad(k);
      const double np = normal(rng);
      const double na = normal(rng);
      dx0(filter::ix::kPosL + k) = sp * np;
      dx0(filter::ix::kAttL + k) = sa * na;
      if (s.initial_error.enlarge_covariance) {
        double& pp = P0(filter::ix::kPosL + k, filter::ix::kPosL + k);
        double& pa = P0(filter::ix::kAttL + k, filter::ix::kAttL + k);
        pp = std::max(pp, sp * sp);
        pa = std::max(pa, sa * sa);
      }
    }
  }
  // truth = estimate [+] dx, so the estimate is the truth moved by -dx (to first order).
  filter::NominalState x0 = filter::boxplus(T.initial, -dx0);
  // Recording: the estimate starts from the initial state as the dataset holds it.
  if (dataset != nullptr) x0 = dataset->write_initial_state(x0, &P0);
  filter::RelativeNavFilter ekf(s.filter, x0, P0);
  ins::ImuSimulator imu(s.filter.imu, stream_seed(out.run_seed, kImuStream));
  std::mt19937_64 sensor_rng(stream_seed(out.run_seed, kSensorStream));
  // Faults draw from their own stream: a scenario without faults is unchanged by them.
  std::mt19937_64 fault_rng(stream_seed(out.run_seed, kFaultStream));
  const FaultConfig& faults = s.faults;
  filter::IntegrityMonitor monitor(s.filter.integrity);
  vision::FrameHistory frames(s.filter.integrity.repeated_frame_window_s);
  // The frames delivered in the last stale_age_s (+ a frame period): a stale frame is a stuck
  // buffer delivering one of them again.
  std::deque<std::pair<double, cv::Mat>> delivered;
  const double keep_s = faults.stale_age_s + 2.0 / s.sensor_rate_hz;
  ins::ImuSample held;  // the last good IMU sample (an IMU dropout holds its rates)
  bool have_held = false;

  const auto draw6 = [&](const geo::Vec6& sigma) {
    geo::Vec6 n;
    for (int k = 0; k < 6; ++k) n(k) = sigma(k) * sensor_normal(sensor_rng);
    return n;
  };

  out.samples.reserve(T.epochs.size());
  long step = 0;
  for (std::size_t e = 0; e < T.epochs.size(); ++e) {
    const Epoch& ep = T.epochs[e];
    if (interrupt != nullptr && interrupt->load()) throw Interrupted{};
    for (; step < ep.step; ++step) {
      ins::ImuSample sample = imu.corrupt(T.ideal[static_cast<std::size_t>(step)]);
      if (faults.imu_dropout.contains(sample.t_s - T.t0_s) && have_held) {
        ins::ImuSample h = held;
        h.t_s = sample.t_s;
        h.dtheta_ib_b *= sample.dt_s / held.dt_s;
        h.dv_ib_b *= sample.dt_s / held.dt_s;
        h.dt_s = sample.dt_s;
        sample = h;
      } else {
        held = sample;
        have_held = true;
      }
      // Recording: the estimator sees the sample the replay will rebuild from the dataset.
      if (dataset != nullptr) sample = dataset->write_imu(sample);
      ekf.propagate(sample);
    }
    RunSample row;
    row.nis = kNaN;
    row.latency_ms = kNaN;
    if (ep.sensor) {
      const double t_s = ekf.nominal().wing.t_s;
      FrameFault fault =
          faults.any() ? draw_frame_fault(faults, t_s - T.t0_s, fault_rng) : FrameFault::kNone;
      // A pose sensor has no pixels to occlude.
      if (fault == FrameFault::kOccluded && s.sensor == SensorKind::kSynthetic) {
        fault = FrameFault::kNone;
      }
      row.fault = fault_name(fault);
      // A stale frame shows the pose of age_s earlier (the latest epoch at or before then).
      std::size_t pose_epoch = e;
      if (fault == FrameFault::kStale) {
        const double t_then = T.solution[e].t_s - faults.stale_age_s;
        while (pose_epoch > 0 && T.solution[pose_epoch].t_s > t_then + 1e-9) --pose_epoch;
      }
      const geo::RelativePose& truth_pose = T.pose[pose_epoch];
      const auto start = std::chrono::steady_clock::now();
      geo::RelativePoseMeasurement z;
      bool have = false;
      if (fault == FrameFault::kDropout) {
        row.status = "dropout";  // no frame: nothing attempted
      } else if (s.sensor == SensorKind::kSynthetic && fault == FrameFault::kBlank) {
        row.status = update::status_name(update::UpdateStatus::kNoTarget);
        monitor.record(filter::UpdateHealth::kNoTarget);
      } else if (s.sensor == SensorKind::kSynthetic) {
        z.t_s = t_s;
        z.pose = truth_pose.boxplus(draw6(s.synthetic.sigma));
        z.R = s.synthetic.sigma.cwiseAbs2().asDiagonal();
        have = true;
        row.status = "ok";
      } else {
        const ImageSensorConfig& ic = s.image;
        const geo::RelativePose predicted = ekf.predicted_measurement();
        // Re-acquiring after K rejections: the search's perturbations widen.
        const geo::Mat6 prior = ekf.measurement_covariance_prior() * monitor.prior_inflation();
        const geo::Vec6 jitter = draw6(ic.jitter.sigma);
        cv::Mat frame;
        // A stale frame: the frame delivered age_s earlier, again, bit for bit (a stuck
        // buffer); without one (the start of a run, after a dropout) the view of then.
        if (fault == FrameFault::kStale) {
          const double t_then = t_s - faults.stale_age_s;
          for (auto it = delivered.rbegin(); it != delivered.rend(); ++it) {
            if (it->first <= t_then + 1e-9) {
              frame = it->second.clone();
              break;
            }
          }
        }
        const bool redelivered = !frame.empty();
        if (!redelivered) frame = rig->render_truth(truth_pose.boxplus(jitter));
        if (!redelivered && ic.blur_sigma_px > 0.0) {
          cv::GaussianBlur(frame, frame, cv::Size(), ic.blur_sigma_px, ic.blur_sigma_px);
        }
        if (!redelivered && ic.noise_sigma > 0.0) {
          cv::Mat f;
          frame.convertTo(f, CV_32F);
          cv::Mat noise(f.size(), CV_32F);
          cv::RNG cv_rng(sensor_rng());
          cv_rng.fill(noise, cv::RNG::NORMAL, 0.0, ic.noise_sigma);
          f += noise;
          f.convertTo(frame, CV_8U);  // the sensor quantises and saturates
        }
        if (fault == FrameFault::kBlank) blank_frame(frame, faults.blank_level);
        if (fault == FrameFault::kOccluded) occlude(frame, faults, fault_rng);
        if (dataset != nullptr) dataset->write_image(t_s, frame);  // the frame searched below
        if (faults.stale_probability > 0.0) {
          delivered.emplace_back(t_s, frame.clone());
          while (delivered.front().first < t_s - keep_s) delivered.pop_front();
        }
        const auto measure_start = std::chrono::steady_clock::now();
        if (frames.repeated(frame, t_s)) {
          // Nothing new to measure: refused before the search (vision/frame_history.hpp).
          row.status = "repeated_frame";
          monitor.record(filter::UpdateHealth::kGated);
        } else {
          update::UpdateResult r = rig->updater().update(predicted, prior, frame, t_s);
          row.status = update::status_name(r.status);
          if (r.ok()) {
            z = r.measurement;
            if (ic.jitter.add_to_R) z.R.diagonal() += ic.jitter.sigma.cwiseAbs2();
            have = true;
          } else {
            monitor.record(update::health_of(r.status));
          }
        }
        row.latency_ms = std::chrono::duration<double, std::milli>(
                             std::chrono::steady_clock::now() - measure_start)
                             .count();
      }
      if (have) {
        // The NIS gate (filter/health.hpp) decides; a refused measurement changes nothing.
        filter::UpdateResult u;
        if (monitor.update(ekf, z, &u) == filter::UpdateHealth::kAccepted) {
          row.nis = u.nis;
        } else {
          row.status = "gated";
        }
      }
      if (s.sensor == SensorKind::kSynthetic) {
        row.latency_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
      }
    }
    // Recording: truth at every epoch, so the replay logs (and steps its covariance at) the
    // same epochs.
    if (dataset != nullptr) {
      dataset->write_truth(ekf.nominal().wing.t_s, T.nominal[e], imu.gyro_bias_rad_per_s(),
                           imu.accel_bias_m_per_s2());
    }
    ekf.propagate_covariance();  // the logged covariance is that of the logged time
    const filter::RelativeNavSolution est = ekf.state();
    const filter::RelativeNavSolution& tru = T.solution[e];
    const geo::Vec6 err = filter::relative_error_W(tru, est);
    row.t_s = est.t_s;
    row.truth_p_W_m = tru.p_LW_W_m;
    row.est_p_W_m = est.p_LW_W_m;
    // Relative attitude: roll/pitch/yaw of C_L_W (the lead's attitude seen from the wing; the
    // absolute attitudes are not observable from relative updates, their difference is).
    row.truth_rpy_deg = geo::dcm_to_euler(tru.C_L_W) * kRadToDeg;
    row.est_rpy_deg = geo::dcm_to_euler(est.C_L_W) * kRadToDeg;
    row.err_p_W_m = err.head<3>();
    row.err_att_W_deg = err.tail<3>() * kRadToDeg;
    row.sigma_p_W_m = est.cov_W.diagonal().head<3>().cwiseSqrt();
    row.sigma_att_W_deg = est.cov_W.diagonal().tail<3>().cwiseSqrt() * kRadToDeg;
    row.res_p_n_m = est.p_LW_n_m - tru.p_LW_n_m;
    for (int k = 0; k < 3; ++k)
      row.res_rpy_deg(k) = wrap_deg(row.est_rpy_deg(k) - row.truth_rpy_deg(k));
    const Eigen::LDLT<geo::Mat6> ldlt(est.cov_W);
    row.nees = err.dot(ldlt.solve(err));
    out.samples.push_back(std::move(row));
  }
  return out;
}

std::vector<RunResult> MonteCarlo::run_all(const std::vector<int>& run_indices, int threads,
                                           const std::function<void(const RunResult&)>& on_done,
                                           const std::atomic<bool>* interrupt) const {
  std::vector<RunResult> results(run_indices.size());
  std::vector<char> finished(run_indices.size(), 0);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::exception_ptr error;
  const auto worker = [&]() {
    try {
      std::unique_ptr<SensorRig> rig;
      for (;;) {
        if (stop.load()) return;
        const std::size_t j = next.fetch_add(1);
        if (j >= run_indices.size()) return;
        if (!rig) rig = make_rig();
        if (interrupt != nullptr && interrupt->load()) return;
        RunResult r;
        try {
          r = run_with(run_indices[j], rig.get(), interrupt);
        } catch (const Interrupted&) {
          return;
        }
        const std::lock_guard<std::mutex> lock(mutex);
        if (on_done) on_done(r);
        results[j] = std::move(r);
        finished[j] = 1;
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex);
      if (!error) error = std::current_exception();
      stop.store(true);
    }
  };
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(run_indices.size())));
  if (n == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) pool.emplace_back(worker);
    for (std::thread& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
  if (interrupt != nullptr && interrupt->load()) {
    std::vector<RunResult> done;
    for (std::size_t j = 0; j < results.size(); ++j) {
      if (finished[j]) done.push_back(std::move(results[j]));
    }
    return done;
  }
  return results;
}

}  // namespace prenav::sim
