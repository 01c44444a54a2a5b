#pragma once
// RelativeNavigator: the one online pipeline - IMU samples and camera frames in, the tanker's
// relative pose with its covariance out. It owns the relative-navigation EKF
// (filter/ekf.hpp), the integrity monitor (filter/health.hpp), the repeated-frame check
// (vision/frame_history.hpp) and the image update (update/image_update.hpp with its renderer
// pyramid), and applies each frame's measurement at the frame's capture time.
//
//   nav::RelativeNavigator nav(config, x0, P0);
//   for (;;) {
//     nav.feed_imu(sample);                       // every IMU sample, in time order
//     if (frame) nav.feed_frame(t_capture, image);  // whenever the camera delivers
//     const nav::Solution s = nav.solution();     // whenever the autopilot wants it
//   }
//
// Per frame, in order: the repeated-frame check; the prior (predicted pose and H P H^T,
// widened while re-acquiring) at the capture time; the image update's search; the NIS gate
// and the update; re-propagation to the present. A frame is applied after the last IMU sample
// at or before its capture time (t_sample <= t_capture + 1 ns).
//
// Delayed measurements. The navigator keeps a bounded history of the last history_s seconds:
// every IMU sample, every measurement it applied, and a filter snapshot at every covariance
// step. A frame captured in the past (transport delay, a busy worker, frames out of order) is
// measured from the state reconstructed at its capture time; its result is applied there and
// the samples and measurements after it are applied again (re-propagation). Repeating the
// same operations from a snapshot repeats the same arithmetic, so a measurement applied late
// leaves exactly the estimate it would have left on time, provided its search started from
// the same prior (FramePolicy::kQueueOne guarantees that for frames in capture order).
//
// Modes. kThread: the image update runs on a worker thread the navigator owns (GL contexts
// are per thread: the worker builds its renderers); results are applied by the caller's next
// feed_imu(), feed_frame(), poll() or flush(). kSynchronous: feed_frame() measures and
// applies on the calling thread before it returns (the simulator and tests).
//
// Contract.
//  - Threads: every public member function is called from one thread at a time (the owner's
//    loop); the worker is internal. Callbacks run on the owner's thread, inside the call that
//    applied the result (never on the worker).
//  - Exceptions: the constructors throw (std::invalid_argument for a bad configuration,
//    io::ConfigError / std::runtime_error for a model that cannot be loaded, render::EglError
//    when no GL context can be had). Nothing else throws: feed_imu(), feed_frame(), poll(),
//    flush() and solution() are noexcept and report through statuses and Health.
//  - Allocation: feed_imu(), poll() and solution() do no heap allocation after construction
//    (buffers are preallocated; test/nav/allocation_test.cpp counts). feed_frame() may
//    allocate (the image update does); a user callback may allocate at will.
//  - Timing: feed_imu() is one mechanization step and, every filter period, one covariance
//    step (~0.2 ms); applying a delayed result costs a re-propagation over the delay (one
//    mechanization per sample, one covariance step per filter period of it). feed_frame() in
//    kThread mode copies the frame and returns; in kSynchronous mode it takes the image
//    update's time (tens of ms on llvmpipe).
//  - Overruns, all defined, reported and counted in Health, never a crash or a silent loss:
//    a frame arriving while the worker is busy follows FramePolicy; a frame captured before
//    the history's oldest instant is refused (kTooOld); a result whose capture time has left
//    the history is dropped (kTooLate); an IMU sample out of order or not finite is refused
//    (ImuStatus); a gap in the IMU stream is bridged with the next sample's rates (kGap).
#include <prenav/filter/config.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/health.hpp>
#include <prenav/filter/protection.hpp>
#include <prenav/geo/relative_pose.hpp>
#include <prenav/ins/imu_sample.hpp>
#include <prenav/nav/outcome.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/update/image_update.hpp>

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace prenav::render {
struct Mesh;
}

namespace prenav::nav {

/// What happens to a frame that arrives while the worker is measuring another (kThread mode;
/// in kSynchronous mode nothing waits).
enum class FramePolicy : std::uint8_t {
  kQueueOne,    // one frame waits; a further frame is dropped while one is waiting (the
                // waiting one keeps its place: capture order, priors with every result in)
  kDropOldest,  // one frame waits; a newer frame replaces the waiting one (freshest wins)
  kDropNewest,  // nothing waits: a frame arriving while one is measured is dropped
};
inline constexpr io::EnumName<FramePolicy> kFramePolicyNames[] = {
    {FramePolicy::kQueueOne, "queue_one"},
    {FramePolicy::kDropOldest, "drop_oldest"},
    {FramePolicy::kDropNewest, "drop_newest"}};

enum class WorkerMode : std::uint8_t { kThread, kSynchronous };
inline constexpr io::EnumName<WorkerMode> kWorkerModeNames[] = {
    {WorkerMode::kThread, "thread"}, {WorkerMode::kSynchronous, "synchronous"}};

/// The image side of the navigator: the prediction model, the renderer (its camera is the
/// calibration the navigator believes) and the image update.
struct ImageConfig {
  std::string model_path;  // model sidecar (render/model.hpp)
  render::RendererConfig renderer;
  update::UpdateConfig update;
  // Added (squared) to the diagonal of every image measurement's R: what the image update
  // does not see, e.g. the simulator's truth-image pose jitter [m m m rad rad rad].
  geo::Vec6 extra_R_sigma = geo::Vec6::Zero();
};

/// The formation phase flight software flies (it sets the alert limit of the integrity alert).
enum class Phase : std::uint8_t { kPrecontact, kContact };
inline constexpr io::EnumName<Phase> kPhaseNames[] = {{Phase::kPrecontact, "precontact"},
                                                      {Phase::kContact, "contact"}};

/// Radial alert limits per phase: the largest relative-position error the phase tolerates.
/// Contact: the boom's 5 ft envelope (Ross); pre-contact: 3 m, the station's spacing margin.
struct AlertLimits {
  double precontact_m = 3.0;
  double contact_m = 1.5;
  double of(Phase p) const { return p == Phase::kContact ? contact_m : precontact_m; }
};

struct NavigatorConfig {
  filter::FilterConfig filter;
  // Protection levels (filter/protection.hpp) and the alert limits they are held to.
  filter::ProtectionConfig protection;
  AlertLimits alert_limits;
  bool has_image = false;  // true: frames are measured with `image`; false: IMU and poses only
  ImageConfig image;
  WorkerMode mode = WorkerMode::kThread;
  FramePolicy frame_policy = FramePolicy::kQueueOne;
  double history_s = 10.0;           // how far back a frame may be applied (re-propagation horizon)
  double max_frame_rate_hz = 100.0;  // sizes the history's measurement buffer
  // An IMU sample whose interval starts more than this many nominal intervals after the
  // previous sample's end leaves a gap (bridged, counted).
  double max_gap_intervals = 1.5;
  // Vision is reported degraded when no frame was accepted for this long (frames arriving or
  // not); Health::vision_degraded_s says for how long.
  double vision_timeout_s = 3.0;
};

/// Read a navigator config file:
///   navigator:                 # optional mapping, every key optional
///     mode: thread             # thread | synchronous
///     frame_policy: queue_one  # queue_one | drop_oldest | drop_newest
///     history_s: 10
///     max_frame_rate_hz: 100
///     max_gap_intervals: 1.5
///     vision_timeout_s: 3
///   filter: {...}              # filter::load_filter_config (presets: the file's folder first)
///   image:                     # optional; without it IMU (and external poses) only
///     model: ../assets/kc135r.yaml   # relative to this file
///     renderer: {...}          # render::RendererConfig::from_config
///     update: {...}            # update::UpdateConfig::from_config
///     extra_R_sigma_position_m: [0, 0, 0]
///     extra_R_sigma_attitude_deg: [0, 0, 0]
/// Unknown top-level keys are refused unless listed in `other_top_level_keys` (a replay file
/// adds its own `replay` mapping). Errors: io::ConfigError (file:line:key).
NavigatorConfig read_navigator_config(const std::string& path,
                                      const std::vector<std::string>& config_dirs,
                                      const std::vector<std::string>& other_top_level_keys = {});

/// The image update of one thread: the search and the renderers it draws with.
class FrameMeasurer {
 public:
  virtual ~FrameMeasurer() = default;
  virtual update::UpdateResult measure(const geo::RelativePose& predicted, const geo::Mat6& prior,
                                       const cv::Mat& frame, double t_s) = 0;
};
/// Makes a measurer on the calling thread (the worker calls it; renderers are per thread).
using MeasurerFactory = std::function<std::unique_ptr<FrameMeasurer>()>;

/// The measurer of an ImageConfig: a renderer pyramid of its model and an ImageUpdater.
/// `mesh` empty: loaded from config.model_path.
std::unique_ptr<FrameMeasurer> make_image_measurer(
    const ImageConfig& config, const std::shared_ptr<const render::Mesh>& mesh = nullptr);
/// A factory for it, the model loaded once here and shared by every measurer it makes.
MeasurerFactory image_measurer_factory(const ImageConfig& config);

enum class ImuStatus : std::uint8_t {
  kOk,
  kGap,          // accepted; the gap before it was bridged with its rates
  kOutOfOrder,   // refused: not after the previous sample
  kNonFinite,    // refused: NaN or infinity, or a non-positive interval
  kBadInterval,  // refused: its interval (t_s - dt_s, t_s] starts before the previous sample
};
inline constexpr io::EnumName<ImuStatus> kImuStatusNames[] = {
    {ImuStatus::kOk, "ok"},
    {ImuStatus::kGap, "gap"},
    {ImuStatus::kOutOfOrder, "out_of_order"},
    {ImuStatus::kNonFinite, "non_finite"},
    {ImuStatus::kBadInterval, "bad_interval"}};

/// The navigator's state of health, in every Solution.
struct Health {
  FrameOutcome last_outcome = FrameOutcome::kNone;  // of the last frame judged
  double last_frame_t_s = -1.0;                     // capture time of that frame (-1: none)
  double last_accepted_t_s = -1.0;                  // capture time of the last accepted frame
  int consecutive_rejections = 0;
  bool reacquiring = false;  // K rejections in a row: the search prior is widened
  int reacquisitions = 0;    // the estimate's resets: frames accepted through the widened gate,
                             // and re-initialisations by gated frames that agreed (agree_frames)
  bool vision_ok = false;    // a frame was accepted within vision_timeout_s
  double vision_degraded_s = 0.0;  // how long vision has been degraded (0 while ok)
  int covariance_repairs = 0;
  bool covariance_finite = true;
  filter::HealthCounts counts;  // the integrity monitor's counts
  // Overruns and refusals (see the contract above).
  int frames_received = 0;
  int frames_dropped_busy = 0;
  int frames_too_old = 0;
  int results_too_late = 0;
  int imu_refused = 0;
  int imu_gaps = 0;
  int revised_outcomes = 0;    // frames whose gate decision changed when an older frame came in
  bool worker_failed = false;  // the worker's measurer threw (no further frames are measured)
};

/// How large the error can be, in every Solution: protection levels at the configured
/// integrity risk (filter/protection.hpp) and the alert. The alert is raised when the radial
/// protection level exceeds the phase's alert limit, when there is no bound (a covariance that
/// is not finite), and while the navigator is lost (K rejections in a row: re-acquiring) - in
/// the same call that makes the solution, so within the frame that causes it.
struct Integrity {
  filter::ProtectionLevels pl;
  Phase phase = Phase::kPrecontact;
  double alert_limit_m = 0.0;  // radial, of the phase
  bool alert = true;
};

/// The estimate at the last IMU sample.
struct Solution {
  double t_s = 0.0;             // time of the estimate (the last IMU sample)
  double covariance_t_s = 0.0;  // time the covariances refer to (the last covariance step)
  // The tanker (its reference point, L) relative to the receiver body W, resolved in W and in
  // the NED frame n at the receiver; covariances of [dp; dphi] as filter::RelativeNavSolution.
  filter::RelativeNavSolution relative;
  // The same pose in the camera frame (2.42)-(2.43) and its covariance H P H^T.
  geo::RelativePose camera;
  geo::Mat6 cov_camera = geo::Mat6::Zero();
  // The tanker's velocity over ground, in its body frame L and in n; and the velocity of the
  // tanker relative to the receiver, resolved in W (d/dt of p_LW_W minus the rotation term:
  // C_e_W (v_L_e - v_W_e)). Covariances of each.
  geo::Vec3 v_L_L_m_per_s = geo::Vec3::Zero();
  geo::Vec3 v_L_n_m_per_s = geo::Vec3::Zero();
  geo::Vec3 v_LW_W_m_per_s = geo::Vec3::Zero();
  geo::Mat3 cov_v_L_L = geo::Mat3::Zero();
  geo::Mat3 cov_v_LW_W = geo::Mat3::Zero();
  Health health;
  Integrity integrity;
};

/// One frame's outcome, for the frame callback (and feed_frame's return in kSynchronous mode).
struct FrameReport {
  std::int64_t frame_id = -1;  // feed order, from 0
  double capture_t_s = 0.0;
  FrameOutcome outcome = FrameOutcome::kNone;
  bool revised = false;  // a second report of this frame: its gate decision changed
  double nis = 0.0;      // of an accepted or gated measurement (NaN otherwise)
  // The image update's measurement (valid when measured: accepted or gated) and its figures.
  bool measured = false;
  geo::RelativePoseMeasurement measurement;
  double search_s = 0.0;   // the image update's own time
  double latency_s = 0.0;  // wall time from feed_frame() to the result applied (or refused)
  double correlation = 0.0;
  double unexplained_fraction = 0.0;
  int tiles_rendered = 0;
  const char* reason = "";  // why no measurement (valid during the callback only)
};

/// Where a Solution's covariances are taken.
enum class CovarianceAt : std::uint8_t {
  kLastStep,  // as of the last covariance step (<= one filter period old): no extra work
  kNow,       // the pending covariance step completed first, on a copy (a log epoch): the
              // live estimate is untouched, so queries never change later estimates
};

class RelativeNavigator {
 public:
  /// The filter starts from x0 with covariance P0 (24x24, symmetric positive definite).
  /// The image update's measurer comes from image_measurer_factory(config.image) unless
  /// `factory` is given (tests inject stand-ins); in kSynchronous mode `borrowed` (not owned,
  /// used on the calling thread) takes precedence over both, so one set of renderers can
  /// serve many navigators in turn (the simulator's runs).
  RelativeNavigator(NavigatorConfig config, const filter::NominalState& x0, const filter::Mat24& P0,
                    MeasurerFactory factory = {}, FrameMeasurer* borrowed = nullptr);
  ~RelativeNavigator();
  RelativeNavigator(const RelativeNavigator&) = delete;
  RelativeNavigator& operator=(const RelativeNavigator&) = delete;

  /// One IMU sample (its t_s and dt_s as ins::ImuSample has them), in time order. Applies any
  /// result the worker has finished.
  ImuStatus feed_imu(const ins::ImuSample& sample) noexcept;

  /// A camera frame captured at capture_t_s: 8-bit gray (or BGR), 16-bit, or float on the
  /// 8-bit scale, of the renderer camera's size. kSynchronous: measured and applied before the
  /// return, which is the frame's final report. kThread: kPending (handed to the worker, or
  /// waiting for it), or the frame's immediate refusal (repeated, invalid, too old, dropped).
  /// A frame captured after the last IMU sample waits until the IMU reaches its time.
  FrameReport feed_frame(double capture_t_s, const cv::Mat& image) noexcept;
  /// The same from a raw 8-bit single-channel buffer of `height` rows of `width` pixels,
  /// `stride_bytes` apart (the buffer is copied before the call returns).
  FrameReport feed_frame(double capture_t_s, const std::uint8_t* pixels, int width, int height,
                         std::size_t stride_bytes) noexcept;

  /// A relative-pose measurement from another sensor (synthetic in the simulator), applied
  /// at once through the NIS gate, at the last IMU sample's time: kAccepted or kGated, with
  /// the NIS.
  FrameReport feed_pose(const geo::RelativePoseMeasurement& z) noexcept;
  /// A pose sensor's report that it saw nothing at this epoch: counts as a rejection of
  /// class `why` (e.g. kNoTarget) for the re-acquisition policy.
  void note_missed_measurement(FrameOutcome why) noexcept;

  /// Apply every result the worker has finished (feed_imu does this too).
  void poll() noexcept;
  /// Wait for every frame in flight or waiting (kThread), and apply them; a frame still
  /// waiting for the IMU to reach its capture time is dropped as kTooLate.
  void flush() noexcept;
  /// Frames in flight or waiting.
  int frames_pending() const noexcept;

  /// The estimate at the last IMU sample (see CovarianceAt). With mark >= 0 (and kNow) the
  /// solution is remembered as the mark's: when a delayed measurement is applied before it,
  /// the revision callback receives the mark's solution again, with the measurement in.
  Solution solution(CovarianceAt at = CovarianceAt::kLastStep, std::int64_t mark = -1) noexcept;
  /// The phase flown from now on (its alert limit judges the protection levels).
  void set_phase(Phase phase) noexcept;

  void set_solution_callback(std::function<void(const Solution&)> callback);  // per IMU sample
  void set_frame_callback(std::function<void(const FrameReport&)> callback);
  void set_revision_callback(std::function<void(std::int64_t mark, const Solution&)> callback);

  const NavigatorConfig& config() const;
  /// The filter (read only: the navigator's history must see every change).
  const filter::RelativeNavFilter& filter() const;
  const Health& health() const;
  /// Longest re-propagation so far (IMU samples), and how many results were applied late.
  std::size_t max_repropagated_samples() const;
  int delayed_updates() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace prenav::nav
