#pragma once
// Helpers of the rover simulator tests: temporary recordings, TUM reading, file comparison.
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace cairn::sim::test {

inline std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("cairn-sim-" + name + "-" + std::to_string(static_cast<long>(::getpid())));
  std::filesystem::remove_all(dir);
  return dir;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct TumPose {
  double t = 0.0;
  std::array<double, 3> p{};
  std::array<double, 4> q{};  // w, x, y, z
  [[nodiscard]] double yaw() const {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    return std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  }
};

inline std::vector<TumPose> read_tum(const std::filesystem::path& p) {
  std::vector<TumPose> out;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    TumPose pose;
    s >> pose.t >> pose.p[0] >> pose.p[1] >> pose.p[2] >> pose.q[1] >> pose.q[2] >> pose.q[3] >> pose.q[0];
    out.push_back(pose);
  }
  return out;
}

}  // namespace cairn::sim::test
