#include <prenav/io/config.hpp>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace prenav::io {

namespace {

std::string locate(const std::string& file, int line, const std::string& key) {
  const std::string at = line > 0 ? fmt::format("{}:{}", file, line) : file;
  return key.empty() ? at : fmt::format("{}: {}", at, key);
}

// No config of ours nests this deep; a YAML alias that contains itself (a: &x [*x]) makes
// the document a cycle, which a recursive walk would follow until the stack overflows (found
// by fuzz_config).
constexpr int kMaxDepth = 64;

// The index of the first byte of s that is not part of well-formed UTF-8 (RFC 3629: no
// overlong forms, no surrogates, nothing above U+10FFFF), or npos. YAML is UTF-8 text and
// every string we read may end up in a JSON file, whose writer refuses anything else.
std::size_t invalid_utf8_at(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  std::size_t i = 0;
  while (i < n) {
    const unsigned c = b[i];
    std::size_t len = 0;
    unsigned lo = 0x80;
    unsigned hi = 0xBF;
    if (c < 0x80) {
      ++i;
      continue;
    }
    if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;  // overlong
      if (c == 0xED) hi = 0x9F;  // surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;  // overlong
      if (c == 0xF4) hi = 0x8F;  // above U+10FFFF
    } else {
      return i;
    }
    if (i + len > n) return i;
    for (std::size_t k = 1; k < len; ++k) {
      const unsigned t = b[i + k];
      if (t < (k == 1 ? lo : 0x80u) || t > (k == 1 ? hi : 0xBFu)) return i;
    }
    i += len;
  }
  return std::string::npos;
}

void check_utf8(const YAML::Node& scalar, const std::string& file, const std::string& path) {
  const std::string& s = scalar.Scalar();
  const std::size_t at = invalid_utf8_at(s);
  if (at != std::string::npos) {
    throw ConfigError(
        file, scalar.Mark().line + 1, path,
        fmt::format("not UTF-8 text (byte 0x{:02X} at character {} of the value); "
                    "save the file as UTF-8",
                    static_cast<unsigned>(static_cast<unsigned char>(s[at])), at + 1));
  }
}

// Every mapping key must be a plain word and appear once: the getters look keys up by name,
// so a sequence used as a key or a repeated key would otherwise be silently unreachable.
void check_keys(const YAML::Node& node, const std::string& file, const std::string& path,
                int depth = 0) {
  if (depth > kMaxDepth) {
    throw ConfigError(file, node.Mark().line + 1, path,
                      fmt::format("nested deeper than {} levels (a recursive alias?)", kMaxDepth));
  }
  if (node.IsSequence()) {
    for (const auto& item : node) {
      check_keys(item, file, path, depth + 1);
    }
    return;
  }
  if (node.IsScalar()) {
    check_utf8(node, file, path);
    return;
  }
  if (!node.IsMap()) {
    return;
  }
  std::set<std::string> seen;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {
      throw ConfigError(file, kv.first.Mark().line + 1, path, "a key must be a plain word");
    }
    const std::string key = kv.first.Scalar();
    const std::string key_path = path.empty() ? key : path + "." + key;
    check_utf8(kv.first, file, key_path);
    if (!seen.insert(key).second) {
      throw ConfigError(file, kv.first.Mark().line + 1, key_path, "duplicate key");
    }
    check_keys(kv.second, file, key_path, depth + 1);
  }
}

}  // namespace

ConfigError::ConfigError(std::string file, int line, std::string key, const std::string& what)
    : std::runtime_error(fmt::format("{}: {}", locate(file, line, key), what)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)) {}

ConfigNode::ConfigNode(std::string file, std::string path, const YAML::Node& node)
    : file_(std::move(file)),
      path_(std::move(path)),
      node_(std::make_unique<YAML::Node>(node)),
      used_(std::make_shared<std::set<std::string>>()),
      known_(std::make_shared<std::set<std::string>>()) {}

ConfigNode::ConfigNode(const ConfigNode& other)
    : file_(other.file_),
      path_(other.path_),
      node_(std::make_unique<YAML::Node>(*other.node_)),
      used_(other.used_),
      known_(other.known_) {}

ConfigNode& ConfigNode::operator=(const ConfigNode& other) {
  if (this != &other) {
    file_ = other.file_;
    path_ = other.path_;
    node_ = std::make_unique<YAML::Node>(*other.node_);
    used_ = other.used_;
    known_ = other.known_;
  }
  return *this;
}

ConfigNode::~ConfigNode() = default;

ConfigNode ConfigNode::load_string(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(name, e.mark.line + 1, "", fmt::format("YAML syntax error: {}", e.msg));
  }
  if (root.IsNull()) {
    root = YAML::Node(YAML::NodeType::Map);
  }
  if (!root.IsMap()) {
    throw ConfigError(name, root.Mark().line + 1, "", "the top level must be a mapping of keys");
  }
  check_keys(root, name, "");
  return {name, "", root};
}

ConfigNode ConfigNode::load_file(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, 0, "", "is a directory, not a YAML file");
  }
  std::ifstream in(path);
  if (!in) {
    throw ConfigError(path, 0, "", "cannot open the file");
  }
  std::stringstream text;
  text << in.rdbuf();
  return load_string(text.str(), path);
}

int ConfigNode::line() const { return node_->Mark().line + 1; }

std::string ConfigNode::key_path(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

int ConfigNode::line_of(const std::string& key) const {
  // yaml-cpp marks values; the key's own line is the value's line for block mappings with
  // scalar values and the line after it for nested blocks, so search the keys directly.
  for (const auto& kv : *node_) {
    if (kv.first.as<std::string>() == key) {
      return kv.first.Mark().line + 1;
    }
  }
  return line();
}

bool ConfigNode::has(const std::string& key) const {
  // A key a reader asks about is a valid name: finish() may suggest it for a misspelling.
  known_->insert(key);
  for (const auto& kv : *node_) {
    if (kv.first.IsScalar() && kv.first.as<std::string>() == key) {
      return true;
    }
  }
  return false;
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  for (const auto& kv : *node_) {
    out.push_back(kv.first.as<std::string>());
  }
  return out;
}

void ConfigNode::fail(const std::string& key, const std::string& message) const {
  throw ConfigError(file_, key.empty() ? line() : line_of(key), key_path(key), message);
}

YAML::Node ConfigNode::value(const std::string& key) const {
  used_->insert(key);
  if (!has(key)) {
    throw ConfigError(file_, line(), key_path(key), "missing required key");
  }
  return (*node_)[key];
}

ConfigNode ConfigNode::child(const std::string& key) const {
  const YAML::Node v = value(key);
  if (!v.IsMap()) {
    fail(key, "expected a mapping of keys");
  }
  return {file_, key_path(key), v};
}

namespace {

template <typename T>
T scalar_as(const ConfigNode& self, const YAML::Node& v, const std::string& key,
            const char* type_name) {
  if (!v.IsScalar()) {
    self.fail(key, fmt::format("expected {}, got a {}", type_name,
                               v.IsMap() ? "mapping" : (v.IsSequence() ? "sequence" : "null")));
  }
  try {
    return v.as<T>();
  } catch (const YAML::Exception&) {
    self.fail(key, fmt::format("expected {}, got '{}'", type_name, v.Scalar()));
  }
}

}  // namespace

double ConfigNode::get_double(const std::string& key) const {
  const double x = scalar_as<double>(*this, value(key), key, "a number");
  if (!std::isfinite(x)) {
    fail(key, "must be a finite number");
  }
  return x;
}

int ConfigNode::get_int(const std::string& key) const {
  return scalar_as<int>(*this, value(key), key, "an integer");
}

bool ConfigNode::get_bool(const std::string& key) const {
  return scalar_as<bool>(*this, value(key), key, "true or false");
}

std::string ConfigNode::get_string(const std::string& key) const {
  return scalar_as<std::string>(*this, value(key), key, "a string");
}

double ConfigNode::get_double_or(const std::string& key, double fallback) const {
  used_->insert(key);
  return has(key) ? get_double(key) : fallback;
}

int ConfigNode::get_int_or(const std::string& key, int fallback) const {
  used_->insert(key);
  return has(key) ? get_int(key) : fallback;
}

bool ConfigNode::get_bool_or(const std::string& key, bool fallback) const {
  used_->insert(key);
  return has(key) ? get_bool(key) : fallback;
}

std::string ConfigNode::get_string_or(const std::string& key, const std::string& fallback) const {
  used_->insert(key);
  return has(key) ? get_string(key) : fallback;
}

double ConfigNode::get_nonnegative(const std::string& key) const {
  const double x = get_double(key);
  if (x < 0.0) {
    fail(key, fmt::format("must be >= 0, got {}", x));
  }
  return x;
}

double ConfigNode::get_positive(const std::string& key) const {
  const double x = get_double(key);
  if (x <= 0.0) {
    fail(key, fmt::format("must be > 0, got {}", x));
  }
  return x;
}

double ConfigNode::get_in_range(const std::string& key, double lo, double hi) const {
  const double x = get_double(key);
  if (x < lo || x > hi) {
    fail(key, fmt::format("must be in [{}, {}], got {}", lo, hi, x));
  }
  return x;
}

int ConfigNode::get_int_in_range(const std::string& key, int lo, int hi) const {
  const int x = get_int(key);
  if (x < lo || x > hi) {
    fail(key, fmt::format("must be an integer in [{}, {}], got {}", lo, hi, x));
  }
  return x;
}

double ConfigNode::get_nonnegative_or(const std::string& key, double fallback) const {
  used_->insert(key);
  return has(key) ? get_nonnegative(key) : fallback;
}

double ConfigNode::get_positive_or(const std::string& key, double fallback) const {
  used_->insert(key);
  return has(key) ? get_positive(key) : fallback;
}

double ConfigNode::get_in_range_or(const std::string& key, double lo, double hi,
                                   double fallback) const {
  used_->insert(key);
  return has(key) ? get_in_range(key, lo, hi) : fallback;
}

int ConfigNode::get_int_in_range_or(const std::string& key, int lo, int hi, int fallback) const {
  used_->insert(key);
  return has(key) ? get_int_in_range(key, lo, hi) : fallback;
}

std::string ConfigNode::get_choice(const std::string& key,
                                   const std::vector<std::string>& choices) const {
  std::string s = get_string(key);
  if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
    fail(key, fmt::format("must be one of {}, got '{}'", fmt::join(choices, ", "), s));
  }
  return s;
}

std::string ConfigNode::get_choice_or(const std::string& key,
                                      const std::vector<std::string>& choices,
                                      const std::string& fallback) const {
  used_->insert(key);
  return has(key) ? get_choice(key, choices) : fallback;
}

Eigen::VectorXd ConfigNode::get_vector(const std::string& key, int n) const {
  const YAML::Node v = value(key);
  if (!v.IsSequence() || static_cast<int>(v.size()) != n) {
    fail(key, fmt::format("expected a sequence of {} numbers", n));
  }
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) {
    try {
      out[i] = v[i].as<double>();
    } catch (const YAML::Exception&) {
      fail(key, fmt::format("element {} is not a number", i));
    }
    if (!std::isfinite(out[i])) {
      fail(key, fmt::format("element {} must be finite", i));
    }
  }
  return out;
}

Eigen::VectorXd ConfigNode::get_vector(const std::string& key) const {
  const YAML::Node v = value(key);
  if (!v.IsSequence() || v.size() == 0) fail(key, "expected a sequence of numbers");
  return get_vector(key, static_cast<int>(v.size()));
}

Eigen::Vector3d ConfigNode::get_vec3(const std::string& key) const { return get_vector(key, 3); }

std::vector<std::string> ConfigNode::get_string_list(const std::string& key) const {
  const YAML::Node v = value(key);
  if (!v.IsSequence()) fail(key, "expected a sequence of words ([a, b])");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!v[i].IsScalar()) fail(key, fmt::format("element {} is not a word", i));
    out.push_back(v[i].Scalar());
    if (out.back().empty()) fail(key, fmt::format("element {} is empty", i));
  }
  return out;
}

Eigen::VectorXd ConfigNode::get_vector_or(const std::string& key, int n,
                                          const Eigen::VectorXd& fallback) const {
  used_->insert(key);
  return has(key) ? get_vector(key, n) : fallback;
}

Eigen::Vector3d ConfigNode::get_vec3_or(const std::string& key,
                                        const Eigen::Vector3d& fallback) const {
  used_->insert(key);
  return has(key) ? get_vec3(key) : fallback;
}

void ConfigNode::finish() const {
  const std::vector<std::string> all = keys();
  for (const std::string& k : all) {
    if (used_->count(k) != 0) {
      continue;
    }
    std::string best;
    int best_d = 1 << 30;
    for (const auto* names : {used_.get(), known_.get()}) {
      for (const std::string& u : *names) {
        const int d = edit_distance(k, u);
        if (d < best_d) {
          best_d = d;
          best = u;
        }
      }
    }
    std::string msg = "unknown key";
    if (!best.empty() && best_d <= std::max<int>(3, static_cast<int>(k.size()) / 3)) {
      msg += fmt::format(" (did you mean '{}'?)", best);
    }
    fail(k, msg);
  }
}

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> prev(b.size() + 1);
  std::vector<int> cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) {
    prev[j] = static_cast<int>(j);
  }
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const int sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace prenav::io
