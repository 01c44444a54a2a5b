// The fits behind R and the sigma-point step, on exact synthetic curves.
#include <prenav/update/curve_fit.hpp>

#include <gtest/gtest.h>

#include <cmath>

namespace prenav::update {
namespace {

TEST(CurveFit, NegatedGaussianRecoversItsWidth) {
  // Exact samples of b - A exp(-a^2 / 2 s^2) at a thesis-like pattern (coarse +/-1, fine
  // +/-0.1, 0.2); the log grid has 240 steps over 0.01..50, i.e. 3.6% per step, so s comes
  // back within half a step.
  const double b = 900, A = 600, s = 0.7;
  std::vector<double> a{-1.0, -0.2, -0.1, 0.0, 0.1, 0.2, 1.0, 2.0}, c;
  for (double x : a) c.push_back(b - A * std::exp(-0.5 * x * x / (s * s)));
  const NegatedGaussian g = fit_negated_gaussian(a, c, 0.0, 0.01, 50.0);
  ASSERT_TRUE(g.ok);
  EXPECT_NEAR(g.s, s, 0.02 * s);
  EXPECT_NEAR(g.A, A, 0.05 * A);
}

TEST(CurveFit, NegatedGaussianNeedsThreeAbscissae) {
  EXPECT_FALSE(fit_negated_gaussian({0.0, 0.1, 0.1}, {1.0, 2.0, 2.0}, 0.0, 0.01, 10.0).ok);
}

TEST(CurveFit, ParabolaIsExactOnAParabola) {
  std::vector<double> a{-1.0, -0.3, 0.0, 0.4, 1.1}, c;
  for (double x : a) c.push_back(5.0 + 0.5 * 8.0 * (x - 0.25) * (x - 0.25));
  const Parabola p = fit_parabola(a, c, 0.0);
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.k, 8.0, 1e-9);
  EXPECT_NEAR(p.vertex(0.0), 0.25, 1e-9);
}

}  // namespace
}  // namespace prenav::update
