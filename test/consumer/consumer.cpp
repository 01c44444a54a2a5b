// A C++ program outside the project: replays a dataset through the installed prenav's C++ API
// (nav::RelativeNavigator) and prints the solution after every frame, as consumer.c does.
//   consumer_cpp DATASET NAVIGATOR.yaml OUT.txt
#include <prenav/io/data_paths.hpp>
#include <prenav/io/dataset.hpp>
#include <prenav/nav/navigator.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: consumer_cpp DATASET NAVIGATOR.yaml OUT.txt\n");
    return 2;
  }
  try {
    const prenav::io::Dataset d = prenav::io::load_dataset(argv[1]);
    // Presets as the installed library finds them: $PRENAV_CONFIG_DIR, then beside itself.
    const prenav::nav::NavigatorConfig config =
        prenav::nav::read_navigator_config(argv[2], prenav::io::config_dirs());
    prenav::nav::RelativeNavigator nav(
        config, d.initial->x, d.initial->P0 ? *d.initial->P0 : config.filter.initial_covariance());
    std::FILE* out = std::fopen(argv[3], "w");
    if (out == nullptr) return 1;
    std::int64_t previous = d.initial->t_ns;
    std::size_t next_image = 0;
    int accepted = 0;
    for (const prenav::io::ImuRecord& r : d.imu_records) {
      if (r.t_ns <= previous) continue;
      nav.feed_imu(prenav::io::imu_sample_of(r, previous));
      previous = r.t_ns;
      for (; next_image < d.images.size() && d.images[next_image].t_ns <= r.t_ns; ++next_image) {
        const prenav::io::ImageRecord& image = d.images[next_image];
        prenav::io::DataIssue issue;
        const cv::Mat frame = prenav::io::read_image(image, "cam0/data.csv", cv::Size(), &issue);
        prenav::nav::FrameOutcome outcome = prenav::nav::FrameOutcome::kNone;
        if (!frame.empty()) outcome = nav.feed_frame(prenav::io::to_s(image.t_ns), frame).outcome;
        const prenav::nav::Solution s = nav.solution(prenav::nav::CovarianceAt::kNow);
        std::fprintf(out, "%.17g %s", s.t_s, prenav::nav::outcome_name(outcome));
        for (int k = 0; k < 3; ++k) std::fprintf(out, " %.17g", s.relative.p_LW_W_m(k));
        for (int k = 0; k < 6; ++k) std::fprintf(out, " %.17g", s.relative.cov_W(k, k));
        std::fprintf(out, "\n");
        accepted += outcome == prenav::nav::FrameOutcome::kAccepted;
      }
    }
    std::fclose(out);
    std::printf("consumer_cpp: %d frames accepted\n", accepted);
    return accepted > 0 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer_cpp: %s\n", e.what());
    return 1;
  }
}
