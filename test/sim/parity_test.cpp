// The simulator on the navigator (issue 13) reproduces the simulator before it bit for bit:
// test/data/golden/precontact_nav_run_0000.csv is run 0 of the shipped precontact_nav as
// prenav_sim wrote it at commit afc93f4 (that scenario and model sidecar are frozen beside it),
// before the navigator existed (its own loop of filter, monitor, frame history and image update).
// Every number of every row must come out the same but the measured latency.
//
// Bit for bit holds where the renderer (llvmpipe's JIT) and OpenCV's dispatched kernels give
// the bits they gave on the machine the file was made on (an x86-64 with AVX-512). A
// fingerprint of those primitives - one rendered tile, blurred and area-resized - tells: on a
// machine where it differs the comparison proves nothing about the refactor and is skipped,
// saying so.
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
constexpr std::uint64_t kGoldenMachineFingerprint = 0x8e745c0628a5392eULL;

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
  return vision::frame_hash(tile) ^ (vision::frame_hash(small) * 31u);
}

bool same_double(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0 || (std::isnan(a) && std::isnan(b));
}

TEST(SimParity, RunZeroOfPrecontactNavIsTheSimulatorsBeforeTheNavigatorBitForBit) {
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
  for (std::size_t k = 0; k < run.samples.size(); ++k) {
    const eval::RunSample& a = run.samples[k];
    const eval::RunSample& b = golden.samples[k];
    const std::string where = "row " + std::to_string(k);
    EXPECT_TRUE(same_double(a.t_s, b.t_s)) << where;
    for (int i = 0; i < 3; ++i) {
      EXPECT_TRUE(same_double(a.est_p_W_m(i), b.est_p_W_m(i))) << where << " est " << i;
      EXPECT_TRUE(same_double(a.truth_p_W_m(i), b.truth_p_W_m(i))) << where << " truth " << i;
      EXPECT_TRUE(same_double(a.est_rpy_deg(i), b.est_rpy_deg(i))) << where << " rpy " << i;
      EXPECT_TRUE(same_double(a.err_p_W_m(i), b.err_p_W_m(i))) << where << " err " << i;
      EXPECT_TRUE(same_double(a.sigma_p_W_m(i), b.sigma_p_W_m(i))) << where << " sigma " << i;
      EXPECT_TRUE(same_double(a.err_att_W_deg(i), b.err_att_W_deg(i))) << where << " att " << i;
      EXPECT_TRUE(same_double(a.sigma_att_W_deg(i), b.sigma_att_W_deg(i))) << where;
      EXPECT_TRUE(same_double(a.res_p_n_m(i), b.res_p_n_m(i))) << where;
      EXPECT_TRUE(same_double(a.res_rpy_deg(i), b.res_rpy_deg(i))) << where;
    }
    EXPECT_TRUE(same_double(a.nees, b.nees)) << where;
    EXPECT_TRUE(same_double(a.nis, b.nis)) << where;
    EXPECT_EQ(a.status, b.status) << where;
    EXPECT_EQ(a.fault, b.fault) << where;
  }
}

}  // namespace
}  // namespace prenav::sim
