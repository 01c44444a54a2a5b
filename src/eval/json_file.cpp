#include <prenav/eval/summary.hpp>
#include <prenav/io/atomic_file.hpp>

#include <fstream>
#include <stdexcept>

namespace prenav::eval {

using nlohmann::json;

void write_json(const std::string& path, const json& j) {
  std::string text;
  try {
    text = j.dump(2) + "\n";
  } catch (const json::exception& e) {
    throw std::runtime_error("cannot write " + path + ": " + e.what());
  }
  io::write_file_atomically(path, text);
}

json read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read " + path);
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

}  // namespace prenav::eval
