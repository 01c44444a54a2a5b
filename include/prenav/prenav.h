/* prenav's C API: the relative navigator (nav/navigator.hpp) behind plain C types, for flight
 * software written in C or linking through a C ABI.
 *
 *   prenav_navigator* nav;
 *   if (prenav_create("navigator.yaml", &x0, &nav) != PRENAV_OK) {
 *     fprintf(stderr, "%s\n", prenav_last_error());
 *     return 1;
 *   }
 *   prenav_feed_imu(nav, &sample);                               every IMU sample
 *   prenav_feed_frame(nav, t, pixels, w, h, stride, &outcome);   every camera frame
 *   prenav_get_solution(nav, 0, &solution);                      when wanted
 *   prenav_destroy(nav);
 *
 * Units are SI and the frames are written into the names as in the C++ API: C_a_b rotates
 * frame-a vectors into frame b (row-major 3x3), p_LW_W_m is the tanker's reference point
 * relative to the receiver body, resolved in the receiver body frame W (x forward, y right,
 * z down), covariances are row-major 6x6 of [dp; dphi] (dphi a small rotation about the
 * parent frame's axes).
 *
 * Threads: one navigator is used from one thread at a time (its image update runs on a
 * worker thread of its own; see the C++ header). Errors: every function returns a status;
 * prenav_last_error() gives the message of the last failure on the calling thread (a config
 * error names file:line: key). Nothing here throws or aborts. */
#ifndef PRENAV_PRENAV_H
#define PRENAV_PRENAV_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct prenav_navigator prenav_navigator;

typedef enum prenav_status {
  PRENAV_OK = 0,
  PRENAV_ERROR_ARGUMENT = 1, /* a null pointer or a value out of range */
  PRENAV_ERROR_CONFIG = 2,   /* the configuration file: missing, invalid (file:line: key) */
  PRENAV_ERROR_MODEL = 3,    /* the tanker model or its sidecar cannot be loaded */
  PRENAV_ERROR_RENDERER = 4, /* no OpenGL context through EGL */
  PRENAV_ERROR_IO = 5,       /* a file to read cannot be read or decoded */
  PRENAV_IMU_GAP = 6,        /* the IMU sample was accepted; a gap before it was bridged */
  PRENAV_IMU_REFUSED = 7,    /* the IMU sample was refused: out of order, not finite, or its
                                dt_s longer than the time since the previous sample */
  PRENAV_ERROR_INTERNAL = 99 /* an unexpected failure (the message says what) */
} prenav_status;

/* What became of a frame (the names of summary.json: prenav_outcome_name). */
typedef enum prenav_outcome {
  PRENAV_OUTCOME_NONE = 0,
  PRENAV_OUTCOME_ACCEPTED = 1,
  PRENAV_OUTCOME_GATED = 2,
  PRENAV_OUTCOME_REPEATED_FRAME = 3,
  PRENAV_OUTCOME_OCCLUDED = 4,
  PRENAV_OUTCOME_NO_TARGET = 5,
  PRENAV_OUTCOME_ALL_TILES_EMPTY = 6,
  PRENAV_OUTCOME_LOST_TARGET = 7,
  PRENAV_OUTCOME_ITERATION_CAP = 8,
  PRENAV_OUTCOME_COVARIANCE_NOT_PD = 9,
  PRENAV_OUTCOME_UNOBSERVABLE = 10,
  PRENAV_OUTCOME_INVALID_FRAME = 11,
  PRENAV_OUTCOME_DROPOUT = 12,
  PRENAV_OUTCOME_BAD_IMAGE = 13,
  PRENAV_OUTCOME_PENDING = 14,
  PRENAV_OUTCOME_DROPPED_BUSY = 15,
  PRENAV_OUTCOME_TOO_OLD = 16,
  PRENAV_OUTCOME_TOO_LATE = 17,
  PRENAV_OUTCOME_PARTS_DISAGREE = 18
} prenav_outcome;

/* The filter's initial estimate: the receiver (wing) as its INS keeps it, the tanker (lead)
 * as the lead model does (section 3.1.2), and optionally the 24x24 covariance of the error
 * state (3.18), row-major; without it Table 4.2 and the IMU bias sigmas. */
typedef struct prenav_initial_state {
  double t_s;
  double wing_C_b_e[9];          /* body -> ECEF, row-major */
  double wing_v_eb_e_m_per_s[3]; /* velocity over the Earth, ECEF */
  double wing_p_eb_e_m[3];       /* position, ECEF */
  double wing_accel_bias_m_per_s2[3];
  double wing_gyro_bias_rad_per_s[3];
  double lead_p_L_e_m[3];       /* the tanker's reference point, ECEF */
  double lead_v_L_L_m_per_s[3]; /* its velocity over the Earth in its body frame */
  double lead_rpy_rad[3];       /* roll, pitch, yaw of its body w.r.t. its local NED */
  int has_covariance;
  double covariance[576];
} prenav_initial_state;

/* One strapdown IMU sample: increments over (t_s - dt_s, t_s]. */
typedef struct prenav_imu_sample {
  double t_s;
  double dt_s;
  double dtheta_ib_b_rad[3]; /* integral of the angular rate */
  double dv_ib_b_m_per_s[3]; /* integral of the specific force */
} prenav_imu_sample;

typedef struct prenav_solution {
  double t_s;            /* time of the estimate (the last IMU sample) */
  double covariance_t_s; /* time the covariances refer to */
  double p_LW_W_m[3];    /* the tanker relative to the receiver, receiver body axes */
  double C_L_W[9];
  double cov_W[36];
  double p_LW_n_m[3]; /* ... resolved in the NED frame at the receiver */
  double C_L_n[9];
  double cov_n[36];
  double s_c_m[3]; /* the tanker in the camera frame (2.42)-(2.43) */
  double C_L_c[9];
  double cov_c[36];
  double v_L_L_m_per_s[3];  /* the tanker's velocity over the Earth, its body axes */
  double v_LW_W_m_per_s[3]; /* its velocity relative to the receiver, receiver body axes */
  /* Health. */
  int last_outcome;      /* prenav_outcome of the last frame judged */
  double last_frame_t_s; /* its capture time (-1: none yet) */
  int consecutive_rejections;
  int reacquiring; /* 1: the search prior is widened after K rejections */
  int reacquisitions;
  int vision_ok;            /* 1: a frame was accepted within the vision timeout */
  double vision_degraded_s; /* how long vision has been degraded (0 while ok) */
  int covariance_repairs;
  int covariance_finite;
  int frames_received;
  int frames_dropped_busy;
  int frames_too_old;
  int results_too_late;
  int imu_refused;
  int imu_gaps;
  /* Integrity (nav::Integrity, filter/protection.hpp): protection levels at the configured
   * risk per epoch (default 1e-7), the phase's radial alert limit and the alert. */
  double pl_W_m[3];   /* along, lateral, vertical: receiver body x, y, z */
  double pl_radial_m; /* sqrt of the three squared */
  double pl_attitude_deg[3];
  double alert_limit_m; /* radial, of the phase set with prenav_set_phase */
  int integrity_alert;  /* 1: PL above the alert limit, no bound, or lost: do not use */
} prenav_solution;

/* The formation phase flown (sets the alert limit). */
typedef enum prenav_phase { PRENAV_PHASE_PRECONTACT = 0, PRENAV_PHASE_CONTACT = 1 } prenav_phase;

/* Create a navigator from a config file (nav::read_navigator_config; presets are found in
 * its folder, $PRENAV_CONFIG_DIR and the installed config folder) and an initial state. */
prenav_status prenav_create(const char* config_path, const prenav_initial_state* x0,
                            prenav_navigator** out);
/* The initial state of a dataset's initial_state.yaml (io/dataset.hpp). */
prenav_status prenav_read_initial_state(const char* path, prenav_initial_state* out);
/* Free a navigator and everything it holds. prenav_destroy(NULL) is a no-op. Using a
 * handle after prenav_destroy - any call with it, destroying it twice included - is undefined
 * behaviour: the handle is not checked (set your pointer to NULL after destroying it). */
void prenav_destroy(prenav_navigator* nav);

/* PRENAV_OK, PRENAV_IMU_GAP (accepted) or PRENAV_IMU_REFUSED. */
prenav_status prenav_feed_imu(prenav_navigator* nav, const prenav_imu_sample* sample);
/* An 8-bit single-channel frame of `height` rows, `stride_bytes` apart, captured at
 * capture_t_s; copied before the return. `outcome` (may be NULL) receives the frame's
 * outcome, or PRENAV_OUTCOME_PENDING while the worker measures it. */
prenav_status prenav_feed_frame(prenav_navigator* nav, double capture_t_s, const uint8_t* pixels,
                                int width, int height, size_t stride_bytes, int* outcome);
/* Wait for the frames in flight and apply them. */
prenav_status prenav_flush(prenav_navigator* nav);
/* The estimate; covariance_now != 0 completes the pending covariance step first, on a copy
 * (a log epoch; see CovarianceAt in the C++ header): queries never change the estimate. */
prenav_status prenav_get_solution(prenav_navigator* nav, int covariance_now, prenav_solution* out);

/* The phase flown from now on: PRENAV_PHASE_PRECONTACT (alert limit 3 m by default) or
 * PRENAV_PHASE_CONTACT (1.5 m). */
prenav_status prenav_set_phase(prenav_navigator* nav, int phase);

/* Decode an image file into an 8-bit gray buffer of the given size (a convenience for
 * replaying datasets; 16-bit images are scaled to 8 bits). PRENAV_ERROR_IO when it cannot:
 * the message names the file and why (its size against width x height, its channels and
 * bit depth, a corrupt PNG). */
prenav_status prenav_load_frame(const char* path, uint8_t* pixels, int width, int height,
                                size_t stride_bytes);

/* The message of the last failure on this thread ("" when none). */
const char* prenav_last_error(void);
const char* prenav_status_name(prenav_status status);
const char* prenav_outcome_name(int outcome);

#ifdef __cplusplus
}
#endif

#endif /* PRENAV_PRENAV_H */
