#pragma once
// Writing one run as an ASL/EuRoC dataset (the layout: io/dataset.hpp). Numbers "%.17g" and
// integer-nanosecond times, so a replay of the files rebuilds the very values written.
#include <prenav/filter/state.hpp>
#include <prenav/io/atomic_file.hpp>
#include <prenav/io/dataset.hpp>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

namespace prenav::io {

/// Writes one run as a dataset (see the layout above). Each file is written to a temporary
/// beside it (io::AtomicFile) and renamed into place when complete: the YAML files and frames
/// as they are written, the CSVs by close() or the destructor. Every write is checked; a failure
/// throws std::runtime_error naming the file (under the dataset folder) and the reason, and
/// leaves no part-written file under its final name (a file there before stays as it was). A
/// destructor run while an exception unwinds leaves the CSVs uncommitted (removed).
class DatasetWriter {
 public:
  /// Creates DIR/imu0 (and DIR/cam0/data when `camera` is given) and their sensor.yaml.
  DatasetWriter(const std::string& dir, const ImuSensorInfo& imu,
                const std::optional<CameraSensorInfo>& camera);
  ~DatasetWriter();
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  /// The filter's initial estimate (its time: x.wing.t_s). Returns it as the replay reads it
  /// back (times quantised to ns); call before the first write_imu.
  filter::NominalState write_initial_state(const filter::NominalState& x,
                                           const filter::Mat24* P0 = nullptr);
  /// One IMU sample (in time order). Returns the sample the replay will rebuild from the line
  /// written: feed THAT to the estimator for an exactly reproducible dataset.
  ins::ImuSample write_imu(const ins::ImuSample& sample);
  /// One camera frame captured at t_s (8-bit or 16-bit single channel), as DIR/cam0/data/
  /// <t_ns>.png. Returns the file's t_ns.
  std::int64_t write_image(double t_s, const cv::Mat& frame);
  /// Truth of both aircraft at t_s (wing biases: the IMU simulator's current ones).
  void write_truth(double t_s, const BodyState& wing, const BodyState& lead);
  /// The same from a truth nominal state (the lead as filter::LeadState) and the IMU
  /// simulator's biases.
  void write_truth(double t_s, const filter::NominalState& truth,
                   const Eigen::Vector3d& gyro_bias_rad_per_s,
                   const Eigen::Vector3d& accel_bias_m_per_s2);
  void close();
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  std::unique_ptr<AtomicFile> imu_, cam_, truth_wing_, truth_lead_;
  int uncaught_at_start_ = 0;  // std::uncaught_exceptions() when constructed
  std::int64_t last_imu_ns_ = INT64_MIN;
  bool have_initial_ = false;
  std::int64_t last_initial_ns_ = 0;
};

}  // namespace prenav::io
