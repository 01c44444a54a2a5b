#pragma once
// One table per enum maps its values to the words that config files, CSV columns and
// summary.json use, and back: the name, the parse and the list of valid words come from the
// same table, so they cannot drift apart (they were switch statements copied per enum).
//
//   inline constexpr io::EnumName<Metric> kMetricNames[] = {{Metric::kSsd, "ssd"}, ...};
//   io::name_of(kMetricNames, m);            // "ssd"
//   io::value_of(kMetricNames, "ssd");       // std::optional<Metric>
//   io::parse_name(kMetricNames, w, "metric");  // or std::invalid_argument listing the words
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace prenav::io {

template <typename E>
struct EnumName {
  E value;
  const char* name;
};

/// The word of `value` ("?" for a value the table lacks, which a test of the table rules out).
template <typename E, std::size_t N>
constexpr const char* name_of(const EnumName<E> (&table)[N], E value) {
  for (const EnumName<E>& e : table) {
    if (e.value == value) return e.name;
  }
  return "?";
}

/// The value named `word`, if any.
template <typename E, std::size_t N>
std::optional<E> value_of(const EnumName<E> (&table)[N], std::string_view word) {
  for (const EnumName<E>& e : table) {
    if (word == e.name) return e.value;
  }
  return std::nullopt;
}

/// Every word of the table, in its order (for config choices and help texts).
template <typename E, std::size_t N>
std::vector<std::string> names_of(const EnumName<E> (&table)[N]) {
  std::vector<std::string> words;
  words.reserve(N);
  for (const EnumName<E>& e : table) words.emplace_back(e.name);
  return words;
}

/// The value named `word`, or std::invalid_argument "unknown <what> 'word' (expected a, b or
/// c)".
template <typename E, std::size_t N>
E parse_name(const EnumName<E> (&table)[N], std::string_view word, const char* what) {
  if (const std::optional<E> v = value_of(table, word)) return *v;
  std::string expected;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) expected += i + 1 == N ? " or " : ", ";
    expected += table[i].name;
  }
  throw std::invalid_argument("unknown " + std::string(what) + " '" + std::string(word) +
                              "' (expected " + expected + ")");
}

}  // namespace prenav::io
