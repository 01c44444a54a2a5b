#pragma once
// Validated reading of YAML configuration. Every error names the file, the line and the key
// path ("config/imu/hg1700.yaml:4: gyro_bias_sigma_deg_per_hr: must be >= 0, got -1") so a
// user can fix the file without reading code. Readers record which keys they took; finish()
// refuses any key nobody took, suggesting the nearest valid one (a typo must never be
// silently ignored in a navigation config).
#include <prenav/io/enum_names.hpp>

#include <Eigen/Core>

#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace prenav::io {

/// A configuration error: where it is (file, 1-based line, key path) and what is wrong.
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, int line, std::string key, const std::string& what);
  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

/// A mapping node of a YAML document, with its file name and key path for error messages.
class ConfigNode {
 public:
  /// Parse a file; a syntax error or a top level that is not a mapping is a ConfigError.
  static ConfigNode load_file(const std::string& path);
  /// Parse text (tests, fuzzing); `name` stands in for the file name in messages.
  static ConfigNode load_string(const std::string& text, const std::string& name);

  ConfigNode(const ConfigNode&);
  ConfigNode& operator=(const ConfigNode&);
  ~ConfigNode();

  const std::string& file() const { return file_; }
  /// Dotted path of this node from the document root ("" for the root).
  const std::string& path() const { return path_; }
  /// 1-based line of this node in its file.
  int line() const;

  bool has(const std::string& key) const;
  /// The keys of this mapping, in file order.
  std::vector<std::string> keys() const;

  /// A required child mapping.
  ConfigNode child(const std::string& key) const;
  /// Required scalars. Wrong type or missing key -> ConfigError.
  double get_double(const std::string& key) const;
  int get_int(const std::string& key) const;
  bool get_bool(const std::string& key) const;
  std::string get_string(const std::string& key) const;
  /// Optional scalars: the fallback when the key is absent, an error when it is malformed.
  double get_double_or(const std::string& key, double fallback) const;
  int get_int_or(const std::string& key, int fallback) const;
  bool get_bool_or(const std::string& key, bool fallback) const;
  std::string get_string_or(const std::string& key, const std::string& fallback) const;

  /// Range-checked numbers (finite, and inside the stated bounds).
  double get_nonnegative(const std::string& key) const;
  double get_positive(const std::string& key) const;
  double get_in_range(const std::string& key, double lo, double hi) const;
  /// An integer in [lo, hi]; a fractional number is refused, not truncated.
  int get_int_in_range(const std::string& key, int lo, int hi) const;
  /// The same, optional: the fallback when the key is absent (the fallback itself is not
  /// range-checked), the range check when it is present.
  double get_nonnegative_or(const std::string& key, double fallback) const;
  double get_positive_or(const std::string& key, double fallback) const;
  double get_in_range_or(const std::string& key, double lo, double hi, double fallback) const;
  int get_int_in_range_or(const std::string& key, int lo, int hi, int fallback) const;
  /// One of the listed words.
  std::string get_choice(const std::string& key, const std::vector<std::string>& choices) const;
  std::string get_choice_or(const std::string& key, const std::vector<std::string>& choices,
                            const std::string& fallback) const;
  /// One of the words of an enum's name table (io/enum_names.hpp), as its value.
  template <typename E, std::size_t N>
  E get_enum(const std::string& key, const EnumName<E> (&table)[N]) const {
    return *value_of(table, get_choice(key, names_of(table)));
  }
  template <typename E, std::size_t N>
  E get_enum_or(const std::string& key, const EnumName<E> (&table)[N], E fallback) const {
    return has(key) ? get_enum(key, table) : fallback;
  }
  /// A sequence of exactly n numbers ([1, 2, 3]).
  Eigen::VectorXd get_vector(const std::string& key, int n) const;
  /// A sequence of numbers of any length (at least one).
  Eigen::VectorXd get_vector(const std::string& key) const;
  Eigen::Vector3d get_vec3(const std::string& key) const;
  /// A sequence of words ([a, b]).
  std::vector<std::string> get_string_list(const std::string& key) const;
  Eigen::VectorXd get_vector_or(const std::string& key, int n,
                                const Eigen::VectorXd& fallback) const;
  Eigen::Vector3d get_vec3_or(const std::string& key, const Eigen::Vector3d& fallback) const;

  /// Refuse every key of this mapping that no getter took (with the nearest valid key, by
  /// edit distance, suggested). Call after reading a mapping completely.
  void finish() const;

  /// Throw a ConfigError located at `key` of this node (or at the node itself if absent).
  [[noreturn]] void fail(const std::string& key, const std::string& message) const;

 private:
  ConfigNode(std::string file, std::string path, const YAML::Node& node);
  YAML::Node value(const std::string& key) const;  // marks key used; throws if missing
  std::string key_path(const std::string& key) const;
  int line_of(const std::string& key) const;

  std::string file_;
  std::string path_;
  std::unique_ptr<YAML::Node> node_;
  std::shared_ptr<std::set<std::string>> used_;   // keys a getter took
  std::shared_ptr<std::set<std::string>> known_;  // keys has() asked about (suggestions only)
};

/// Levenshtein distance, used for "did you mean" suggestions.
int edit_distance(const std::string& a, const std::string& b);

}  // namespace prenav::io
