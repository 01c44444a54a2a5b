#pragma once
// Strapdown inertial mechanization resolved in ECEF, thesis (2.32)-(2.36).
//
// Input is one ImuSample per IMU interval: the *increments* dtheta_ib_b = integral of
// omega_ib_b dt and dv_ib_b = integral of f_ib_b dt, not rates. A real strapdown IMU delivers
// increments; they are exact over the whole interval (a rate is a point value and loses what
// happened between samples), and together with the previous increment they let the step apply
// the coning (attitude) and sculling (velocity) corrections that make it accurate on a
// vibrating or manoeuvring body (see imu_sample.hpp).
//
// One step over dt, with the previous increments (dtheta', dv') of the same rate:
//   attitude (2.32), exact from the rotation vector (no first-order DCM integration):
//     alpha = dtheta + (1/12) dtheta' x dtheta                         (two-sample coning)
//     C_b_e+ = exp_so3(-omega_ie_e dt) C_b_e exp_so3(alpha)
//   velocity (2.35), specific-force increment in the start-of-interval body frame, with the
//   rotation and sculling corrections, resolved with the Earth-rotation mid-interval attitude:
//     dv_b = dv + a dtheta x dv + b dtheta x (dtheta x dv) + (1/12)(dtheta' x dv + dv' x dtheta)
//     (a = (1 - cos th)/th^2 ~ 1/2, b = (1 - sin(th)/th)/th^2 ~ 1/6, th = |dtheta|: the exact
//     rotation correction for a constant rate; the usual 1/2 term alone leaves a systematic
//     (omega dt)^2 f dt / 6 per step, millimetres after a minute of manoeuvring)
//     v+ = v + exp_so3(-omega_ie_e dt/2) C_b_e dv_b + g_e(p_mid) dt - 2 Omega_ie (p+ - p)
//   (the Coriolis term integrates exactly, integral of v dt being the position change; the
//   gravity (2.34) is taken at the extrapolated mid-interval position)
//   position (2.36), trapezoid plus the third-order term from the change of the velocity
//   increment between steps (exact for velocity quadratic in time):
//     p+ = p + (v + v+) dt/2 - (dV/dt - dV'/dt') dt^3 / (12 (dt + dt')/2),  dV = v+ - v
// The history terms are used only when the previous sample is contiguous (it ended where this
// one starts) and of the same length to 0.1 %; otherwise (first sample, data gap, rate change)
// they are dropped, leaving a second-order step.
//
// Accuracy: an ideal IMU at 100 Hz on a smooth 2 g manoeuvre with 1 Hz coning reproduces the
// truth to ~0.2 mm and ~5e-8 rad after 60 s (test/ins/strapdown_test.cpp; the position error
// falls as dt^3 without coning, ~dt^3.5 with it). The vertical
// channel is unstable (time constant sqrt(R / 2g) ~ 9.5 min), as in every free inertial
// mechanization; it is aided, not stabilised, here.
//
// step() does no heap allocation.
#include <prenav/ins/imu_sample.hpp>
#include <prenav/ins/nav_state.hpp>

#include <Eigen/Core>

namespace prenav::ins {

/// What a step keeps from the previous one for the coning, sculling and jerk terms.
struct StrapdownHistory {
  bool valid = false;  // false before the first step and after reset()
  double t_s = 0.0;    // end time of the previous sample
  double dt_s = 0.0;   // its interval
  Eigen::Vector3d dtheta_ib_b = Eigen::Vector3d::Zero();  // its angle increment (rad)
  Eigen::Vector3d dv_ib_b = Eigen::Vector3d::Zero();      // its velocity increment (m/s)
  Eigen::Vector3d dv_eb_e = Eigen::Vector3d::Zero();      // the total velocity change it made
};

/// One mechanization step (2.32)-(2.36): advances `state` over the sample's interval to
/// imu.t_s and updates `history` for the next step. dt_s <= 0 -> std::invalid_argument.
void strapdown_step(NavState& state, StrapdownHistory& history, const ImuSample& imu);

/// The mechanization as an object: the navigation state and the increment history.
class Strapdown {
 public:
  explicit Strapdown(const NavState& initial) : state_(initial) {}

  /// Mechanize one IMU sample; returns the state at imu.t_s.
  const NavState& step(const ImuSample& imu) {
    strapdown_step(state_, history_, imu);
    return state_;
  }
  const NavState& state() const { return state_; }
  const StrapdownHistory& history() const { return history_; }

  /// Start again from `state`, forgetting the increment history (new run, after a gap).
  void reset(const NavState& state) {
    state_ = state;
    history_ = StrapdownHistory{};
  }
  /// Replace the navigation state but keep the increment history: for feeding back filter
  /// corrections between samples of one continuous IMU stream. The stored increments are
  /// sensor quantities, unaffected by a state correction.
  void set_state(const NavState& state) { state_ = state; }
  /// Restore a state and its increment history exactly (a snapshot of this mechanization).
  void restore(const NavState& state, const StrapdownHistory& history) {
    state_ = state;
    history_ = history;
  }

 private:
  NavState state_;
  StrapdownHistory history_;
};

}  // namespace prenav::ins
