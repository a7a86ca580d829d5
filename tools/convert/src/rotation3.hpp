#pragma once
// Row-major 3x3 rotations shared by the camera-dataset converters (KITTI, VAMR), and the numeric text tables
// their sources are written in.
#include <array>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "cairn/convert/recording_writer.hpp"

namespace cairn::convert {

// Rover body (x forward, y left, z up) from camera (z forward, x right, y down): camera z → body x,
// camera x → body -y, camera y → body -z. Row-major.
inline constexpr std::array<double, 9> kR_body_camera{0, 0, 1, -1, 0, 0, 0, -1, 0};

inline std::array<double, 9> multiply(const std::array<double, 9>& a, const std::array<double, 9>& b) {
  std::array<double, 9> c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return c;
}

inline std::array<double, 9> transpose(const std::array<double, 9>& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}

inline std::array<double, 3> rotate(const std::array<double, 9>& r, const std::array<double, 3>& v) {
  return {r[0] * v[0] + r[1] * v[1] + r[2] * v[2], r[3] * v[0] + r[4] * v[1] + r[5] * v[2],
          r[6] * v[0] + r[7] * v[1] + r[8] * v[2]};
}

// One row of numbers per non-blank line, with the line number it came from (1-based). A field that is not a
// number throws with file:line.
struct NumericRow {
  std::size_t line = 0;
  std::vector<double> values;
};

inline std::vector<NumericRow> numeric_lines(const std::filesystem::path& file) {
  std::vector<NumericRow> rows;
  std::istringstream in(read_text(file));
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto f = split(line, " \t");
    if (f.empty()) continue;
    NumericRow row{n, {}};
    for (const auto& s : f) row.values.push_back(to_double(s, file.string() + ":" + std::to_string(n)));
    rows.push_back(std::move(row));
  }
  return rows;
}

inline std::vector<std::vector<double>> numeric_rows(const std::filesystem::path& file) {
  std::vector<std::vector<double>> rows;
  for (NumericRow& r : numeric_lines(file)) rows.push_back(std::move(r.values));
  return rows;
}

}  // namespace cairn::convert
