// The simulator against a recorded run: test/data/golden/precontact_nav_run_0000.csv is run 0
// of precontact_nav as it shipped at commit afc93f4 (that scenario and model sidecar are
// frozen beside it). The file was first written by prenav_sim at afc93f4, before the
// navigator existed (its own loop of filter, monitor, frame history and image update), and
// the simulator on the navigator reproduced it to rounding (issue 13; CI at stop 17). It was
// re-recorded once since, by this tree, when the Gauss-Newton search's R began to add the
// residual's variance to its floor instead of taking the larger (issue 16: estimates moved by
// up to 3.3 mm, the same statuses). Every status of every row must come out the same, every
// number the same to rounding: any other change of the pipeline's arithmetic fails here.
//
// The image search turns one pixel rounded the other way into a step of its pattern, so the
// comparison needs the arithmetic the golden machine (an x86-64 with AVX-512, GCC 12, Release)
// did: the renderer (llvmpipe's JIT), OpenCV's dispatched kernels, filters and reductions,
// glibc's libm, and the compiler and its flags. A fingerprint of those tells; where it differs
// the comparison proves nothing about the refactor and is skipped, saying so (with OpenCV's
// SIMD dispatch off numbers moved by up to 5 mm; under clang -O1 they agreed for 56 s and
// drifted 1.7 mm apart by 59 s). Where it matches, the numbers must agree to rounding: with the
// non-FMA libm (GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F, not fingerprinted at the
// time) the largest difference of any number was 3e-10 m (NEES 8e-8); the tolerances below are
// those times 1e3, far below any change of behaviour (the search's own steps are 1e-4 m and
// above). Bit-for-bit agreement is recorded as a test property.
#include <prenav/eval/run_log.hpp>
#include <prenav/render/batch_renderer.hpp>
#include <prenav/render/model.hpp>
#include <prenav/sim/monte_carlo.hpp>
#include <prenav/sim/scenario.hpp>
#include <prenav/vision/frame_history.hpp>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <string>

namespace prenav::sim {
namespace {

// The fingerprint on the machine that made the golden file (see below).
constexpr std::uint64_t kGoldenMachineFingerprint = 0xbbb36872805246b5ULL;

std::uint64_t primitives_fingerprint(const Scenario& s) {
  render::RendererConfig rc = s.image.renderer;
  rc.max_tiles = 1;
  render::BatchRenderer r(rc, render::load_model(s.image.model_path));
  geo::RelativePose pose;
  pose.s_c = geo::Vec3(0.5, 3.0, 55.0);
  pose.C_L_c << 0.0, 1.0, 0.0, -0.47, 0.0, 0.88, 0.88, 0.0, 0.47;
  pose.C_L_c = geo::orthonormalize(pose.C_L_c);
  cv::Mat tile = r.render({pose}).tile(0).clone(), blurred, small;
  tile.convertTo(blurred, CV_32F);
  cv::GaussianBlur(blurred, blurred, cv::Size(), 1.0, 1.0);
  cv::resize(blurred, small, cv::Size(tile.cols / 4, tile.rows / 4), 0, 0, cv::INTER_AREA);
  // Reductions: their SIMD width sets the order of the sums.
  cv::Scalar mean;
  cv::Scalar stddev;
  cv::meanStdDev(blurred, mean, stddev);
  const double sums[] = {mean[0], stddev[0], blurred.dot(blurred), cv::norm(blurred),
                         cv::sum(small)[0]};
  std::uint64_t h = vision::frame_hash(tile) ^ (vision::frame_hash(small) * 31u);
  const auto mix = [&h](double v) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    h = h * 1099511628211ULL ^ bits;
  };
  for (double v : sums) mix(v);
  // libm: glibc picks FMA or plain variants by the CPU; their last bits differ.
  volatile double step = 0.0137;  // volatile: computed at run time, not folded
  for (int i = 0; i < 512; ++i) {
    const double x = step * i;
    mix(std::sin(x + 0.3) + std::cos(3.0 * x) + std::exp(-0.1 * x) + std::log1p(x) +
        std::atan2(x, 1.7) + std::pow(1.0001, x * 100.0) + std::sqrt(x));
  }
  // The compiler and its flags: another compiler or optimisation level rounds differently,
  // and the search turns that into millimetres within a minute (measured under clang -O1 with
  // the sanitizers: equal to 1e-7 for 56 s, 1.7 mm apart at 59 s).
  for (const char c : std::string(__VERSION__)) h = h * 131u + static_cast<unsigned char>(c);
#if defined(__OPTIMIZE__)
  h = h * 131u + 1u;
#endif
#if defined(__SANITIZE_ADDRESS__)
  h = h * 131u + 2u;
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
  h = h * 131u + 3u;
#endif
#endif
  return h;
}

bool same_double(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

// a and b the same to rounding: both NaN, or within abs_tol + rel_tol |b| (see the top).
::testing::AssertionResult close(double a, double b, double abs_tol, double rel_tol,
                                 const std::string& what) {
  if ((std::isnan(a) && std::isnan(b)) || std::abs(a - b) <= abs_tol + rel_tol * std::abs(b)) {
    return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << what << ": " << a << " here, " << b << " golden";
}
constexpr double kTolM = 1e-7;    // position, residual, sigma [m]
constexpr double kTolDeg = 1e-7;  // attitude [deg]
constexpr double kRelTol = 1e-7;  // NEES, NIS, and every number relative to its size

TEST(SimParity, RunZeroOfPrecontactNavIsTheRecordedRun) {
  const Scenario s =
      read_scenario(std::string(PRENAV_SOURCE_DIR) + "/test/data/golden/precontact_nav.yaml",
                    {std::string(PRENAV_SOURCE_DIR) + "/config"});
  const std::uint64_t fp = primitives_fingerprint(s);
  RecordProperty("primitives_fingerprint", std::to_string(fp));
  if (fp != kGoldenMachineFingerprint) {
    GTEST_SKIP() << "the renderer and OpenCV give other bits on this machine (fingerprint "
                 << std::hex << fp << ", golden machine " << kGoldenMachineFingerprint
                 << "): a bit-for-bit comparison with the golden run proves nothing here";
  }
  const eval::RunResult golden = eval::read_run_csv(
      std::string(PRENAV_SOURCE_DIR) + "/test/data/golden/precontact_nav_run_0000.csv");
  const eval::RunResult run = MonteCarlo(s).run(0);
  EXPECT_EQ(run.run_seed, golden.run_seed);
  ASSERT_EQ(run.samples.size(), golden.samples.size());
  std::size_t bit_exact = 0;
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    const eval::RunSample& a = run.samples[k];
    const eval::RunSample& b = golden.samples[k];
    const std::string at = "row " + std::to_string(k) + " ";
    bool exact =
        same_double(a.t_s, b.t_s) && same_double(a.nees, b.nees) && same_double(a.nis, b.nis);
    EXPECT_TRUE(same_double(a.t_s, b.t_s)) << at << "t";
    for (int i = 0; i < 3; ++i) {
      const std::string ax = "[" + std::to_string(i) + "]";
      // Truth does not go through the estimator: bit for bit on any machine with this libm.
      EXPECT_TRUE(close(a.truth_p_W_m(i), b.truth_p_W_m(i), kTolM, kRelTol, at + "truth" + ax));
      EXPECT_TRUE(close(a.est_p_W_m(i), b.est_p_W_m(i), kTolM, kRelTol, at + "est" + ax));
      EXPECT_TRUE(close(a.est_rpy_deg(i), b.est_rpy_deg(i), kTolDeg, kRelTol, at + "rpy" + ax));
      EXPECT_TRUE(close(a.err_p_W_m(i), b.err_p_W_m(i), kTolM, kRelTol, at + "err" + ax));
      EXPECT_TRUE(close(a.sigma_p_W_m(i), b.sigma_p_W_m(i), kTolM, kRelTol, at + "sigma" + ax));
      EXPECT_TRUE(
          close(a.err_att_W_deg(i), b.err_att_W_deg(i), kTolDeg, kRelTol, at + "att err" + ax));
      EXPECT_TRUE(close(a.sigma_att_W_deg(i), b.sigma_att_W_deg(i), kTolDeg, kRelTol,
                        at + "att sigma" + ax));
      EXPECT_TRUE(close(a.res_p_n_m(i), b.res_p_n_m(i), kTolM, kRelTol, at + "res" + ax));
      EXPECT_TRUE(close(a.res_rpy_deg(i), b.res_rpy_deg(i), kTolDeg, kRelTol, at + "res rpy" + ax));
      exact = exact && same_double(a.est_p_W_m(i), b.est_p_W_m(i)) &&
              same_double(a.sigma_p_W_m(i), b.sigma_p_W_m(i)) &&
              same_double(a.est_rpy_deg(i), b.est_rpy_deg(i)) &&
              same_double(a.sigma_att_W_deg(i), b.sigma_att_W_deg(i));
    }
    EXPECT_TRUE(close(a.nees, b.nees, 0.0, kRelTol, at + "NEES"));
    EXPECT_TRUE(close(a.nis, b.nis, 0.0, kRelTol, at + "NIS"));
    EXPECT_EQ(a.status, b.status) << at;
    EXPECT_EQ(a.fault, b.fault) << at;
    if (exact) ++bit_exact;
  }
  RecordProperty("bit_exact_rows",
                 std::to_string(bit_exact) + " of " + std::to_string(run.samples.size()));
}

}  // namespace
}  // namespace prenav::sim
