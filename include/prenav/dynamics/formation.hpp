#pragma once
// Refuelling formation geometry and the wing (receiver) trajectory it implies.
//
// The lead (tanker) flies a RigidTrajectory. The wing holds the lead's attitude and puts its
// body origin at r_L(t), a point given in the lead body frame L (x forward, y right, z down;
// origin on the fuselage centreline at the nose tip). So
//   C_W_e = C_L_e,   p_W = p_L + C_L_e r_L(t),
// and with omega = omega_eL_L, dC_L_e/dt = C_L_e [omega x]:
//   v_W = v_L + C_L_e (omega x r + r'),
//   a_W = a_L + C_L_e (omega x (omega x r) + 2 omega x r' + omega' x r + r'').
// The wing's omega_ib_b equals the lead's (same attitude); its f_ib_b differs (a lever arm in
// a rotating frame plus the gravity at its own position).
#include <prenav/dynamics/rigid_trajectory.hpp>
#include <prenav/geo/rotation.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/enum_names.hpp>

#include <Eigen/Core>

#include <memory>

namespace prenav::dynamics {

enum class FormationPosition { kPrecontact, kContact };
inline constexpr io::EnumName<FormationPosition> kFormationPositionNames[] = {
    {FormationPosition::kPrecontact, "precontact"}, {FormationPosition::kContact, "contact"}};

/// KC-135R-like tanker boom and a receiver receptacle: all the formation geometry constants.
/// Lead body frame L: origin at the nose tip on the fuselage centreline, x forward, y right,
/// z down; the fuselage is 41.5 m long, so the tail is at x = -41.5 m.
struct FormationGeometry {
  static constexpr double kFuselageLength_m = 41.5;
  // Boom pivot under the aft fuselage; the boom, lowered boom_elevation_rad below the lead's
  // horizontal, reaches the nozzle boom_length_m away (thesis 2.8 contact position).
  Eigen::Vector3d boom_pivot_L_m{-30.0, 0.0, 1.8};
  double boom_length_m = 12.0;
  double boom_elevation_rad = 30.0 * geo::kDegToRad;
  // The receiver's refuelling receptacle in its own body frame W (x fwd, y right, z down),
  // relative to the wing body origin: on the upper fuselage ahead of the origin.
  Eigen::Vector3d receptacle_W_m{2.0, 0.0, -0.5};
  // Pre-contact (thesis 2.8): the receptacle 50 ft behind and 10 ft below the boom tip.
  double precontact_behind_m = 15.24;
  double precontact_below_m = 3.048;

  /// The boom nozzle (tip) in L.
  Eigen::Vector3d nozzle_L_m() const;
  /// Where the wing's receptacle sits, in L: at the nozzle (contact) or behind and below it.
  Eigen::Vector3d receptacle_L_m(FormationPosition position) const;
  /// The wing body origin r_L in L that puts the receptacle there (C_W_L = I).
  Eigen::Vector3d wing_origin_L_m(FormationPosition position) const;
};

/// Which position the wing holds when: a fixed position, or one timed transition between the
/// two (holding `from` before t_start_s and `to` after t_start_s + duration_s).
struct FormationSchedule {
  enum class Mode { kPrecontact, kContact, kTransition };
  Mode mode = Mode::kPrecontact;
  double t_start_s = 0.0;
  double duration_s = 20.0;
  FormationPosition from = FormationPosition::kPrecontact;
  FormationPosition to = FormationPosition::kContact;

  static FormationSchedule hold(FormationPosition position);
  static FormationSchedule transition(double t_start_s, double duration_s, FormationPosition from,
                                      FormationPosition to);
};

/// The wing origin offset in L and its first two time derivatives.
struct FormationOffset {
  Eigen::Vector3d r_L_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d r_dot_L_m_per_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d r_ddot_L_m_per_s2 = Eigen::Vector3d::Zero();
};

inline constexpr io::EnumName<FormationSchedule::Mode> kFormationModeNames[] = {
    {FormationSchedule::Mode::kPrecontact, "precontact"},
    {FormationSchedule::Mode::kContact, "contact"},
    {FormationSchedule::Mode::kTransition, "transition"}};

/// r_L(t) of a schedule. A transition blends with the septic "smootherstep"
/// s = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7, whose first three derivatives vanish at both
/// ends: position, velocity, acceleration and jerk of the wing are continuous, so the ideal
/// IMU quadrature stays exact across the start and the end of the manoeuvre.
FormationOffset formation_offset(const FormationGeometry& geometry,
                                 const FormationSchedule& schedule, double t_s);

class Wander;

/// The wing's trajectory in a formation with `lead`.
class Formation : public RigidTrajectory {
 public:
  /// Throws std::invalid_argument for a null lead or a transition of non-positive duration.
  /// With a `wander` (dynamics/perturbed_flight.hpp) the wing's origin wanders about r_L(t)
  /// and its attitude about the lead's: C_W_e = C_L_e C_W_L(t).
  Formation(std::shared_ptr<const RigidTrajectory> lead, FormationGeometry geometry,
            FormationSchedule schedule, std::shared_ptr<const Wander> wander = nullptr);

  RigidMotion motion(double t_s) const override;

  const RigidTrajectory& lead() const { return *lead_; }
  const FormationGeometry& geometry() const { return geometry_; }
  const FormationSchedule& schedule() const { return schedule_; }
  FormationOffset offset(double t_s) const { return formation_offset(geometry_, schedule_, t_s); }

  /// ECEF positions of the lead's boom nozzle and of the wing's receptacle at t_s.
  Eigen::Vector3d nozzle_e_m(double t_s) const;
  Eigen::Vector3d receptacle_e_m(double t_s) const;

 private:
  std::shared_ptr<const RigidTrajectory> lead_;
  FormationGeometry geometry_;
  FormationSchedule schedule_;
  std::shared_ptr<const Wander> wander_;
};

}  // namespace prenav::dynamics
