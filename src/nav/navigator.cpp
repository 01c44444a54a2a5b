#include <prenav/nav/navigator.hpp>
#include <prenav/render/model.hpp>
#include <prenav/update/pose_renderer.hpp>
#include <prenav/vision/frame_history.hpp>
#include <prenav/vision/undistort.hpp>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "navigator_impl.hpp"
#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>

namespace prenav::nav {

namespace {

// The renderer configuration with the geometry outputs the search needs.
render::RendererConfig renderer_for(const ImageConfig& c) {
  render::RendererConfig r = c.renderer;
  r.geometry_outputs = r.geometry_outputs || c.update.needs_geometry();
  return r;
}

class ImageMeasurer final : public FrameMeasurer {
 public:
  ImageMeasurer(const ImageConfig& c, const render::Mesh& mesh)
      : pyramid_(renderer_for(c), mesh, c.update.required_downscales()),
        updater_(c.update, pyramid_.levels()),
        undistort_(c.renderer.camera) {}
  update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                               const cv::Mat& frame, double t_s) override {
    return updater_.update(predicted, prior, undistort_.apply(frame), t_s);
  }

 private:
  update::RendererPyramid pyramid_;
  update::ImageUpdater updater_;
  vision::Undistorter undistort_;
};

}  // namespace

std::unique_ptr<FrameMeasurer> make_image_measurer(
    const ImageConfig& config, const std::shared_ptr<const render::Mesh>& mesh) {
  if (mesh) return std::make_unique<ImageMeasurer>(config, *mesh);
  const render::Mesh loaded = render::load_model(config.model_path);
  return std::make_unique<ImageMeasurer>(config, loaded);
}

MeasurerFactory image_measurer_factory(const ImageConfig& config) {
  auto mesh = std::make_shared<const render::Mesh>(render::load_model(config.model_path));
  return [config, mesh]() -> std::unique_ptr<FrameMeasurer> {
    return make_image_measurer(config, mesh);
  };
}

// ---- the public face ---------------------------------------------------------------------

namespace {

// The initial state and covariance a navigator can start from: finite, rotations orthonormal
// (to the 1e-6 an attitude read from 8 significant digits keeps), P0 symmetric and positive
// semi-definite (eigenvalues above -1e-12 of the largest: what symmetric round-off leaves).
void check_initial(const filter::NominalState& x0, const filter::Mat24& P0) {
  const auto bad = [](const std::string& what) {
    throw std::invalid_argument("RelativeNavigator: initial state: " + what);
  };
  const ins::NavState& w = x0.wing;
  if (!std::isfinite(w.t_s) || !w.C_b_e.allFinite() || !w.v_eb_e.allFinite() ||
      !w.p_eb_e.allFinite()) {
    bad("the wing's time, attitude, velocity and position must be finite");
  }
  if (!x0.accel_bias_b.allFinite() || !x0.gyro_bias_b.allFinite()) {
    bad("the bias estimates must be finite");
  }
  if (!std::isfinite(x0.lead.t_s) || !x0.lead.p_L_e.allFinite() || !x0.lead.v_L_L.allFinite() ||
      !x0.lead.rpy_rad.allFinite()) {
    bad("the lead's time, position, velocity and attitude must be finite");
  }
  if (!(w.C_b_e * w.C_b_e.transpose() - geo::Mat3::Identity()).isZero(1e-6) ||
      !(w.C_b_e.determinant() > 0.0)) {
    bad("the wing attitude C_b_e is not a rotation matrix (orthonormal, determinant +1)");
  }
  for (int i = 0; i < 24; ++i) {
    for (int j = 0; j < 24; ++j) {
      if (!std::isfinite(P0(i, j))) {
        bad("P0(" + std::to_string(i) + "," + std::to_string(j) + ") is not finite");
      }
    }
  }
  const double scale = P0.cwiseAbs().maxCoeff();
  for (int i = 0; i < 24; ++i) {
    if (P0(i, i) < 0.0) {
      bad("P0(" + std::to_string(i) + "," + std::to_string(i) + ") = " + std::to_string(P0(i, i)) +
          ": a variance cannot be negative");
    }
  }
  if (!(P0 - P0.transpose()).isZero(1e-9 * std::max(scale, 1e-300))) {
    bad("P0 is not symmetric");
  }
  const Eigen::SelfAdjointEigenSolver<filter::Mat24> eig(P0, Eigen::EigenvaluesOnly);
  if (eig.info() != Eigen::Success || eig.eigenvalues().minCoeff() < -1e-12 * scale) {
    bad("P0 is not positive semi-definite (smallest eigenvalue " +
        std::to_string(eig.eigenvalues().minCoeff()) + ")");
  }
}

}  // namespace

RelativeNavigator::RelativeNavigator(NavigatorConfig config, const filter::NominalState& x0,
                                     const filter::Mat24& P0, MeasurerFactory factory,
                                     FrameMeasurer* borrowed) {
  check_initial(x0, P0);
  if (!(config.history_s > 0.0) || !(config.max_frame_rate_hz > 0.0) ||
      !(config.max_gap_intervals >= 1.0) || !(config.vision_timeout_s > 0.0)) {
    throw std::invalid_argument(
        "RelativeNavigator: history_s, max_frame_rate_hz and vision_timeout_s must be > 0 and "
        "max_gap_intervals >= 1");
  }
  if (config.has_image &&
      (config.image.renderer.camera.width <= 0 || config.image.renderer.camera.height <= 0)) {
    throw std::invalid_argument(
        "RelativeNavigator: the image configuration needs a camera (renderer.camera)");
  }
  impl_ = std::make_unique<Impl>(std::move(config), x0, P0);
  Impl& I = *impl_;
  const NavigatorConfig& c = I.config;
  I.nominal_dt_s = c.filter.imu.sample_interval_s;
  I.t_s = x0.wing.t_s;
  I.t0_s = x0.wing.t_s;
  // Sizes: the samples of history_s (and a margin), a restore point per covariance step (the
  // filter takes one every period and at every frame, mark and pose measurement), and the
  // events of history_s at the highest frame rate (a frame and a log mark each).
  const double span = c.history_s * 1.25;
  const auto imu_capacity = static_cast<std::size_t>(std::ceil(span / I.nominal_dt_s)) + 64;
  const auto snap_capacity =
      static_cast<std::size_t>(std::ceil(span * (c.filter.filter_rate_hz + c.max_frame_rate_hz))) +
      16;
  const auto event_capacity = static_cast<std::size_t>(std::ceil(
                                  span * (2.0 * c.max_frame_rate_hz + c.filter.filter_rate_hz))) +
                              64;
  I.imu = detail::BoundedDeque<ImuEntry>(imu_capacity);
  I.snapshots = detail::BoundedDeque<SnapshotEntry>(snap_capacity);
  I.events = detail::BoundedDeque<Event>(event_capacity);
  I.take_snapshot(0);
  I.refresh_health();
  if (!c.has_image) return;

  const cv::Size size(c.image.renderer.camera.width, c.image.renderer.camera.height);
  I.waiting.image.create(size, CV_8UC1);
  I.job.image.create(size, CV_8UC1);
  if (c.mode == WorkerMode::kSynchronous) {
    if (borrowed != nullptr) {
      I.measurer = borrowed;
    } else {
      I.owned_measurer = factory ? factory() : make_image_measurer(c.image);
      I.measurer = I.owned_measurer.get();
    }
    return;
  }
  I.factory = factory ? std::move(factory) : image_measurer_factory(c.image);
  I.worker = std::thread([&I] { I.worker_loop(); });
  std::unique_lock<std::mutex> lock(I.mutex);
  I.cv.wait(lock, [&] { return I.worker_up; });
  if (I.worker_error) {
    lock.unlock();
    I.worker.join();
    std::rethrow_exception(I.worker_error);
  }
}

RelativeNavigator::~RelativeNavigator() {
  if (impl_ && impl_->worker.joinable()) {
    {
      const std::lock_guard<std::mutex> lock(impl_->mutex);
      impl_->stop = true;
    }
    impl_->cv.notify_all();
    impl_->worker.join();
  }
}

ImuStatus RelativeNavigator::feed_imu(const ins::ImuSample& in) noexcept {
  Impl& I = *impl_;
  if (!std::isfinite(in.t_s) || !std::isfinite(in.dt_s) || !(in.dt_s > 0.0) ||
      !in.dtheta_ib_b.allFinite() || !in.dv_ib_b.allFinite()) {
    ++I.health.imu_refused;
    return ImuStatus::kNonFinite;
  }
  if (!(in.t_s > I.t_s + kTimeTolerance_s)) {
    ++I.health.imu_refused;
    return ImuStatus::kOutOfOrder;
  }
  // Increments over more time than passed since the previous sample (beyond half a nominal
  // interval of timestamp jitter) would integrate time twice: dt_s = 1e9 s four ms on.
  if (in.dt_s > (in.t_s - I.t_s) + 0.5 * I.nominal_dt_s) {
    ++I.health.imu_refused;
    return ImuStatus::kBadInterval;
  }
  ImuStatus status = ImuStatus::kOk;
  ins::ImuSample s = in;
  const double gap_s = (in.t_s - in.dt_s) - I.t_s;
  if (gap_s > (I.config.max_gap_intervals - 1.0) * I.nominal_dt_s + kTimeTolerance_s) {
    // Bridged: the sample's rates held across the gap too (as a dataset replay does).
    const double dt = in.t_s - I.t_s;
    s.dtheta_ib_b = in.dtheta_ib_b * (dt / in.dt_s);
    s.dv_ib_b = in.dv_ib_b * (dt / in.dt_s);
    s.dt_s = dt;
    ++I.health.imu_gaps;
    status = ImuStatus::kGap;
  }
  if (I.imu.full()) {
    // The oldest sample leaves, and the restore points that need it; with none left the
    // history re-anchors at the present below.
    const std::int64_t s0 = I.imu.front().seq;
    I.imu.pop_front();
    while (!I.snapshots.empty() && I.snapshots.front().seq < s0) I.snapshots.pop_front();
    I.trim_to_snapshots();
  }
  ++I.seq;
  I.imu.push_back(ImuEntry{I.seq, s});
  I.filter.propagate(s);
  I.t_s = s.t_s;
  if (I.snapshots.empty()) {
    I.events.clear();
    I.take_snapshot(0);
  } else if (I.filter.covariance_time_s() == I.filter.nominal().wing.t_s) {
    I.take_snapshot(0);
  }
  I.trim_by_age();
  I.place_waiting();
  if (I.config.mode == WorkerMode::kThread) I.collect(false);
  I.dispatch();
  I.refresh_health();
  if (I.on_solution) I.on_solution(I.make_solution(I.filter, I.monitor));
  return status;
}

FrameReport RelativeNavigator::feed_frame(double capture_t_s, const cv::Mat& image) noexcept {
  Impl& I = *impl_;
  const auto fed = Clock::now();
  const std::int64_t id = I.next_frame_id++;
  ++I.health.frames_received;
  try {
    if (!I.config.has_image) {
      return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                      "the navigator has no image configuration");
    }
    if (image.empty() || image.cols != I.job.image.cols || image.rows != I.job.image.rows ||
        !std::isfinite(capture_t_s)) {
      return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                      "the frame is empty, of another size than the camera's, or its time is "
                      "not finite");
    }
    if (I.too_old(capture_t_s)) {
      ++I.health.frames_too_old;
      return I.report(id, capture_t_s, FrameOutcome::kTooOld, fed,
                      "captured before the oldest instant the navigator's history keeps");
    }
    if (I.frames.repeated(image, capture_t_s)) {
      // A stuck or replayed buffer: nothing new to measure (vision/frame_history.hpp); a
      // rejection at its capture time.
      std::size_t index = 0;
      Event& e = I.add_event(Event::kRecord, I.seq_at(capture_t_s), &index);
      e.record = filter::UpdateHealth::kGated;
      if (index + 1 == I.events.size() && e.seq == I.seq) {
        I.monitor.record(e.record);
      } else {
        I.repropagate_from(index);
      }
      return I.report(id, capture_t_s, FrameOutcome::kRepeatedFrame, fed,
                      "the frame is bit-identical to a recent one (a stuck or replayed buffer)");
    }
    const bool threaded = I.config.mode == WorkerMode::kThread;
    if (threaded) I.collect(false);
    // The frame policy, while a frame is being measured.
    if (threaded && I.in_flight) {
      const FramePolicy p = I.config.frame_policy;
      if (p == FramePolicy::kDropNewest || (p == FramePolicy::kQueueOne && I.waiting.used)) {
        ++I.health.frames_dropped_busy;
        return I.report(id, capture_t_s, FrameOutcome::kDroppedBusy, fed,
                        "the image update is busy (frame policy)");
      }
      if (I.waiting.used) {  // kDropOldest: the waiting frame gives way to this one
        ++I.health.frames_dropped_busy;
        if (I.waiting.placed) {
          const std::size_t i = I.event_index(I.waiting.event_id);
          if (i < I.events.size()) {
            I.events[i].filled = true;  // no result: only its covariance step stays
            I.events[i].reported = FrameOutcome::kDroppedBusy;
          }
        }
        I.waiting.used = false;
        I.report(I.waiting.frame_id, I.waiting.t_s, FrameOutcome::kDroppedBusy, I.waiting.fed,
                 "replaced by a newer frame while the image update was busy (frame policy)");
      }
    }
    I.waiting.used = true;
    I.waiting.frame_id = id;
    I.waiting.t_s = capture_t_s;
    I.waiting.fed = fed;
    I.waiting.placed = false;
    if (image.type() == CV_8UC1) {
      image.copyTo(I.waiting.image);
    } else {
      vision::to_gray_float(image).copyTo(I.waiting.image);
    }
    I.place_waiting();
    if (const std::optional<FrameReport> done = I.dispatch()) return *done;
    FrameReport pending;
    pending.frame_id = id;
    pending.capture_t_s = capture_t_s;
    pending.outcome =
        I.waiting.used || I.in_flight ? FrameOutcome::kPending : I.health.last_outcome;
    pending.nis = kNaN;
    return pending;
  } catch (const std::exception&) {
    // Only a failed allocation gets here (the frame copy).
    return I.report(id, capture_t_s, FrameOutcome::kInvalidFrame, fed,
                    "the frame could not be copied");
  }
}

FrameReport RelativeNavigator::feed_frame(double capture_t_s, const std::uint8_t* pixels, int width,
                                          int height, std::size_t stride_bytes) noexcept {
  if (pixels == nullptr || width <= 0 || height <= 0 ||
      stride_bytes < static_cast<std::size_t>(width)) {
    return feed_frame(capture_t_s, cv::Mat());
  }
  // A header over the caller's buffer (feed_frame copies it before returning).
  const cv::Mat view(height, width, CV_8UC1, const_cast<std::uint8_t*>(pixels), stride_bytes);
  return feed_frame(capture_t_s, view);
}

FrameReport RelativeNavigator::feed_pose(const geo::RelativePoseMeasurement& z) noexcept {
  Impl& I = *impl_;
  Event& e = I.add_event(Event::kPose, I.seq);
  e.has_z = true;
  e.z = z;
  I.apply(e, I.filter, I.monitor, false);
  FrameReport r;
  r.capture_t_s = I.t_s;
  r.outcome = e.reported;
  r.nis = e.nis;
  r.measured = true;
  r.measurement = z;
  if (r.outcome == FrameOutcome::kAccepted) I.health.last_accepted_t_s = I.t_s;
  I.health.last_outcome = r.outcome;
  I.health.last_frame_t_s = I.t_s;
  I.refresh_health();
  return r;
}

void RelativeNavigator::note_missed_measurement(FrameOutcome why) noexcept {
  Impl& I = *impl_;
  const std::optional<filter::UpdateHealth> h = monitor_class(why);
  if (!h) return;
  Event& e = I.add_event(Event::kRecord, I.seq);
  e.record = *h;
  I.monitor.record(*h);
  I.health.last_outcome = why;
  I.health.last_frame_t_s = I.t_s;
  I.refresh_health();
}

void RelativeNavigator::poll() noexcept {
  if (impl_->config.mode == WorkerMode::kThread) impl_->collect(false);
}

void RelativeNavigator::flush() noexcept {
  Impl& I = *impl_;
  while (I.in_flight) I.collect(true);
  if (I.waiting.used && !I.waiting.placed) {
    I.waiting.used = false;
    ++I.health.results_too_late;
    I.report(I.waiting.frame_id, I.waiting.t_s, FrameOutcome::kTooLate, I.waiting.fed,
             "the IMU never reached the frame's capture time");
  }
  I.refresh_health();
}

int RelativeNavigator::frames_pending() const noexcept {
  return (impl_->in_flight ? 1 : 0) + (impl_->waiting.used ? 1 : 0);
}

Solution RelativeNavigator::solution(CovarianceAt at, std::int64_t mark) noexcept {
  Impl& I = *impl_;
  I.refresh_health();
  if (at != CovarianceAt::kNow) return I.make_solution(I.filter, I.monitor);
  if (mark >= 0) I.add_event(Event::kMark, I.seq).tag = mark;
  return I.solution_now(I.filter, I.monitor);
}

void RelativeNavigator::set_phase(Phase phase) noexcept { impl_->phase = phase; }

void RelativeNavigator::set_solution_callback(std::function<void(const Solution&)> callback) {
  impl_->on_solution = std::move(callback);
}
void RelativeNavigator::set_frame_callback(std::function<void(const FrameReport&)> callback) {
  impl_->on_frame = std::move(callback);
}
void RelativeNavigator::set_revision_callback(
    std::function<void(std::int64_t, const Solution&)> callback) {
  impl_->on_revision = std::move(callback);
}

const NavigatorConfig& RelativeNavigator::config() const { return impl_->config; }
const filter::RelativeNavFilter& RelativeNavigator::filter() const { return impl_->filter; }
const Health& RelativeNavigator::health() const { return impl_->health; }
std::size_t RelativeNavigator::max_repropagated_samples() const { return impl_->max_repropagated; }
int RelativeNavigator::delayed_updates() const { return impl_->delayed; }

}  // namespace prenav::nav
