#pragma once
// Recorded (or simulated) sensor data in the ASL / EuRoC dataset layout used by visual-inertial
// datasets and tools, plus the TUM trajectory format of trajectory tools such as evo.
//
//   DIR/imu0/data.csv      #timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],
//                          w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m
//                          s^-2]
//   DIR/imu0/sensor.yaml   rate_hz, Kalibr-style noise (gyroscope_noise_density [rad/s/sqrt(Hz)],
//                          gyroscope_random_walk [rad/s^2/sqrt(Hz)], accelerometer_noise_density
//                          [m/s^2/sqrt(Hz)], accelerometer_random_walk [m/s^3/sqrt(Hz)]),
//                          optional prenav_preset (a preset name), T_BS (IMU = body: identity)
//   DIR/cam0/data.csv      #timestamp [ns],filename      images in DIR/cam0/data/ (PNG, 8 or
//                          16 bit, single channel)
//   DIR/cam0/sensor.yaml   rate_hz, resolution [w, h], camera_model pinhole, intrinsics
//                          [fx, fy, cx, cy], distortion_coefficients (must be zero), T_BS
//                          (camera -> wing body, row-major 4x4: p_W = C_c_W p_c + p_c_W)
//   DIR/state_groundtruth_estimate0/data.csv   optional receiver (wing) truth, EuRoC columns:
//                          #timestamp, p_RS_R_xyz [m], q_RS_wxyz, v_RS_R_xyz [m s^-1],
//                          b_w_RS_S_xyz [rad s^-1], b_a_RS_S_xyz [m s^-2], R = ECEF, S = W
//   DIR/leader_groundtruth0/data.csv           optional tanker (lead) truth, the same columns
//                          (biases zero), S = L; its timestamps must be the wing truth's
//   DIR/initial_state.yaml optional filter initial estimate: t_ns, wing {C_b_e (row-major 9),
//                          v_eb_e_m_per_s, p_eb_e_m, accel_bias_m_per_s2, gyro_bias_rad_per_s},
//                          lead {p_L_e_m, v_L_L_m_per_s, rpy_rad}, optional covariance (576
//                          numbers, row-major 24x24 in the filter's error state (3.18))
//
// Exactness: numbers are written "%.17g" (they read back as the very doubles written) and
// times as integer nanoseconds. The replay takes t_s = t_ns * 1e-9 and the IMU interval from
// consecutive timestamps, dt_s = (t_ns[k] - t_ns[k-1]) * 1e-9 (the first sample's from the
// initial state's t_ns, else from rate_hz). DatasetWriter::write_imu returns the sample exactly
// as the replay will rebuild it, so a simulator that feeds its estimator that sample makes the
// replay reproduce its estimates bit for bit.
//
// Bad input. Structural problems (a missing imu0/data.csv, an unreadable sensor.yaml) are a
// DatasetError at once. Record problems (malformed CSV lines, NaN/Inf, non-monotonic or
// duplicate timestamps, IMU gaps, images listed but missing, unreadable or of the wrong size)
// are DataIssue's with file and line: under BadInputPolicy::kSkip the record is dropped and the
// issue counted; under kFail the data are kept up to the first issue (stop_at) so the consumer
// processes what came before it, keeps those results and then reports the issue. Never a crash.
#include <prenav/filter/state.hpp>
#include <prenav/ins/imu_sample.hpp>
#include <prenav/io/enum_names.hpp>
#include <prenav/render/camera.hpp>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace prenav::io {

enum class BadInputPolicy { kFail, kSkip };
inline constexpr EnumName<BadInputPolicy> kBadInputPolicyNames[] = {
    {BadInputPolicy::kFail, "fail"}, {BadInputPolicy::kSkip, "skip"}};
const char* policy_name(BadInputPolicy p);
BadInputPolicy policy_from_name(const std::string& name);  // std::invalid_argument if unknown

/// One bad record: where (file, 1-based line; 0 when the whole file) and what.
struct DataIssue {
  std::string kind;  // missing_file | malformed | non_finite | non_monotonic | duplicate | gap |
                     // bad_image
  std::string file;
  int line = 0;
  std::string message;
  std::string text() const;  // "file:line: message"
};

/// A dataset that cannot be read (or, under kFail, a bad record).
class DatasetError : public std::runtime_error {
 public:
  explicit DatasetError(DataIssue issue);
  const DataIssue& issue() const { return issue_; }

 private:
  DataIssue issue_;
};

struct DatasetOptions {
  BadInputPolicy policy = BadInputPolicy::kFail;
  // An IMU step longer than this many nominal intervals (1 / rate_hz) is a gap. Under kSkip
  // it is counted and the filter propagates across it (the rates held over the gap).
  double max_gap_intervals = 1.5;
};

struct ImuSensorInfo {
  double rate_hz = 100.0;
  std::string preset;                        // prenav preset name, may be empty
  double gyroscope_noise_density = 0.0;      // rad/s/sqrt(Hz) (ARW)
  double gyroscope_random_walk = 0.0;        // rad/s^2/sqrt(Hz) (bias driving noise)
  double accelerometer_noise_density = 0.0;  // m/s^2/sqrt(Hz) (VRW)
  double accelerometer_random_walk = 0.0;    // m/s^3/sqrt(Hz)
};

struct CameraSensorInfo {
  double rate_hz = 1.0;
  render::CameraIntrinsics intrinsics;
  filter::CameraMount mount;  // from T_BS: C_W_c = R^T, p_c_W_m = t
};

struct ImuRecord {
  std::int64_t t_ns = 0;
  Eigen::Vector3d omega_ib_b = Eigen::Vector3d::Zero();  // rad/s
  Eigen::Vector3d f_ib_b = Eigen::Vector3d::Zero();      // m/s^2
  int line = 0;
};

struct ImageRecord {
  std::int64_t t_ns = 0;
  std::string path;  // absolute (or as joined from DIR)
  int line = 0;      // in cam0/data.csv
};

/// One body's truth as the EuRoC ground-truth files hold it.
struct BodyState {
  ins::NavState nav;  // t_s, C_b_e, v_eb_e, p_eb_e
  Eigen::Vector3d gyro_bias_rad_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_bias_m_per_s2 = Eigen::Vector3d::Zero();
};

struct TruthRecord {
  std::int64_t t_ns = 0;
  BodyState wing;
  BodyState lead;
  int line = 0;
};

struct InitialState {
  std::int64_t t_ns = 0;
  filter::NominalState x;
  std::optional<filter::Mat24> P0;
};

struct Dataset {
  std::string root;
  ImuSensorInfo imu;
  std::optional<CameraSensorInfo> camera;  // no cam0/: free inertial
  std::vector<ImuRecord> imu_records;      // strictly increasing t_ns, finite
  std::vector<ImageRecord> images;         // strictly increasing t_ns; files not yet opened
  std::vector<TruthRecord> truth;          // empty: no ground truth
  std::optional<InitialState> initial;
  std::vector<DataIssue> skipped;      // kSkip: every dropped record
  std::optional<DataIssue> stop_at;    // kFail: the first bad record (data end before it)
  std::int64_t stop_t_ns = INT64_MAX;  // ... records at or after this time were dropped
  bool has_truth() const { return !truth.empty(); }
};

/// Read an initial_state.yaml (the layout above); io::ConfigError (file:line:key) when bad.
InitialState read_initial_state(const std::string& path);

/// Read and validate a dataset folder (images are checked when read_image() opens them).
Dataset load_dataset(const std::string& dir, const DatasetOptions& options = {});

/// Open one image: must exist, decode, be single channel 8 or 16 bit, and have `expected` size
/// (when not empty; `expected_from` says whose size it is: "is 30x24, <expected_from> 32x24").
/// 16-bit images are scaled to the 8-bit range as float (the image update takes float on the
/// 8-bit scale). Problems -> a DataIssue (kind bad_image or missing_file) naming cam0/data.csv's
/// line and the image file (its message names the image file alone); returns an empty Mat. A
/// PNG is checked (chunk lengths and CRCs) before it is decoded, so a truncated or corrupt one
/// gets this message alone, without libpng's own line on stderr.
cv::Mat read_image(const ImageRecord& record, const std::string& csv_path, cv::Size expected,
                   DataIssue* issue, const std::string& expected_from = "cam0/sensor.yaml says");

/// Nanoseconds of a time in seconds (rounded to nearest), and back.
std::int64_t to_ns(double t_s);
inline double to_s(std::int64_t t_ns) { return static_cast<double>(t_ns) * 1e-9; }

/// The IMU sample the replay builds from a record: t_s = t_ns 1e-9,
/// dt_s = (t_ns - previous_t_ns) 1e-9, increments = rate * dt_s (ImuSample::from_rates).
ins::ImuSample imu_sample_of(const ImuRecord& r, std::int64_t previous_t_ns);

}  // namespace prenav::io
