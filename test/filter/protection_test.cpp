// Protection levels (filter/protection.hpp): the allocation's quantiles against values computed
// independently (SciPy 1.10's norm.isf, ncx2.cdf and brentq, the numbers quoted below), the
// levels of a case worked by hand, their coverage by Monte Carlo under the fault-free
// hypothesis at a risk large enough to count, and the worst undetected fault held inside them.
#include <prenav/filter/ekf.hpp>
#include <prenav/filter/protection.hpp>

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace prenav::filter {
namespace {

TEST(Protection, QuantilesMatchAnIndependentComputation) {
  // scipy.stats.norm.isf(p / 2): 1.9599639845400545 (p = 0.05), 5.643459582182407 (1e-7 / 6)
  EXPECT_NEAR(two_sided_normal_k(0.05), 1.9599639845400545, 1e-9);
  EXPECT_NEAR(two_sided_normal_k(1e-7 / 6), 5.643459582182407, 1e-9);
  // ncx2.cdf(22.46, 6, 30) = 0.10904944110556983; ncx2.cdf(10, 2, 3) = 0.8874767216968269;
  // chi2.cdf(22.46, 6) = 0.9990009441033373 (the gate's 99.9 %).
  EXPECT_NEAR(noncentral_chi2_cdf(22.46, 6, 30.0), 0.10904944110556983, 1e-12);
  EXPECT_NEAR(noncentral_chi2_cdf(10.0, 2, 3.0), 0.8874767216968269, 1e-12);
  EXPECT_NEAR(noncentral_chi2_cdf(22.46, 6, 0.0), 0.9990009441033373, 1e-12);
  // ncx2.cdf(22.46, 6, 85) = 6.061469226406754e-07: deep in the tail, 1e-3 relative.
  EXPECT_NEAR(noncentral_chi2_cdf(22.46, 6, 85.0), 6.061469226406754e-07, 6e-10);
  // brentq for P(chi2_6(lambda) <= 22.46) = 2.777...e-6 (the default allocation): 79.23113794596077
  EXPECT_NEAR(noncentrality_for_missed_detection(22.46, 6, 0.5e-7 / 6 / 3 / 1e-3),
              79.23113794596077, 1e-6);
  EXPECT_EQ(noncentrality_for_missed_detection(22.46, 6, 0.9995), 0.0);
}

TEST(Protection, LevelsOfACaseWorkedByHand) {
  const ProtectionModel m(ProtectionConfig{}, 22.46);  // 1e-7, p_fault 1e-3, 3 hypotheses
  // K0 = norm.isf(1e-7 / 2 / 6 / 2) = 5.761573552227225, Kf = norm.isf(1e-7 / 2 / 6 / 3 / 2)
  // = 5.944219147363144, lambda_md = 79.23113794596077 (above).
  EXPECT_NEAR(m.k_fault_free(), 5.761573552227225, 1e-9);
  EXPECT_NEAR(m.k_fault(), 5.944219147363144, 1e-9);
  Mat6 P = Mat6::Zero();
  P.diagonal() << 0.04, 0.01, 0.09, 1e-6, 4e-6, 9e-6;
  Mat6 sep = Mat6::Zero();
  sep(0, 0) = 0.01;  // the newest measurement moved x only
  const ProtectionLevels pl = m.levels(P, &sep, 1);
  // x: max(5.7616 * 0.2, sqrt(79.2311 * 0.01) + 5.9442 * sqrt(0.04 + 0.01))
  //    = max(1.15231, 0.890118 + 1.329168) = 2.219286 (the fault hypothesis decides);
  // y, z: fault-free: 5.7616 * 0.1 = 0.576157, 5.7616 * 0.3 = 1.728472 (with sep 0, the fault
  // hypothesis gives Kf sigma, larger: 0.594422 and 1.783266).
  EXPECT_NEAR(pl.position_W_m.x(),
              std::sqrt(79.23113794596077 * 0.01) + 5.944219147363144 * std::sqrt(0.05), 1e-8);
  EXPECT_NEAR(pl.position_W_m.x(), 2.219286, 1e-6);
  EXPECT_NEAR(pl.position_W_m.y(), 0.594422, 1e-6);
  EXPECT_NEAR(pl.position_W_m.z(), 1.783266, 1e-6);
  EXPECT_NEAR(pl.radial_m, pl.position_W_m.norm(), 1e-12);
  EXPECT_NEAR(pl.attitude_W_deg.z(), 5.944219147363144 * 3e-3 * 180.0 / M_PI, 1e-9);
  EXPECT_EQ(pl.hypotheses, 1);
  // Without hypotheses every bound is the fault-free one.
  const ProtectionLevels pl0 = m.levels(P, nullptr, 0);
  EXPECT_NEAR(pl0.position_W_m.x(), 5.761573552227225 * 0.2, 1e-9);
  // A non-finite covariance has no protection level.
  P(1, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(m.levels(P, nullptr, 0).finite());
}

// Fault-free: the fraction of Gaussian errors beyond PL0 on an axis is the risk allocated to
// it. At P_HMI = 0.06 with no fault hypotheses each axis has 0.01; 200,000 draws (fixed seed)
// count it to +-4 binomial sigmas (4 sqrt(0.01 * 0.99 / 2e5) = 0.00089).
TEST(Protection, FaultFreeLevelsCoverTheirShareOfTheRisk) {
  ProtectionConfig c;
  c.integrity_risk = 0.06;
  c.fault_hypotheses = 0;
  const ProtectionModel m(c, 22.46);
  Mat6 P = Mat6::Zero();
  P.diagonal() << 0.04, 0.01, 0.09, 1e-6, 4e-6, 9e-6;
  P(0, 2) = P(2, 0) = 0.03;  // correlated: the per-axis bound needs only the marginal
  const ProtectionLevels pl = m.levels(P, nullptr, 0);
  const Eigen::LLT<Mat6> llt(P);
  const Mat6 L = llt.matrixL();
  std::mt19937_64 rng(20);
  std::normal_distribution<double> n01;
  constexpr int kDraws = 200000;
  Eigen::Matrix<int, 6, 1> beyond = Eigen::Matrix<int, 6, 1>::Zero();
  for (int i = 0; i < kDraws; ++i) {
    Vec6 w;
    for (int k = 0; k < 6; ++k) w(k) = n01(rng);
    const Vec6 e = L * w;
    for (int k = 0; k < 3; ++k) beyond(k) += std::abs(e(k)) > pl.position_W_m(k);
    for (int k = 0; k < 3; ++k)
      beyond(3 + k) += std::abs(e(3 + k)) * 180.0 / M_PI > pl.attitude_W_deg(k);
  }
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(static_cast<double>(beyond(k)) / kDraws, 0.01, 0.00089) << "axis " << k;
  }
}

// The worst fault a gate lets through with probability P_md: a bias f with f^T S^-1 f =
// lambda_md in the direction that moves the estimate most along x. Through a real update of
// the filter (a tracking prior, 5 cm: the update is linear), its effect on x equals
// sqrt(lambda_md) times the separation sigma of the filter's own factor, so PLk - Kf sigma_k
// bounds it exactly (Cauchy-Schwarz is attained in that direction).
TEST(Protection, TheWorstUndetectedFaultOfTheNewestMeasurementStaysInsideItsBound) {
  FilterConfig fc;
  fc.imu.sample_interval_s = 0.01;
  NominalState x;
  x.wing.p_eb_e = Vec3(6378137.0 + 7620.0, 0.0, 0.0);
  x.lead = lead_state_from(x.wing);
  x.lead.p_L_e += x.wing.C_b_e * Vec3(57.6, 0.0, -11.3);
  const Mat24 P0 = 1e-4 * fc.initial_covariance();
  geo::RelativePoseMeasurement z;
  z.t_s = 0.0;
  z.pose = RelativeNavFilter(fc, x, P0).predicted_measurement();
  z.R.diagonal() << 4e-4, 4e-4, 2.5e-3, 1e-6, 1e-6, 1e-6;
  const auto moved_x = [&](const Vec6& f) {
    RelativeNavFilter a(fc, x, P0), b(fc, x, P0);
    a.update(z);
    geo::RelativePoseMeasurement zf = z;
    zf.pose = z.pose.boxplus(f);
    b.update(zf);
    return (b.state().p_LW_W_m - a.state().p_LW_W_m).x();
  };
  // The gain row of x, by differences (the update is linear to 1e-6 m over 1 mm offsets).
  Eigen::Matrix<double, 1, 6> J;
  for (int k = 0; k < 6; ++k) {
    const double h = k < 3 ? 1e-3 : 1e-5;
    J(k) = moved_x(Vec6::Unit(k) * h) / h;
  }
  RelativeNavFilter filter(fc, x, P0);
  const Mat6 S = filter.evaluate(z).S;
  filter.update(z);
  ASSERT_EQ(filter.fault_hypotheses(), 1);
  const Mat6x24 JW = relative_jacobian_W(filter.nominal());
  const double sigma_sep_x = (JW * filter.separation_factor(0)).row(0).norm();
  // The separation's sigma is the gain's through S: sqrt(J S J^T).
  const double through_S = std::sqrt((J * S * J.transpose())(0, 0));
  EXPECT_NEAR(sigma_sep_x, through_S, 0.01 * through_S);
  // The worst fault of non-centrality lambda: f = sqrt(lambda) S J^T / sqrt(J S J^T).
  const double lambda = 79.23113794596077;
  const Vec6 f = std::sqrt(lambda) * S * J.transpose() / through_S;
  EXPECT_NEAR(f.dot(S.llt().solve(f)), lambda, 1e-6 * lambda);
  const double moved = std::abs(moved_x(f));
  EXPECT_NEAR(moved, std::sqrt(lambda) * sigma_sep_x, 0.02 * moved);
  const ProtectionModel m(ProtectionConfig{}, 22.46);
  const Mat6 L = JW * filter.separation_factor(0);
  const Mat6 sep_W = L * L.transpose();
  const ProtectionLevels pl = m.levels(filter.state().cov_W, &sep_W, 1);
  EXPECT_LE(moved, pl.position_W_m.x());
  EXPECT_GT(moved, 0.3 * pl.position_W_m.x());  // and the bound is not vacuous
}

}  // namespace
}  // namespace prenav::filter
