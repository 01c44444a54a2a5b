#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/perturbed_flight.hpp>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace prenav::dynamics {

Eigen::Vector3d FormationGeometry::nozzle_L_m() const {
  // Lowered below the horizontal: backwards (-x) and down (+z).
  return boom_pivot_L_m + boom_length_m * Eigen::Vector3d(-std::cos(boom_elevation_rad), 0.0,
                                                          std::sin(boom_elevation_rad));
}

Eigen::Vector3d FormationGeometry::receptacle_L_m(FormationPosition position) const {
  if (position == FormationPosition::kContact) return nozzle_L_m();
  return nozzle_L_m() + Eigen::Vector3d(-precontact_behind_m, 0.0, precontact_below_m);
}

Eigen::Vector3d FormationGeometry::wing_origin_L_m(FormationPosition position) const {
  return receptacle_L_m(position) - receptacle_W_m;
}

FormationSchedule FormationSchedule::hold(FormationPosition position) {
  FormationSchedule s;
  s.mode = position == FormationPosition::kContact ? Mode::kContact : Mode::kPrecontact;
  s.from = s.to = position;
  return s;
}

FormationSchedule FormationSchedule::transition(double t_start_s, double duration_s,
                                                FormationPosition from, FormationPosition to) {
  FormationSchedule s;
  s.mode = Mode::kTransition;
  s.t_start_s = t_start_s;
  s.duration_s = duration_s;
  s.from = from;
  s.to = to;
  return s;
}

FormationOffset formation_offset(const FormationGeometry& geometry,
                                 const FormationSchedule& schedule, double t_s) {
  FormationOffset o;
  switch (schedule.mode) {
    case FormationSchedule::Mode::kPrecontact:
      o.r_L_m = geometry.wing_origin_L_m(FormationPosition::kPrecontact);
      return o;
    case FormationSchedule::Mode::kContact:
      o.r_L_m = geometry.wing_origin_L_m(FormationPosition::kContact);
      return o;
    case FormationSchedule::Mode::kTransition:
      break;
  }
  const Eigen::Vector3d r0 = geometry.wing_origin_L_m(schedule.from);
  const Eigen::Vector3d dr = geometry.wing_origin_L_m(schedule.to) - r0;
  const double T = schedule.duration_s;
  const double tau = std::clamp((t_s - schedule.t_start_s) / T, 0.0, 1.0);
  const double tau2 = tau * tau;
  const double u = 1.0 - tau;
  // s(tau) = tau^4 (35 - 84 tau + 70 tau^2 - 20 tau^3), s' = 140 tau^3 (1 - tau)^3,
  // s'' = 420 tau^2 (1 - tau)^2 (1 - 2 tau); both vanish outside (0, 1) by the clamp.
  const double s = tau2 * tau2 * (35.0 + tau * (-84.0 + tau * (70.0 - 20.0 * tau)));
  const double s1 = 140.0 * tau2 * tau * u * u * u;
  const double s2 = 420.0 * tau2 * u * u * (1.0 - 2.0 * tau);
  o.r_L_m = r0 + s * dr;
  o.r_dot_L_m_per_s = (s1 / T) * dr;
  o.r_ddot_L_m_per_s2 = (s2 / (T * T)) * dr;
  return o;
}

Formation::Formation(std::shared_ptr<const RigidTrajectory> lead, FormationGeometry geometry,
                     FormationSchedule schedule, std::shared_ptr<const Wander> wander)
    : lead_(std::move(lead)),
      geometry_(std::move(geometry)),
      schedule_(schedule),
      wander_(std::move(wander)) {
  if (!lead_) throw std::invalid_argument("Formation: null lead trajectory");
  if (schedule_.mode == FormationSchedule::Mode::kTransition &&
      !(schedule_.duration_s > 0.0 && std::isfinite(schedule_.duration_s))) {
    throw std::invalid_argument(
        fmt::format("Formation: transition duration must be > 0, got {} s", schedule_.duration_s));
  }
}

RigidMotion Formation::motion(double t_s) const {
  const RigidMotion L = lead_->motion(t_s);
  FormationOffset o = offset(t_s);
  if (wander_) {
    const FormationOffset d = wander_->offset(t_s);
    o.r_L_m += d.r_L_m;
    o.r_dot_L_m_per_s += d.r_dot_L_m_per_s;
    o.r_ddot_L_m_per_s2 += d.r_ddot_L_m_per_s2;
  }
  const Eigen::Matrix3d& C_L_e = L.truth.C_b_e;
  const Eigen::Vector3d& w = L.omega_eb_b;
  const Eigen::Vector3d& w_dot = L.omega_dot_eb_b;
  const Eigen::Vector3d& r = o.r_L_m;
  const Eigen::Vector3d& r1 = o.r_dot_L_m_per_s;
  const Eigen::Vector3d& r2 = o.r_ddot_L_m_per_s2;

  RigidMotion W;
  W.truth.t_s = t_s;
  W.truth.C_b_e = C_L_e;
  W.truth.p_eb_e = L.truth.p_eb_e + C_L_e * r;
  W.truth.v_eb_e = L.truth.v_eb_e + C_L_e * (w.cross(r) + r1);
  W.truth.a_eb_e =
      L.truth.a_eb_e + C_L_e * (w.cross(w.cross(r)) + 2.0 * w.cross(r1) + w_dot.cross(r) + r2);
  W.omega_eb_b = w;
  W.omega_dot_eb_b = w_dot;
  if (wander_) {
    // C_W_e = C_L_e R: omega_W = R^T omega_L + omega_R, and its derivative.
    const EulerMotion e = wander_->attitude(t_s);
    const Eigen::Vector3d w_in_W = e.R.transpose() * w;
    W.truth.C_b_e = C_L_e * e.R;
    W.omega_eb_b = w_in_W + e.omega;
    W.omega_dot_eb_b = -e.omega.cross(w_in_W) + e.R.transpose() * w_dot + e.omega_dot;
  }
  complete_imu_truth(W.truth, W.omega_eb_b);
  return W;
}

Eigen::Vector3d Formation::nozzle_e_m(double t_s) const {
  const BodyTruth L = lead_->at(t_s);
  return L.p_eb_e + L.C_b_e * geometry_.nozzle_L_m();
}

Eigen::Vector3d Formation::receptacle_e_m(double t_s) const {
  const BodyTruth W = at(t_s);
  return W.p_eb_e + W.C_b_e * geometry_.receptacle_W_m;
}

}  // namespace prenav::dynamics
