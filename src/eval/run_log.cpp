#include <prenav/eval/run_log.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/atomic_file.hpp>
#include <prenav/nav/navigator.hpp>

#include <Eigen/Cholesky>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace prenav::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double wrap_deg(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0.0) a += 360.0;
  return a - 180.0;
}

void append17(std::string& out, double x) {
  char buf[40];
  const int n = std::snprintf(buf, sizeof buf, "%.17g", x);
  out.append(buf, static_cast<std::size_t>(n));
}

const char* const kColumns[] = {"t_s",
                                "truth_x_m",
                                "truth_y_m",
                                "truth_z_m",
                                "est_x_m",
                                "est_y_m",
                                "est_z_m",
                                "truth_roll_deg",
                                "truth_pitch_deg",
                                "truth_yaw_deg",
                                "est_roll_deg",
                                "est_pitch_deg",
                                "est_yaw_deg",
                                "err_x_m",
                                "err_y_m",
                                "err_z_m",
                                "sigma_x_m",
                                "sigma_y_m",
                                "sigma_z_m",
                                "err_att_x_deg",
                                "err_att_y_deg",
                                "err_att_z_deg",
                                "sigma_att_x_deg",
                                "sigma_att_y_deg",
                                "sigma_att_z_deg",
                                "res_n_m",
                                "res_e_m",
                                "res_d_m",
                                "res_roll_deg",
                                "res_pitch_deg",
                                "res_yaw_deg",
                                "nees",
                                "nis",
                                "latency_ms",
                                "vision_ok",
                                "meas_err_x_m",
                                "meas_err_y_m",
                                "meas_err_z_m",
                                "meas_err_rx_deg",
                                "meas_err_ry_deg",
                                "meas_err_rz_deg",
                                "meas_sigma_R_x_m",
                                "meas_sigma_R_y_m",
                                "meas_sigma_R_z_m",
                                "meas_sigma_R_rx_deg",
                                "meas_sigma_R_ry_deg",
                                "meas_sigma_R_rz_deg",
                                "meas_sigma_x_m",
                                "meas_sigma_y_m",
                                "meas_sigma_z_m",
                                "meas_sigma_rx_deg",
                                "meas_sigma_ry_deg",
                                "meas_sigma_rz_deg",
                                "pl_x_m",
                                "pl_y_m",
                                "pl_z_m",
                                "pl_radial_m",
                                "pl_att_x_deg",
                                "pl_att_y_deg",
                                "pl_att_z_deg",
                                "alert_limit_m",
                                "integrity_alert",
                                "status",
                                "fault"};
constexpr int kNumberColumns = 62;
constexpr int kColumnCount = kNumberColumns + 2;
// Layouts: 1 the first (no vision_ok, no meas_), 2 with them, 3 with the integrity columns.
constexpr int kLayout = 3;
constexpr int kMeasColumns = 19;      // vision_ok and meas_: from layout 2
constexpr int kIntegrityColumns = 9;  // pl_ ... integrity_alert: from layout 3
constexpr int kFirstMeasColumn = kNumberColumns - kIntegrityColumns - kMeasColumns;
constexpr int kFirstIntegrityColumn = kNumberColumns - kIntegrityColumns;

// Every number of a row, in column order.
template <typename Sample, typename F>
void visit_numbers(Sample& s, F&& f, int layout = kLayout) {
  f(s.t_s);
  for (auto* v :
       {&s.truth_p_W_m, &s.est_p_W_m, &s.truth_rpy_deg, &s.est_rpy_deg, &s.err_p_W_m,
        &s.sigma_p_W_m, &s.err_att_W_deg, &s.sigma_att_W_deg, &s.res_p_n_m, &s.res_rpy_deg}) {
    for (int k = 0; k < 3; ++k) f((*v)(k));
  }
  f(s.nees);
  f(s.nis);
  f(s.latency_ms);
  if (layout < 2) return;
  f(s.vision_ok);
  for (auto* v : {&s.meas_err, &s.meas_sigma_R, &s.meas_sigma_total}) {
    for (int k = 0; k < 6; ++k) f((*v)(k));
  }
  if (layout < 3) return;
  for (int k = 0; k < 3; ++k) f(s.pl_W_m(k));
  f(s.pl_radial_m);
  for (int k = 0; k < 3; ++k) f(s.pl_att_W_deg(k));
  f(s.alert_limit_m);
  f(s.integrity_alert);
}

// The header of a layout.
std::string header(int layout = kLayout) {
  std::string h;
  for (int c = 0; c < kColumnCount; ++c) {
    const bool meas = c >= kFirstMeasColumn && c < kFirstIntegrityColumn;
    const bool integrity = c >= kFirstIntegrityColumn && c < kNumberColumns;
    if ((meas && layout < 2) || (integrity && layout < 3)) continue;
    if (!h.empty()) h += ',';
    h += kColumns[c];
  }
  return h;
}

}  // namespace

RunSample make_row(const filter::RelativeNavSolution& est, const filter::RelativeNavSolution* tru) {
  RunSample row;
  row.nis = kNaN;
  row.latency_ms = kNaN;
  row.t_s = est.t_s;
  row.est_p_W_m = est.p_LW_W_m;
  // Relative attitude: roll/pitch/yaw of C_L_W (the lead's attitude seen from the wing; the
  // absolute attitudes are not observable from relative updates, their difference is).
  row.est_rpy_deg = geo::dcm_to_euler(est.C_L_W) * geo::kRadToDeg;
  row.sigma_p_W_m = est.cov_W.diagonal().head<3>().cwiseSqrt();
  row.sigma_att_W_deg = est.cov_W.diagonal().tail<3>().cwiseSqrt() * geo::kRadToDeg;
  if (tru == nullptr) {
    const geo::Vec3 nan3 = geo::Vec3::Constant(kNaN);
    row.truth_p_W_m = row.truth_rpy_deg = row.err_p_W_m = row.err_att_W_deg = nan3;
    row.res_p_n_m = row.res_rpy_deg = nan3;
    row.nees = kNaN;
    return row;
  }
  const geo::Vec6 err = filter::relative_error_W(*tru, est);
  row.truth_p_W_m = tru->p_LW_W_m;
  row.truth_rpy_deg = geo::dcm_to_euler(tru->C_L_W) * geo::kRadToDeg;
  row.err_p_W_m = err.head<3>();
  row.err_att_W_deg = err.tail<3>() * geo::kRadToDeg;
  row.res_p_n_m = est.p_LW_n_m - tru->p_LW_n_m;
  for (int k = 0; k < 3; ++k)
    row.res_rpy_deg(k) = wrap_deg(row.est_rpy_deg(k) - row.truth_rpy_deg(k));
  const Eigen::LDLT<geo::Mat6> ldlt(est.cov_W);
  row.nees = err.dot(ldlt.solve(err));
  return row;
}

void set_measurement(RunSample& row, const geo::RelativePoseMeasurement& z,
                     const geo::RelativePose& truth, const filter::MatC& P_cc) {
  const geo::Vec6 d = z.pose.boxminus(truth);
  const geo::Mat6 total = z.R + z.B * P_cc * z.B.transpose();
  row.meas_err << d.head<3>(), d.tail<3>() * geo::kRadToDeg;
  row.meas_sigma_R = z.R.diagonal().cwiseSqrt();
  row.meas_sigma_total = total.diagonal().cwiseSqrt();
  row.meas_sigma_R.tail<3>() *= geo::kRadToDeg;
  row.meas_sigma_total.tail<3>() *= geo::kRadToDeg;
}

void keep_frame_fields(RunSample& to, const RunSample& from) {
  to.status = from.status;
  to.fault = from.fault;
  to.nis = from.nis;
  to.latency_ms = from.latency_ms;
  to.vision_ok = from.vision_ok;
  to.meas_err = from.meas_err;
  to.meas_sigma_R = from.meas_sigma_R;
  to.meas_sigma_total = from.meas_sigma_total;
}

void set_integrity(RunSample& row, const nav::Integrity& integrity) {
  row.pl_W_m = integrity.pl.position_W_m;
  row.pl_radial_m = integrity.pl.radial_m;
  row.pl_att_W_deg = integrity.pl.attitude_W_deg;
  row.alert_limit_m = integrity.alert_limit_m;
  row.integrity_alert = integrity.alert ? 1.0 : 0.0;
}

std::string run_file_name(int run_index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "run_%04d.csv", run_index);
  return buf;
}

void write_run_csv(const std::string& path, const std::string& source, const RunResult& run) {
  std::string out = "# prenav_sim scenario=" + source + " run=" + std::to_string(run.run_index) +
                    " run_seed=" + std::to_string(run.run_seed) + "\n" + header() + "\n";
  out.reserve(out.size() + run.samples.size() * 700);
  for (const RunSample& s : run.samples) {
    visit_numbers(s, [&](double x) {
      append17(out, x);
      out += ',';
    });
    out += nav::outcome_name(s.status);
    out += ',';
    out += fault_name(s.fault);
    out += '\n';
  }
  io::write_file_atomically(path, out);
}

RunResult read_run_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read " + path);
  RunResult r;
  std::string line;
  int line_no = 0;
  bool have_meta = false, have_header = false;
  const auto fail = [&](const std::string& why) {
    throw std::runtime_error(path + ":" + std::to_string(line_no) + ": " + why);
  };
  int layout = kLayout;
  while (std::getline(f, line)) {
    ++line_no;
    if (line.empty()) continue;
    if (line[0] == '#') {
      const auto run_pos = line.find(" run=");
      const auto seed_pos = line.find(" run_seed=");
      if (run_pos == std::string::npos || seed_pos == std::string::npos) {
        fail("expected '# prenav_sim scenario=... run=R run_seed=S'");
      }
      r.run_index = std::atoi(line.c_str() + run_pos + 5);
      r.run_seed = std::strtoull(line.c_str() + seed_pos + 10, nullptr, 10);
      have_meta = true;
      continue;
    }
    if (!have_header) {
      while (layout > 0 && line != header(layout)) --layout;
      if (layout == 0) fail("unexpected header (not a prenav_sim run file?)");
      have_header = true;
      continue;
    }
    RunSample s;
    const char* p = line.c_str();
    int column = 0;
    visit_numbers(
        s,
        [&](double& x) {
          char* end = nullptr;
          errno = 0;
          x = std::strtod(p, &end);
          ++column;
          if (end == p || *end != ',') fail("malformed number in column " + std::to_string(column));
          p = end + 1;
        },
        layout);
    const char* comma = std::strchr(p, ',');
    if (comma == nullptr) fail("missing fault column");
    const std::string status(p, comma);
    const std::string fault(comma + 1);
    const auto st = io::value_of(nav::kFrameOutcomeNames, status);
    const auto fa = io::value_of(kFrameFaultNames, fault);
    if (!st) fail("unknown status '" + status + "'");
    if (!fa) fail("unknown fault '" + fault + "'");
    s.status = *st;
    s.fault = *fa;
    r.samples.push_back(s);
  }
  if (!have_meta || !have_header) {
    line_no = 0;
    fail("not a prenav_sim run file");
  }
  return r;
}

}  // namespace prenav::eval
