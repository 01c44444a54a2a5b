// The C API (include/prenav/prenav.h) over nav::RelativeNavigator: conversions between the C
// structs and the C++ types, and every exception turned into a status and a message.
#include <prenav/io/config.hpp>
#include <prenav/io/data_paths.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/io/enum_names.hpp>
#include <prenav/nav/navigator.hpp>
#include <prenav/prenav.h>
#include <prenav/render/egl_context.hpp>

#include <opencv2/core.hpp>

#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <string>
#include <vector>

struct prenav_navigator {
  std::unique_ptr<prenav::nav::RelativeNavigator> nav;
};

namespace {

using prenav::nav::FrameOutcome;

static_assert(static_cast<int>(FrameOutcome::kAccepted) == PRENAV_OUTCOME_ACCEPTED &&
                  static_cast<int>(FrameOutcome::kOccluded) == PRENAV_OUTCOME_OCCLUDED &&
                  static_cast<int>(FrameOutcome::kInvalidFrame) == PRENAV_OUTCOME_INVALID_FRAME &&
                  static_cast<int>(FrameOutcome::kTooLate) == PRENAV_OUTCOME_TOO_LATE &&
                  static_cast<int>(FrameOutcome::kPartsDisagree) == PRENAV_OUTCOME_PARTS_DISAGREE,
              "prenav_outcome must follow nav::FrameOutcome");

constexpr prenav::io::EnumName<prenav_status> kStatusNames[] = {
    {PRENAV_OK, "ok"},
    {PRENAV_ERROR_ARGUMENT, "error_argument"},
    {PRENAV_ERROR_CONFIG, "error_config"},
    {PRENAV_ERROR_MODEL, "error_model"},
    {PRENAV_ERROR_RENDERER, "error_renderer"},
    {PRENAV_ERROR_IO, "error_io"},
    {PRENAV_IMU_GAP, "imu_gap"},
    {PRENAV_IMU_REFUSED, "imu_refused"},
    {PRENAV_ERROR_INTERNAL, "error_internal"}};

thread_local std::string t_last_error;

prenav_status fail(prenav_status s, const std::string& message) {
  t_last_error = message;
  return s;
}

// The status of the exception in flight.
prenav_status fail_current(const char* what_call) {
  try {
    throw;
  } catch (const prenav::io::ConfigError& e) {
    return fail(PRENAV_ERROR_CONFIG, e.what());
  } catch (const prenav::render::EglError& e) {
    return fail(PRENAV_ERROR_RENDERER, e.what());
  } catch (const std::invalid_argument& e) {
    return fail(PRENAV_ERROR_ARGUMENT, std::string(what_call) + ": " + e.what());
  } catch (const std::exception& e) {
    return fail(PRENAV_ERROR_MODEL, std::string(what_call) + ": " + e.what());
  } catch (...) {
    return fail(PRENAV_ERROR_INTERNAL, std::string(what_call) + ": unknown failure");
  }
}

template <int R, int C>
void put(const Eigen::Matrix<double, R, C>& m, double* out) {
  for (int i = 0; i < R; ++i) {
    for (int j = 0; j < C; ++j) out[i * C + j] = m(i, j);
  }
}
void put3(const Eigen::Vector3d& v, double* out) {
  for (int k = 0; k < 3; ++k) out[k] = v(k);
}
Eigen::Vector3d vec3(const double* v) { return {v[0], v[1], v[2]}; }
Eigen::Matrix3d mat3(const double* m) {
  Eigen::Matrix3d M;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) M(i, j) = m[3 * i + j];
  }
  return M;
}

}  // namespace

extern "C" {

prenav_status prenav_create(const char* config_path, const prenav_initial_state* x0,
                            prenav_navigator** out) {
  if (config_path == nullptr || x0 == nullptr || out == nullptr) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_create: a null argument");
  }
  *out = nullptr;
  try {
    const prenav::nav::NavigatorConfig c =
        prenav::nav::read_navigator_config(config_path, prenav::io::config_dirs());
    prenav::filter::NominalState x;
    x.wing.t_s = x0->t_s;
    x.wing.C_b_e = mat3(x0->wing_C_b_e);
    x.wing.v_eb_e = vec3(x0->wing_v_eb_e_m_per_s);
    x.wing.p_eb_e = vec3(x0->wing_p_eb_e_m);
    x.accel_bias_b = vec3(x0->wing_accel_bias_m_per_s2);
    x.gyro_bias_b = vec3(x0->wing_gyro_bias_rad_per_s);
    x.lead.t_s = x0->t_s;
    x.lead.p_L_e = vec3(x0->lead_p_L_e_m);
    x.lead.v_L_L = vec3(x0->lead_v_L_L_m_per_s);
    x.lead.rpy_rad = vec3(x0->lead_rpy_rad);
    prenav::filter::Mat24 P0 = c.filter.initial_covariance();
    if (x0->has_covariance != 0) {
      for (int i = 0; i < 24; ++i) {
        for (int j = 0; j < 24; ++j) P0(i, j) = x0->covariance[24 * i + j];
      }
    }
    if (!P0.allFinite()) return fail(PRENAV_ERROR_ARGUMENT, "prenav_create: P0 is not finite");
    auto nav = std::make_unique<prenav_navigator>();
    nav->nav = std::make_unique<prenav::nav::RelativeNavigator>(c, x, P0);
    *out = nav.release();
    t_last_error.clear();
    return PRENAV_OK;
  } catch (...) {
    return fail_current("prenav_create");
  }
}

prenav_status prenav_read_initial_state(const char* path, prenav_initial_state* out) {
  if (path == nullptr || out == nullptr) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_read_initial_state: a null argument");
  }
  try {
    const prenav::io::InitialState s = prenav::io::read_initial_state(path);
    std::memset(out, 0, sizeof *out);
    out->t_s = prenav::io::to_s(s.t_ns);
    put(s.x.wing.C_b_e, out->wing_C_b_e);
    put3(s.x.wing.v_eb_e, out->wing_v_eb_e_m_per_s);
    put3(s.x.wing.p_eb_e, out->wing_p_eb_e_m);
    put3(s.x.accel_bias_b, out->wing_accel_bias_m_per_s2);
    put3(s.x.gyro_bias_b, out->wing_gyro_bias_rad_per_s);
    put3(s.x.lead.p_L_e, out->lead_p_L_e_m);
    put3(s.x.lead.v_L_L, out->lead_v_L_L_m_per_s);
    put3(s.x.lead.rpy_rad, out->lead_rpy_rad);
    if (s.P0) {
      out->has_covariance = 1;
      put(*s.P0, out->covariance);
    }
    return PRENAV_OK;
  } catch (const prenav::io::ConfigError& e) {
    return fail(PRENAV_ERROR_CONFIG, e.what());
  } catch (const std::exception& e) {
    return fail(PRENAV_ERROR_IO, std::string("prenav_read_initial_state: ") + e.what());
  }
}

void prenav_destroy(prenav_navigator* nav) { delete nav; }

prenav_status prenav_feed_imu(prenav_navigator* nav, const prenav_imu_sample* s) {
  if (nav == nullptr || s == nullptr) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_feed_imu: a null argument");
  }
  prenav::ins::ImuSample sample;
  sample.t_s = s->t_s;
  sample.dt_s = s->dt_s;
  sample.dtheta_ib_b = vec3(s->dtheta_ib_b_rad);
  sample.dv_ib_b = vec3(s->dv_ib_b_m_per_s);
  switch (nav->nav->feed_imu(sample)) {
    case prenav::nav::ImuStatus::kOk:
      return PRENAV_OK;
    case prenav::nav::ImuStatus::kGap:
      return PRENAV_IMU_GAP;
    case prenav::nav::ImuStatus::kOutOfOrder:
      return fail(PRENAV_IMU_REFUSED, "prenav_feed_imu: the sample is not after the previous one");
    case prenav::nav::ImuStatus::kNonFinite:
      return fail(PRENAV_IMU_REFUSED,
                  "prenav_feed_imu: the sample is not finite or its interval not positive");
    case prenav::nav::ImuStatus::kBadInterval:
      return fail(PRENAV_IMU_REFUSED,
                  "prenav_feed_imu: dt_s is longer than the time since the previous sample "
                  "(more than half a nominal interval of jitter)");
  }
  return PRENAV_ERROR_INTERNAL;
}

prenav_status prenav_feed_frame(prenav_navigator* nav, double capture_t_s, const uint8_t* pixels,
                                int width, int height, size_t stride_bytes, int* outcome) {
  if (nav == nullptr || pixels == nullptr || width <= 0 || height <= 0 ||
      stride_bytes < static_cast<size_t>(width)) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_feed_frame: a null buffer or a bad size");
  }
  const prenav::nav::FrameReport r =
      nav->nav->feed_frame(capture_t_s, pixels, width, height, stride_bytes);
  if (outcome != nullptr) *outcome = static_cast<int>(r.outcome);
  return PRENAV_OK;
}

prenav_status prenav_flush(prenav_navigator* nav) {
  if (nav == nullptr) return fail(PRENAV_ERROR_ARGUMENT, "prenav_flush: a null navigator");
  nav->nav->flush();
  return PRENAV_OK;
}

prenav_status prenav_get_solution(prenav_navigator* nav, int covariance_now, prenav_solution* out) {
  if (nav == nullptr || out == nullptr) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_get_solution: a null argument");
  }
  const prenav::nav::Solution s = nav->nav->solution(
      covariance_now != 0 ? prenav::nav::CovarianceAt::kNow : prenav::nav::CovarianceAt::kLastStep);
  out->t_s = s.t_s;
  out->covariance_t_s = s.covariance_t_s;
  put3(s.relative.p_LW_W_m, out->p_LW_W_m);
  put(s.relative.C_L_W, out->C_L_W);
  put(s.relative.cov_W, out->cov_W);
  put3(s.relative.p_LW_n_m, out->p_LW_n_m);
  put(s.relative.C_L_n, out->C_L_n);
  put(s.relative.cov_n, out->cov_n);
  put3(s.camera.s_c, out->s_c_m);
  put(s.camera.C_L_c, out->C_L_c);
  put(s.cov_camera, out->cov_c);
  put3(s.v_L_L_m_per_s, out->v_L_L_m_per_s);
  put3(s.v_LW_W_m_per_s, out->v_LW_W_m_per_s);
  const prenav::nav::Health& h = s.health;
  out->last_outcome = static_cast<int>(h.last_outcome);
  out->last_frame_t_s = h.last_frame_t_s;
  out->consecutive_rejections = h.consecutive_rejections;
  out->reacquiring = h.reacquiring ? 1 : 0;
  out->reacquisitions = h.reacquisitions;
  out->vision_ok = h.vision_ok ? 1 : 0;
  out->vision_degraded_s = h.vision_degraded_s;
  out->covariance_repairs = h.covariance_repairs;
  out->covariance_finite = h.covariance_finite ? 1 : 0;
  out->frames_received = h.frames_received;
  out->frames_dropped_busy = h.frames_dropped_busy;
  out->frames_too_old = h.frames_too_old;
  out->results_too_late = h.results_too_late;
  out->imu_refused = h.imu_refused;
  out->imu_gaps = h.imu_gaps;
  const prenav::nav::Integrity& in = s.integrity;
  put3(in.pl.position_W_m, out->pl_W_m);
  out->pl_radial_m = in.pl.radial_m;
  put3(in.pl.attitude_W_deg, out->pl_attitude_deg);
  out->alert_limit_m = in.alert_limit_m;
  out->integrity_alert = in.alert ? 1 : 0;
  return PRENAV_OK;
}

prenav_status prenav_set_phase(prenav_navigator* nav, int phase) {
  if (nav == nullptr) return fail(PRENAV_ERROR_ARGUMENT, "prenav_set_phase: a null navigator");
  if (phase != PRENAV_PHASE_PRECONTACT && phase != PRENAV_PHASE_CONTACT) {
    return fail(PRENAV_ERROR_ARGUMENT,
                "prenav_set_phase: phase must be PRENAV_PHASE_PRECONTACT or PRENAV_PHASE_CONTACT, "
                "got " +
                    std::to_string(phase));
  }
  nav->nav->set_phase(phase == PRENAV_PHASE_CONTACT ? prenav::nav::Phase::kContact
                                                    : prenav::nav::Phase::kPrecontact);
  return PRENAV_OK;
}

prenav_status prenav_load_frame(const char* path, uint8_t* pixels, int width, int height,
                                size_t stride_bytes) {
  if (path == nullptr || pixels == nullptr || width <= 0 || height <= 0 ||
      stride_bytes < static_cast<size_t>(width)) {
    return fail(PRENAV_ERROR_ARGUMENT, "prenav_load_frame: a null argument or a bad size");
  }
  try {
    prenav::io::ImageRecord record;
    record.path = path;
    prenav::io::DataIssue issue;
    // The message names the frame file once, and the size asked for as the expected one.
    const cv::Mat image =
        prenav::io::read_image(record, path, cv::Size(width, height), &issue, "the caller expects");
    if (image.empty()) return fail(PRENAV_ERROR_IO, "prenav_load_frame: " + issue.message);
    cv::Mat out(height, width, CV_8UC1, pixels, stride_bytes);
    if (image.type() == CV_8UC1) {
      image.copyTo(out);
    } else {
      image.convertTo(out, CV_8U);  // float on the 8-bit scale
    }
    return PRENAV_OK;
  } catch (const std::exception& e) {
    return fail(PRENAV_ERROR_IO, std::string("prenav_load_frame: ") + path + ": " + e.what());
  }
}

const char* prenav_last_error(void) { return t_last_error.c_str(); }

const char* prenav_status_name(prenav_status status) {
  return prenav::io::name_of(kStatusNames, status);
}

const char* prenav_outcome_name(int outcome) {
  if (outcome < 0 || outcome > PRENAV_OUTCOME_PARTS_DISAGREE) return "?";
  return prenav::nav::outcome_name(static_cast<FrameOutcome>(outcome));
}

}  // extern "C"
