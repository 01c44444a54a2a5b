#pragma once
// A progress bar with run count, elapsed time and ETA on stderr, drawn only when stderr is a
// terminal (isatty), so logs and CI output stay clean.
#include <chrono>
#include <string>

namespace prenav::sim {

class ProgressBar {
 public:
  /// `enabled` defaults to isatty(STDERR_FILENO).
  explicit ProgressBar(int total, std::string label = "runs");
  ProgressBar(int total, std::string label, bool enabled);
  /// One more item done; redraws.
  void tick();
  /// Ends the line (idempotent).
  void finish();
  bool enabled() const { return enabled_; }
  int done() const { return done_; }
  /// The bar text for `done` of `total` after `elapsed_s` ("[####....] 3/30 runs 0:12 ETA 1:48").
  static std::string text(int done, int total, double elapsed_s, const std::string& label,
                          int width = 30);

 private:
  int total_;
  int done_ = 0;
  std::string label_;
  bool enabled_;
  bool finished_ = false;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

}  // namespace prenav::sim
