// Estimator integrity: the NIS gate, the health counts, re-acquisition after K consecutive
// rejections, covariance inflation and the symmetric positive-definite repair of P.
#include <prenav/dynamics/formation.hpp>
#include <prenav/dynamics/level_flight.hpp>
#include <prenav/filter/health.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>

namespace prenav::filter {
namespace {

// A filter 1 s into straight and level precontact flight, started at the truth with the
// default (Table 4.2) covariance; no measurement so far.
class HealthFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    dynamics::LevelFlightConfig lc;
    lc.duration_s = 10.0;
    lead_ = std::make_shared<dynamics::LevelFlight>(lc);
    wing_ = std::make_unique<dynamics::Formation>(
        lead_, dynamics::FormationGeometry{},
        dynamics::FormationSchedule::hold(dynamics::FormationPosition::kPrecontact));
    config_.imu = ins::load_imu_preset(PRENAV_SOURCE_DIR "/config/imu/hg1700.yaml");
    config_.lead.vx_ref_m_per_s = lc.speed_m_per_s;
    NominalState x0 = nominal_from(wing_->at(0.0).nav_state(), lead_->at(0.0).nav_state());
    filter_ = std::make_unique<RelativeNavFilter>(config_, x0);
    const double dt = config_.imu.sample_interval_s;
    const int n = static_cast<int>(std::lround(1.0 / dt));
    for (int k = 1; k <= n; ++k) filter_->propagate(dynamics::ideal_imu(*wing_, k * dt, dt));
    z_.t_s = filter_->nominal().wing.t_s;
    // Centimetre / 0.1 mrad measurement noise: small against the 5 m prior (H P H^T >> R).
    z_.R = (Vec6() << 1e-4, 1e-4, 4e-4, 1e-8, 1e-8, 1e-8).finished().asDiagonal();
  }

  // A measurement whose innovation is `direction` scaled to give exactly NIS = nis against
  // the filter's current S (innovation = L v with S = L L^T and |v|^2 = nis).
  geo::RelativePoseMeasurement at_nis(double nis, const Vec6& direction) {
    geo::RelativePoseMeasurement z = z_;
    z.pose = filter_->predicted_measurement();
    const Mat6 S = filter_->evaluate(z).S;
    const Mat6 L = Eigen::LLT<Mat6>(S).matrixL();
    z.pose = z.pose.boxplus(L * direction.normalized() * std::sqrt(nis));
    return z;
  }

  std::shared_ptr<dynamics::LevelFlight> lead_;
  std::unique_ptr<dynamics::Formation> wing_;
  FilterConfig config_;
  std::unique_ptr<RelativeNavFilter> filter_;
  geo::RelativePoseMeasurement z_;
};

const Vec6 kDir = (Vec6() << 1.0, -0.5, 0.3, 0.2, 0.1, -0.4).finished();

TEST(FilterHealth, NamesAndDefaultGate) {
  EXPECT_STREQ(health_name(UpdateHealth::kAccepted), "accepted");
  EXPECT_STREQ(health_name(UpdateHealth::kGated), "gated");
  EXPECT_STREQ(health_name(UpdateHealth::kNoTarget), "no_target");
  EXPECT_STREQ(health_name(UpdateHealth::kSearchFailed), "search_failed");
  // The default gate is the 99.9 % point of chi2(6), 22.458 in the tables.
  EXPECT_NEAR(IntegrityConfig{}.gate_nis, 22.458, 0.005);
}

TEST(FilterHealth, ReacquisitionScheduleFollowsConsecutiveRejections) {
  IntegrityConfig c;
  c.reacquire_after = 3;
  c.reacquire_inflation = 4.0;
  c.max_inflation = 40.0;
  IntegrityMonitor m(c);
  m.record(UpdateHealth::kGated);
  m.record(UpdateHealth::kNoTarget);
  EXPECT_FALSE(m.reacquiring());
  EXPECT_EQ(m.prior_inflation(), 1.0);
  m.record(UpdateHealth::kSearchFailed);  // the K-th consecutive rejection, any kind
  EXPECT_TRUE(m.reacquiring());
  EXPECT_EQ(m.prior_inflation(), 4.0);
  EXPECT_EQ(m.counts().reacquisitions, 1);
  for (int i = 0; i < 2; ++i) m.record(UpdateHealth::kGated);
  EXPECT_EQ(m.prior_inflation(), 4.0);  // still the first stage until 2K
  m.record(UpdateHealth::kGated);
  EXPECT_EQ(m.prior_inflation(), 16.0);
  for (int i = 0; i < 3; ++i) m.record(UpdateHealth::kGated);
  EXPECT_EQ(m.prior_inflation(), 40.0);  // 64 capped at max_inflation
  m.record(UpdateHealth::kAccepted);
  EXPECT_FALSE(m.reacquiring());
  EXPECT_EQ(m.prior_inflation(), 1.0);
  EXPECT_EQ(m.consecutive_rejections(), 0);
  EXPECT_EQ(m.counts().reacquisitions, 1);  // one episode
  EXPECT_EQ(m.counts().accepted, 1);
  EXPECT_EQ(m.counts().gated, 7);
  EXPECT_EQ(m.counts().no_target, 1);
  EXPECT_EQ(m.counts().search_failed, 1);
  EXPECT_EQ(m.counts().total(), 10);
  EXPECT_EQ(m.counts().rejected(), 9);
}

TEST_F(HealthFixture, GateAcceptsBelowAndRejectsAboveTheThreshold) {
  IntegrityMonitor m(config_.integrity);
  const double gate = config_.integrity.gate_nis;

  const geo::RelativePoseMeasurement far = at_nis(1.05 * gate, kDir);
  const geo::RelativePose before = filter_->predicted_measurement();
  const Mat24 P_before = filter_->covariance();
  UpdateResult r;
  EXPECT_EQ(m.update(*filter_, far, &r), UpdateHealth::kGated);
  EXPECT_FALSE(r.applied);
  EXPECT_NEAR(r.nis, 1.05 * gate, 1e-6 * gate);
  // A gated measurement leaves the estimate and its covariance untouched.
  EXPECT_EQ(filter_->predicted_measurement().s_c, before.s_c);
  EXPECT_EQ(filter_->covariance(), P_before);

  const geo::RelativePoseMeasurement near = at_nis(0.95 * gate, kDir);
  EXPECT_EQ(m.update(*filter_, near, &r), UpdateHealth::kAccepted);
  EXPECT_TRUE(r.applied);
  EXPECT_NEAR(r.nis, 0.95 * gate, 1e-6 * gate);
  EXPECT_EQ(m.counts().gated, 1);
  EXPECT_EQ(m.counts().accepted, 1);
  EXPECT_EQ(m.consecutive_rejections(), 0);
}

TEST_F(HealthFixture, EvaluateMatchesUpdateAndChangesNothing) {
  const geo::RelativePoseMeasurement z = at_nis(4.0, kDir);
  const Mat24 P = filter_->covariance();
  const geo::RelativePose h = filter_->predicted_measurement();
  const UpdateResult e = filter_->evaluate(z);
  EXPECT_FALSE(e.applied);
  EXPECT_EQ(filter_->covariance(), P);
  EXPECT_EQ(filter_->predicted_measurement().s_c, h.s_c);
  const UpdateResult u = filter_->update(z);
  ASSERT_TRUE(u.applied);
  EXPECT_EQ(e.innovation, u.innovation);
  EXPECT_EQ(e.S, u.S);
  EXPECT_NEAR(e.nis, u.nis, 1e-12 * u.nis);
}

TEST_F(HealthFixture, FalseRejectionRateOfConsistentMeasurementsIsTheGateProbability) {
  // Innovations drawn from N(0, S) give NIS ~ chi2(6); the 22.46 gate rejects 0.1 % of them.
  // 20000 draws: the binomial sigma of the rate is sqrt(1e-3 (1 - 1e-3) / 2e4) = 2.2e-4; the
  // bound is 4 sigma.
  IntegrityMonitor m(config_.integrity);
  geo::RelativePoseMeasurement z = z_;
  const geo::RelativePose h = filter_->predicted_measurement();
  const Mat6 S = filter_->evaluate(z).S;
  const Mat6 L = Eigen::LLT<Mat6>(S).matrixL();
  std::mt19937_64 rng(20091);
  std::normal_distribution<double> n01;
  const int n = 20000;
  int rejected = 0;
  for (int i = 0; i < n; ++i) {
    Vec6 v;
    for (int k = 0; k < 6; ++k) v[k] = n01(rng);
    z.pose = h.boxplus(L * v);
    if (!m.passes(filter_->evaluate(z).nis)) ++rejected;
  }
  EXPECT_NEAR(static_cast<double>(rejected) / n, 1e-3, 4.0 * 2.2e-4);
}

TEST_F(HealthFixture, ReacquiresAfterKRejectionsWithAnInflatedPrior) {
  IntegrityConfig c;
  c.reacquire_after = 3;
  c.reacquire_inflation = 4.0;
  IntegrityMonitor m(c);
  // NIS = 2 x the gate: refused while tracking; with the prior inflated 4x (R is a 1e-4
  // fraction of H P H^T here) its widened NIS is close to half the gate.
  const geo::RelativePoseMeasurement z = at_nis(2.0 * c.gate_nis, kDir);
  {
    const UpdateResult e = filter_->evaluate(z);
    const Mat6 wide = 4.0 * (e.S - z.R) + z.R;
    ASSERT_LT(e.innovation.dot(wide.ldlt().solve(e.innovation)), 0.6 * c.gate_nis);
  }
  // Far off: 400 x the gate, still 100 x the gate when widened; it must stay refused.
  const geo::RelativePoseMeasurement corrupt = at_nis(400.0 * c.gate_nis, kDir);
  const RelativeNavFilter plain = *filter_;  // a copy to compare the update's strength

  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(m.update(*filter_, z), UpdateHealth::kGated) << i;
    EXPECT_EQ(m.prior_inflation(), i < 2 ? 1.0 : 4.0);
  }
  ASSERT_TRUE(m.reacquiring());
  EXPECT_EQ(m.update(*filter_, corrupt), UpdateHealth::kGated);
  EXPECT_EQ(filter_->covariance(), plain.covariance());  // nothing inflated for a refusal

  UpdateResult r;
  EXPECT_EQ(m.update(*filter_, z, &r), UpdateHealth::kAccepted);
  EXPECT_TRUE(r.applied);
  EXPECT_EQ(m.counts().reacquired, 1);
  EXPECT_EQ(m.counts().reacquisitions, 1);
  EXPECT_EQ(m.counts().gated, 4);
  EXPECT_FALSE(m.reacquiring());
  EXPECT_EQ(m.prior_inflation(), 1.0);

  // The inflated prior weights the measurement more: the post-update residual to z is smaller
  // than after the same update from the uninflated prior.
  RelativeNavFilter normal = plain;
  ASSERT_TRUE(normal.update(z).applied);
  const double res_reacq = z.pose.boxminus(filter_->predicted_measurement()).head<3>().norm();
  const double res_plain = z.pose.boxminus(normal.predicted_measurement()).head<3>().norm();
  EXPECT_LT(res_reacq, res_plain);
}

// Issue 21 (the widened gate as lambda S instead of lambda (S - R) + R survived): while
// re-acquiring, the gate widens the prior part of S only - the measurement's own noise R is
// no less for the filter being lost. With R = H P H^T (= A) the three candidate matrices are
// multiples of one another, so the NIS through each follows from the NIS n through S = 2A
// exactly, whatever the innovation's direction: lambda (S - R) + R = 5A gives 2n/5 (lambda =
// 4), lambda S = 8A gives 2n/8, lambda (S - R) = 4A gives 2n/4. Against the 22.46 gate:
// n = 70 is refused (28; lambda S would admit it at 17.5) and n = 50 admitted (20; without
// its + R the gate would refuse it at 25).
TEST_F(HealthFixture, WidenedGateInflatesThePriorPartOfSOnly) {
  IntegrityConfig c;
  c.reacquire_after = 3;
  c.reacquire_inflation = 4.0;
  IntegrityMonitor m(c);
  for (int i = 0; i < 3; ++i) m.record(UpdateHealth::kNoTarget);
  ASSERT_TRUE(m.reacquiring());
  ASSERT_EQ(m.prior_inflation(), 4.0);
  z_.R = filter_->measurement_covariance_prior();
  z_.R = (0.5 * (z_.R + z_.R.transpose())).eval();
  const Mat24 P = filter_->covariance();
  UpdateResult r;
  EXPECT_EQ(m.update(*filter_, at_nis(70.0, kDir), &r), UpdateHealth::kGated);
  EXPECT_NEAR(r.nis, 70.0, 1e-6 * 70.0);
  EXPECT_EQ(filter_->covariance(), P);  // refused: nothing inflated, nothing applied
  ASSERT_EQ(m.prior_inflation(), 4.0);  // 4 rejections: still the first stage (until 2K)
  EXPECT_EQ(m.update(*filter_, at_nis(50.0, kDir), &r), UpdateHealth::kAccepted);
  EXPECT_TRUE(r.applied);
  EXPECT_EQ(m.counts().reacquired, 1);
}

TEST_F(HealthFixture, NonPositiveDefiniteInnovationCovarianceIsGated) {
  IntegrityMonitor m(config_.integrity);
  geo::RelativePoseMeasurement z = z_;
  z.pose = filter_->predicted_measurement();
  z.R = -1e6 * Mat6::Identity();  // S = H P H^T + R negative definite
  const Mat24 P = filter_->covariance();
  UpdateResult r;
  EXPECT_EQ(m.update(*filter_, z, &r), UpdateHealth::kGated);
  EXPECT_FALSE(r.applied);
  EXPECT_TRUE(std::isinf(r.nis));
  EXPECT_EQ(filter_->covariance(), P);
}

TEST_F(HealthFixture, InflateCovarianceScalesPAndNeverShrinks) {
  const Mat24 P = filter_->covariance();
  filter_->inflate_covariance(0.5);
  EXPECT_EQ(filter_->covariance(), P);
  filter_->inflate_covariance(9.0);
  EXPECT_EQ(filter_->covariance(), 9.0 * P);
}

TEST(FilterHealth, EnforceLeavesAWidelyScaledPdMatrixAlone) {
  // Variances 25 m^2 down to 1e-16 (rad/s)^2 with strong correlation: positive definite.
  Eigen::Matrix<double, 4, 4> P;
  const Eigen::Vector4d s(5.0, 0.1, 1e-4, 1e-8);
  Eigen::Matrix4d C;
  C << 1.0, 0.9, 0.2, 0.0, 0.9, 1.0, 0.1, 0.3, 0.2, 0.1, 1.0, -0.5, 0.0, 0.3, -0.5, 1.0;
  P = s.asDiagonal() * C * s.asDiagonal();
  P = (0.5 * (P + P.transpose())).eval();  // exactly symmetric (the products round apart)
  const Eigen::Matrix4d P0 = P;
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kOk);
  EXPECT_EQ(P, P0);
}

TEST(FilterHealth, EnforceSymmetrises) {
  Eigen::Matrix3d P = Eigen::Matrix3d::Identity();
  P(0, 1) = 0.2;
  P(1, 0) = 0.1;
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kOk);
  EXPECT_EQ(P(0, 1), P(1, 0));
  EXPECT_DOUBLE_EQ(P(0, 1), 0.15);
}

TEST(FilterHealth, EnforceRepairsANegativeEigenvalueWithASmallChange) {
  // Correlation 1 + 1e-9 between two states (round-off past the rank-deficient limit): the
  // eigenvalue -1e-9 of the correlation matrix is raised to the 1e-12 floor. The change in
  // P is of the size of that eigenvalue, relative to each variance.
  const Eigen::Vector3d s(3.0, 2e-7, 1.0);
  Eigen::Matrix3d C;
  C << 1.0, 1.0 + 1e-9, 0.0, 1.0 + 1e-9, 1.0, 0.0, 0.0, 0.0, 1.0;
  Eigen::Matrix3d P = s.asDiagonal() * C * s.asDiagonal();
  const Eigen::Matrix3d P0 = P;
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kRepaired);
  const Eigen::Matrix3d Cr = s.cwiseInverse().asDiagonal() * P * s.cwiseInverse().asDiagonal();
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Cr).eigenvalues().minCoeff(), 0.0);
  EXPECT_EQ(Eigen::LLT<Eigen::Matrix3d>(Cr).info(), Eigen::Success);
  const Eigen::Matrix3d rel =
      (s.cwiseInverse().asDiagonal() * (P - P0) * s.cwiseInverse().asDiagonal()).cwiseAbs();
  EXPECT_LT(rel.maxCoeff(), 2e-9);
  EXPECT_EQ(P, P.transpose());
}

TEST(FilterHealth, EnforceRepairsANegativeVariance) {
  Eigen::Matrix2d P;
  P << 4.0, 0.0, 0.0, -1e-18;
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kRepaired);
  EXPECT_GT(P(1, 1), 0.0);
  EXPECT_LT(P(1, 1), 1e-18);  // raised to 1e-12 of its own scale, not to P(0,0)'s
  EXPECT_DOUBLE_EQ(P(0, 0), 4.0);
}

TEST(FilterHealth, EnforceKeepsAnExactlyKnownState) {
  Eigen::Matrix3d P = Eigen::Vector3d(2.0, 0.0, 3.0).asDiagonal();
  P(0, 2) = P(2, 0) = 1.0;
  const Eigen::Matrix3d P0 = P;
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kOk);
  EXPECT_EQ(P, P0);
}

TEST(FilterHealth, EnforceReportsNonFinite) {
  Eigen::Matrix2d P = Eigen::Matrix2d::Identity();
  P(0, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(enforce_symmetric_pd(P), CovarianceCheck::kNonFinite);
}

TEST_F(HealthFixture, FilterCountsNoRepairsInNormalOperation) {
  // Tight updates every 0.5 s for 5 s: Joseph form keeps P PD without the repair.
  geo::RelativePoseMeasurement z = z_;
  const double dt = config_.imu.sample_interval_s;
  const int n = static_cast<int>(std::lround(5.0 / dt));
  for (int k = 1; k <= n; ++k) {
    filter_->propagate(dynamics::ideal_imu(*wing_, 1.0 + k * dt, dt));
    if (k % (n / 10) == 0) {
      z.pose = filter_->predicted_measurement();
      ASSERT_TRUE(filter_->update(z).applied);
    }
  }
  EXPECT_EQ(filter_->covariance_repairs(), 0);
  EXPECT_TRUE(filter_->covariance_finite());
}

}  // namespace
}  // namespace prenav::filter
