#include <prenav/geo/rotation.hpp>
#include <prenav/io/dataset_writer.hpp>

#include <fmt/core.h>
#include <opencv2/imgcodecs.hpp>

#include "text.hpp"
#include <exception>
#include <filesystem>
#include <sstream>
#include <vector>

namespace prenav::io {

namespace fs = std::filesystem;

namespace {

std::unique_ptr<AtomicFile> open_csv(const fs::path& p, const char* header) {
  auto f = std::make_unique<AtomicFile>(p.string());
  f->write(header);
  return f;
}

std::string vec_text(const double* v, int n) {
  std::string s = "[";
  for (int k = 0; k < n; ++k) s += (k ? ", " : "") + fmt17(v[k]);
  return s + "]";
}
std::string vec_text(const Eigen::Vector3d& v) { return vec_text(v.data(), 3); }
std::string mat_text(const Eigen::Matrix3d& M) {
  double d[9];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) d[3 * r + c] = M(r, c);
  }
  return vec_text(d, 9);
}

std::string t_bs_text(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  double d[16] = {0};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) d[4 * r + c] = R(r, c);
    d[4 * r + 3] = t(r);
  }
  d[15] = 1.0;
  return "T_BS:\n  cols: 4\n  rows: 4\n  data: " + vec_text(d, 16) + "\n";
}

std::string truth_line(std::int64_t t_ns, const BodyState& b) {
  const geo::Quat q = geo::dcm_to_quat(b.nav.C_b_e);
  std::string s = std::to_string(t_ns);
  const double v[16] = {b.nav.p_eb_e.x(),
                        b.nav.p_eb_e.y(),
                        b.nav.p_eb_e.z(),
                        q.w(),
                        q.x(),
                        q.y(),
                        q.z(),
                        b.nav.v_eb_e.x(),
                        b.nav.v_eb_e.y(),
                        b.nav.v_eb_e.z(),
                        b.gyro_bias_rad_per_s.x(),
                        b.gyro_bias_rad_per_s.y(),
                        b.gyro_bias_rad_per_s.z(),
                        b.accel_bias_m_per_s2.x(),
                        b.accel_bias_m_per_s2.y(),
                        b.accel_bias_m_per_s2.z()};
  for (double x : v) s += "," + fmt17(x);
  return s + "\n";
}

constexpr const char* kTruthHeader =
    "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], "
    "q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
    "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
    "b_a_RS_S_z [m s^-2]\n";

}  // namespace

// ---- writing --------------------------------------------------------------------------------

DatasetWriter::DatasetWriter(const std::string& dir, const ImuSensorInfo& imu,
                             const std::optional<CameraSensorInfo>& camera)
    : dir_(dir), uncaught_at_start_(std::uncaught_exceptions()) {
  const fs::path root(dir);
  fs::create_directories(root / "imu0");
  {
    std::ostringstream f;
    f << "# prenav simulated IMU (the wing body frame); noise densities Kalibr-style\n"
      << "sensor_type: imu\n"
      << "rate_hz: " << fmt17(imu.rate_hz) << "\n";
    if (!imu.preset.empty()) f << "prenav_preset: \"" << imu.preset << "\"\n";
    f << "gyroscope_noise_density: " << fmt17(imu.gyroscope_noise_density) << "\n"
      << "gyroscope_random_walk: " << fmt17(imu.gyroscope_random_walk) << "\n"
      << "accelerometer_noise_density: " << fmt17(imu.accelerometer_noise_density) << "\n"
      << "accelerometer_random_walk: " << fmt17(imu.accelerometer_random_walk) << "\n"
      << t_bs_text(Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero());
    write_file_atomically((root / "imu0/sensor.yaml").string(), f.str());
  }
  imu_ = open_csv(root / kImuCsv,
                  "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                  "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n");
  if (camera) {
    fs::create_directories(root / "cam0/data");
    const render::CameraIntrinsics& k = camera->intrinsics;
    std::ostringstream f;
    f << "# prenav simulated camera; T_BS: camera -> wing body\n"
      << "sensor_type: camera\n"
      << "rate_hz: " << fmt17(camera->rate_hz) << "\n"
      << "resolution: [" << k.width << ", " << k.height << "]\n"
      << "camera_model: pinhole\n"
      << "intrinsics: [" << fmt17(k.fx) << ", " << fmt17(k.fy) << ", " << fmt17(k.cx) << ", "
      << fmt17(k.cy) << "]\n"
      << "distortion_model: "
      << (k.distortion == render::DistortionModel::kEquidistant ? "equidistant"
                                                                : "radial-tangential")
      << "\n"
      << "distortion_coefficients: [" << fmt17(k.distortion_coefficients[0]) << ", "
      << fmt17(k.distortion_coefficients[1]) << ", " << fmt17(k.distortion_coefficients[2]) << ", "
      << fmt17(k.distortion_coefficients[3]) << "]\n"
      << t_bs_text(camera->mount.C_W_c.transpose(), camera->mount.p_c_W_m);
    write_file_atomically((root / "cam0/sensor.yaml").string(), f.str());
    cam_ = open_csv(root / kCamCsv, "#timestamp [ns],filename\n");
  }
}

DatasetWriter::~DatasetWriter() {
  if (std::uncaught_exceptions() > uncaught_at_start_) return;  // the CSVs' temporaries go
  try {
    close();
  } catch (...) {
    // A destructor must not throw; close() explicitly to see write errors.
  }
}

void DatasetWriter::close() {
  // Every CSV is committed (or its temporary removed) even when one fails; the first failure
  // is thrown.
  std::string first_error;
  for (std::unique_ptr<AtomicFile>* f : {&imu_, &cam_, &truth_wing_, &truth_lead_}) {
    if (*f == nullptr) continue;
    try {
      (*f)->commit();
    } catch (const std::exception& e) {
      if (first_error.empty()) first_error = e.what();
    }
    f->reset();
  }
  if (!first_error.empty()) throw std::runtime_error(first_error);
}

filter::NominalState DatasetWriter::write_initial_state(const filter::NominalState& x,
                                                        const filter::Mat24* P0) {
  if (last_imu_ns_ != INT64_MIN) throw std::logic_error("write_initial_state after write_imu");
  const std::int64_t t_ns = to_ns(x.wing.t_s);
  const fs::path p = fs::path(dir_) / kInitialYaml;
  std::ostringstream f;
  f << "# prenav filter initial estimate (wing in ECEF, lead per filter::LeadState)\n"
    << "t_ns: " << t_ns << "\n"
    << "wing:\n"
    << "  C_b_e: " << mat_text(x.wing.C_b_e) << "\n"
    << "  v_eb_e_m_per_s: " << vec_text(x.wing.v_eb_e) << "\n"
    << "  p_eb_e_m: " << vec_text(x.wing.p_eb_e) << "\n"
    << "  accel_bias_m_per_s2: " << vec_text(x.accel_bias_b) << "\n"
    << "  gyro_bias_rad_per_s: " << vec_text(x.gyro_bias_b) << "\n"
    << "lead:\n"
    << "  p_L_e_m: " << vec_text(x.lead.p_L_e) << "\n"
    << "  v_L_L_m_per_s: " << vec_text(x.lead.v_L_L) << "\n"
    << "  rpy_rad: " << vec_text(x.lead.rpy_rad) << "\n";
  if (P0 != nullptr) {
    const filter::Mat24 Pr = P0->transpose();  // column-major storage -> row-major text
    f << "covariance: " << vec_text(Pr.data(), filter::kStateDim * filter::kStateDim) << "\n";
  }
  write_file_atomically(p.string(), f.str());
  have_initial_ = true;
  last_initial_ns_ = t_ns;
  filter::NominalState r = x;
  r.wing.t_s = to_s(t_ns);
  r.lead.t_s = r.wing.t_s;
  return r;
}

ins::ImuSample DatasetWriter::write_imu(const ins::ImuSample& sample) {
  ImuRecord r;
  r.t_ns = to_ns(sample.t_s);
  const std::int64_t previous =
      last_imu_ns_ != INT64_MIN ? last_imu_ns_
                                : (have_initial_ ? last_initial_ns_ : r.t_ns - to_ns(sample.dt_s));
  if (r.t_ns <= previous) {
    throw std::invalid_argument(
        fmt::format("write_imu: timestamp {} ns is not after {} ns", r.t_ns, previous));
  }
  r.omega_ib_b = sample.omega_ib_b();
  r.f_ib_b = sample.f_ib_b();
  std::string line = std::to_string(r.t_ns);
  for (int k = 0; k < 3; ++k) line += "," + fmt17(r.omega_ib_b(k));
  for (int k = 0; k < 3; ++k) line += "," + fmt17(r.f_ib_b(k));
  if (imu_ == nullptr) throw std::logic_error("write_imu after close: " + dir_);
  imu_->write(line + "\n");
  last_imu_ns_ = r.t_ns;
  return imu_sample_of(r, previous);
}

std::int64_t DatasetWriter::write_image(double t_s, const cv::Mat& frame) {
  if (cam_ == nullptr) throw std::logic_error("write_image: no camera, or closed: " + dir_);
  if (frame.channels() != 1 || (frame.depth() != CV_8U && frame.depth() != CV_16U)) {
    throw std::invalid_argument("write_image: frames must be single-channel 8 or 16 bit");
  }
  const std::int64_t t_ns = to_ns(t_s);
  const std::string name = std::to_string(t_ns) + ".png";
  const fs::path p = fs::path(dir_) / "cam0/data" / name;
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", frame, png)) throw std::runtime_error("cannot encode " + p.string());
  write_file_atomically(p.string(), std::string(png.begin(), png.end()));
  cam_->write(std::to_string(t_ns) + "," + name + "\n");
  return t_ns;
}

void DatasetWriter::write_truth(double t_s, const BodyState& wing, const BodyState& lead) {
  if (imu_ == nullptr) throw std::logic_error("write_truth after close: " + dir_);
  if (truth_wing_ == nullptr) {
    const fs::path root(dir_);
    fs::create_directories(root / "state_groundtruth_estimate0");
    fs::create_directories(root / "leader_groundtruth0");
    truth_wing_ = open_csv(root / kWingTruthCsv, kTruthHeader);
    truth_lead_ = open_csv(root / kLeadTruthCsv, kTruthHeader);
  }
  const std::int64_t t_ns = to_ns(t_s);
  truth_wing_->write(truth_line(t_ns, wing));
  truth_lead_->write(truth_line(t_ns, lead));
}

void DatasetWriter::write_truth(double t_s, const filter::NominalState& truth,
                                const Eigen::Vector3d& gyro_bias_rad_per_s,
                                const Eigen::Vector3d& accel_bias_m_per_s2) {
  BodyState wing, lead;
  wing.nav = truth.wing;
  wing.gyro_bias_rad_per_s = gyro_bias_rad_per_s;
  wing.accel_bias_m_per_s2 = accel_bias_m_per_s2;
  lead.nav =
      ins::NavState{truth.lead.t_s, truth.lead.C_L_e(), truth.lead.v_L_e(), truth.lead.p_L_e};
  write_truth(t_s, wing, lead);
}

}  // namespace prenav::io
