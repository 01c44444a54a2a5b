#include <prenav/geo/rotation.hpp>
#include <prenav/io/config.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/render/batch_renderer.hpp>

#include <fmt/core.h>
#include <opencv2/imgcodecs.hpp>

#include "text.hpp"
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <vector>

namespace prenav::io {

namespace fs = std::filesystem;

namespace {

// Parse "timestamp, n numbers" lines into (t_ns, values); issues for malformed and non-finite.
struct NumericRow {
  std::int64_t t_ns = 0;
  std::vector<double> v;
  int line = 0;
};

// One CSV stream checked record by record under the policy. `accept` gets a parsed row and
// returns an issue kind/message to reject it (empty kind: accepted).
class StreamChecker {
 public:
  StreamChecker(Dataset& d, const DatasetOptions& o, std::string file)
      : d_(d), o_(o), file_(std::move(file)) {}

  // Returns false when the stream must stop (kFail).
  bool report(const std::string& kind, int line, const std::string& message) {
    DataIssue i{kind, file_, line, message};
    if (o_.policy == BadInputPolicy::kSkip) {
      d_.skipped.push_back(std::move(i));
      return true;
    }
    // The data stop before this record: the stream is valid up to its last good time.
    const std::int64_t stop = last_good_ns_ == INT64_MIN ? INT64_MIN + 1 : last_good_ns_ + 1;
    if (!d_.stop_at || stop < d_.stop_t_ns) {
      d_.stop_at = i;
      d_.stop_t_ns = stop;
    }
    return false;
  }
  void good(std::int64_t t_ns) { last_good_ns_ = t_ns; }
  std::int64_t last_good_ns() const { return last_good_ns_; }
  const std::string& file() const { return file_; }

 private:
  Dataset& d_;
  const DatasetOptions& o_;
  std::string file_;
  std::int64_t last_good_ns_ = INT64_MIN;
};

// Rows of `columns` numbers after the timestamp, finite, strictly increasing in time.
std::vector<NumericRow> read_numeric(const std::string& path, StreamChecker& c, int columns,
                                     double gap_ns = 0.0) {
  std::vector<NumericRow> rows;
  for (const CsvLine& l : read_csv(path)) {
    NumericRow r;
    r.line = l.line;
    if (static_cast<int>(l.fields.size()) != columns + 1) {
      if (!c.report("malformed", l.line,
                    fmt::format("expected {} comma-separated fields, got {}", columns + 1,
                                l.fields.size()))) {
        break;
      }
      continue;
    }
    if (!parse_int64(l.fields[0], &r.t_ns)) {
      if (!c.report("malformed", l.line,
                    fmt::format("timestamp '{}' is not an integer (ns)", l.fields[0]))) {
        break;
      }
      continue;
    }
    r.v.resize(static_cast<std::size_t>(columns));
    int bad = -1;
    for (int k = 0; k < columns; ++k) {
      if (!parse_double(l.fields[static_cast<std::size_t>(k + 1)],
                        &r.v[static_cast<std::size_t>(k)])) {
        bad = k + 1;
        break;
      }
    }
    if (bad >= 0) {
      if (!c.report("malformed", l.line,
                    fmt::format("field {} '{}' is not a number", bad + 1,
                                l.fields[static_cast<std::size_t>(bad)]))) {
        break;
      }
      continue;
    }
    int nonfinite = -1;
    for (int k = 0; k < columns && nonfinite < 0; ++k) {
      if (!std::isfinite(r.v[static_cast<std::size_t>(k)])) nonfinite = k + 1;
    }
    if (nonfinite >= 0) {
      if (!c.report("non_finite", l.line,
                    fmt::format("field {} is {}", nonfinite + 1,
                                l.fields[static_cast<std::size_t>(nonfinite)]))) {
        break;
      }
      continue;
    }
    if (c.last_good_ns() != INT64_MIN && r.t_ns <= c.last_good_ns()) {
      const bool dup = r.t_ns == c.last_good_ns();
      if (!c.report(dup ? "duplicate" : "non_monotonic", l.line,
                    fmt::format("timestamp {} {} the previous one ({})", r.t_ns,
                                dup ? "repeats" : "is before", c.last_good_ns()))) {
        break;
      }
      continue;
    }
    if (gap_ns > 0.0 && c.last_good_ns() != INT64_MIN &&
        static_cast<double>(r.t_ns - c.last_good_ns()) > gap_ns) {
      // A gap is reported but the record is good: under kSkip it is kept.
      if (!c.report("gap", l.line,
                    fmt::format("gap of {:.3f} ms before timestamp {} (more than {:.3f} ms)",
                                static_cast<double>(r.t_ns - c.last_good_ns()) * 1e-6, r.t_ns,
                                gap_ns * 1e-6))) {
        break;
      }
    }
    c.good(r.t_ns);
    rows.push_back(std::move(r));
  }
  return rows;
}

[[noreturn]] void structural(const std::string& kind, const std::string& file,
                             const std::string& message) {
  throw DatasetError(DataIssue{kind, file, 0, message});
}

Eigen::Matrix4d read_T_BS(const ConfigNode& n) {
  const ConfigNode t = n.child("T_BS");
  if (t.get_int("rows") != 4 || t.get_int("cols") != 4) t.fail("rows", "T_BS must be 4x4");
  const Eigen::VectorXd d = t.get_vector("data", 16);
  t.finish();
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = d(4 * r + c);
  }
  return T;
}

// Common keys of EuRoC sensor files that carry no information for prenav.
void take_descriptive(const ConfigNode& n) {
  (void)n.get_string_or("sensor_type", "");
  (void)n.get_string_or("comment", "");
}

ImuSensorInfo read_imu_sensor(const std::string& path) {
  const ConfigNode n = ConfigNode::load_file(path);
  take_descriptive(n);
  ImuSensorInfo i;
  i.rate_hz = n.get_positive("rate_hz");
  i.preset = n.get_string_or("prenav_preset", "");
  i.gyroscope_noise_density =
      n.has("gyroscope_noise_density") ? n.get_nonnegative("gyroscope_noise_density") : 0.0;
  i.gyroscope_random_walk =
      n.has("gyroscope_random_walk") ? n.get_nonnegative("gyroscope_random_walk") : 0.0;
  i.accelerometer_noise_density =
      n.has("accelerometer_noise_density") ? n.get_nonnegative("accelerometer_noise_density") : 0.0;
  i.accelerometer_random_walk =
      n.has("accelerometer_random_walk") ? n.get_nonnegative("accelerometer_random_walk") : 0.0;
  if (n.has("T_BS")) {
    const Eigen::Matrix4d T = read_T_BS(n);
    // The filter mechanizes the IMU frame as the wing body frame.
    if (!T.isIdentity(1e-12)) n.fail("T_BS", "the IMU frame must be the body frame (identity)");
  }
  n.finish();
  return i;
}

CameraSensorInfo read_camera_sensor(const std::string& path) {
  const ConfigNode n = ConfigNode::load_file(path);
  take_descriptive(n);
  CameraSensorInfo c;
  c.rate_hz = n.get_positive("rate_hz");
  const std::string model = n.get_string_or("camera_model", "pinhole");
  if (model != "pinhole") n.fail("camera_model", "only the pinhole model is supported");
  const Eigen::VectorXd res = n.get_vector("resolution", 2);
  const Eigen::VectorXd k = n.get_vector("intrinsics", 4);
  if (!(res(0) >= 1 && res(1) >= 1) || res(0) != std::floor(res(0)) ||
      res(1) != std::floor(res(1))) {
    n.fail("resolution", "must be two positive integers [width, height]");
  }
  if (res(0) > render::kMaxImageSidePx || res(1) > render::kMaxImageSidePx) {
    n.fail("resolution", fmt::format("each side at most {} px (the renderer's largest texture "
                                     "side), got [{}, {}]",
                                     render::kMaxImageSidePx, res(0), res(1)));
  }
  if (!(k(0) > 0.0 && k(1) > 0.0) || !k.allFinite()) {
    n.fail("intrinsics", "[fx, fy, cx, cy] with positive focal lengths");
  }
  // The lens (Kalibr / EuRoC names); frames are undistorted with it before the image update.
  const std::string dm = n.get_string_or("distortion_model", "none");
  const std::optional<render::DistortionModel> model_of = render::distortion_model_of(dm);
  if (!model_of) {
    n.fail("distortion_model",
           "must be none, radial-tangential (radtan) or equidistant, got '" + dm + "'");
  }
  c.intrinsics.distortion = *model_of;
  if (n.has("distortion_coefficients")) {
    const Eigen::VectorXd d = n.get_vector("distortion_coefficients", 4);
    for (int i = 0; i < 4; ++i)
      c.intrinsics.distortion_coefficients[static_cast<std::size_t>(i)] = d(i);
    if (*model_of == render::DistortionModel::kNone && !d.isZero(0.0)) {
      n.fail("distortion_coefficients", "non-zero coefficients need a distortion_model");
    }
  }
  c.intrinsics.width = static_cast<int>(res(0));
  c.intrinsics.height = static_cast<int>(res(1));
  c.intrinsics.fx = k(0);
  c.intrinsics.fy = k(1);
  c.intrinsics.cx = k(2);
  c.intrinsics.cy = k(3);
  const Eigen::Matrix4d T = read_T_BS(n);
  const Eigen::Matrix3d C_c_W = T.topLeftCorner<3, 3>();
  if (!(C_c_W * C_c_W.transpose()).isIdentity(1e-9) || C_c_W.determinant() < 0.0) {
    n.fail("T_BS", "its rotation is not a rotation matrix");
  }
  c.mount.C_W_c = C_c_W.transpose();
  c.mount.p_c_W_m = T.block<3, 1>(0, 3);
  n.finish();
  return c;
}

std::int64_t read_ns(const ConfigNode& n, const std::string& key) {
  std::int64_t v = 0;
  if (!parse_int64(n.get_string(key), &v)) n.fail(key, "must be an integer (ns)");
  return v;
}

Eigen::Matrix3d mat3_of(const Eigen::VectorXd& v) {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) M(r, c) = v(3 * r + c);
  }
  return M;
}

InitialState read_initial_file(const std::string& path) {
  const ConfigNode n = ConfigNode::load_file(path);
  InitialState s;
  s.t_ns = read_ns(n, "t_ns");
  const double t_s = to_s(s.t_ns);
  const ConfigNode w = n.child("wing");
  s.x.wing.t_s = t_s;
  s.x.wing.C_b_e = mat3_of(w.get_vector("C_b_e", 9));
  if (!(s.x.wing.C_b_e * s.x.wing.C_b_e.transpose()).isIdentity(1e-9)) {
    w.fail("C_b_e", "is not a rotation matrix");
  }
  s.x.wing.v_eb_e = w.get_vec3("v_eb_e_m_per_s");
  s.x.wing.p_eb_e = w.get_vec3("p_eb_e_m");
  s.x.accel_bias_b = w.get_vec3("accel_bias_m_per_s2");
  s.x.gyro_bias_b = w.get_vec3("gyro_bias_rad_per_s");
  w.finish();
  const ConfigNode l = n.child("lead");
  s.x.lead.t_s = t_s;
  s.x.lead.p_L_e = l.get_vec3("p_L_e_m");
  s.x.lead.v_L_L = l.get_vec3("v_L_L_m_per_s");
  s.x.lead.rpy_rad = l.get_vec3("rpy_rad");
  l.finish();
  if (n.has("covariance")) {
    const Eigen::VectorXd v = n.get_vector("covariance", filter::kStateDim * filter::kStateDim);
    filter::Mat24 P;
    for (int r = 0; r < filter::kStateDim; ++r) {
      for (int c = 0; c < filter::kStateDim; ++c) P(r, c) = v(filter::kStateDim * r + c);
    }
    if (!P.allFinite() || !P.isApprox(P.transpose(), 1e-12)) {
      n.fail("covariance", "must be a finite symmetric 24x24 matrix");
    }
    s.P0 = P;
  }
  n.finish();
  return s;
}

BodyState body_of(const NumericRow& r) {
  BodyState b;
  b.nav.t_s = to_s(r.t_ns);
  b.nav.p_eb_e = Eigen::Vector3d(r.v[0], r.v[1], r.v[2]);
  b.nav.C_b_e = geo::quat_to_dcm(geo::Quat(r.v[3], r.v[4], r.v[5], r.v[6]));
  b.nav.v_eb_e = Eigen::Vector3d(r.v[7], r.v[8], r.v[9]);
  b.gyro_bias_rad_per_s = Eigen::Vector3d(r.v[10], r.v[11], r.v[12]);
  b.accel_bias_m_per_s2 = Eigen::Vector3d(r.v[13], r.v[14], r.v[15]);
  return b;
}

template <class Record>
void truncate(std::vector<Record>& v, std::int64_t stop_t_ns) {
  v.erase(std::remove_if(v.begin(), v.end(), [&](const Record& r) { return r.t_ns >= stop_t_ns; }),
          v.end());
}

}  // namespace

// ---- issues ---------------------------------------------------------------------------------

const char* policy_name(BadInputPolicy p) { return name_of(kBadInputPolicyNames, p); }

BadInputPolicy policy_from_name(const std::string& name) {
  return parse_name(kBadInputPolicyNames, name, "bad-input policy");
}

std::string DataIssue::text() const {
  return line > 0 ? fmt::format("{}:{}: {}", file, line, message)
                  : fmt::format("{}: {}", file, message);
}

DatasetError::DatasetError(DataIssue issue)
    : std::runtime_error(issue.text()), issue_(std::move(issue)) {}

std::int64_t to_ns(double t_s) { return static_cast<std::int64_t>(std::llround(t_s * 1e9)); }

ins::ImuSample imu_sample_of(const ImuRecord& r, std::int64_t previous_t_ns) {
  return ins::ImuSample::from_rates(
      to_s(r.t_ns), static_cast<double>(r.t_ns - previous_t_ns) * 1e-9, r.omega_ib_b, r.f_ib_b);
}

// ---- reading --------------------------------------------------------------------------------

InitialState read_initial_state(const std::string& path) { return read_initial_file(path); }

Dataset load_dataset(const std::string& dir, const DatasetOptions& options) {
  Dataset d;
  d.root = dir;
  const fs::path root(dir);
  if (!fs::is_directory(root)) structural("missing_file", dir, "no such dataset folder");
  const auto file = [&](const char* rel) { return (root / rel).string(); };
  const auto need = [&](const char* rel) {
    if (!fs::is_regular_file(root / rel))
      structural("missing_file", file(rel), "missing (required)");
  };

  // Sensor descriptions: a broken one is a configuration error of the dataset (file:line:key).
  need("imu0/sensor.yaml");
  need(kImuCsv);
  try {
    d.imu = read_imu_sensor(file("imu0/sensor.yaml"));
    if (fs::exists(root / "cam0")) {
      need("cam0/sensor.yaml");
      need(kCamCsv);
      if (!fs::is_directory(root / "cam0/data")) {
        structural("missing_file", file("cam0/data"), "missing image folder");
      }
      d.camera = read_camera_sensor(file("cam0/sensor.yaml"));
    }
    if (fs::exists(root / kInitialYaml)) d.initial = read_initial_state(file(kInitialYaml));
  } catch (const ConfigError& e) {
    // Its text already starts "file:line: "; keep the rest as the message.
    std::string m = e.what();
    const std::string prefix = fmt::format("{}:{}: ", e.file(), e.line());
    if (m.rfind(prefix, 0) == 0) m = m.substr(prefix.size());
    throw DatasetError(DataIssue{"malformed", e.file(), e.line(), m});
  }

  // IMU.
  {
    StreamChecker c(d, options, file(kImuCsv));
    const double gap_ns = options.max_gap_intervals * 1e9 / d.imu.rate_hz;
    for (NumericRow& r : read_numeric(file(kImuCsv), c, 6, gap_ns)) {
      if (d.initial && r.t_ns <= d.initial->t_ns) {
        if (!c.report("non_monotonic", r.line,
                      fmt::format("timestamp {} is not after the initial state's ({})", r.t_ns,
                                  d.initial->t_ns))) {
          break;
        }
        continue;
      }
      d.imu_records.push_back(ImuRecord{r.t_ns, Eigen::Vector3d(r.v[0], r.v[1], r.v[2]),
                                        Eigen::Vector3d(r.v[3], r.v[4], r.v[5]), r.line});
    }
    if (d.imu_records.empty() && !d.stop_at)
      structural("malformed", file(kImuCsv), "no IMU samples");
  }

  // Camera: timestamps and file names; the files must exist (decoded when replayed).
  if (d.camera) {
    StreamChecker c(d, options, file(kCamCsv));
    for (const CsvLine& l : read_csv(file(kCamCsv))) {
      std::int64_t t = 0;
      bool ok = true;
      if (l.fields.size() != 2 || l.fields[1].empty()) {
        ok = c.report("malformed", l.line,
                      fmt::format("expected 'timestamp,filename', got {} fields", l.fields.size()));
      } else if (!parse_int64(l.fields[0], &t)) {
        ok = c.report("malformed", l.line,
                      fmt::format("timestamp '{}' is not an integer (ns)", l.fields[0]));
      } else if (c.last_good_ns() != INT64_MIN && t <= c.last_good_ns()) {
        const bool dup = t == c.last_good_ns();
        ok = c.report(dup ? "duplicate" : "non_monotonic", l.line,
                      fmt::format("timestamp {} {} the previous one ({})", t,
                                  dup ? "repeats" : "is before", c.last_good_ns()));
      } else if (!fs::is_regular_file(root / "cam0/data" / l.fields[1])) {
        ok = c.report(
            "missing_file", l.line,
            fmt::format("image {} does not exist", (root / "cam0/data" / l.fields[1]).string()));
      } else {
        c.good(t);
        d.images.push_back(ImageRecord{t, (root / "cam0/data" / l.fields[1]).string(), l.line});
        continue;
      }
      if (!ok) break;
    }
  }

  // Ground truth: both files or neither, the same timestamps.
  const bool wing_truth = fs::exists(root / kWingTruthCsv);
  const bool lead_truth = fs::exists(root / kLeadTruthCsv);
  if (wing_truth != lead_truth) {
    structural("missing_file", file(wing_truth ? kLeadTruthCsv : kWingTruthCsv),
               "missing: ground truth needs both the receiver and the tanker file");
  }
  if (wing_truth) {
    StreamChecker cw(d, options, file(kWingTruthCsv));
    StreamChecker cl(d, options, file(kLeadTruthCsv));
    const std::vector<NumericRow> w = read_numeric(file(kWingTruthCsv), cw, 16);
    const std::vector<NumericRow> l = read_numeric(file(kLeadTruthCsv), cl, 16);
    std::size_t j = 0;
    for (const NumericRow& rw : w) {
      while (j < l.size() && l[j].t_ns < rw.t_ns) ++j;
      if (j == l.size() || l[j].t_ns != rw.t_ns) {
        if (!cw.report("malformed", rw.line,
                       fmt::format("no tanker truth at timestamp {} in {}", rw.t_ns,
                                   file(kLeadTruthCsv)))) {
          break;
        }
        continue;
      }
      d.truth.push_back(TruthRecord{rw.t_ns, body_of(rw), body_of(l[j]), rw.line});
    }
  }
  if (!d.initial && d.truth.empty() && !d.stop_at) {
    structural("missing_file", file(kInitialYaml),
               "missing, and no ground truth to start the filter from");
  }

  if (d.stop_at) {
    truncate(d.imu_records, d.stop_t_ns);
    truncate(d.images, d.stop_t_ns);
    truncate(d.truth, d.stop_t_ns);
  }
  return d;
}

namespace {

// CRC-32 (ISO 3309, as PNG chunks use it).
std::uint32_t crc32(const unsigned char* p, std::size_t n, std::uint32_t crc = 0xFFFFFFFFu) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  for (std::size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return crc;
}

std::uint32_t be32(const unsigned char* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

// Why a PNG's chunk structure is broken (truncated, a chunk's CRC wrong, no IHDR or IEND), or
// empty. Checked before OpenCV decodes it: libpng prints its own "libpng error: ..." line on
// stderr for such a file, ahead of the located message. Not a PNG at all: empty (left to the
// decoders).
std::string png_problem(const std::vector<unsigned char>& b) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() < 8 || !std::equal(kSignature, kSignature + 8, b.begin())) return {};
  std::size_t at = 8;
  bool first = true;
  while (true) {
    if (b.size() - at < 12) {
      return fmt::format("a truncated PNG (it ends inside a chunk at byte {})", at);
    }
    const std::uint32_t length = be32(&b[at]);
    const std::string type(reinterpret_cast<const char*>(&b[at + 4]), 4);
    if (length > b.size() - at - 12) {
      return fmt::format("a truncated PNG (chunk {} at byte {} runs past the end)", type, at);
    }
    if (first && type != "IHDR") return "a corrupt PNG (its first chunk is not IHDR)";
    first = false;
    const std::uint32_t crc = crc32(&b[at + 4], length + 4u) ^ 0xFFFFFFFFu;
    if (crc != be32(&b[at + 8 + length])) {
      return fmt::format("a corrupt PNG (chunk {} at byte {}: CRC mismatch)", type, at);
    }
    at += 12u + length;
    if (type == "IEND") return {};
  }
}

std::string depth_name(int depth) {
  switch (depth) {
    case CV_8U:
      return "8-bit";
    case CV_8S:
      return "8-bit signed";
    case CV_16U:
      return "16-bit";
    case CV_16S:
      return "16-bit signed";
    case CV_32S:
      return "32-bit integer";
    case CV_32F:
      return "32-bit float";
    case CV_64F:
      return "64-bit float";
    default:
      return fmt::format("depth code {}", depth);
  }
}

}  // namespace

cv::Mat read_image(const ImageRecord& record, const std::string& csv_path, cv::Size expected,
                   DataIssue* issue, const std::string& expected_from) {
  const auto fail = [&](const std::string& kind, const std::string& msg) {
    if (issue != nullptr) *issue = DataIssue{kind, csv_path, record.line, record.path + ": " + msg};
    return cv::Mat();
  };
  if (!fs::is_regular_file(record.path)) return fail("missing_file", "does not exist");
  // Read here and decoded from memory, after the PNG check above.
  std::vector<unsigned char> bytes;
  {
    std::ifstream f(record.path, std::ios::binary);
    if (!f.is_open()) return fail("bad_image", "cannot be opened");
    bytes.assign(std::istreambuf_iterator<char>(f), {});
  }
  if (bytes.empty()) return fail("bad_image", "cannot be decoded as an image (an empty file)");
  if (const std::string why = png_problem(bytes); !why.empty()) {
    return fail("bad_image", "cannot be decoded: " + why);
  }
  cv::Mat m;
  try {
    m = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return fail("bad_image", std::string("cannot be decoded: ") + e.what());
  }
  if (m.empty()) return fail("bad_image", "cannot be decoded as an image");
  if (m.channels() != 1 || (m.depth() != CV_8U && m.depth() != CV_16U)) {
    return fail("bad_image",
                fmt::format("must be single-channel 8 or 16 bit, got {} channel{} of {}",
                            m.channels(), m.channels() == 1 ? "" : "s", depth_name(m.depth())));
  }
  if (!expected.empty() && m.size() != expected) {
    return fail("bad_image", fmt::format("is {}x{}, {} {}x{}", m.cols, m.rows, expected_from,
                                         expected.width, expected.height));
  }
  if (m.depth() == CV_16U) {
    cv::Mat f;
    m.convertTo(f, CV_32F, 255.0 / 65535.0);
    return f;
  }
  return m;
}

}  // namespace prenav::io
