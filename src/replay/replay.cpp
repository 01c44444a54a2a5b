#include <prenav/io/config.hpp>
#include <prenav/replay/replay.hpp>

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <thread>

namespace prenav::replay {

using Clock = std::chrono::steady_clock;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The measurer of another, with an artificial processing delay after each frame (the real-time
// replay's image_delay_s: a slow image update made deterministic).
class DelayedMeasurer final : public nav::FrameMeasurer {
 public:
  DelayedMeasurer(std::unique_ptr<nav::FrameMeasurer> inner, double delay_s)
      : inner_(std::move(inner)), delay_s_(delay_s) {}
  update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                               const cv::Mat& frame, double t_s) override {
    update::UpdateResult r = inner_->measure(predicted, prior, frame, t_s);
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s_));
    return r;
  }

 private:
  std::unique_ptr<nav::FrameMeasurer> inner_;
  double delay_s_;
};

}  // namespace

ReplayConfig read_replay_config(const std::string& path,
                                const std::vector<std::string>& config_dirs) {
  ReplayConfig c;
  double history_s = 0.0;  // 0: the navigator's own
  const io::ConfigNode root = io::ConfigNode::load_file(path);
  if (root.has("replay")) {
    const io::ConfigNode r = root.child("replay");
    c.name = r.get_string_or("name", c.name);
    c.data.policy = r.get_enum_or("bad_input", io::kBadInputPolicyNames, c.data.policy);
    c.data.max_gap_intervals =
        r.get_in_range_or("max_gap_intervals", 1.0, 1e9, c.data.max_gap_intervals);
    c.speed = r.get_positive_or("speed", c.speed);
    c.image_delay_s = r.get_nonnegative_or("image_delay_s", c.image_delay_s);
    history_s = r.get_positive_or("max_delay_s", history_s);
    r.finish();
  }
  c.navigator = nav::read_navigator_config(path, config_dirs, {"replay"});
  if (history_s > 0.0) c.navigator.history_s = history_s;
  return c;
}

filter::RelativeNavSolution truth_solution(const io::TruthRecord& truth) {
  return filter::relative_solution(filter::nominal_from(truth.wing.nav, truth.lead.nav));
}

eval::EnsembleInfo replay_info(const ReplayConfig& config, const io::Dataset& data) {
  eval::EnsembleInfo i;
  i.scenario = config.name;
  i.description = "replay of " + data.root;
  i.sensor = data.camera && config.navigator.has_image ? "image" : "none";
  i.imu = config.navigator.filter.imu.name;
  i.runs_total = 1;
  i.seed = 0;
  if (!data.imu_records.empty()) {
    const std::int64_t t0 = data.initial ? data.initial->t_ns : data.imu_records.front().t_ns;
    i.duration_s = io::to_s(data.imu_records.back().t_ns - t0);
  }
  i.sensor_rate_hz = data.camera ? data.camera->rate_hz : 0.0;
  return i;
}

ReplayEngine::ReplayEngine(ReplayConfig config, const io::Dataset& data,
                           nav::MeasurerFactory measure, const FactoryWrapper& wrap)
    : config_(std::move(config)), data_(data), factory_(std::move(measure)) {
  nav::NavigatorConfig& n = config_.navigator;
  if (data_.camera) {
    n.filter.camera = data_.camera->mount;
    n.image.renderer.camera = data_.camera->intrinsics;
  }
  n.has_image = n.has_image && data_.camera.has_value();
  n.mode = config_.realtime ? nav::WorkerMode::kThread : nav::WorkerMode::kSynchronous;
  if (n.has_image && !factory_) factory_ = nav::image_measurer_factory(n.image);
  if (wrap && factory_) factory_ = wrap(std::move(factory_));
  if (config_.realtime && config_.image_delay_s > 0.0 && factory_) {
    factory_ = [inner = factory_, delay = config_.image_delay_s] {
      return std::make_unique<DelayedMeasurer>(inner(), delay);
    };
  }
}

ReplayResult ReplayEngine::run(const RowCallback& on_row, const std::atomic<bool>* stop) {
  const io::Dataset& d = data_;
  const ReplayConfig& c = config_;
  result_ = ReplayResult{};
  ReplayResult& out = result_;
  out.skipped = d.skipped;
  out.run.run_index = 0;

  // Initial estimate: the dataset's, else the truth at its first record.
  filter::NominalState x0;
  filter::Mat24 P0 = c.navigator.filter.initial_covariance();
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
  const bool measuring = c.navigator.has_image && static_cast<bool>(factory_);
  nav::NavigatorConfig nc = c.navigator;
  nc.has_image = measuring;
  nav::RelativeNavigator nav(nc, x0, P0, factory_);
  // navigator() while this run lasts (also when it throws).
  struct Expose {
    const nav::RelativeNavigator** slot;
    ~Expose() { *slot = nullptr; }
  } expose{&navigator_};
  navigator_ = &nav;

  // Each frame's row: the frame reports (and revisions) land there.
  std::vector<std::size_t> frame_row;
  // The truth pose in the camera of each row (where the dataset has ground truth): what the
  // image update should have measured.
  std::vector<std::optional<geo::RelativePose>> row_truth_pose;
  const filter::MatC consider_P = c.navigator.filter.consider.covariance();
  nav.set_frame_callback([&](const nav::FrameReport& r) {
    const auto id = static_cast<std::size_t>(r.frame_id);
    if (id >= frame_row.size()) return;
    eval::RunSample& row = out.run.samples[frame_row[id]];
    if (r.measured && row_truth_pose[frame_row[id]]) {
      eval::set_measurement(row, r.measurement, *row_truth_pose[frame_row[id]], consider_P);
    }
    row.status = r.outcome;
    row.nis = r.outcome == nav::FrameOutcome::kAccepted ? r.nis : kNaN;
    if (r.revised) return;
    switch (r.outcome) {
      case nav::FrameOutcome::kDroppedBusy:
        ++out.dropped_busy;
        return;
      case nav::FrameOutcome::kRepeatedFrame:
      case nav::FrameOutcome::kTooOld:
      case nav::FrameOutcome::kTooLate:
        return;  // not measured
      default:
        break;
    }
    row.latency_ms = r.latency_s * 1e3;
    out.latency_ms.push_back(row.latency_ms);
  });
  // A delayed measurement revises the rows after its capture.
  std::vector<std::optional<filter::RelativeNavSolution>> row_truth;
  nav.set_revision_callback([&](std::int64_t mark, const nav::Solution& s) {
    const auto k = static_cast<std::size_t>(mark);
    if (k >= out.run.samples.size()) return;
    eval::RunSample& row = out.run.samples[k];
    eval::RunSample fresh = eval::make_row(s.relative, row_truth[k] ? &*row_truth[k] : nullptr);
    eval::keep_frame_fields(fresh, row);
    eval::set_integrity(fresh, s.integrity);
    row = fresh;
    out.estimates[k] = s.relative;
  });

  const std::string cam_csv = d.root + "/cam0/data.csv";
  const cv::Size frame_size =
      d.camera ? cv::Size(d.camera->intrinsics.width, d.camera->intrinsics.height) : cv::Size();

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
    std::optional<filter::RelativeNavSolution> tru;
    if (truth != nullptr) tru = truth_solution(*truth);
    // The row exists before the frame is fed: its report lands in it.
    out.run.samples.emplace_back();
    out.estimates.emplace_back();
    row_truth.push_back(tru);
    if (truth != nullptr) {
      const filter::NominalState xt = filter::nominal_from(truth->wing.nav, truth->lead.nav);
      row_truth_pose.emplace_back(
          filter::relative_pose(xt.wing, xt.lead, c.navigator.filter.camera));
    } else {
      row_truth_pose.emplace_back();
    }
    eval::RunSample& placeholder = out.run.samples.back();
    placeholder.nis = kNaN;
    placeholder.latency_ms = kNaN;
    if (image != nullptr) ++out.images;
    if (image != nullptr && measuring) {
      io::DataIssue issue;
      const cv::Mat frame = io::read_image(*image, cam_csv, frame_size, &issue);
      if (frame.empty()) {
        if (c.data.policy == io::BadInputPolicy::kFail) {
          out.run.samples.pop_back();
          out.estimates.pop_back();
          row_truth.pop_back();
          row_truth_pose.pop_back();
          throw io::DatasetError(issue);
        }
        out.skipped.push_back(issue);
        placeholder.status = nav::FrameOutcome::kBadImage;
      } else {
        frame_row.push_back(row_index);
        if (nav.frames_pending() > 0) ++out.waited;
        const nav::FrameReport r = nav.feed_frame(io::to_s(t_ns), frame);
        if (r.outcome == nav::FrameOutcome::kPending) {
          out.run.samples[row_index].status = nav::FrameOutcome::kPending;
        }
      }
    }
    // The logged covariance is that of the logged time; the row is the mark.
    const nav::Solution est =
        nav.solution(nav::CovarianceAt::kNow, static_cast<std::int64_t>(row_index));
    eval::RunSample& slot = out.run.samples[row_index];
    eval::RunSample row = eval::make_row(est.relative, tru ? &*tru : nullptr);
    eval::keep_frame_fields(row, slot);
    eval::set_integrity(row, est.integrity);
    row.vision_ok = nav.health().vision_ok ? 1.0 : 0.0;
    slot = row;
    out.estimates[row_index] = est.relative;
    out.row_t_ns.push_back(t_ns);
    out.row_has_truth.push_back(truth != nullptr);
    if (c.realtime) out.available.push_back(row);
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
    if (stop != nullptr && stop->load()) {
      out.interrupted = true;
      break;
    }
    if (c.realtime) {
      const auto due =
          wall0 + std::chrono::duration_cast<Clock::duration>(
                      std::chrono::duration<double>(io::to_s(r.t_ns - t0_ns) / c.speed));
      std::this_thread::sleep_until(due);
    }
    nav.feed_imu(io::imu_sample_of(r, previous_ns));
    previous_ns = r.t_ns;
    epochs_until(r.t_ns);
  }
  nav.flush();  // the measurements still in flight
  out.delayed_updates = nav.delayed_updates();
  out.max_repropagated_samples = nav.max_repropagated_samples();
  for (const eval::RunSample& s : out.run.samples) {
    out.updates_applied += s.status == nav::FrameOutcome::kAccepted;
  }
  // Images after the last IMU sample cannot be applied at their time.
  if (d.stop_at && !out.interrupted) throw io::DatasetError(*d.stop_at);
  return out;
}

}  // namespace prenav::replay
