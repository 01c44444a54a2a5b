#pragma once
// Text helpers of the dataset reader and writer (private to src/io): numbers written so they
// read back as the very doubles, CSV fields, the dataset's file names.
#include <cstdint>
#include <string>
#include <vector>

namespace prenav::io {

inline constexpr const char* kImuCsv = "imu0/data.csv";
inline constexpr const char* kCamCsv = "cam0/data.csv";
inline constexpr const char* kWingTruthCsv = "state_groundtruth_estimate0/data.csv";
inline constexpr const char* kLeadTruthCsv = "leader_groundtruth0/data.csv";
inline constexpr const char* kInitialYaml = "initial_state.yaml";

/// "%.17g": read back as the very double written.
std::string fmt17(double x);
std::string trim(const std::string& s);
/// The comma-separated fields of a line, trimmed.
std::vector<std::string> split(const std::string& line);
bool parse_int64(const std::string& s, std::int64_t* v);
/// Any strtod number, NaN and Inf included (they are caught as non_finite, not malformed).
bool parse_double(const std::string& s, double* v);

struct CsvLine {
  int line = 0;
  std::vector<std::string> fields;
};
/// Data lines of a CSV: '#' comment/header lines and blank lines are skipped.
std::vector<CsvLine> read_csv(const std::string& path);

}  // namespace prenav::io
