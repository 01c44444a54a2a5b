#pragma once
// A fast rig for the navigator's tests: the pre-contact formation in straight and level
// flight, its ideal IMU samples at 100 Hz, and an oracle in place of the image update that
// measures the true relative pose at a frame's capture time with noise drawn from the capture
// time alone (so two navigators fed the same frames in another order get the same
// measurements). No renderer: the frames are small images whose pixels only make them
// distinct (the repeated-frame check).
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/state.hpp>
#include <prenav/ins/imu_model.hpp>
#include <prenav/nav/navigator.hpp>

#include <opencv2/core.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

namespace prenav::nav::testing {

constexpr double kImuDt_s = 0.01;
constexpr int kFrameWidth = 32, kFrameHeight = 24;

struct Truth {
  std::shared_ptr<dynamics::LevelFlight> lead;
  std::unique_ptr<dynamics::Formation> wing;
  filter::CameraMount camera;

  Truth() {
    dynamics::LevelFlightConfig lc;
    lc.duration_s = 120.0;
    lead = std::make_shared<dynamics::LevelFlight>(lc);
    wing = std::make_unique<dynamics::Formation>(
        lead, dynamics::FormationGeometry{},
        dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  }
  filter::NominalState at(double t) const {
    return filter::nominal_from(wing->at(t).nav_state(), lead->at(t).nav_state());
  }
  geo::RelativePose pose(double t) const {
    const filter::NominalState x = at(t);
    return filter::relative_pose(x.wing, x.lead, camera);
  }
  ins::ImuSample imu(int k) const { return dynamics::ideal_imu(*wing, k * kImuDt_s, kImuDt_s); }
};

inline const Truth& truth() {
  static const Truth t;
  return t;
}

/// The measurement noise of the oracle [m m m rad rad rad].
inline geo::Vec6 oracle_sigma() {
  return (geo::Vec6() << 0.02, 0.02, 0.05, 3e-4, 3e-4, 3e-4).finished();
}

/// The true pose at t_s with noise seeded by t_s; optionally slow (a busy image update).
class Oracle final : public FrameMeasurer {
 public:
  explicit Oracle(double delay_s = 0.0, std::atomic<int>* calls = nullptr,
                  std::vector<geo::Mat6>* priors = nullptr)
      : delay_s_(delay_s), calls_(calls), priors_(priors) {}
  update::UpdateResult measure(const geo::RelativePose&, const geo::Mat6& prior, const cv::Mat&,
                               double t_s) override {
    if (delay_s_ > 0.0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s_));
    if (calls_ != nullptr) ++*calls_;
    if (priors_ != nullptr) priors_->push_back(prior);
    std::mt19937_64 rng(static_cast<std::uint64_t>(std::llround(t_s * 1e6)));
    std::normal_distribution<double> n(0.0, 1.0);
    geo::Vec6 e;
    for (int k = 0; k < 6; ++k) e(k) = oracle_sigma()(k) * n(rng);
    update::UpdateResult r;
    r.measurement.t_s = t_s;
    r.measurement.pose = truth().pose(t_s).boxplus(e);
    r.measurement.R = oracle_sigma().cwiseAbs2().asDiagonal();
    return r;
  }

 private:
  double delay_s_;
  std::atomic<int>* calls_;
  std::vector<geo::Mat6>* priors_;
};

/// A measurer that finds nothing (a search failure of the given status).
class Blind final : public FrameMeasurer {
 public:
  explicit Blind(update::UpdateStatus status = update::UpdateStatus::kNoTarget) : status_(status) {}
  update::UpdateResult measure(const geo::RelativePose&, const geo::Mat6&, const cv::Mat&,
                               double) override {
    update::UpdateResult r;
    r.status = status_;
    r.reason = "blind";
    return r;
  }

 private:
  update::UpdateStatus status_;
};

inline NavigatorConfig config(WorkerMode mode) {
  NavigatorConfig c;
  c.filter.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/h764g.yaml");
  c.filter.imu.sample_interval_s = kImuDt_s;
  c.filter.camera = truth().camera;
  c.has_image = true;
  c.image.renderer.camera =
      render::CameraIntrinsics{40.0, 40.0, 15.5, 11.5, kFrameWidth, kFrameHeight};
  c.mode = mode;
  return c;
}

/// A distinct frame for capture time t.
inline cv::Mat frame(double t) {
  cv::Mat f(kFrameHeight, kFrameWidth, CV_8UC1);
  std::mt19937 rng(static_cast<unsigned>(std::llround(t * 1000.0)) + 17u);
  for (int r = 0; r < f.rows; ++r) {
    for (int c = 0; c < f.cols; ++c) f.at<std::uint8_t>(r, c) = static_cast<std::uint8_t>(rng());
  }
  return f;
}

template <typename M>
MeasurerFactory factory_of(M prototype) {
  return [prototype] { return std::make_unique<M>(prototype); };
}

/// The filter's initial state: the truth at t = 0 and Table 4.2's covariance.
inline RelativeNavigator make(const NavigatorConfig& c, MeasurerFactory f,
                              FrameMeasurer* borrowed = nullptr) {
  return RelativeNavigator(c, truth().at(0.0), c.filter.initial_covariance(), std::move(f),
                           borrowed);
}

}  // namespace prenav::nav::testing
