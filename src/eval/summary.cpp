#include <prenav/eval/summary.hpp>
#include <prenav/filter/consistency.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

namespace prenav::eval {

using filter::chi2_quantile;
using nlohmann::json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json vec3(const double* v) { return json::array({v[0], v[1], v[2]}); }

// A figure that could not be computed is NaN while summarising; in the summary it is null, in
// memory as in the file (a NaN there is still a number to is_number() and prints as "nan").
void nan_to_null(json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>())) {
    j = nullptr;
  } else if (j.is_structured()) {
    for (json& e : j) nan_to_null(e);
  }
}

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
constexpr double kSteadyFromS = 10.0;  // summary rms_steady: epochs from this time on
constexpr double kDivergeSeconds = 5.0;

bool beyond(const RunSample& s, double n_sigma) {
  for (int a = 0; a < 3; ++a) {
    if (std::abs(s.err_p_W_m(a)) > n_sigma * s.sigma_p_W_m(a)) return true;
    if (std::abs(s.err_att_W_deg(a)) > n_sigma * s.sigma_att_W_deg(a)) return true;
  }
  return false;
}

// Protection levels against the truth, every epoch of every run (the Stanford diagram's
// counts): hazardously misleading (HMI) = a radial error beyond the radial PL while no alert
// is raised; misleading (MI) = the same with the error inside the alert limit; available =
// no alert (the PL inside the AL, a bound, not lost); a false alert = an alert while the true
// error is inside the alert limit. Null where the runs carry no protection levels (run files
// before layout 3).
json protection_block(const std::vector<RunResult>& runs) {
  long epochs = 0, hmi = 0, mi = 0, alerts = 0, false_alerts = 0, beyond_3d = 0;
  double max_ratio = 0.0, max_ratio_t = kNaN;
  int max_ratio_run = -1;
  int first_accepted_runs = 0, never_accepted = 0;
  std::vector<double> first_accepted_s;
  for (const RunResult& r : runs) {
    double first = kNaN;
    for (const RunSample& s : r.samples) {
      if (std::isnan(first) && s.status == nav::FrameOutcome::kAccepted) {
        first = s.t_s - r.samples.front().t_s;
      }
      if (std::isnan(s.pl_radial_m) || std::isnan(s.integrity_alert)) continue;
      const double e = s.err_p_W_m.norm();
      if (!std::isfinite(e)) continue;
      ++epochs;
      const bool alert = s.integrity_alert > 0.5;
      alerts += alert;
      false_alerts += alert && e <= s.alert_limit_m;
      const bool beyond = e > s.pl_radial_m;
      beyond_3d += beyond;
      if (beyond && !alert) {
        ++hmi;
        mi += e <= s.alert_limit_m;
      }
      if (!alert && s.pl_radial_m > 0.0 && e / s.pl_radial_m > max_ratio) {
        max_ratio = e / s.pl_radial_m;
        max_ratio_run = r.run_index;
        max_ratio_t = s.t_s - r.samples.front().t_s;
      }
    }
    if (std::isnan(first)) {
      ++never_accepted;
    } else {
      ++first_accepted_runs;
      first_accepted_s.push_back(first);
    }
  }
  std::sort(first_accepted_s.begin(), first_accepted_s.end());
  json first = {
      {"runs_with_an_accepted_frame", first_accepted_runs},
      {"runs_never_accepted", never_accepted},
      {"median_s", quantile_sorted(first_accepted_s, 0.5)},
      {"max_s", first_accepted_s.empty() ? json(nullptr) : json(first_accepted_s.back())}};
  if (epochs == 0) {
    return {{"epochs", 0}, {"time_to_first_accepted_frame", first}};
  }
  const auto n = static_cast<double>(epochs);
  return {{"rule",
           "HMI: radial error beyond the radial protection level while no integrity alert; MI: "
           "the same inside the alert limit; available: no alert; false alert: an alert while "
           "the radial error is inside the alert limit"},
          {"epochs", epochs},
          {"hmi_epochs", hmi},
          {"mi_epochs", mi},
          {"error_beyond_pl_epochs", beyond_3d},
          {"max_error_over_pl_without_alert", max_ratio},
          {"max_error_over_pl_run", max_ratio_run},
          {"max_error_over_pl_t_s", max_ratio_t},
          {"alert_epochs", alerts},
          {"availability", 1.0 - static_cast<double>(alerts) / n},
          {"false_alert_epochs", false_alerts},
          {"false_alert_fraction", static_cast<double>(false_alerts) / n},
          {"time_to_first_accepted_frame", first}};
}

json integrity_block(const EnsembleInfo& info, const std::vector<RunResult>& runs) {
  int accepted = 0, gated = 0, no_target = 0, search_failed = 0, dropout = 0;
  // Gated: refused by an integrity check - the NIS gate, the occlusion check of the image
  // update, or the repeated-frame check before it.
  int gated_nis = 0, gated_occluded = 0, gated_repeated = 0;
  std::map<std::string, std::array<int, 2>> by_fault;  // fault -> {frames, accepted}
  int corrupted_frames = 0, corrupted_accepted = 0;
  json divergent = json::array();
  // Confidently wrong: an error beyond 3 sigmas while the health reports vision good, the
  // longest such stretch of any run (the gross-mismatch target of issue 12: <= 5 s).
  double overconfident_max_s = 0.0;
  int overconfident_runs = 0;
  bool have_vision = false;
  for (const RunResult& r : runs) {
    double streak_start = kNaN;
    bool diverged = false;
    double oc_start = kNaN, oc_max = 0.0;
    for (const RunSample& s : r.samples) {
      const bool ok = s.status == nav::FrameOutcome::kAccepted;
      switch (nav::outcome_class(s.status)) {
        case nav::OutcomeClass::kNone:
          break;
        case nav::OutcomeClass::kAccepted:
          ++accepted;
          break;
        case nav::OutcomeClass::kGated:
          ++gated;
          ++(s.status == nav::FrameOutcome::kGated      ? gated_nis
             : s.status == nav::FrameOutcome::kOccluded ? gated_occluded
                                                        : gated_repeated);
          break;
        case nav::OutcomeClass::kNoTarget:
          ++no_target;
          break;
        case nav::OutcomeClass::kSearchFailed:
          ++search_failed;
          break;
        case nav::OutcomeClass::kDropout:
          ++dropout;
          break;
      }
      if (s.fault != FrameFault::kNone) {
        std::array<int, 2>& f = by_fault[fault_name(s.fault)];
        ++f[0];
        if (ok) ++f[1];
        if (corrupted(s.fault)) {
          ++corrupted_frames;
          if (ok) ++corrupted_accepted;
        }
      }
      if (beyond(s, kDivergeSigmas)) {
        if (std::isnan(streak_start)) streak_start = s.t_s;
        if (s.t_s - streak_start > kDivergeSeconds) diverged = true;
      } else {
        streak_start = kNaN;
      }
      if (!std::isnan(s.vision_ok)) have_vision = true;
      if (s.vision_ok == 1.0 && beyond(s, kDivergeSigmas)) {
        if (std::isnan(oc_start)) oc_start = s.t_s;
        oc_max = std::max(oc_max, s.t_s - oc_start);
      } else {
        oc_start = kNaN;
      }
    }
    if (diverged) divergent.push_back(r.run_index);
    overconfident_max_s = std::max(overconfident_max_s, oc_max);
    if (oc_max > kDivergeSeconds) ++overconfident_runs;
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
      {"corrupted_frames", corrupted_frames},
      {"corrupted_accepted", corrupted_accepted},
      {"corrupted_rejected_fraction",
       corrupted_frames
           ? static_cast<double>(corrupted_frames - corrupted_accepted) / corrupted_frames
           : kNaN},
      {"divergence_rule", "an error component beyond 3 filter sigmas for more than 5 s"},
      {"divergent_runs", divergent.size()},
      {"divergent_run_indices", divergent},
      {"overconfident_rule",
       "an error component beyond 3 filter sigmas while the health reports vision good"},
      {"overconfident_max_s", have_vision ? json(overconfident_max_s) : json(nullptr)},
      {"overconfident_runs", have_vision ? json(overconfident_runs) : json(nullptr)}};
  j["image_dropout_end_s"] =
      std::isnan(info.image_dropout_end_s) ? json(nullptr) : json(info.image_dropout_end_s);
  j["image_dropout_recovery_s"] = recovery;
  return j;
}

}  // namespace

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
  // The same RMS from kSteadyFromS on: what the estimate holds once it has acquired (a run
  // that starts from a draw of P0 spends its first seconds converging from metres).
  double sq_err_st[3] = {0, 0, 0}, sq_att_st[3] = {0, 0, 0};
  double count_st = 0.0;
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
        if (s.t_s - r.samples.front().t_s >= kSteadyFromS - 1e-9) {
          sq_err_st[a] += s.err_p_W_m(a) * s.err_p_W_m(a);
          sq_att_st[a] += s.res_rpy_deg(a) * s.res_rpy_deg(a);
          if (a == 0) count_st += 1.0;
        }
      }
      const double mean = sum / N;
      double dev = 0;
      for (const RunResult& r : runs) dev += std::pow(r.samples[k].err_p_W_m(a) - mean, 2);
      // One run has no spread to estimate: not computed (null), not 0.
      const double sd = runs.size() > 1 ? std::sqrt(dev / (N - 1.0)) : kNaN;
      sq_err[a] += sq;
      sq_sigma[a] += sq_s;
      max_abs_mean[a] = std::max(max_abs_mean[a], std::abs(mean));
      max_abs_mean_att[a] = std::max(max_abs_mean_att[a], std::abs(sum_att / N));
      max_std[a] = std::isnan(sd) ? kNaN : std::max(max_std[a], sd);
      rms_err_k[k][a] = std::sqrt(sq / N);
      rms_sigma_k[k][a] = std::sqrt(sq_s / N);
    }
    for (const RunResult& r : runs) nees_bar[k] += r.samples[k].nees;
    nees_bar[k] /= N;
  }
  const double count = N * static_cast<double>(K);
  double rms[3], sigma_rms[3], att_rms[3], rms_st[3], att_rms_st[3];
  for (int a = 0; a < 3; ++a) {
    rms_st[a] = count_st > 0 ? std::sqrt(sq_err_st[a] / count_st) : kNaN;
    att_rms_st[a] = count_st > 0 ? std::sqrt(sq_att_st[a] / count_st) : kNaN;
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
  std::map<std::string, int> status_count;  // by name: summary.json's order
  double nis_sum = 0;
  int nis_n = 0, nis_inside = 0, attempted = 0;
  const double nis_lo = chi2_quantile(0.025, dof), nis_hi = chi2_quantile(0.975, dof);
  for (const RunResult& r : runs) {
    for (const RunSample& s : r.samples) {
      if (s.status == nav::FrameOutcome::kNone) continue;
      ++attempted;
      ++status_count[nav::outcome_name(s.status)];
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
                           {"rms_steady", vec3(rms_st)},
                           {"steady_from_s", kSteadyFromS},
                           {"filter_sigma_rms", vec3(sigma_rms)}};
  j["attitude_error_deg"] = {
      {"what", "roll/pitch/yaw of C_L_W (lead relative to wing body), estimate minus truth"},
      {"rms", vec3(att_rms)},
      {"rms_steady", vec3(att_rms_st)},
      {"max_abs_mean", vec3(max_abs_mean_att)}};
  // Bounds of both kinds: of one sample (chi2(6)) and of the mean. The NEES mean is the time
  // average of the per-epoch ensemble means, each inside chi2(6N)/N when consistent (the
  // time average of correlated epochs has no tighter bound we can state: these are its
  // conservative bounds); lower/upper keep that per-epoch meaning. The NIS of a consistent
  // filter is white, so the mean of its count samples lies within chi2(6 count)/count.
  const double nis_mean_lo = nis_n ? chi2_quantile(0.025, dof * nis_n) / nis_n : kNaN;
  const double nis_mean_hi = nis_n ? chi2_quantile(0.975, dof * nis_n) / nis_n : kNaN;
  j["nees"] = {{"dof", 6},
               {"mean", nees_n ? nees_sum / nees_n : kNaN},
               {"lower", lower},
               {"upper", upper},
               {"mean_lower", lower},
               {"mean_upper", upper},
               {"sample_lower", nis_lo},
               {"sample_upper", nis_hi},
               {"fraction_inside", nees_n ? static_cast<double>(inside) / nees_n : kNaN}};
  j["nis"] = {{"dof", 6},
              {"count", nis_n},
              {"mean", nis_n ? nis_sum / nis_n : kNaN},
              {"lower", nis_lo},
              {"upper", nis_hi},
              {"mean_lower", nis_mean_lo},
              {"mean_upper", nis_mean_hi},
              {"sample_lower", nis_lo},
              {"sample_upper", nis_hi},
              {"fraction_inside", nis_n ? static_cast<double>(nis_inside) / nis_n : kNaN}};
  json by_status = json::object();
  for (const auto& [name, c] : status_count) by_status[name] = c;
  j["updates"] = {{"attempted", attempted}, {"applied", nis_n}, {"status", by_status}};
  j["recovery_time_s"] = recovery;
  j["update_latency_ms"] = {{"median", quantile_sorted(latency, 0.5)},
                            {"p95", quantile_sorted(latency, 0.95)}};
  j["integrity"] = integrity_block(info, runs);
  j["protection"] = protection_block(runs);
  j["wall_s"] = wall_s;
  nan_to_null(j);
  return j;
}

}  // namespace prenav::eval
