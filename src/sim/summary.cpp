#include <prenav/sim/summary.hpp>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>

namespace prenav::sim {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Regularised lower incomplete gamma P(a, x): series for x < a + 1, else Lentz's continued
// fraction for Q = 1 - P (Numerical Recipes 6.2, written from the formulas).
double gamma_p(double a, double x) {
  if (x <= 0.0) return 0.0;
  const double log_prefix = a * std::log(x) - x - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a, sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * 1e-16) break;
    }
    return sum * std::exp(log_prefix);
  }
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return 1.0 - std::exp(log_prefix) * h;
}

std::string fmt17(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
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
                                "status",
                                "fault"};
constexpr int kNumberColumns = 34;

std::vector<double*> row_fields(RunSample& s) {
  std::vector<double*> f{&s.t_s};
  for (geo::Vec3* v :
       {&s.truth_p_W_m, &s.est_p_W_m, &s.truth_rpy_deg, &s.est_rpy_deg, &s.err_p_W_m,
        &s.sigma_p_W_m, &s.err_att_W_deg, &s.sigma_att_W_deg, &s.res_p_n_m, &s.res_rpy_deg}) {
    for (int k = 0; k < 3; ++k) f.push_back(&(*v)(k));
  }
  f.push_back(&s.nees);
  f.push_back(&s.nis);
  f.push_back(&s.latency_ms);
  return f;
}

json vec3(const double* v) { return json::array({v[0], v[1], v[2]}); }

double quantile_sorted(const std::vector<double>& v, double q) {
  if (v.empty()) return kNaN;
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<std::size_t>(std::floor(pos));
  const std::size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

// Divergence: an error component beyond kDivergeSigmas filter sigmas for more than
// kDivergeSeconds (issue 8.3).
constexpr double kDivergeSigmas = 3.0;
constexpr double kDivergeSeconds = 5.0;

bool beyond(const RunSample& s, double n_sigma) {
  for (int a = 0; a < 3; ++a) {
    if (std::abs(s.err_p_W_m(a)) > n_sigma * s.sigma_p_W_m(a)) return true;
    if (std::abs(s.err_att_W_deg(a)) > n_sigma * s.sigma_att_W_deg(a)) return true;
  }
  return false;
}

json integrity_block(const EnsembleInfo& info, const std::vector<RunResult>& runs) {
  int accepted = 0, gated = 0, no_target = 0, search_failed = 0, dropout = 0;
  // Gated: refused by an integrity check - the NIS gate, the occlusion check of the image
  // update, or the repeated-frame check before it.
  int gated_nis = 0, gated_occluded = 0, gated_repeated = 0;
  std::map<std::string, std::array<int, 2>> by_fault;  // fault -> {frames, accepted}
  int corrupted = 0, corrupted_accepted = 0;
  json divergent = json::array();
  for (const RunResult& r : runs) {
    double streak_start = kNaN;
    bool diverged = false;
    for (const RunSample& s : r.samples) {
      const std::string& st = s.status;
      if (st == "ok") {
        ++accepted;
      } else if (st == "gated") {
        ++gated;
        ++gated_nis;
      } else if (st == "occluded") {
        ++gated;
        ++gated_occluded;
      } else if (st == "repeated_frame") {
        ++gated;
        ++gated_repeated;
      } else if (st == "dropout") {
        ++dropout;
      } else if (st == "no_target" || st == "invalid_frame" || st == "all_tiles_empty") {
        ++no_target;
      } else if (st != "none") {
        ++search_failed;
      }
      if (s.fault != "none") {
        std::array<int, 2>& f = by_fault[s.fault];
        ++f[0];
        if (st == "ok") ++f[1];
        if (s.fault == "blank" || s.fault == "occluded" || s.fault == "stale") {
          ++corrupted;
          if (st == "ok") ++corrupted_accepted;
        }
      }
      if (beyond(s, kDivergeSigmas)) {
        if (std::isnan(streak_start)) streak_start = s.t_s;
        if (s.t_s - streak_start > kDivergeSeconds) diverged = true;
      } else {
        streak_start = kNaN;
      }
    }
    if (diverged) divergent.push_back(r.run_index);
  }
  json faults = json::object();
  for (const auto& [name, f] : by_fault) faults[name] = {{"frames", f[0]}, {"accepted", f[1]}};

  // After the image dropout: the first epoch at which the errors are back inside 1 sigma, in
  // the ensemble sense: the RMS error of every axis (position and attitude) over the N runs
  // is inside the bound a consistent filter's RMS error keeps with 97.5 % probability, RMS
  // sigma sqrt(chi2_0.975(N) / N) (an RMS of N errors exceeds the RMS sigma itself about half
  // of the time, so "below 1 sigma" alone would rarely hold on six axes at once).
  json recovery = nullptr;
  if (!std::isnan(info.image_dropout_end_s) && !runs.empty()) {
    const std::vector<RunSample>& ref = runs.front().samples;
    const auto N = static_cast<double>(runs.size());
    const double bound = std::sqrt(chi2_quantile(0.975, N) / N);
    for (std::size_t k = 0; k < ref.size(); ++k) {
      const double t_rel = ref[k].t_s - ref.front().t_s;
      if (t_rel < info.image_dropout_end_s - 1e-9) continue;
      bool inside = true;
      for (int a = 0; a < 3 && inside; ++a) {
        double e2 = 0, s2 = 0, ea2 = 0, sa2 = 0;
        for (const RunResult& r : runs) {
          const RunSample& s = r.samples[k];
          e2 += s.err_p_W_m(a) * s.err_p_W_m(a);
          s2 += s.sigma_p_W_m(a) * s.sigma_p_W_m(a);
          ea2 += s.err_att_W_deg(a) * s.err_att_W_deg(a);
          sa2 += s.sigma_att_W_deg(a) * s.sigma_att_W_deg(a);
        }
        inside = std::sqrt(e2 / N) <= bound * std::sqrt(s2 / N) &&
                 std::sqrt(ea2 / N) <= bound * std::sqrt(sa2 / N);
      }
      if (inside) {
        recovery = t_rel - info.image_dropout_end_s;
        break;
      }
    }
  }
  json j = {
      {"accepted", accepted},
      {"gated", gated},
      {"gated_by",
       {{"nis", gated_nis}, {"occlusion", gated_occluded}, {"repeated_frame", gated_repeated}}},
      {"no_target", no_target},
      {"search_failed", search_failed},
      {"dropout", dropout},
      {"faults", faults},
      {"corrupted_frames", corrupted},
      {"corrupted_accepted", corrupted_accepted},
      {"corrupted_rejected_fraction",
       corrupted ? static_cast<double>(corrupted - corrupted_accepted) / corrupted : kNaN},
      {"divergence_rule", "an error component beyond 3 filter sigmas for more than 5 s"},
      {"divergent_runs", divergent.size()},
      {"divergent_run_indices", divergent}};
  j["image_dropout_end_s"] =
      std::isnan(info.image_dropout_end_s) ? json(nullptr) : json(info.image_dropout_end_s);
  j["image_dropout_recovery_s"] = recovery;
  return j;
}

}  // namespace

EnsembleInfo EnsembleInfo::of(const Scenario& s) {
  EnsembleInfo i;
  i.scenario = s.name;
  i.description = s.description;
  i.sensor = sensor_name(s.sensor);
  i.imu = s.filter.imu.name;
  i.runs_total = s.runs;
  i.seed = s.seed;
  i.duration_s = s.duration_s;
  i.sensor_rate_hz = s.sensor == SensorKind::kNone ? 0.0 : s.sensor_rate_hz;
  if (s.faults.image_dropout.duration_s > 0.0)
    i.image_dropout_end_s = s.faults.image_dropout.end_s();
  return i;
}

double chi2_quantile(double q, double k) {
  if (!(q > 0.0 && q < 1.0) || !(k > 0.0)) throw std::invalid_argument("chi2_quantile: bad q or k");
  double lo = 0.0, hi = std::max(1.0, k);
  while (gamma_p(0.5 * k, 0.5 * hi) < q) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gamma_p(0.5 * k, 0.5 * mid) < q ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::string run_file_name(int run_index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "run_%04d.csv", run_index);
  return buf;
}

void write_run_csv(const std::string& path, const std::string& scenario, const RunResult& run) {
  const std::string tmp = path + ".part";
  {
    std::ofstream f(tmp);
    if (!f) throw std::runtime_error("cannot write " + tmp);
    f << "# prenav_sim scenario=" << scenario << " run=" << run.run_index
      << " run_seed=" << run.run_seed << "\n";
    for (int c = 0; c <= kNumberColumns + 1; ++c) f << (c ? "," : "") << kColumns[c];
    f << "\n";
    for (RunSample s : run.samples) {
      for (double* v : row_fields(s)) f << fmt17(*v) << ",";
      f << s.status << "," << s.fault << "\n";
    }
    if (!f) throw std::runtime_error("error writing " + tmp);
  }
  fs::rename(tmp, path);  // a run file is either complete or absent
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
      std::string expected;
      for (int c = 0; c <= kNumberColumns + 1; ++c) {
        expected += std::string(c ? "," : "") + kColumns[c];
      }
      if (line != expected) fail("unexpected header (not a prenav_sim run file?)");
      have_header = true;
      continue;
    }
    RunSample s;
    std::vector<double*> fields = row_fields(s);
    const char* p = line.c_str();
    for (std::size_t c = 0; c < fields.size(); ++c) {
      char* end = nullptr;
      errno = 0;
      *fields[c] = std::strtod(p, &end);
      if (end == p || *end != ',') fail("malformed number in column " + std::to_string(c + 1));
      p = end + 1;
    }
    const char* comma = std::strchr(p, ',');
    if (comma == nullptr) fail("missing fault column");
    s.status.assign(p, comma);
    s.fault = comma + 1;
    if (s.status.empty()) fail("missing status");
    if (s.fault.empty()) fail("missing fault");
    r.samples.push_back(std::move(s));
  }
  if (!have_meta || !have_header) {
    line_no = 0;
    fail("not a prenav_sim run file");
  }
  return r;
}

json summarize(const EnsembleInfo& info, std::vector<RunResult> runs, double wall_s) {
  if (runs.empty()) throw std::invalid_argument("summarize: no runs");
  std::sort(runs.begin(), runs.end(),
            [](const RunResult& a, const RunResult& b) { return a.run_index < b.run_index; });
  const std::size_t K = runs.front().samples.size();
  for (const RunResult& r : runs) {
    if (r.samples.size() != K)
      throw std::runtime_error("runs with different epochs cannot be summarised together");
    for (std::size_t k = 0; k < K; ++k) {
      if (r.samples[k].t_s != runs.front().samples[k].t_s) {
        throw std::runtime_error("runs with different epoch times cannot be summarised together");
      }
    }
  }
  const auto N = static_cast<double>(runs.size());

  double sq_err[3] = {0, 0, 0}, sq_sigma[3] = {0, 0, 0}, sq_att[3] = {0, 0, 0};
  double max_abs_mean[3] = {0, 0, 0}, max_std[3] = {0, 0, 0}, max_abs_mean_att[3] = {0, 0, 0};
  std::vector<double> nees_bar(K, 0.0);
  std::vector<std::array<double, 3>> rms_err_k(K), rms_sigma_k(K);
  for (std::size_t k = 0; k < K; ++k) {
    for (int a = 0; a < 3; ++a) {
      double sum = 0, sum_att = 0, sq = 0, sq_s = 0;
      for (const RunResult& r : runs) {
        const RunSample& s = r.samples[k];
        sum += s.err_p_W_m(a);
        sum_att += s.res_rpy_deg(a);
        sq += s.err_p_W_m(a) * s.err_p_W_m(a);
        sq_s += s.sigma_p_W_m(a) * s.sigma_p_W_m(a);
        sq_att[a] += s.res_rpy_deg(a) * s.res_rpy_deg(a);
      }
      const double mean = sum / N;
      double dev = 0;
      for (const RunResult& r : runs) dev += std::pow(r.samples[k].err_p_W_m(a) - mean, 2);
      const double sd = runs.size() > 1 ? std::sqrt(dev / (N - 1.0)) : 0.0;
      sq_err[a] += sq;
      sq_sigma[a] += sq_s;
      max_abs_mean[a] = std::max(max_abs_mean[a], std::abs(mean));
      max_abs_mean_att[a] = std::max(max_abs_mean_att[a], std::abs(sum_att / N));
      max_std[a] = std::max(max_std[a], sd);
      rms_err_k[k][a] = std::sqrt(sq / N);
      rms_sigma_k[k][a] = std::sqrt(sq_s / N);
    }
    for (const RunResult& r : runs) nees_bar[k] += r.samples[k].nees;
    nees_bar[k] /= N;
  }
  const double count = N * static_cast<double>(K);
  double rms[3], sigma_rms[3], att_rms[3];
  for (int a = 0; a < 3; ++a) {
    rms[a] = std::sqrt(sq_err[a] / count);
    sigma_rms[a] = std::sqrt(sq_sigma[a] / count);
    att_rms[a] = std::sqrt(sq_att[a] / count);
  }

  // NEES: the ensemble mean of N chi2(6) is chi2(6N)/N when the filter is consistent; its
  // two-sided 95% bounds (Bar-Shalom). The initial epoch (the filter's own start) is left out.
  constexpr double dof = 6.0;
  const double lower = chi2_quantile(0.025, dof * N) / N;
  const double upper = chi2_quantile(0.975, dof * N) / N;
  double nees_sum = 0;
  int nees_n = 0, inside = 0;
  for (std::size_t k = 1; k < K; ++k) {
    nees_sum += nees_bar[k];
    ++nees_n;
    if (nees_bar[k] >= lower && nees_bar[k] <= upper) ++inside;
  }

  // NIS of the applied updates, each ~ chi2(6).
  std::vector<double> latency;
  std::map<std::string, int> status_count;
  double nis_sum = 0;
  int nis_n = 0, nis_inside = 0, attempted = 0;
  const double nis_lo = chi2_quantile(0.025, dof), nis_hi = chi2_quantile(0.975, dof);
  for (const RunResult& r : runs) {
    for (const RunSample& s : r.samples) {
      if (s.status == "none") continue;
      ++attempted;
      ++status_count[s.status];
      if (!std::isnan(s.latency_ms)) latency.push_back(s.latency_ms);
      if (!std::isnan(s.nis)) {
        nis_sum += s.nis;
        ++nis_n;
        if (s.nis >= nis_lo && s.nis <= nis_hi) ++nis_inside;
      }
    }
  }
  std::sort(latency.begin(), latency.end());

  // Recovery: from when on the ensemble RMS error of every axis stays inside the 95% bound of
  // a consistent filter's RMS, sigma_rms sqrt(chi2_0.975(N) / N).
  const double rms_bound = std::sqrt(chi2_quantile(0.975, N) / N);
  json recovery = nullptr;
  {
    std::size_t first_ok = K;
    for (std::size_t k = K; k-- > 0;) {
      bool ok = true;
      for (int a = 0; a < 3; ++a) ok = ok && rms_err_k[k][a] <= rms_bound * rms_sigma_k[k][a];
      if (!ok) break;
      first_ok = k;
    }
    if (first_ok < K) {
      recovery = runs.front().samples[first_ok].t_s - runs.front().samples.front().t_s;
    }
  }

  json j;
  j["scenario"] = info.scenario;
  j["description"] = info.description;
  j["sensor"] = info.sensor;
  j["imu"] = info.imu;
  j["runs"] = runs.size();
  j["seed"] = info.seed;
  j["duration_s"] = info.duration_s;
  j["image_rate_hz"] = info.sensor_rate_hz;
  if (!info.shard.empty()) {
    j["shard"] = info.shard;
    j["runs_total"] = info.runs_total;
    json idx = json::array();
    for (const RunResult& r : runs) idx.push_back(r.run_index);
    j["run_indices"] = idx;
  }
  j["epochs"] = K;
  j["position_error_m"] = {{"frame", "wing body (x fwd, y right, z down); true minus estimate"},
                           {"rms", vec3(rms)},
                           {"max_abs_mean", vec3(max_abs_mean)},
                           {"max_sigma", vec3(max_std)},
                           {"filter_sigma_rms", vec3(sigma_rms)}};
  j["attitude_error_deg"] = {
      {"what", "roll/pitch/yaw of C_L_W (lead relative to wing body), estimate minus truth"},
      {"rms", vec3(att_rms)},
      {"max_abs_mean", vec3(max_abs_mean_att)}};
  j["nees"] = {{"dof", 6},
               {"mean", nees_n ? nees_sum / nees_n : kNaN},
               {"lower", lower},
               {"upper", upper},
               {"fraction_inside", nees_n ? static_cast<double>(inside) / nees_n : kNaN}};
  j["nis"] = {{"dof", 6},
              {"count", nis_n},
              {"mean", nis_n ? nis_sum / nis_n : kNaN},
              {"lower", nis_lo},
              {"upper", nis_hi},
              {"fraction_inside", nis_n ? static_cast<double>(nis_inside) / nis_n : kNaN}};
  json by_status = json::object();
  for (const auto& [name, c] : status_count) by_status[name] = c;
  j["updates"] = {{"attempted", attempted}, {"applied", nis_n}, {"status", by_status}};
  j["recovery_time_s"] = recovery;
  j["update_latency_ms"] = {{"median", quantile_sorted(latency, 0.5)},
                            {"p95", quantile_sorted(latency, 0.95)}};
  j["integrity"] = integrity_block(info, runs);
  j["wall_s"] = wall_s;
  return j;
}

void write_json(const std::string& path, const json& j) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error("cannot write " + path);
  f << j.dump(2) << "\n";
  if (!f) throw std::runtime_error("error writing " + path);
}

json read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read " + path);
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

json merge_shards(const std::vector<std::string>& dirs, std::vector<RunResult>* runs_out) {
  if (dirs.empty()) throw std::runtime_error("--merge needs at least one shard folder");
  EnsembleInfo info;
  bool first = true;
  double wall_s = 0.0;
  std::vector<RunResult> runs;
  std::set<int> seen;
  for (const std::string& dir : dirs) {
    const std::string summary_path = (fs::path(dir) / "summary.json").string();
    const json s = read_json(summary_path);
    const auto get = [&](const char* key) {
      if (!s.contains(key)) throw std::runtime_error(summary_path + ": no '" + key + "'");
      return s.at(key);
    };
    EnsembleInfo here;
    here.scenario = get("scenario").get<std::string>();
    here.description = get("description").get<std::string>();
    here.sensor = get("sensor").get<std::string>();
    here.imu = get("imu").get<std::string>();
    here.seed = get("seed").get<std::uint64_t>();
    here.duration_s = get("duration_s").get<double>();
    here.sensor_rate_hz = get("image_rate_hz").get<double>();
    here.runs_total =
        s.contains("runs_total") ? s.at("runs_total").get<int>() : get("runs").get<int>();
    if (s.contains("integrity") && s.at("integrity").contains("image_dropout_end_s") &&
        s.at("integrity").at("image_dropout_end_s").is_number()) {
      here.image_dropout_end_s = s.at("integrity").at("image_dropout_end_s").get<double>();
    }
    if (first) {
      info = here;
      first = false;
    } else if (here.scenario != info.scenario || here.seed != info.seed ||
               here.runs_total != info.runs_total || here.sensor != info.sensor ||
               here.duration_s != info.duration_s) {
      throw std::runtime_error(summary_path + ": not a shard of the same ensemble as " +
                               dirs.front() + " (scenario, seed, runs and duration must agree)");
    }
    wall_s += get("wall_s").is_number() ? get("wall_s").get<double>() : 0.0;
    const fs::path run_dir = fs::path(dir) / "runs";
    if (!fs::is_directory(run_dir)) throw std::runtime_error(run_dir.string() + ": no such folder");
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(run_dir)) {
      if (e.path().extension() == ".csv") files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    for (const std::string& file : files) {
      RunResult r = read_run_csv(file);
      if (!seen.insert(r.run_index).second) {
        throw std::runtime_error(file + ": run " + std::to_string(r.run_index) + " appears twice");
      }
      runs.push_back(std::move(r));
    }
  }
  for (int r = 0; r < info.runs_total; ++r) {
    if (!seen.count(r)) {
      throw std::runtime_error("run " + std::to_string(r) + " of " +
                               std::to_string(info.runs_total) + " is in none of the shards");
    }
  }
  if (static_cast<int>(seen.size()) != info.runs_total) {
    throw std::runtime_error("the shards hold runs beyond the ensemble's " +
                             std::to_string(info.runs_total));
  }
  info.shard.clear();
  json j = summarize(info, runs, wall_s);
  if (runs_out) *runs_out = std::move(runs);
  return j;
}

}  // namespace prenav::sim
