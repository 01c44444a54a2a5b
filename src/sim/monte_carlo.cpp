#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/dynamics/perturbed_flight.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/ins/imu_simulator.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/dataset_writer.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/sensor_effects.hpp>
#include <prenav/sim/truth_frames.hpp>
#include <prenav/vision/undistort.hpp>

#include <Eigen/Cholesky>
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <thread>

namespace prenav::sim {

namespace {
using eval::FrameFault;
using eval::RunResult;
using eval::RunSample;
using nav::FrameOutcome;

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
  kFaultStream = 4,
  kTruthStream = 5  // truth motion, airframe, sensor and camera (sim/truth_frames.hpp)
};
std::uint64_t stream_seed(std::uint64_t run_seed, Stream s) {
  return splitmix64(run_seed ^ (s << 56));
}

}  // namespace

eval::EnsembleInfo ensemble_info(const Scenario& s) {
  eval::EnsembleInfo i;
  i.scenario = s.name;
  i.description = s.description;
  i.sensor = sensor_name(s.sensor);
  i.imu = s.filter.imu.name;
  i.runs_total = s.runs;
  i.seed = s.seed;
  i.duration_s = s.duration_s;
  i.sensor_rate_hz = s.sensor == SensorKind::kNone ? 0.0 : s.sensor_rate_hz;
  if (s.faults.image_dropout.duration_s > 0.0)
    i.image_dropout_end_s = s.faults.image_dropout.end_s();
  return i;
}

filter::Mat24 initial_covariance(const Scenario& s) {
  filter::Mat24 P0 = s.filter.initial_covariance();
  if (s.initial_error.from_covariance || !s.initial_error.enlarge_covariance) return P0;
  for (int k = 0; k < 3; ++k) {
    const double sp = s.initial_error.lead_position_ned_sigma_m(k);
    const double sa = s.initial_error.lead_rpy_sigma_rad(k);
    double& pp = P0(filter::ix::kPosL + k, filter::ix::kPosL + k);
    double& pa = P0(filter::ix::kAttL + k, filter::ix::kAttL + k);
    pp = std::max(pp, sp * sp);
    pa = std::max(pa, sa * sa);
  }
  return P0;
}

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
  /// The scenario's truth; with `motion` (a run's truth stream) the tanker and the receiver
  /// move as the truth block says (dynamics/perturbed_flight.hpp), drawn from it.
  explicit TruthTables(const Scenario& s, std::mt19937_64* motion = nullptr) {
    auto base = std::make_shared<dynamics::LevelFlight>(s.trajectory);
    const TruthMotionConfig& m = s.image.truth.motion;
    if (motion != nullptr && m.lead) {
      dynamics::LeadMotionConfig lc;
      const filter::LeadModelConfig& f = s.filter.lead;  // the statistics the filter assumes
      lc.sigma_vx_m_per_s = f.sigma_vx_m_per_s;
      lc.tau_vx_s = f.tau_vx_s;
      lc.psd_vy_m2_per_s3 = f.psd_vy_m2_per_s3;
      lc.psd_vz_m2_per_s3 = f.psd_vz_m2_per_s3;
      lc.sigma_roll_rad =
          std::isnan(m.lead_roll_sigma_rad) ? f.sigma_roll_rad : m.lead_roll_sigma_rad;
      lc.tau_roll_s = std::isnan(m.lead_roll_tau_s) ? f.tau_roll_s : m.lead_roll_tau_s;
      lc.sigma_pitch_rad = f.sigma_pitch_rad;
      lc.tau_pitch_s = f.tau_pitch_s;
      lc.g_m_per_s2 = f.g_m_per_s2;
      lc.span_s = 2.0 * s.duration_s;
      lead = std::make_shared<dynamics::PerturbedFlight>(base, lc, *motion);
    } else {
      lead = base;
    }
    std::shared_ptr<const dynamics::Wander> wander;
    if (motion != nullptr && m.receiver.any()) {
      wander = std::make_shared<dynamics::Wander>(m.receiver, *motion, s.trajectory.t0_s);
    }
    wing = std::make_shared<dynamics::Formation>(lead, s.formation.geometry, s.formation.schedule,
                                                 wander);
    dt_s = s.filter.imu.sample_interval_s;
    t0_s = s.trajectory.t0_s;
    const long steps = static_cast<long>(std::floor(s.duration_s / dt_s + 1e-9));
    ideal.reserve(static_cast<std::size_t>(steps));
    for (long i = 1; i <= steps; ++i) ideal.push_back(dynamics::ideal_imu(*wing, t(i), dt_s));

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
      const filter::NominalState x = at(t(i));
      nominal.push_back(x);
      solution.push_back(filter::relative_solution(x));
      pose.push_back(filter::relative_pose(x.wing, x.lead, s.filter.camera));
    }
    initial = at(t0_s);
  }
  filter::NominalState at(double t_s) const {
    return filter::nominal_from(wing->at(t_s).nav_state(), lead->at(t_s).nav_state());
  }
  double t(long step) const { return t0_s + static_cast<double>(step) * dt_s; }

  std::shared_ptr<const dynamics::RigidTrajectory> lead;
  std::shared_ptr<const dynamics::Formation> wing;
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
  SensorRig(const Scenario& s, const render::Mesh& predicted, const render::Mesh& truth)
      : measurer_(nav::make_image_measurer(navigator_image_config(s.image),
                                           std::make_shared<const render::Mesh>(predicted))) {
    const ImageSensorConfig& c = s.image;
    if (c.truth.draws_frames()) {
      truth_frames_ =
          std::make_unique<TruthFrames>(c.truth, c.renderer, truth, s.formation.geometry);
      return;
    }
    render::RendererConfig tc = c.renderer;
    tc.downscale = 1;
    tc.max_tiles = 1;
    truth_renderer_ = std::make_unique<render::BatchRenderer>(tc, truth);
    // Same-model frames through the calibrated lens itself, so that they are what the filter
    // believes its camera takes (the navigator undistorts every frame with that lens).
    if (c.renderer.camera.distorted()) lens_ = vision::pinhole_positions(c.renderer.camera);
  }
  cv::Mat render_truth(const geo::RelativePose& pose) {
    const cv::Mat pinhole = truth_renderer_->render({pose}).tile(0);
    if (lens_.empty()) return pinhole.clone();
    cv::Mat frame;
    cv::remap(pinhole, frame, lens_, cv::noArray(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
    return frame;
  }
  nav::FrameMeasurer* measurer() { return measurer_.get(); }
  TruthFrames* truth_frames() { return truth_frames_.get(); }

 private:
  std::unique_ptr<nav::FrameMeasurer> measurer_;
  std::unique_ptr<render::BatchRenderer> truth_renderer_;
  cv::Mat lens_;  // render_truth's lens (vision::pinhole_positions); empty without distortion
  std::unique_ptr<TruthFrames> truth_frames_;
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
  return std::make_unique<SensorRig>(scenario_, meshes_->predicted, meshes_->truth);
}

namespace {

// A run abandoned because the ensemble was interrupted (never escapes run_all).
struct Interrupted {};

// The phase the autopilot flies at trajectory time t: contact once the schedule holds the
// contact position (a transition counts as its approach phase until it ends there).
nav::Phase phase_at(const dynamics::FormationSchedule& schedule, double t_s) {
  using Mode = dynamics::FormationSchedule::Mode;
  using Position = dynamics::FormationPosition;
  switch (schedule.mode) {
    case Mode::kContact:
      return nav::Phase::kContact;
    case Mode::kPrecontact:
      return nav::Phase::kPrecontact;
    case Mode::kTransition:
      break;
  }
  const bool after = t_s >= schedule.t_start_s + schedule.duration_s;
  const bool before = t_s < schedule.t_start_s;
  const bool contact = (after && schedule.to == Position::kContact) ||
                       (before && schedule.from == Position::kContact);
  return contact ? nav::Phase::kContact : nav::Phase::kPrecontact;
}

}  // namespace

RunResult MonteCarlo::run(int run_index) const {
  const std::unique_ptr<SensorRig> rig = make_rig();
  return run_with(run_index, rig.get());
}

RunResult MonteCarlo::run(int run_index, io::DatasetWriter& dataset) const {
  const std::unique_ptr<SensorRig> rig = make_rig();
  return run_with(run_index, rig.get(), nullptr, &dataset);
}

RunResult MonteCarlo::run(int run_index, const RunObserver& observer,
                          io::DatasetWriter* dataset) const {
  const std::unique_ptr<SensorRig> rig = make_rig();
  return run_with(run_index, rig.get(), nullptr, dataset, &observer);
}

RunResult MonteCarlo::run_with(int run_index, SensorRig* rig, const std::atomic<bool>* interrupt,
                               io::DatasetWriter* dataset, const RunObserver* observer) const {
  const Scenario& s = scenario_;
  const filter::MatC consider_P = s.filter.consider.covariance();
  RunResult out;
  out.run_index = run_index;
  out.run_seed = run_seed(s.seed, run_index);
  // The truth: the scenario's, or this run's own when the tanker and the receiver move.
  std::mt19937_64 truth_rng(stream_seed(out.run_seed, kTruthStream));
  std::unique_ptr<TruthTables> own_truth;
  if (s.image.truth.enabled && s.image.truth.motion.any()) {
    own_truth = std::make_unique<TruthTables>(s, &truth_rng);
  }
  const TruthTables& T = own_truth ? *own_truth : *truth_;
  TruthFrames* truth_frames = rig != nullptr ? rig->truth_frames() : nullptr;
  TrueCamera true_camera;
  filter::CameraMount true_mount = s.filter.camera;
  if (truth_frames != nullptr) {
    true_camera = truth_frames->start_run(truth_rng, T.t0_s);
    true_mount.C_W_c = true_camera.rotation * s.filter.camera.C_W_c;
    true_mount.p_c_W_m = s.filter.camera.p_c_W_m + true_camera.lever_arm_error_W_m;
  }
  // One distribution per stream: libstdc++'s caches a second draw, which must not cross streams.
  std::normal_distribution<double> normal(0.0, 1.0);
  std::normal_distribution<double> sensor_normal(0.0, 1.0);

  // Initial estimate: the truth, moved by the configured random lead errors (section 4.2.2).
  const filter::Mat24 P0 = initial_covariance(s);
  filter::Vec24 dx0 = filter::Vec24::Zero();
  {
    std::mt19937_64 rng(stream_seed(out.run_seed, kInitialStream));
    if (s.initial_error.from_covariance) {
      // Every error state from P0 but the biases, whose truth the IMU simulator draws (their
      // estimates start at zero, consistently with P0's bias sigmas).
      for (int i = 0; i < filter::kStateDim; ++i) {
        const bool bias = i >= filter::ix::kAccBias && i < filter::ix::kPosL;
        const double n = normal(rng);
        if (!bias) dx0(i) = std::sqrt(P0(i, i)) * n;
      }
    }
    for (int k = 0; k < 3 && !s.initial_error.from_covariance; ++k) {
      const double sp = s.initial_error.lead_position_ned_sigma_m(k);
      const double sa = s.initial_error.lead_rpy_sigma_rad(k);
      const double np = normal(rng);
      const double na = normal(rng);
      dx0(filter::ix::kPosL + k) = sp * np;
      dx0(filter::ix::kAttL + k) = sa * na;
    }
  }
  // truth = estimate [+] dx, so the estimate is the truth moved by -dx (to first order).
  filter::NominalState x0 = filter::boxplus(T.initial, -dx0);
  // Recording: the estimate starts from the initial state as the dataset holds it.
  if (dataset != nullptr) x0 = dataset->write_initial_state(x0, &P0);
  // A watched run measures through the observer's wrapper (which forwards every call).
  std::unique_ptr<nav::FrameMeasurer> watched;
  if (observer != nullptr && observer->wrap && rig != nullptr) {
    watched = observer->wrap(rig->measurer());
  }
  nav::RelativeNavigator nav(navigator_config(s), x0, P0, {},
                             watched          ? watched.get()
                             : rig != nullptr ? rig->measurer()
                                              : nullptr);
  double frame_t_s = kNaN;  // the capture time of this epoch's frame
  ins::ImuSimulator imu(s.filter.imu, stream_seed(out.run_seed, kImuStream));
  std::mt19937_64 sensor_rng(stream_seed(out.run_seed, kSensorStream));
  // Faults draw from their own stream: a scenario without faults is unchanged by them.
  std::mt19937_64 fault_rng(stream_seed(out.run_seed, kFaultStream));
  const FaultConfig& faults = s.faults;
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
      nav.feed_imu(sample);
    }
    FrameOutcome status = FrameOutcome::kNone;
    FrameFault fault = FrameFault::kNone;
    double nis = kNaN;
    double latency_ms = kNaN;
    // The measurement and the pose it should have found (the truth through the believed
    // mount, with the frame's jitter): the search's own error.
    std::optional<geo::RelativePoseMeasurement> measured;
    geo::RelativePose meas_truth = T.pose[e];
    frame_t_s = kNaN;
    cv::Mat delivered_frame;  // for the observer
    if (ep.sensor) {
      const double t_s = nav.filter().nominal().wing.t_s;
      frame_t_s = t_s;
      fault = faults.any() ? draw_frame_fault(faults, t_s - T.t0_s, fault_rng) : FrameFault::kNone;
      // A pose sensor has no pixels to occlude.
      if (fault == FrameFault::kOccluded && s.sensor == SensorKind::kSynthetic) {
        fault = FrameFault::kNone;
      }
      // A stale frame shows the pose of age_s earlier (the latest epoch at or before then).
      std::size_t pose_epoch = e;
      if (fault == FrameFault::kStale) {
        const double t_then = T.solution[e].t_s - faults.stale_age_s;
        while (pose_epoch > 0 && T.solution[pose_epoch].t_s > t_then + 1e-9) --pose_epoch;
      }
      const geo::RelativePose& truth_pose = T.pose[pose_epoch];
      const auto start = std::chrono::steady_clock::now();
      if (fault == FrameFault::kDropout) {
        status = FrameOutcome::kDropout;  // no frame: nothing attempted
      } else if (s.sensor == SensorKind::kSynthetic && fault == FrameFault::kBlank) {
        status = FrameOutcome::kNoTarget;
        nav.note_missed_measurement(status);
      } else if (s.sensor == SensorKind::kSynthetic) {
        geo::RelativePoseMeasurement z;
        z.t_s = t_s;
        z.pose = truth_pose.boxplus(draw6(s.synthetic.sigma));
        z.R = s.synthetic.sigma.cwiseAbs2().asDiagonal();
        const nav::FrameReport r = nav.feed_pose(z);
        if (r.measured) measured = r.measurement;
        status = r.outcome;
        if (status == FrameOutcome::kAccepted) nis = r.nis;
        latency_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                .count();
      } else {
        const ImageSensorConfig& ic = s.image;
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
        if (!redelivered && truth_frames != nullptr) {
          // The true camera's view, at its true capture time (stamped t_s).
          const double t_cap = T.solution[pose_epoch].t_s + true_camera.time_offset_s;
          const filter::NominalState x = T.at(t_cap);
          const geo::RelativePose p = filter::relative_pose(x.wing, x.lead, true_mount);
          const geo::Lla lla = geo::ecef_to_lla(x.wing.p_eb_e);
          const geo::Mat3 C_W_n = geo::C_e_n(lla.lat_rad, lla.lon_rad) * x.wing.C_b_e;
          const geo::Mat3 C_c_n = C_W_n * true_mount.C_W_c.transpose();
          frame = truth_frames->frame(t_cap, p.boxplus(jitter), C_c_n);
        } else if (!redelivered) {
          frame = rig->render_truth(truth_pose.boxplus(jitter));
        }
        if (!redelivered) apply_sensor_effects(frame, ic, sensor_rng);
        if (fault == FrameFault::kBlank) blank_frame(frame, faults.blank_level);
        if (fault == FrameFault::kOccluded) occlude(frame, faults, fault_rng);
        if (dataset != nullptr) dataset->write_image(t_s, frame);  // the frame searched below
        if (faults.stale_probability > 0.0) {
          delivered.emplace_back(t_s, frame.clone());
          while (delivered.front().first < t_s - keep_s) delivered.pop_front();
        }
        const nav::FrameReport r = nav.feed_frame(t_s, frame);
        if (observer != nullptr) delivered_frame = frame;
        if (r.measured) measured = r.measurement;
        meas_truth = T.pose[e].boxplus(jitter);
        status = r.outcome;
        if (status == FrameOutcome::kAccepted) nis = r.nis;
        latency_ms = r.latency_s * 1e3;
      }
    }
    // Recording: truth at every epoch, so the replay logs (and steps its covariance at) the
    // same epochs.
    if (dataset != nullptr) {
      dataset->write_truth(nav.filter().nominal().wing.t_s, T.nominal[e], imu.gyro_bias_rad_per_s(),
                           imu.accel_bias_m_per_s2());
    }
    // The logged covariance is that of the logged time.
    // The phase flown (the autopilot's, from the schedule): it sets the alert limit.
    nav.set_phase(phase_at(s.formation.schedule, nav.filter().nominal().wing.t_s));
    const nav::Solution est = nav.solution(nav::CovarianceAt::kNow);
    RunSample row = eval::make_row(est.relative, &T.solution[e]);
    eval::set_integrity(row, est.integrity);
    row.status = status;
    row.fault = fault;
    row.nis = nis;
    row.latency_ms = latency_ms;
    row.vision_ok = nav.health().vision_ok ? 1.0 : 0.0;
    if (measured) eval::set_measurement(row, *measured, meas_truth, consider_P);
    if (observer != nullptr && observer->on_row) {
      observer->on_row(row, est, T.solution[e], nav.filter().nominal().wing, frame_t_s,
                       delivered_frame);
    }
    out.samples.push_back(row);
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
