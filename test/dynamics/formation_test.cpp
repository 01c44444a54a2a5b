// Formation geometry (pre-contact and contact offsets), the transition blend's continuity, and
// the wing truth's self-consistency when the lead turns.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

using prenav::geo::kDegToRad;

namespace prenav::dynamics {
namespace {
constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kFt_m = 0.3048;

// Maxima over tau in [0, 1] of the septic blend's derivatives |s^(k)| (k = 1..4), from the
// closed forms s' = 140 tau^3 (1-tau)^3 (max 35/16 at 1/2), s'' (max 7.52 near 0.276),
// s''' (max 52.5 at 1/2), s'''' (max 840 at the ends); rounded up.
constexpr double kS1 = 2.1875;
constexpr double kS2 = 7.6;
constexpr double kS3 = 52.5;
constexpr double kS4 = 840.0;

std::shared_ptr<const LevelFlight> turning_lead() {
  LevelFlightConfig c;
  c.heading_rad = 45.0 * kDegToRad;
  c.bank_rad = 30.0 * kDegToRad;
  c.duration_s = 120.0;
  return std::make_shared<LevelFlight>(c);
}

TEST(FormationGeometry, NozzleIsAtTheEndOfTheLoweredBoom) {
  const FormationGeometry g;
  const Eigen::Vector3d nozzle = g.nozzle_L_m();
  // -30 - 12 cos 30 deg, 0, 1.8 + 12 sin 30 deg; rounding only (a few eps of 40 m).
  EXPECT_NEAR(nozzle.x(), -30.0 - 12.0 * std::sqrt(3.0) / 2.0, 1e-13);
  EXPECT_NEAR(nozzle.y(), 0.0, 1e-13);
  EXPECT_NEAR(nozzle.z(), 1.8 + 6.0, 1e-13);
  // Ahead of the tail (x = -41.5 m), below the fuselage.
  EXPECT_GT(nozzle.x(), -FormationGeometry::kFuselageLength_m);
  EXPECT_GT(nozzle.z(), g.boom_pivot_L_m.z());
}

TEST(FormationGeometry, PrecontactIsFiftyFeetBehindAndTenBelowTheNozzleContactAtIt) {
  const FormationGeometry g;
  // The receptacle is the wing origin plus the lever arm (C_W_L = I).
  const Eigen::Vector3d pre = g.wing_origin_L_m(FormationPosition::kPrecontact) + g.receptacle_W_m;
  const Eigen::Vector3d con = g.wing_origin_L_m(FormationPosition::kContact) + g.receptacle_W_m;
  EXPECT_LT((pre - g.nozzle_L_m() - Eigen::Vector3d(-50 * kFt_m, 0, 10 * kFt_m)).norm(), 1e-9);
  EXPECT_LT((con - g.nozzle_L_m()).norm(), 1e-9);
}

TEST(Formation, ReceptacleSitsWhereTheScheduleSaysInEcef) {
  // Through the full ECEF composition with a turning lead. Positions ~6.4e6 m are rounded at
  // eps |p| ~ 1.4e-9 m per operation; the composition takes fewer than 16 such roundings.
  const auto lead = turning_lead();
  const FormationGeometry g;
  for (FormationPosition p : {FormationPosition::kPrecontact, FormationPosition::kContact}) {
    const Formation wing(lead, g, FormationSchedule::hold(p));
    for (double t : {0.0, 33.3, 100.0}) {
      const BodyTruth L = lead->at(t);
      const double tol_m = 16 * kEps * L.p_eb_e.norm();
      const Eigen::Vector3d d_L =
          L.C_b_e.transpose() * (wing.receptacle_e_m(t) - wing.nozzle_e_m(t));
      const Eigen::Vector3d expected = p == FormationPosition::kContact
                                           ? Eigen::Vector3d::Zero()
                                           : Eigen::Vector3d(-50 * kFt_m, 0, 10 * kFt_m);
      EXPECT_LT((d_L - expected).norm(), tol_m) << "t = " << t;
      // Same attitude as the lead.
      EXPECT_LT((wing.at(t).C_b_e - L.C_b_e).norm(), 1e-15);
    }
  }
}

TEST(FormationOffset, TransitionStartsAndEndsAtRestAndIsSmooth) {
  const FormationGeometry g;
  const double t0 = 10.0;
  const double T = 20.0;
  const FormationSchedule s = FormationSchedule::transition(t0, T, FormationPosition::kPrecontact,
                                                            FormationPosition::kContact);
  const Eigen::Vector3d r0 = g.wing_origin_L_m(FormationPosition::kPrecontact);
  const Eigen::Vector3d r1 = g.wing_origin_L_m(FormationPosition::kContact);
  const double dr = (r1 - r0).norm();
  // Before, at, and after the ends: exactly the held positions at rest.
  for (double t : {0.0, t0, t0 + T, 100.0}) {
    const FormationOffset o = formation_offset(g, s, t);
    EXPECT_LT((o.r_L_m - (t <= t0 ? r0 : r1)).norm(), 1e-13) << "t = " << t;
    EXPECT_EQ(o.r_dot_L_m_per_s.norm(), 0.0) << "t = " << t;
    EXPECT_EQ(o.r_ddot_L_m_per_s2.norm(), 0.0) << "t = " << t;
  }
  // Half way: half way, at the peak speed 35/16 dr / T, zero acceleration (odd symmetry).
  const FormationOffset mid = formation_offset(g, s, t0 + T / 2);
  EXPECT_LT((mid.r_L_m - (r0 + r1) / 2).norm(), 1e-13);
  EXPECT_NEAR(mid.r_dot_L_m_per_s.norm(), 35.0 / 16.0 * dr / T, 1e-13);
  EXPECT_LT(mid.r_ddot_L_m_per_s2.norm(), 1e-13);
  // r' and r'' are the derivatives of r and r' (central differences: h^2/6 max|r'''|, and
  // h^2/6 max|r''''|, plus rounding).
  const double h = 1e-3;
  for (double t : {t0 + 0.5, t0 + 3.7, t0 + 10.1, t0 + 19.5}) {
    const FormationOffset o = formation_offset(g, s, t);
    const FormationOffset op = formation_offset(g, s, t + h);
    const FormationOffset om = formation_offset(g, s, t - h);
    EXPECT_LT(((op.r_L_m - om.r_L_m) / (2 * h) - o.r_dot_L_m_per_s).norm(),
              h * h / 6 * kS3 * dr / (T * T * T) + 4 * kEps * 60.0 / h);
    EXPECT_LT(((op.r_dot_L_m_per_s - om.r_dot_L_m_per_s) / (2 * h) - o.r_ddot_L_m_per_s2).norm(),
              h * h / 6 * kS4 * dr / (T * T * T * T) + 4 * kEps * 2.0 / h);
  }
}

TEST(Formation, WingIsContinuousInPositionVelocityAndAccelerationAtTheTransitionEnds) {
  // Just inside each end (delta = 10 ms, tau = delta / T), the transitioning wing differs from
  // the wing holding that end's position by dr s(tau) in position, dr (s'/T + w s) in
  // velocity and dr (s''/T^2 + 2 w s'/T + (w^2 + w') s) in acceleration, with s ~ 35 tau^4,
  // s' ~ 140 tau^3, s'' ~ 420 tau^2: 4e-11 m, 1e-9 m/s, 6e-6 m/s^2 here. A quintic blend
  // would jump 1.5e-3 m/s^2, a cubic 3e-3 m/s. Rounding: 16 eps |p|, 16 eps |v|.
  const auto lead = turning_lead();
  const FormationGeometry g;
  const double t0 = 10.0;
  const double T = 20.0;
  const double delta = 0.01;
  const Formation moving(lead, g,
                         FormationSchedule::transition(t0, T, FormationPosition::kPrecontact,
                                                       FormationPosition::kContact));
  const double dr = (g.wing_origin_L_m(FormationPosition::kContact) -
                     g.wing_origin_L_m(FormationPosition::kPrecontact))
                        .norm();
  const double tau = delta / T;
  const double s0 = 35 * std::pow(tau, 4);
  const double s1 = 140 * std::pow(tau, 3);
  const double s2 = 420 * tau * tau;
  const double w = std::abs(lead->turn_rate_rad_per_s()) + 1e-4;
  struct End {
    double t_s;
    FormationPosition held;
  };
  for (const End& end : {End{t0 + delta, FormationPosition::kPrecontact},
                         End{t0 + T - delta, FormationPosition::kContact}}) {
    const Formation holding(lead, g, FormationSchedule::hold(end.held));
    const BodyTruth a = moving.at(end.t_s);
    const BodyTruth b = holding.at(end.t_s);
    EXPECT_LT((a.p_eb_e - b.p_eb_e).norm(), 2 * (dr * s0) + 16 * kEps * a.p_eb_e.norm());
    EXPECT_LT((a.v_eb_e - b.v_eb_e).norm(),
              2 * dr * (s1 / T + w * s0) + 16 * kEps * a.v_eb_e.norm());
    EXPECT_LT((a.a_eb_e - b.a_eb_e).norm(),
              2 * dr * (s2 / (T * T) + 2 * w * s1 / T + w * w * s0) + 1e-12);
    // And exactly the held truth outside the manoeuvre.
    const double outside = end.held == FormationPosition::kPrecontact ? t0 - 1.0 : t0 + T + 1.0;
    EXPECT_LT((moving.at(outside).p_eb_e - holding.at(outside).p_eb_e).norm(), 1e-15);
    EXPECT_LT((moving.at(outside).a_eb_e - holding.at(outside).a_eb_e).norm(), 1e-15);
  }
}

TEST(Formation, WingTruthIsSelfConsistentDuringATransitionBehindATurningLead) {
  // Central differences (step h) of p and v against v and a, and of C_b_e against
  // C_b_e [omega_eb_b x]. Truncation h^2/6 |x'''| with the bounds below (the lead's own terms,
  // V w^k, plus the lever arm |r| <= 60 m rotating at w and the blend r^(k) <= dr s^(k) / T^k);
  // rounding ~4 eps |x| / h.
  const auto lead = turning_lead();
  const FormationGeometry g;
  const double t0 = 10.0;
  const double T = 20.0;
  const Formation wing(lead, g,
                       FormationSchedule::transition(t0, T, FormationPosition::kPrecontact,
                                                     FormationPosition::kContact));
  const double dr = (g.wing_origin_L_m(FormationPosition::kContact) -
                     g.wing_origin_L_m(FormationPosition::kPrecontact))
                        .norm();
  const double V = lead->config().speed_m_per_s;
  const double w = std::abs(lead->turn_rate_rad_per_s()) + 1e-4;
  const double r = 60.0;
  const double d1 = dr * kS1 / T;
  const double d2 = dr * kS2 / (T * T);
  const double d3 = dr * kS3 / (T * T * T);
  const double d4 = dr * kS4 / (T * T * T * T);
  const double jerk = 2 * (V * w * w + w * w * w * r + 3 * w * w * d1 + 3 * w * d2 + d3);
  const double snap = 2 * (V * w * w * w + w * w * w * w * r + 4 * w * w * w * d1 + 6 * w * w * d2 +
                           4 * w * d3 + d4);
  const double h = 0.01;
  for (double t : {5.0, t0 + 0.3, t0 + 7.0, t0 + 10.0, t0 + 19.9, 45.0}) {
    const RigidMotion m = wing.motion(t);
    const RigidMotion mp = wing.motion(t + h);
    const RigidMotion mm = wing.motion(t - h);
    const Eigen::Vector3d v_num = (mp.truth.p_eb_e - mm.truth.p_eb_e) / (2 * h);
    EXPECT_LT((v_num - m.truth.v_eb_e).norm(),
              h * h / 6 * jerk + 4 * kEps * m.truth.p_eb_e.norm() / h)
        << "t = " << t;
    const Eigen::Vector3d a_num = (mp.truth.v_eb_e - mm.truth.v_eb_e) / (2 * h);
    EXPECT_LT((a_num - m.truth.a_eb_e).norm(), h * h / 6 * snap + 4 * kEps * V / h) << "t = " << t;
    const Eigen::Vector3d omega_eb_b =
        m.truth.omega_ib_b - m.truth.C_b_e.transpose() * geo::omega_ie_e();
    const Eigen::Matrix3d C_dot_num = (mp.truth.C_b_e - mm.truth.C_b_e) / (2 * h);
    EXPECT_LT((C_dot_num - m.truth.C_b_e * geo::skew(omega_eb_b)).norm(),
              h * h / 6 * 2 * w * w * w + 8 * kEps / h)
        << "t = " << t;
  }
}

TEST(Formation, WingFeelsADifferentSpecificForceThanTheTurningLead) {
  // Same attitude, so the same gyro output; but the wing sits ~40 m behind and ~8 m below the
  // centre of a turn of radius V / r, so its specific force differs by ~ r^2 |r_L| ~ 0.03
  // m/s^2 (centripetal term of the lever arm): above any rounding (1e-12), below 1 m/s^2.
  const auto lead = turning_lead();
  const Formation wing(lead, FormationGeometry{},
                       FormationSchedule::hold(FormationPosition::kPrecontact));
  const BodyTruth L = lead->at(20.0);
  const BodyTruth W = wing.at(20.0);
  EXPECT_LT((W.omega_ib_b - L.omega_ib_b).norm(), 1e-15);
  const double df = (W.f_ib_b - L.f_ib_b).norm();
  const double r = lead->turn_rate_rad_per_s();
  const double lever = FormationGeometry{}.wing_origin_L_m(FormationPosition::kPrecontact).norm();
  EXPECT_GT(df, 0.5 * r * r * lever);
  EXPECT_LT(df, 2.0 * r * r * lever);
}

TEST(Formation, RejectsANullLeadAndAnEmptyTransition) {
  EXPECT_THROW(Formation(nullptr, FormationGeometry{}, FormationSchedule{}), std::invalid_argument);
  EXPECT_THROW(Formation(turning_lead(), FormationGeometry{},
                         FormationSchedule::transition(1.0, 0.0, FormationPosition::kPrecontact,
                                                       FormationPosition::kContact)),
               std::invalid_argument);
}

}  // namespace
}  // namespace prenav::dynamics
