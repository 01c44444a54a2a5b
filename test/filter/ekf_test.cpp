// The EKF given the truth: exact output; configuration loading; covariance hygiene.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/model.hpp>
#include <prenav/geo/earth.hpp>
#include <prenav/geo/units.hpp>
#include <prenav/io/config.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

using prenav::geo::kDegToRad;

namespace prenav::filter {
namespace {

TEST(FilterEkf, OutputEqualsTruthWhenGivenTruthAndZeroNoise) {
  // Truth initial state, an error-free IMU at 100 Hz, and the truth relative pose as the
  // measurement every second: every innovation is the mechanization's own integration error,
  // so the output must equal the truth to that accuracy. The strapdown reproduces an ideal
  // IMU to well under a millimetre over 60 s of straight and level flight (ins tests); the
  // bound below is a millimetre and 1e-6 rad, a thousandth of the 1-sigma pose noise.
  dynamics::LevelFlightConfig lc;
  lc.heading_rad = 30.0 * kDegToRad;
  lc.duration_s = 70.0;
  auto lead = std::make_shared<dynamics::LevelFlight>(lc);
  const dynamics::Formation wing(
      lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  FilterConfig config;
  config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/hg1700.yaml");
  config.lead.vx_ref_m_per_s = lc.speed_m_per_s;
  NominalState x0 = nominal_from(wing.at(0.0).nav_state(), lead->at(0.0).nav_state());
  RelativeNavFilter f(config, x0);

  geo::RelativePoseMeasurement z;
  z.R = (Vec6() << 0.01, 0.01, 0.25, 3e-5, 3e-5, 3e-5).finished().asDiagonal();
  double worst_pos = 0.0;
  double worst_att = 0.0;
  for (int k = 1; k <= 6000; ++k) {
    f.propagate(dynamics::ideal_imu(wing, k * 0.01, 0.01));
    if (k % 100 != 0) continue;
    const double t = k * 0.01;
    NominalState truth = nominal_from(wing.at(t).nav_state(), lead->at(t).nav_state());
    z.t_s = t;
    z.pose = relative_pose(truth.wing, truth.lead, config.camera);
    ASSERT_TRUE(f.update(z).applied);
    const RelativeNavSolution s = f.state();
    const RelativeNavSolution st = relative_solution(truth);
    worst_pos = std::max(worst_pos, (s.p_LW_W_m - st.p_LW_W_m).norm());
    worst_pos = std::max(worst_pos, (s.p_LW_n_m - st.p_LW_n_m).norm());
    worst_att = std::max(worst_att, geo::log_so3(s.C_L_W * st.C_L_W.transpose()).norm());
    worst_att = std::max(worst_att, geo::log_so3(s.C_L_n * st.C_L_n.transpose()).norm());
  }
  EXPECT_LT(worst_pos, 1e-3);
  EXPECT_LT(worst_att, 1e-6);
}

TEST(FilterEkf, CovarianceStaysSymmetricPositiveDefinite) {
  // Many tight updates (R a hundredth of the default) drive P toward the rank-deficient
  // limit; Joseph form and symmetrisation must keep it symmetric with positive eigenvalues.
  dynamics::LevelFlightConfig lc;
  lc.duration_s = 40.0;
  auto lead = std::make_shared<dynamics::LevelFlight>(lc);
  const dynamics::Formation wing(
      lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  FilterConfig config;
  config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/h764g.yaml");
  NominalState x0 = nominal_from(wing.at(0.0).nav_state(), lead->at(0.0).nav_state());
  RelativeNavFilter f(config, x0);
  geo::RelativePoseMeasurement z;
  z.R = (Vec6() << 1e-4, 1e-4, 1e-3, 1e-8, 1e-8, 1e-8).finished().asDiagonal();
  const double dt = config.imu.sample_interval_s;
  for (int k = 1; k <= 256 * 30; ++k) {
    f.propagate(dynamics::ideal_imu(wing, k * dt, dt));
    if (k % 64 == 0) {
      z.pose = f.predicted_measurement();
      ASSERT_TRUE(f.update(z).applied);
    }
  }
  const Mat24& P = f.covariance();
  EXPECT_EQ((P - P.transpose()).cwiseAbs().maxCoeff(), 0.0);
  // Eigenvalues of the correlation matrix (units differ by 1e9 between states).
  const Vec24 d = P.diagonal().cwiseSqrt();
  const Mat24 C = d.cwiseInverse().asDiagonal() * P * d.cwiseInverse().asDiagonal();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat24>(C).eigenvalues().minCoeff(), 0.0);
  // ... by themselves: enforce_covariance() would repair a P that lost either property (and
  // count it), which would make the two checks above pass whatever the update did (issue 16).
  EXPECT_EQ(f.covariance_repairs(), 0);
}

// One precise measurement of the truth from an estimate 10 m and 5 deg off (the lead, per
// axis; P0 enlarged to match, as faults_initial_error.yaml): the relative pose after the
// update must agree with the measurement to within a few of its sigmas, which a single
// linearisation misses by the second-order term ~ |dphi| |s| (5 deg x 30 m ~ 1 m). The
// iterated update must get there; the plain EKF (update_iterations = 1) is shown to miss.
TEST(FilterEkf, IteratedUpdateReachesAMeasurementFarFromThePrediction) {
  dynamics::LevelFlightConfig lc;
  lc.duration_s = 10.0;
  auto lead = std::make_shared<dynamics::LevelFlight>(lc);
  const dynamics::Formation wing(
      lead, dynamics::FormationGeometry{},
      dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
  NominalState truth = nominal_from(wing.at(0.0).nav_state(), lead->at(0.0).nav_state());
  Vec24 dx0 = Vec24::Zero();
  dx0.segment<3>(ix::kPosL) << 10.0, -10.0, 10.0;
  dx0.segment<3>(ix::kAttL) << 5.0 * kDegToRad, -5.0 * kDegToRad, 5.0 * kDegToRad;
  const auto run = [&](int iterations) {
    FilterConfig config;
    config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/h764g.yaml");
    config.update_iterations = iterations;
    Mat24 P0 = config.initial_covariance();
    for (int k = 0; k < 3; ++k) {
      P0(ix::kPosL + k, ix::kPosL + k) = 100.0;
      P0(ix::kAttL + k, ix::kAttL + k) = std::pow(5.0 * kDegToRad, 2);
    }
    RelativeNavFilter f(config, boxplus(truth, -dx0), P0);
    geo::RelativePoseMeasurement z;
    z.R = (Vec6() << 1e-4, 1e-4, 4e-4, 1e-7, 1e-7, 1e-7).finished().asDiagonal();
    z.pose = relative_pose(truth.wing, truth.lead, config.camera);
    EXPECT_TRUE(f.update(z).applied);
    const Vec6 e = z.pose.boxminus(f.predicted_measurement());
    return std::sqrt(e.dot(z.R.inverse() * e));  // Mahalanobis distance in R
  };
  const double iterated = run(5);
  const double plain = run(1);
  std::printf("measurement residual after the update: iterated %.3f, plain EKF %.1f sigma\n",
              iterated, plain);
  // The prior pulls the posterior off the measurement by far less than one sigma (R is
  // 10^4-10^6 times tighter than P0 here); 3 sigma is generous.
  EXPECT_LT(iterated, 3.0);
  EXPECT_GT(plain, 10.0);
}

TEST(FilterEkf, DefaultConfigFileMatchesTheStructDefaults) {
  const FilterConfig c = load_filter_config_file(PRENAV_SOURCE_DIR "/config/filter.yaml");
  const FilterConfig d;
  EXPECT_DOUBLE_EQ(c.filter_rate_hz, d.filter_rate_hz);
  EXPECT_EQ(c.imu.name, "HG-1700");
  EXPECT_LT((c.camera.C_W_c - d.camera.C_W_c).norm(), 1e-15);
  EXPECT_LT((c.camera.p_c_W_m - d.camera.p_c_W_m).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(c.lead.tau_vx_s, d.lead.tau_vx_s);
  EXPECT_DOUBLE_EQ(c.lead.sigma_vx_m_per_s, d.lead.sigma_vx_m_per_s);
  EXPECT_DOUBLE_EQ(c.lead.psd_vy_m2_per_s3, d.lead.psd_vy_m2_per_s3);
  EXPECT_DOUBLE_EQ(c.lead.psd_vz_m2_per_s3, d.lead.psd_vz_m2_per_s3);
  EXPECT_NEAR(c.lead.sigma_roll_rad, d.lead.sigma_roll_rad, 1e-15);
  EXPECT_NEAR(c.lead.sigma_pitch_rad, d.lead.sigma_pitch_rad, 1e-15);
  EXPECT_DOUBLE_EQ(c.initial.position_m, 5.0);  // Table 4.2
  EXPECT_DOUBLE_EQ(c.initial.velocity_m_per_s, 0.1);
  EXPECT_NEAR(c.initial.roll_pitch_rad, 1.0 * kDegToRad, 1e-15);
  EXPECT_NEAR(c.initial.heading_rad, 5.0 * kDegToRad, 1e-15);
}

TEST(FilterEkf, ConfigRejectsUnknownKeysAndBadValues) {
  const std::string good =
      "filter_rate_hz: 10\nimu_preset: h764g\n"
      "camera: {lever_arm_W_m: [5, 0, 0.3], boresight_rpy_deg: [0, 28, 0]}\n"
      "lead_model: {vx_ref_m_per_s: 0, tau_vx_s: 60, sigma_vx_m_per_s: 0.5,"
      " psd_vy_m2_per_s3: 0.0025, psd_vz_m2_per_s3: 0.0025, tau_roll_s: 10, sigma_roll_deg: 0.5,"
      " tau_pitch_s: 10, sigma_pitch_deg: 0.3, g_m_per_s2: 9.80665}\n"
      "initial_uncertainty: {position_m: 5, velocity_m_per_s: 0.1, roll_pitch_deg: 1,"
      " heading_deg: 5}\n";
  const std::vector<std::string> dirs{PRENAV_SOURCE_DIR "/config"};
  EXPECT_EQ(load_filter_config(io::ConfigNode::load_string(good, "t.yaml"), dirs).imu.name,
            "H764-G");
  EXPECT_THROW(
      load_filter_config(io::ConfigNode::load_string(good + "filter_rat_hz: 5\n", "t"), dirs),
      io::ConfigError);
  std::string bad = good;
  bad.replace(bad.find("tau_vx_s: 60"), 12, "tau_vx_s: -1");
  EXPECT_THROW(load_filter_config(io::ConfigNode::load_string(bad, "t"), dirs), io::ConfigError);
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

struct Fixture {
  std::shared_ptr<dynamics::LevelFlight> lead;
  std::unique_ptr<dynamics::Formation> wing;
  FilterConfig config;
  Fixture() {
    dynamics::LevelFlightConfig lc;
    lc.heading_rad = 30.0 * kDegToRad;
    lc.duration_s = 20.0;
    lead = std::make_shared<dynamics::LevelFlight>(lc);
    wing = std::make_unique<dynamics::Formation>(
        lead, dynamics::FormationGeometry{},
        dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
    config.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/h764g.yaml");
    config.update_iterations = 1;  // the plain EKF update: Joseph = the Kalman posterior
  }
  NominalState x0() const {
    return nominal_from(wing->at(0.0).nav_state(), lead->at(0.0).nav_state());
  }
};

// Issue 16: a Joseph update without its + K R K^T term failed only the slow ensemble. For the
// optimal gain the Joseph form equals the information form of the posterior,
// P+ = (P^-1 + H^T R^-1 H)^-1, in exact arithmetic; the two computations differ by round-off,
// about cond(P) * 1e-16 relative - 1e-8 on the correlation scale leaves a margin of 1e4 over
// what the 1e9 range of the state units can cost. Dropping K R K^T changes P+ by K R K^T,
// comparable to P+ itself.
TEST(FilterEkf, UpdatedCovarianceIsTheKalmanPosterior) {
  Fixture fx;
  RelativeNavFilter f(fx.config, fx.x0());
  const double dt = fx.config.imu.sample_interval_s;
  for (int k = 1; k <= 100; ++k) f.propagate(dynamics::ideal_imu(*fx.wing, k * dt, dt));
  f.propagate_covariance();
  const Mat24 P = f.covariance();
  const Mat6x24 H = f.H();
  geo::RelativePoseMeasurement z;
  z.pose = f.predicted_measurement();  // zero innovation: no reset, the posterior alone
  z.R = (Vec6() << 0.04, 0.04, 0.25, 1e-5, 1e-5, 1e-5).finished().asDiagonal();
  ASSERT_TRUE(f.update(z).applied);
  const Mat24 expected = (P.inverse() + H.transpose() * z.R.inverse() * H).inverse();
  const Vec24 d = expected.diagonal().cwiseSqrt();
  const Mat24 Dinv = d.cwiseInverse().asDiagonal();
  const double err = (Dinv * (f.covariance() - expected) * Dinv).cwiseAbs().maxCoeff();
  EXPECT_LT(err, 1e-8);
  // The update did something (else equality proves nothing): the relative pose's shrank.
  EXPECT_LT((H * f.covariance() * H.transpose()).trace(), 0.9 * (H * P * H.transpose()).trace());
}

// Issue 16: the specific force summed in ECEF instead of NED escaped every fast test
// (model_test computes f_ib_n itself). The covariance step must use the mean specific force
// over the period resolved in NED: computed here from the truth (its attitude and the NED
// frame at its position), independently of the filter's sum, the step must equal
// Phi P0 Phi^T + Qd from error_dynamics with it. The truth and the nominal agree to the
// mechanization's error (1e-9 relative over 1 s), so 1e-6 on the correlation scale; a
// specific force rotated into ECEF changes the velocity-attitude coupling by O(1).
TEST(FilterEkf, CovarianceStepUsesTheMeanSpecificForceInNed) {
  Fixture fx;
  fx.config.filter_rate_hz = 1.0;
  RelativeNavFilter f(fx.config, fx.x0());
  const Mat24 P0 = f.covariance();
  const double dt = fx.config.imu.sample_interval_s;
  const int n =
      static_cast<int>(std::ceil((1.0 - 1e-6) / dt));  // the first sample ending the period
  // One NED frame for the period (at its start, where the filter linearises), each sample's
  // increment resolved with the attitude at its start (the filter holds it over the sample).
  const geo::Lla lla = geo::ecef_to_lla(fx.wing->at(0.0).p_eb_e);
  const Mat3 C_e_n = geo::C_e_n(lla.lat_rad, lla.lon_rad);
  Vec3 dv_n = Vec3::Zero();
  for (int k = 1; k <= n; ++k) {
    const ins::ImuSample s = dynamics::ideal_imu(*fx.wing, k * dt, dt);
    dv_n += C_e_n * (fx.wing->at((k - 1) * dt).C_b_e * s.dv_ib_b);
    f.propagate(s);
  }
  ASSERT_NEAR(f.covariance_time_s(), f.nominal().wing.t_s, 1e-9);  // the step was taken
  Mat24 F;
  Mat24x18 G;
  error_dynamics(f.nominal(), dv_n / (n * dt), fx.config, F, G);
  Mat24 Phi, Qd;
  van_loan(F, G, fx.config.noise_psd(), n * dt, Phi, Qd);
  Mat24 expected = Phi * P0 * Phi.transpose() + Qd;
  // ... and the second-order lead-velocity term (model.hpp), the first period after the start
  // (no update yet): its moment at the stepped attitude covariance times T^2.
  const double T = n * dt;
  expected.block<3, 3>(ix::kPosL, ix::kPosL) +=
      T * T *
      lead_velocity_second_order_moment(f.nominal(), expected.block<3, 3>(ix::kAttL, ix::kAttL));
  const Vec24 d = expected.diagonal().cwiseSqrt();
  const Mat24 Dinv = d.cwiseInverse().asDiagonal();
  EXPECT_LT((Dinv * (f.covariance() - expected) * Dinv).cwiseAbs().maxCoeff(), 1e-6);
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

// Issue 16 (the pose_bias_refill mutation survived the suite): the consider pose bias is a
// first-order Gauss-Markov (ConsiderConfig::pose_bias_tau_s), stationary at its sigma. Its
// own covariance must stay at sigma^2 however long the filter propagates (the exact
// discretisation D P D + sigma^2 (1 - D^2) keeps a stationary process stationary: equal to
// rounding, 1e-12 relative), and its cross-covariance with the state, built by an update,
// must decay as exp(-t / tau) against a filter whose pose bias is constant (tau = 1e12 s):
// both propagate P_xc by the same Phi, so the ratio is exp(-t / tau) to rounding (1e-9).
TEST(FilterEkf, PoseBiasConsiderStaysStationaryAndItsCrossCovarianceDecays) {
  Fixture fx;
  fx.config.filter_rate_hz = 10.0;
  fx.config.consider.boresight_sigma_rad = 0.05 * kDegToRad;
  fx.config.consider.pose_bias_sigma << 0.03, 0.08, 0.1, 0.002, 0.0015, 0.0013;
  constexpr double kTau_s = 2.0;
  FilterConfig constant = fx.config;
  fx.config.consider.pose_bias_tau_s = kTau_s;
  constant.consider.pose_bias_tau_s = 1e12;
  RelativeNavFilter f(fx.config, fx.x0()), g(constant, fx.x0());
  const MatC C0 = fx.config.consider.covariance();
  const double dt = fx.config.imu.sample_interval_s;
  int k = 0;
  const auto fly = [&](double t_end_s) {
    while ((k + 1) * dt <= t_end_s + 1e-9) {
      ++k;
      const ins::ImuSample s = dynamics::ideal_imu(*fx.wing, k * dt, dt);
      f.propagate(s);
      g.propagate(s);
    }
    f.propagate_covariance();
    g.propagate_covariance();
  };
  fly(1.0);
  geo::RelativePoseMeasurement z;
  z.pose = f.predicted_measurement();
  z.R = (Vec6() << 0.04, 0.04, 0.25, 1e-5, 1e-5, 1e-5).finished().asDiagonal();
  z.B = geo::Mat6xC::Zero();
  z.B.block<6, 6>(0, cx::kPoseBias) = geo::Mat6::Identity();
  ASSERT_TRUE(f.update(z).applied);
  ASSERT_TRUE(g.update(z).applied);
  const double t_update = f.covariance_time_s();
  ASSERT_GT(f.consider_cross_covariance().middleCols<6>(cx::kPoseBias).norm(), 0.0);
  fly(t_update + 2.0 * kTau_s);
  for (int i = 0; i < geo::kConsiderDim; ++i) {
    EXPECT_NEAR(f.consider_covariance()(i, i), C0(i, i), 1e-12 * C0(i, i)) << i;
  }
  const double decay = std::exp(-(f.covariance_time_s() - t_update) / kTau_s);
  const Eigen::Matrix<double, 24, 6> X = f.consider_cross_covariance().middleCols<6>(cx::kPoseBias);
  const Eigen::Matrix<double, 24, 6> Xc =
      g.consider_cross_covariance().middleCols<6>(cx::kPoseBias);
  EXPECT_LT((X - decay * Xc).norm(), 1e-9 * Xc.norm());
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

// Issue 21 (inflate_covariance scaling the consider cross-covariance by lambda survived): the
// re-acquisition's P -> lambda P declares the state less certain and leaves what is known of
// the consider parameters (P_cc) as it is. The augmented covariance is then that of the state
// scaled by sqrt(lambda): [lambda P, sqrt(lambda) X; sqrt(lambda) X^T, C]. So (1) every
// correlation coefficient between a state and a consider parameter, X_ij / sqrt(P_ii C_jj), is
// unchanged (sqrt(9) = 3 is exact: equal to rounding, 1e-12), and (2) the joint matrix stays
// positive semi-definite. Scaling X by lambda multiplies the correlations by sqrt(lambda) and
// makes the Schur complement lambda (P - lambda X C^-1 X^T) indefinite whenever the largest
// canonical correlation between the state and the consider parameters exceeds 1 / sqrt(lambda)
// (asserted below: an update by a pose measurement biased by the consider pose bias makes it
// large).
TEST(FilterEkf, InflationKeepsTheCorrelationsWithTheConsiderParameters) {
  Fixture fx;
  fx.config.consider.boresight_sigma_rad = 0.05 * kDegToRad;
  fx.config.consider.pose_bias_sigma << 0.3, 0.3, 0.5, 0.01, 0.01, 0.01;
  RelativeNavFilter f(fx.config, fx.x0());
  const double dt = fx.config.imu.sample_interval_s;
  for (int k = 1; k <= 100; ++k) f.propagate(dynamics::ideal_imu(*fx.wing, k * dt, dt));
  geo::RelativePoseMeasurement z;
  z.pose = f.predicted_measurement();
  z.R = (Vec6() << 0.04, 0.04, 0.25, 1e-5, 1e-5, 1e-5).finished().asDiagonal();
  z.B = geo::Mat6xC::Zero();
  z.B.block<6, 6>(0, cx::kPoseBias) = geo::Mat6::Identity();
  z.B.block<3, 3>(3, cx::kBoresight) = geo::Mat3::Identity();
  ASSERT_TRUE(f.update(z).applied);
  const Mat24 P = f.covariance();
  const Mat24xC X = f.consider_cross_covariance();
  const MatC C = f.consider_covariance();
  // The correlation scale of each block (the consider parameters with zero variance - none
  // configured - would have no correlation to keep).
  const auto correlation = [](const Mat24& P_, const Mat24xC& X_, const MatC& C_) {
    Mat24xC rho = Mat24xC::Zero();
    for (int i = 0; i < kStateDim; ++i) {
      for (int j = 0; j < kConsiderDim; ++j) {
        if (C_(j, j) > 0.0) rho(i, j) = X_(i, j) / std::sqrt(P_(i, i) * C_(j, j));
      }
    }
    return rho;
  };
  const Mat24xC rho0 = correlation(P, X, C);
  // The largest canonical correlation: the largest singular value of L_P^-1 X L_C^-T over the
  // consider parameters that have a variance (boresight and pose bias here).
  {
    constexpr int kUsed = 9;
    Eigen::Matrix<double, kStateDim, kUsed> Xu;
    Eigen::Matrix<double, kUsed, kUsed> Cu;
    const int used[kUsed] = {cx::kBoresight,    cx::kBoresight + 1, cx::kBoresight + 2,
                             cx::kPoseBias,     cx::kPoseBias + 1,  cx::kPoseBias + 2,
                             cx::kPoseBias + 3, cx::kPoseBias + 4,  cx::kPoseBias + 5};
    for (int a = 0; a < kUsed; ++a) {
      Xu.col(a) = X.col(used[a]);
      for (int b = 0; b < kUsed; ++b) Cu(a, b) = C(used[a], used[b]);
    }
    const Eigen::LLT<Mat24> lp(P);
    const Eigen::LLT<Eigen::Matrix<double, kUsed, kUsed>> lc(Cu);
    ASSERT_EQ(lp.info(), Eigen::Success);
    ASSERT_EQ(lc.info(), Eigen::Success);
    const Eigen::Matrix<double, kStateDim, kUsed> W =
        lc.matrixL().solve(lp.matrixL().solve(Xu).transpose()).transpose();
    const double canonical = Eigen::JacobiSVD<Eigen::MatrixXd>(W).singularValues()(0);
    ASSERT_GT(canonical, 1.0 / 3.0) << "lambda = 9 would not tell sqrt(lambda) from lambda";
    ASSERT_LT(canonical, 1.0);
  }
  constexpr double kLambda = 9.0;
  f.inflate_covariance(kLambda);
  EXPECT_EQ(f.covariance(), kLambda * P);
  EXPECT_EQ(f.consider_covariance(), C);
  const Mat24xC rho1 = correlation(f.covariance(), f.consider_cross_covariance(), C);
  EXPECT_LT((rho1 - rho0).cwiseAbs().maxCoeff(), 1e-12)
      << "largest |rho| " << rho0.cwiseAbs().maxCoeff();
  // The joint covariance on its correlation scale: positive semi-definite (its smallest
  // eigenvalue at most rounding below zero).
  using MatJ = Eigen::Matrix<double, kStateDim + kConsiderDim, kStateDim + kConsiderDim>;
  MatJ J = MatJ::Zero();
  J.topLeftCorner<kStateDim, kStateDim>() = f.covariance();
  J.topRightCorner<kStateDim, kConsiderDim>() = f.consider_cross_covariance();
  J.bottomLeftCorner<kConsiderDim, kStateDim>() = f.consider_cross_covariance().transpose();
  J.bottomRightCorner<kConsiderDim, kConsiderDim>() = C;
  Eigen::Matrix<double, kStateDim + kConsiderDim, 1> s = J.diagonal();
  for (int i = 0; i < s.size(); ++i) s(i) = s(i) > 0.0 ? 1.0 / std::sqrt(s(i)) : 1.0;
  const MatJ Jc = s.asDiagonal() * J * s.asDiagonal();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<MatJ>(Jc).eigenvalues().minCoeff(), -1e-9);
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

// The Schmidt-Kalman (consider) update against its closed form. With the augmented
// covariance [P X; X^T C] and the measurement z = H x + B c + v, the state's optimal gain is
// K = (P H^T + X B^T) S^-1, S = H P H^T + H X B^T + B X^T H^T + B C B^T + R, and for that gain
// the augmented Joseph form (consider rows of K zero) equals
//   P+ = P - K S K^T,   X+ = X - K (H X + B C),   C+ = C.
// The second update is checked, so X is not zero before it (the first one made it). The two
// computations differ by round-off: 1e-8 on the correlation scale, as for the plain update
// above. A sign slip in either cross term of the Joseph form changes P+ or X+ by K B X^T or
// K B C, of the order of the posterior itself.
TEST(FilterEkf, ConsiderUpdateIsTheSchmidtKalmanPosterior) {
  Fixture fx;
  fx.config.consider.boresight_sigma_rad = 0.05 * kDegToRad;
  fx.config.consider.pose_bias_sigma << 0.1, 0.1, 0.2, 0.005, 0.005, 0.005;
  RelativeNavFilter f(fx.config, fx.x0());
  const double dt = fx.config.imu.sample_interval_s;
  geo::RelativePoseMeasurement z;
  z.R = (Vec6() << 0.04, 0.04, 0.25, 1e-5, 1e-5, 1e-5).finished().asDiagonal();
  z.B = geo::Mat6xC::Zero();
  z.B.block<6, 6>(0, cx::kPoseBias) = geo::Mat6::Identity();
  z.B.block<3, 3>(3, cx::kBoresight) = 0.8 * geo::Mat3::Identity();
  z.B(0, cx::kBoresight + 1) = 12.0;  // a pointing error moves the far target sideways
  int k = 0;
  for (int update = 0; update < 2; ++update) {
    for (const int end = k + 50; k < end;) {
      ++k;
      f.propagate(dynamics::ideal_imu(*fx.wing, k * dt, dt));
    }
    f.propagate_covariance();
    if (update == 0) {
      z.pose = f.predicted_measurement();
      ASSERT_TRUE(f.update(z).applied);
    }
  }
  const Mat24 P = f.covariance();
  const Mat24xC X = f.consider_cross_covariance();
  const MatC C = f.consider_covariance();
  ASSERT_GT(X.norm(), 0.0);
  const Mat6x24 H = f.H();
  const Mat6 S = H * P * H.transpose() + H * X * z.B.transpose() +
                 z.B * X.transpose() * H.transpose() + z.B * C * z.B.transpose() + z.R;
  const Mat24x6 K = (P * H.transpose() + X * z.B.transpose()) * S.inverse();
  const Mat24 P_expected = P - K * S * K.transpose();
  const Mat24xC X_expected = X - K * (H * X + z.B * C);
  z.pose = f.predicted_measurement();  // zero innovation: no reset, the posterior alone
  ASSERT_TRUE(f.update(z).applied);
  const Vec24 d = P_expected.diagonal().cwiseSqrt();
  const Mat24 Dinv = d.cwiseInverse().asDiagonal();
  EXPECT_LT((Dinv * (f.covariance() - P_expected) * Dinv).cwiseAbs().maxCoeff(), 1e-8);
  double x_err = 0.0;
  for (int i = 0; i < kStateDim; ++i) {
    for (int j = 0; j < kConsiderDim; ++j) {
      if (C(j, j) > 0.0) {
        x_err = std::max(x_err, std::abs(f.consider_cross_covariance()(i, j) - X_expected(i, j)) /
                                    std::sqrt(P_expected(i, i) * C(j, j)));
      }
    }
  }
  EXPECT_LT(x_err, 1e-8);
  EXPECT_EQ(f.consider_covariance(), C);
  // The update did something: the relative pose's covariance shrank.
  EXPECT_LT((H * f.covariance() * H.transpose()).trace(), 0.9 * (H * P * H.transpose()).trace());
}

}  // namespace
}  // namespace prenav::filter

namespace prenav::filter {
namespace {

// The consider cross-covariance propagates with the state's transition and the consider
// parameters' own decay: X+ = Phi X D (D = exp(-T / tau) for the pose bias, 1 for the
// constant boresight). Phi from error_dynamics with the truth's mean specific force in NED,
// as in CovarianceStepUsesTheMeanSpecificForceInNed (1e-6 on the correlation scale there);
// the same bound here. X without Phi (X D) leaves the position rows without the velocity
// rows' drift over the 1 s period and the attitude coupling: O(1) on that scale.
TEST(FilterEkf, ConsiderCrossCovariancePropagatesWithTheTransitionMatrix) {
  Fixture fx;
  fx.config.filter_rate_hz = 1.0;
  fx.config.consider.boresight_sigma_rad = 0.05 * kDegToRad;
  fx.config.consider.pose_bias_sigma << 0.1, 0.1, 0.2, 0.005, 0.005, 0.005;
  RelativeNavFilter f(fx.config, fx.x0());
  const double dt = fx.config.imu.sample_interval_s;
  const int n = static_cast<int>(std::ceil((1.0 - 1e-6) / dt));
  for (int k = 1; k <= n; ++k) f.propagate(dynamics::ideal_imu(*fx.wing, k * dt, dt));
  ASSERT_NEAR(f.covariance_time_s(), f.nominal().wing.t_s, 1e-9);
  geo::RelativePoseMeasurement z;
  z.pose = f.predicted_measurement();
  z.R = (Vec6() << 0.04, 0.04, 0.25, 1e-5, 1e-5, 1e-5).finished().asDiagonal();
  z.B = geo::Mat6xC::Zero();
  z.B.block<6, 6>(0, cx::kPoseBias) = geo::Mat6::Identity();
  z.B.block<3, 3>(3, cx::kBoresight) = geo::Mat3::Identity();
  ASSERT_TRUE(f.update(z).applied);
  const Mat24xC X0 = f.consider_cross_covariance();
  const MatC C = f.consider_covariance();
  const double t0 = f.covariance_time_s();
  const geo::Lla lla = geo::ecef_to_lla(fx.wing->at(t0).p_eb_e);
  const Mat3 C_e_n = geo::C_e_n(lla.lat_rad, lla.lon_rad);
  Vec3 dv_n = Vec3::Zero();
  for (int k = n + 1; k <= 2 * n; ++k) {
    const ins::ImuSample s = dynamics::ideal_imu(*fx.wing, k * dt, dt);
    dv_n += C_e_n * (fx.wing->at((k - 1) * dt).C_b_e * s.dv_ib_b);
    f.propagate(s);
  }
  ASSERT_NEAR(f.covariance_time_s(), f.nominal().wing.t_s, 1e-9);  // the step was taken
  const double T = f.covariance_time_s() - t0;
  Mat24 F;
  Mat24x18 G;
  error_dynamics(f.nominal(), dv_n / (n * dt), fx.config, F, G);
  Mat24 Phi, Qd;
  van_loan(F, G, fx.config.noise_psd(), T, Phi, Qd);
  VecC D = VecC::Ones();
  D.segment<6>(cx::kPoseBias).setConstant(std::exp(-T / fx.config.consider.pose_bias_tau_s));
  const Mat24xC expected = Phi * X0 * D.asDiagonal();
  const Mat24& P = f.covariance();
  double err = 0.0;
  for (int i = 0; i < kStateDim; ++i) {
    for (int j = 0; j < kConsiderDim; ++j) {
      if (C(j, j) > 0.0) {
        err = std::max(err, std::abs(f.consider_cross_covariance()(i, j) - expected(i, j)) /
                                std::sqrt(P(i, i) * C(j, j)));
      }
    }
  }
  EXPECT_LT(err, 1e-6);
}

}  // namespace
}  // namespace prenav::filter
