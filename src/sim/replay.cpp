#include <prenav/filter/ekf.hpp>
#include <prenav/filter/health.hpp>
#include <prenav/io/config.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/replay.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/update/health.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/frame_history.hpp>

#include <Eigen/Cholesky>
#include <fmt/core.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

namespace prenav::sim {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double wrap_deg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0.0) a += 360.0;
  return a - 180.0;
}

// The row of monte_carlo.cpp, truth fields NaN without truth.
RunSample make_row(const filter::RelativeNavSolution& est, const filter::RelativeNavSolution* tru) {
  RunSample row;
  row.nis = kNaN;
  row.latency_ms = kNaN;
  row.t_s = est.t_s;
  row.est_p_W_m = est.p_LW_W_m;
  row.est_rpy_deg = geo::dcm_to_euler(est.C_L_W) * kRadToDeg;
  row.sigma_p_W_m = est.cov_W.diagonal().head<3>().cwiseSqrt();
  row.sigma_att_W_deg = est.cov_W.diagonal().tail<3>().cwiseSqrt() * kRadToDeg;
  if (tru == nullptr) {
    const geo::Vec3 nan3 = geo::Vec3::Constant(kNaN);
    row.truth_p_W_m = row.truth_rpy_deg = row.err_p_W_m = row.err_att_W_deg = nan3;
    row.res_p_n_m = row.res_rpy_deg = nan3;
    row.nees = kNaN;
    return row;
  }
  const geo::Vec6 err = filter::relative_error_W(*tru, est);
  row.truth_p_W_m = tru->p_LW_W_m;
  row.truth_rpy_deg = geo::dcm_to_euler(tru->C_L_W) * kRadToDeg;
  row.err_p_W_m = err.head<3>();
  row.err_att_W_deg = err.tail<3>() * kRadToDeg;
  row.res_p_n_m = est.p_LW_n_m - tru->p_LW_n_m;
  for (int k = 0; k < 3; ++k)
    row.res_rpy_deg(k) = wrap_deg(row.est_rpy_deg(k) - row.truth_rpy_deg(k));
  const Eigen::LDLT<geo::Mat6> ldlt(est.cov_W);
  row.nees = err.dot(ldlt.solve(err));
  return row;
}

struct Job {
  int id = 0;
  geo::RelativePose predicted;
  geo::Mat6 prior;
  cv::Mat frame;
  double t_s = 0.0;
};

struct Done {
  int id = 0;
  update::UpdateResult result;
};

// The image update on its own thread: jobs in, results out, FIFO.
class MeasureWorker {
 public:
  MeasureWorker(MeasureFactory factory, double delay_s)
      : factory_(std::move(factory)), delay_s_(delay_s), thread_([this] { loop(); }) {}
  ~MeasureWorker() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void submit(Job job) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      jobs_.push_back(std::move(job));
    }
    cv_.notify_all();
  }
  // The next finished result; waits for it when `wait`.
  std::optional<Done> poll(bool wait) {
    std::unique_lock<std::mutex> lock(mutex_);
    if (wait) cv_.wait(lock, [&] { return !done_.empty() || error_; });
    if (error_) std::rethrow_exception(error_);
    if (done_.empty()) return std::nullopt;
    Done d = std::move(done_.front());
    done_.pop_front();
    return d;
  }

 private:
  void loop() {
    try {
      MeasureFn measure = factory_();
      for (;;) {
        Job job;
        {
          std::unique_lock<std::mutex> lock(mutex_);
          cv_.wait(lock, [&] { return stop_ || !jobs_.empty(); });
          if (stop_) return;
          job = std::move(jobs_.front());
          jobs_.pop_front();
        }
        Done d{job.id, measure(job.predicted, job.prior, job.frame, job.t_s)};
        if (delay_s_ > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s_));
        {
          const std::lock_guard<std::mutex> lock(mutex_);
          done_.push_back(std::move(d));
        }
        cv_.notify_all();
      }
    } catch (...) {
      const std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::current_exception();
      cv_.notify_all();
    }
  }

  MeasureFactory factory_;
  double delay_s_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Job> jobs_;
  std::deque<Done> done_;
  std::exception_ptr error_;
  bool stop_ = false;
  std::thread thread_;
};

// What happened after the oldest pending image's capture, to re-propagate through.
struct Event {
  // kRepeated: a frame refused as a repeat (vision/frame_history.hpp), a rejection the
  // monitor must count again when the buffer is re-applied.
  enum Kind { kImu, kEpoch, kImage, kRepeated } kind = kImu;
  ins::ImuSample imu;
  int job = 0;  // kImage: the job; kEpoch: the row logged there
};

}  // namespace

// ---- configuration -------------------------------------------------------------------------

ReplayConfig read_replay_config(const std::string& path,
                                const std::vector<std::string>& config_dirs) {
  const io::ConfigNode root = io::ConfigNode::load_file(path);
  ReplayConfig c;
  const fs::path dir = fs::absolute(path).parent_path();
  if (root.has("scenario")) {
    const Scenario s = read_scenario(path, config_dirs);
    c.name = s.name;
    c.filter = s.filter;
    if (s.sensor == SensorKind::kImage) {
      c.model_path = s.image.model_path;
      c.renderer = s.image.renderer;
      c.update = s.image.update;
      if (s.image.jitter.add_to_R) c.extra_R_sigma = s.image.jitter.sigma;
    }
    return c;
  }
  std::vector<std::string> dirs{dir.string(), dir.parent_path().string()};
  dirs.insert(dirs.end(), config_dirs.begin(), config_dirs.end());
  if (root.has("replay")) {
    const io::ConfigNode r = root.child("replay");
    c.name = r.get_string_or("name", c.name);
    c.data.policy = io::policy_from_name(r.get_choice_or("bad_input", {"fail", "skip"}, "fail"));
    if (r.has("max_gap_intervals"))
      c.data.max_gap_intervals = r.get_in_range("max_gap_intervals", 1.0, 1e9);
    if (r.has("speed")) c.speed = r.get_positive("speed");
    if (r.has("image_delay_s")) c.image_delay_s = r.get_nonnegative("image_delay_s");
    if (r.has("max_delay_s")) c.max_delay_s = r.get_positive("max_delay_s");
    r.finish();
  }
  c.filter = filter::load_filter_config(root.child("filter"), dirs);
  if (root.has("image")) {
    const io::ConfigNode img = root.child("image");
    fs::path model = img.get_string("model");
    if (model.is_relative()) model = dir / model;
    if (!fs::exists(model)) img.fail("model", "no such file: " + model.string());
    c.model_path = model.lexically_normal().string();
    if (img.has("renderer"))
      c.renderer = render::RendererConfig::from_config(img.child("renderer"));
    if (img.has("update")) c.update = update::UpdateConfig::from_config(img.child("update"));
    if (img.has("extra_R_sigma_position_m")) {
      c.extra_R_sigma.head<3>() = img.get_vec3("extra_R_sigma_position_m");
    }
    if (img.has("extra_R_sigma_attitude_deg")) {
      c.extra_R_sigma.tail<3>() = img.get_vec3("extra_R_sigma_attitude_deg") * kDegToRad;
    }
    if ((c.extra_R_sigma.array() < 0.0).any())
      img.fail("extra_R_sigma_position_m", "sigmas must be >= 0");
    img.finish();
  }
  root.finish();
  return c;
}

MeasureFactory image_updater_factory(const ReplayConfig& config,
                                     const render::CameraIntrinsics& camera) {
  auto mesh = std::make_shared<const render::Mesh>(render::load_model(config.model_path));
  render::RendererConfig rc = config.renderer;
  rc.camera = camera;
  const update::UpdateConfig uc = config.update;
  return [mesh, rc, uc]() -> MeasureFn {
    auto pyramid = std::make_shared<update::RendererPyramid>(rc, *mesh, uc.required_downscales());
    auto updater = std::make_shared<update::ImageUpdater>(uc, pyramid->levels());
    return [pyramid, updater](const geo::RelativePose& p, const geo::Mat6& P, const cv::Mat& f,
                              double t_s) { return updater->update(p, P, f, t_s); };
  };
}

io::ImuSensorInfo imu_sensor_info(const Scenario& s) {
  const ins::ImuErrorModel& m = s.filter.imu;
  io::ImuSensorInfo i;
  i.rate_hz = 1.0 / m.sample_interval_s;
  i.preset = m.name;
  // Kalibr's white-noise densities are the random walks; its random walks the bias drives.
  i.gyroscope_noise_density = m.gyro_arw_rad_per_sqrt_s;
  i.gyroscope_random_walk = std::sqrt(m.gyro_bias_driving_psd());
  i.accelerometer_noise_density = m.accel_vrw_m_per_s_per_sqrt_s;
  i.accelerometer_random_walk = std::sqrt(m.accel_bias_driving_psd());
  return i;
}

std::optional<io::CameraSensorInfo> camera_sensor_info(const Scenario& s) {
  if (s.sensor != SensorKind::kImage) return std::nullopt;
  return io::CameraSensorInfo{s.sensor_rate_hz, s.image.renderer.camera, s.filter.camera};
}

filter::RelativeNavSolution truth_solution(const io::TruthRecord& truth) {
  return filter::relative_solution(filter::nominal_from(truth.wing.nav, truth.lead.nav));
}

EnsembleInfo replay_info(const ReplayConfig& config, const io::Dataset& data) {
  EnsembleInfo i;
  i.scenario = config.name;
  i.description = "replay of " + data.root;
  i.sensor = data.camera && !config.model_path.empty() ? "image" : "none";
  i.imu = config.filter.imu.name;
  i.runs_total = 1;
  i.seed = 0;
  if (!data.imu_records.empty()) {
    const std::int64_t t0 = data.initial ? data.initial->t_ns : data.imu_records.front().t_ns;
    i.duration_s = io::to_s(data.imu_records.back().t_ns - t0);
  }
  i.sensor_rate_hz = data.camera ? data.camera->rate_hz : 0.0;
  return i;
}

// ---- the engine ----------------------------------------------------------------------------

ReplayEngine::ReplayEngine(ReplayConfig config, const io::Dataset& data, MeasureFactory measure)
    : config_(std::move(config)), data_(data), factory_(std::move(measure)) {
  if (data_.camera) config_.filter.camera = data_.camera->mount;
  if (!factory_ && data_.camera && !config_.model_path.empty()) {
    factory_ = image_updater_factory(config_, data_.camera->intrinsics);
  }
}

ReplayEngine::~ReplayEngine() = default;

ReplayResult ReplayEngine::run(const RowCallback& on_row) {
  const io::Dataset& d = data_;
  const ReplayConfig& c = config_;
  result_ = ReplayResult{};
  ReplayResult& out = result_;
  out.skipped = d.skipped;
  out.run.run_index = 0;

  // Initial estimate: the dataset's, else the truth at its first record.
  filter::NominalState x0;
  filter::Mat24 P0 = c.filter.initial_covariance();
  std::int64_t t0_ns = 0;
  if (d.initial) {
    x0 = d.initial->x;
    t0_ns = d.initial->t_ns;
    if (d.initial->P0) P0 = *d.initial->P0;
  } else if (!d.truth.empty()) {
    x0 = filter::nominal_from(d.truth.front().wing.nav, d.truth.front().lead.nav);
    t0_ns = d.truth.front().t_ns;
  } else {
    if (d.stop_at) throw io::DatasetError(*d.stop_at);
    throw io::DatasetError(io::DataIssue{"missing_file", d.root + "/initial_state.yaml", 0,
                                         "missing, and no ground truth to start the filter from"});
  }
  filter::RelativeNavFilter ekf(c.filter, x0, P0);
  // The simulator's measurement integrity policy (filter/health.hpp): NIS gate, widened prior
  // while re-acquiring.
  filter::IntegrityMonitor monitor(c.filter.integrity);
  vision::FrameHistory frames(c.filter.integrity.repeated_frame_window_s);

  const std::string cam_csv = d.root + "/cam0/data.csv";
  const cv::Size frame_size =
      d.camera ? cv::Size(d.camera->intrinsics.width, d.camera->intrinsics.height) : cv::Size();
  const bool measuring = d.camera && static_cast<bool>(factory_);
  const bool realtime = c.realtime && measuring;  // the image update on its own thread
  const bool paced = c.realtime;

  // Sequential measuring, on this thread.
  MeasureFn measure;
  // Real time: the worker thread, the pending measurements and the re-propagation buffer.
  std::unique_ptr<MeasureWorker> worker;
  std::optional<filter::RelativeNavFilter> base;  // snapshot at the oldest pending capture
  std::optional<filter::IntegrityMonitor> base_monitor;
  int base_job = -1;
  std::vector<Event> events;
  std::vector<Event> rest;
  const std::size_t capacity =
      static_cast<std::size_t>(std::ceil(c.max_delay_s * d.imu.rate_hz * 1.1)) + 64;
  struct PendingInfo {
    std::size_t row = 0;
    Clock::time_point captured;
  };
  std::vector<PendingInfo> jobs;  // by job id
  std::vector<std::optional<filter::RelativeNavSolution>> row_truth;
  if (realtime) {
    events.reserve(capacity);
    rest.reserve(capacity);
    worker = std::make_unique<MeasureWorker>(factory_, c.image_delay_s);
  }

  // Apply one image-update result to `f`, recording it in row `row`.
  const auto apply = [&](filter::RelativeNavFilter& f, filter::IntegrityMonitor& m,
                         const update::UpdateResult& r, RunSample& s) {
    s.status = update::status_name(r.status);
    if (!r.ok()) {
      m.record(update::health_of(r.status));
      return;
    }
    geo::RelativePoseMeasurement z = r.measurement;
    z.R.diagonal() += c.extra_R_sigma.cwiseAbs2();
    filter::UpdateResult u;
    if (m.update(f, z, &u) == filter::UpdateHealth::kAccepted) {
      s.nis = u.nis;
      ++out.updates_applied;
    } else {
      s.status = "gated";
    }
  };

  // A result arrived: restore the snapshot, update, re-propagate through the buffer.
  const auto complete = [&](const Done& done) {
    if (done.id != base_job) throw std::logic_error("replay: image results out of order");
    filter::RelativeNavFilter f = *base;
    filter::IntegrityMonitor m = *base_monitor;
    apply(f, m, done.result, out.run.samples[jobs[static_cast<std::size_t>(done.id)].row]);
    int next_job = -1;
    std::optional<filter::RelativeNavFilter> next_base;
    std::optional<filter::IntegrityMonitor> next_monitor;
    rest.clear();
    for (const Event& e : events) {
      if (next_job >= 0) rest.push_back(e);
      switch (e.kind) {
        case Event::kImu:
          f.propagate(e.imu);
          break;
        case Event::kEpoch: {
          f.propagate_covariance();
          // The row of this epoch as the non-delayed replay logs it.
          const auto k = static_cast<std::size_t>(e.job);
          RunSample& row = out.run.samples[k];
          const auto& tru = row_truth[k];
          out.estimates[k] = f.state();
          RunSample fresh = make_row(out.estimates[k], tru ? &*tru : nullptr);
          fresh.status = row.status;
          fresh.nis = row.nis;
          fresh.latency_ms = row.latency_ms;
          row = fresh;
          break;
        }
        case Event::kRepeated:
          m.record(filter::UpdateHealth::kGated);
          break;
        case Event::kImage:
          if (next_job < 0) {
            next_job = e.job;
            next_base = f;
            next_monitor = m;
          }
          break;
      }
    }
    ekf = f;
    monitor = m;
    ++out.delayed_updates;
    out.max_buffered_events = std::max(out.max_buffered_events, events.size());
    events.swap(rest);
    base_job = next_job;
    base = next_base;
    base_monitor = next_monitor;
    const PendingInfo& p = jobs[static_cast<std::size_t>(done.id)];
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - p.captured).count();
    out.run.samples[p.row].latency_ms = ms;
    out.latency_ms.push_back(ms);
  };
  const auto poll = [&](bool wait) {
    if (!worker) return;
    while (base_job >= 0) {
      const std::optional<Done> done = worker->poll(wait);
      if (!done) return;
      complete(*done);
      wait = false;
    }
  };
  const auto record = [&](const Event& e) {
    if (base_job < 0) return;
    if (events.size() >= capacity) poll(true);  // too late: wait for it (bounded buffer)
    if (base_job >= 0) events.push_back(e);
  };

  // One epoch: an image and/or a truth record at t_ns.
  std::size_t next_image = 0, next_truth = 0;
  const auto epoch = [&](std::int64_t t_ns) {
    const io::ImageRecord* image = nullptr;
    const io::TruthRecord* truth = nullptr;
    if (next_image < d.images.size() && d.images[next_image].t_ns == t_ns)
      image = &d.images[next_image++];
    if (next_truth < d.truth.size() && d.truth[next_truth].t_ns == t_ns)
      truth = &d.truth[next_truth++];
    const std::size_t row_index = out.run.samples.size();
    std::string status = "none";
    double latency_ms = kNaN;
    double nis = kNaN;
    if (image != nullptr) ++out.images;
    if (image != nullptr && measuring) {
      io::DataIssue issue;
      const cv::Mat frame = io::read_image(*image, cam_csv, frame_size, &issue);
      if (frame.empty()) {
        if (c.data.policy == io::BadInputPolicy::kFail) throw io::DatasetError(issue);
        out.skipped.push_back(issue);
        status = "bad_image";
      } else if (frames.repeated(frame, io::to_s(t_ns))) {
        // A stuck or replayed buffer: nothing new to measure (refused before the search).
        status = "repeated_frame";
        monitor.record(filter::UpdateHealth::kGated);
        record(Event{Event::kRepeated, ins::ImuSample{}, 0});
      } else {
        const auto captured = Clock::now();
        const double t_s = io::to_s(t_ns);
        const geo::RelativePose predicted = ekf.predicted_measurement();
        // Re-acquiring after K rejections: the search's perturbations widen.
        const geo::Mat6 prior = ekf.measurement_covariance_prior() * monitor.prior_inflation();
        if (!realtime) {
          if (!measure) measure = factory_();
          const update::UpdateResult r = measure(predicted, prior, frame, t_s);
          RunSample applied;
          applied.nis = kNaN;
          apply(ekf, monitor, r, applied);
          status = applied.status;
          nis = applied.nis;
          latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - captured).count();
          out.latency_ms.push_back(latency_ms);
        } else {
          const int id = static_cast<int>(jobs.size());
          jobs.push_back(PendingInfo{row_index, captured});
          if (base_job < 0) {
            base = ekf;
            base_monitor = monitor;
            base_job = id;
            events.clear();
          } else {
            ++out.overlapped;  // its prior lacks the measurement in flight
            record(Event{Event::kImage, ins::ImuSample{}, id});
          }
          worker->submit(Job{id, predicted, prior, frame, t_s});
          status = "pending";
        }
      }
    }
    ekf.propagate_covariance();  // the logged covariance is that of the logged time
    record(Event{Event::kEpoch, ins::ImuSample{}, static_cast<int>(row_index)});
    std::optional<filter::RelativeNavSolution> tru;
    if (truth != nullptr) tru = truth_solution(*truth);
    const filter::RelativeNavSolution est = ekf.state();
    RunSample row = make_row(est, tru ? &*tru : nullptr);
    row.status = status;
    row.nis = nis;
    row.latency_ms = latency_ms;
    out.run.samples.push_back(row);
    out.estimates.push_back(est);
    out.row_t_ns.push_back(t_ns);
    out.row_has_truth.push_back(truth != nullptr);
    row_truth.push_back(tru);
    if (realtime) out.available.push_back(row);
    if (on_row) on_row(row, t_ns, est);
  };
  const auto epochs_until = [&](std::int64_t now_ns) {
    for (;;) {
      std::int64_t t = INT64_MAX;
      if (next_image < d.images.size()) t = std::min(t, d.images[next_image].t_ns);
      if (next_truth < d.truth.size()) t = std::min(t, d.truth[next_truth].t_ns);
      if (t > now_ns) return;
      epoch(t);
    }
  };

  // Records before the start cannot be replayed (the estimate begins at t0).
  while (next_image < d.images.size() && d.images[next_image].t_ns < t0_ns) ++next_image;
  while (next_truth < d.truth.size() && d.truth[next_truth].t_ns < t0_ns) ++next_truth;
  epochs_until(t0_ns);

  std::int64_t previous_ns = t0_ns;
  const Clock::time_point wall0 = Clock::now();
  for (const io::ImuRecord& r : d.imu_records) {
    if (r.t_ns <= t0_ns) continue;  // before the initial state (a truth-started replay)
    if (paced) {
      const auto due =
          wall0 + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(io::to_s(r.t_ns - t0_ns) / c.speed));
      std::this_thread::sleep_until(due);
      poll(false);
    }
    const ins::ImuSample s = io::imu_sample_of(r, previous_ns);
    previous_ns = r.t_ns;
    ekf.propagate(s);
    record(Event{Event::kImu, s, 0});
    epochs_until(r.t_ns);
  }
  while (base_job >= 0) poll(true);  // the measurements still in flight
  // Images after the last IMU sample cannot be applied at their time.
  if (d.stop_at) throw io::DatasetError(*d.stop_at);
  return out;
}

}  // namespace prenav::sim
