#include <prenav/sim/progress.hpp>

#include <cmath>
#include <cstdio>
#include <unistd.h>

namespace prenav::sim {

namespace {
std::string clock_text(double s) {
  const long t = std::lround(std::max(0.0, s));
  char buf[32];
  if (t >= 3600) {
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  }
  return buf;
}
}  // namespace

ProgressBar::ProgressBar(int total, std::string label)
    : ProgressBar(total, std::move(label), isatty(STDERR_FILENO) != 0) {}

ProgressBar::ProgressBar(int total, std::string label, bool enabled)
    : total_(total), label_(std::move(label)), enabled_(enabled) {
  if (enabled_) std::fprintf(stderr, "\r%s", text(0, total_, 0.0, label_).c_str());
}

std::string ProgressBar::text(int done, int total, double elapsed_s, const std::string& label,
                              int width) {
  const double frac = total > 0 ? static_cast<double>(done) / total : 1.0;
  const int filled = static_cast<int>(std::floor(frac * width + 1e-9));
  std::string bar = "[" + std::string(static_cast<std::size_t>(filled), '#') +
                    std::string(static_cast<std::size_t>(width - filled), '.') + "] ";
  bar += std::to_string(done) + "/" + std::to_string(total) + " " + label + "  " +
         clock_text(elapsed_s);
  if (done > 0 && done < total) {
    bar += "  ETA " + clock_text(elapsed_s / done * (total - done));
  }
  return bar;
}

void ProgressBar::tick() {
  ++done_;
  if (!enabled_) return;
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "\r%s\033[K", text(done_, total_, elapsed, label_).c_str());
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (enabled_ && !finished_) std::fprintf(stderr, "\n");
  finished_ = true;
}

}  // namespace prenav::sim
