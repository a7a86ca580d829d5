// The two MRCLAM calibrations fitted against Vicon on a set of robots (mrclam.hpp, docs/real-data.md).
// tools/mrclam/fit_calibration.py is the same fit written independently in numpy (the cross-check).
#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "cairn/mrclam/mrclam.hpp"

namespace cairn::mrclam {
namespace {

using Table = std::vector<std::vector<double>>;

// A whitespace-separated table of numbers ('#' lines skipped); every row must have `columns` values.
Table read_table(const std::filesystem::path& path, std::size_t columns) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  Table rows;
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<double> row;
    const char* c = line.c_str();
    for (char* end = nullptr;; c = end) {
      const double v = std::strtod(c, &end);
      if (end == c) break;
      row.push_back(v);
    }
    if (row.size() < columns) {
      throw std::runtime_error(path.string() + ":" + std::to_string(n) + ": expected " + std::to_string(columns) +
                               " numbers");
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

struct Sighting {
  double range = 0.0;      // from the Vicon pose to the surveyed landmark
  double r_meas = 0.0;
  double bearing = 0.0;    // of the landmark from the Vicon pose
};

// Landmark sightings of one robot with Vicon on both sides within 50 ms (the pose interpolated).
std::vector<Sighting> sightings(const std::filesystem::path& src, int robot, const Table& gt,
                                const std::map<int, int>& subject_of, const std::map<int, Eigen::Vector2d>& landmarks) {
  const std::string n = std::to_string(robot);
  const auto meas = read_table(src / ("Robot" + n + "_Measurement.dat"), 4);
  std::vector<Sighting> out;
  for (const auto& m : meas) {
    const auto s = subject_of.find(static_cast<int>(m[1]));
    if (s == subject_of.end()) continue;
    const auto l = landmarks.find(s->second);
    if (l == landmarks.end()) continue;  // a robot, not a landmark
    const auto it = std::lower_bound(gt.begin(), gt.end(), m[0],
                                     [](const std::vector<double>& g, double t) { return g[0] < t; });
    if (it == gt.begin() || it == gt.end()) continue;
    const auto& a = *(it - 1);
    const auto& b = *it;
    if (m[0] - a[0] > 0.05 || b[0] - m[0] > 0.05) continue;
    const double w = (m[0] - a[0]) / (b[0] - a[0]);
    const Eigen::Vector2d p(a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2]));
    const double psi = a[3] + w * wrap(b[3] - a[3]);
    const Eigen::Vector2d d = l->second - p;
    out.push_back({d.norm(), m[2], wrap(std::atan2(d.y(), d.x()) - psi)});
  }
  return out;
}

struct Windows {
  std::vector<double> turn, travel, error;  // ∫ω dt, ∫v dt (odometry), Vicon change − ∫ω dt
};

// 1 s windows stepped by 1 s over the span both records cover; the odometry a zero-order hold.
Windows heading_windows(const std::filesystem::path& src, int robot, const Table& gt) {
  const std::string n = std::to_string(robot);
  const auto od = read_table(src / ("Robot" + n + "_Odometry.dat"), 3);
  if (gt.size() < 2 || od.size() < 2) throw std::runtime_error("Robot" + n + ": too few samples");
  std::vector<double> psi(gt.size());
  psi[0] = gt[0][3];
  for (std::size_t i = 1; i < gt.size(); ++i) psi[i] = psi[i - 1] + wrap(gt[i][3] - gt[i - 1][3]);
  std::vector<double> cv(od.size(), 0.0), cw(od.size(), 0.0);
  for (std::size_t i = 1; i < od.size(); ++i) {
    const double dt = od[i][0] - od[i - 1][0];
    cv[i] = cv[i - 1] + od[i - 1][1] * dt;
    cw[i] = cw[i - 1] + od[i - 1][2] * dt;
  }
  auto integral = [&](const std::vector<double>& c, int col, double t) {
    auto it = std::upper_bound(od.begin(), od.end(), t, [](double v, const std::vector<double>& o) { return v < o[0]; });
    const std::size_t i = it == od.begin() ? 0 : static_cast<std::size_t>(it - od.begin()) - 1;
    return c[i] + od[i][static_cast<std::size_t>(col)] * (t - od[i][0]);
  };
  auto heading = [&](double t) {
    auto it = std::lower_bound(gt.begin(), gt.end(), t, [](const std::vector<double>& g, double v) { return g[0] < v; });
    if (it == gt.begin()) return psi.front();
    if (it == gt.end()) return psi.back();
    const std::size_t i = static_cast<std::size_t>(it - gt.begin());
    const double w = (t - gt[i - 1][0]) / (gt[i][0] - gt[i - 1][0]);
    return psi[i - 1] + w * (psi[i] - psi[i - 1]);
  };
  Windows out;
  const double t0 = std::max(gt.front()[0], od.front()[0]);
  const double t1 = std::min(gt.back()[0], od.back()[0]);
  for (int k = 0; t0 + (k + 1) * 1.0 < t1; ++k) {
    const double a = t0 + k * 1.0, b = a + 1.0;
    const double iw = integral(cw, 2, b) - integral(cw, 2, a);
    const double iv = integral(cv, 1, b) - integral(cv, 1, a);
    const double e = (heading(b) - heading(a)) - iw;
    if (std::abs(e) >= 0.5) continue;  // a Vicon glitch, not odometry
    out.turn.push_back(iw);
    out.travel.push_back(iv);
    out.error.push_back(e);
  }
  return out;
}

}  // namespace

CalibrationFit fit_calibration(const std::filesystem::path& src, const std::vector<int>& robots) {
  if (robots.empty()) throw std::runtime_error("fit_calibration: no robots");
  std::map<int, int> subject_of;  // barcode -> subject
  for (const auto& row : read_table(src / "Barcodes.dat", 2)) {
    subject_of[static_cast<int>(row[1])] = static_cast<int>(row[0]);
  }
  std::map<int, Eigen::Vector2d> landmarks;
  for (const auto& row : read_table(src / "Landmark_Groundtruth.dat", 3)) {
    landmarks[static_cast<int>(row[0])] = Eigen::Vector2d(row[1], row[2]);
  }
  CalibrationFit fit;
  // Range: ordinary least squares of r_meas on r cos b over every sighting of every robot given.
  Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
  Eigen::Vector2d aty = Eigen::Vector2d::Zero();
  std::vector<Table> gt;
  for (const int robot : robots) gt.push_back(read_table(src / ("Robot" + std::to_string(robot) + "_Groundtruth.dat"), 4));
  std::vector<Sighting> all;
  for (std::size_t j = 0; j < robots.size(); ++j) {
    const std::vector<Sighting> s = sightings(src, robots[j], gt[j], subject_of, landmarks);
    all.insert(all.end(), s.begin(), s.end());
  }
  for (const Sighting& s : all) {
    const Eigen::Vector2d a(1.0, s.range * std::cos(s.bearing));
    ata += a * a.transpose();
    aty += a * s.r_meas;
  }
  if (all.size() < 2) throw std::runtime_error("fit_calibration: too few landmark sightings");
  const Eigen::Vector2d c = ata.ldlt().solve(aty);
  fit.range_offset = c[0];
  fit.range_scale = c[1];
  fit.range_samples = all.size();
  std::vector<double> res(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    res[i] = std::abs(all[i].r_meas - (c[0] + c[1] * all[i].range * std::cos(all[i].bearing)));
  }
  std::nth_element(res.begin(), res.begin() + static_cast<std::ptrdiff_t>(res.size() / 2), res.end());
  fit.range_residual_mad_m = res[res.size() / 2];
  // Turn rate: e = a ∫ω dt + k_robot ∫v dt, one a for all the robots given and a k per robot (its wheels).
  const int n = static_cast<int>(robots.size());
  Eigen::MatrixXd ntn = Eigen::MatrixXd::Zero(1 + n, 1 + n);
  Eigen::VectorXd nty = Eigen::VectorXd::Zero(1 + n);
  for (int j = 0; j < n; ++j) {
    const Windows w = heading_windows(src, robots[static_cast<std::size_t>(j)], gt[static_cast<std::size_t>(j)]);
    Eigen::Matrix2d m = Eigen::Matrix2d::Zero();
    Eigen::Vector2d v = Eigen::Vector2d::Zero();
    for (std::size_t i = 0; i < w.error.size(); ++i) {
      Eigen::VectorXd row = Eigen::VectorXd::Zero(1 + n);
      row[0] = w.turn[i];
      row[1 + j] = w.travel[i];
      ntn += row * row.transpose();
      nty += row * w.error[i];
      const Eigen::Vector2d r2(w.turn[i], w.travel[i]);
      m += r2 * r2.transpose();
      v += r2 * w.error[i];
    }
    const Eigen::Vector2d ak = m.ldlt().solve(v);
    fit.per_robot.push_back({robots[static_cast<std::size_t>(j)], 1.0 + ak[0], ak[1], w.error.size()});
  }
  fit.yaw_rate_scale = 1.0 + ntn.ldlt().solve(nty)[0];
  return fit;
}

}  // namespace cairn::mrclam
