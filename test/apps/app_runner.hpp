#pragma once
// The app tests run the built apps as a user does: a command line, its exit status and
// everything it printed.
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/wait.h>
#include <system_error>
#include <unistd.h>
#include <vector>

namespace prenav::testing {

struct AppResult {
  int status = -1;  // the exit status; -1 when the app did not exit normally (a signal)
  std::string output;
};

/// A work folder of this process under the build's test_output: ctest runs the tests of one
/// file in parallel processes, so each needs its own.
inline std::filesystem::path app_work_dir(const std::string& name) {
  return std::filesystem::path(PRENAV_BINARY_DIR) / "test_output" /
         (name + "_" + std::to_string(::getpid()));
}

/// Run build/apps/`app` with `args` (a shell word list), stdout and stderr into
/// work/output.txt, and return its status and that output.
inline AppResult run_app(const std::string& app, const std::string& args,
                         const std::filesystem::path& work) {
  std::filesystem::create_directories(work);
  const std::filesystem::path log = work / "output.txt";
  const std::string cmd = (std::filesystem::path(PRENAV_BINARY_DIR) / "apps" / app).string() + " " +
                          args + " > " + log.string() + " 2>&1";
  const int raw = std::system(cmd.c_str());
  std::ifstream f(log);
  return AppResult{WIFEXITED(raw) ? WEXITSTATUS(raw) : -1,
                   std::string(std::istreambuf_iterator<char>(f), {})};
}

/// Every file under `dir` whose name holds ".tmp." (an io::AtomicFile temporary left behind).
inline std::vector<std::string> temporaries(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (std::filesystem::recursive_directory_iterator it(dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->path().filename().string().find(".tmp.") != std::string::npos) {
      found.push_back(it->path().string());
    }
  }
  return found;
}

}  // namespace prenav::testing
