// The range-bearing settings file and a recording's calibration section (range_bearing_config.hpp).
#include "cairn/mrclam/range_bearing_config.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "cairn/app/config_reader.hpp"

namespace cairn::mrclam {
namespace {

// P(χ²(k) ≤ x): P(k/2, x/2), the regularised lower incomplete gamma function, from
// F_{k+2}(x) = F_k(x) − (x/2)^{k/2} e^{−x/2} / Γ(k/2 + 1), with F_1 = erf(√(x/2)) and F_2 = 1 − e^{−x/2}.
double chi2_cdf(int dof, double x) {
  if (x <= 0.0) return 0.0;
  const double h = 0.5 * x;
  double f = dof % 2 == 1 ? std::erf(std::sqrt(h)) : 1.0 - std::exp(-h);
  for (int k = dof % 2 == 1 ? 1 : 2; k < dof; k += 2) {
    const double a = 0.5 * k;
    f -= std::exp(a * std::log(h) - h - std::lgamma(a + 1.0));
  }
  return f;
}

std::string format(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc{} ? std::string(buf, end) : std::string("nan");
}

std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

void check(app::ConfigFile& file) {
  if (!file.ok()) throw std::runtime_error(file.error());
}

}  // namespace

double chi2_quantile(int dof, double p) {
  if (dof < 1 || dof > 6 || !(p > 0.0 && p < 1.0)) {
    throw std::invalid_argument("chi2_quantile: dof 1..6 and 0 < p < 1");
  }
  double lo = 0.0, hi = 1.0;
  while (chi2_cdf(dof, hi) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (chi2_cdf(dof, mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

std::filesystem::path default_range_bearing_config() {
  return std::filesystem::path(CAIRN_SOURCE_DIR) / "config" / "range-bearing.yaml";
}

RangeBearingSettings read_range_bearing_settings(const std::filesystem::path& path) {
  app::ConfigFile file(path.string());
  check(file);
  app::ConfigNode root = file.root();
  RangeBearingSettings s;
  if (root.text("format") != "cairn-range-bearing-config") root.error("format", "expected cairn-range-bearing-config");
  (void)root.integer("version", 1, 1);
  constexpr double kP1 = 1.0 - 1e-15;  // probabilities below 1
  {
    app::ConfigNode a = root.section("association");
    s.gate_probability = a.number("gate_probability", 0.5, kP1);
    s.new_landmark_probability = a.number("new_landmark_probability", 0.5, kP1);
    if (file.ok() && s.new_landmark_probability < s.gate_probability) {
      a.error("new_landmark_probability", "expected a probability at least gate_probability's");
    }
    a.finish();
  }
  {
    app::ConfigNode r = root.section("robust");
    s.huber_k = r.number("huber_k", 0.1, 100.0);
    s.reject_probability = r.number("reject_probability", 0.5, kP1);
    if (file.ok() && s.reject_probability < s.gate_probability) {
      r.error("reject_probability", "expected a probability at least association.gate_probability's");
    }
    r.finish();
  }
  {
    app::ConfigNode l = root.section("landmarks");
    s.probation_scans = static_cast<int>(l.integer("probation_scans", 0, 100000));
    s.probation_min_hits = static_cast<int>(l.integer("probation_min_hits", 0, 100000));
    s.landmark_height_sigma_m = l.number("height_sigma_m", 1e-6, 1e3);
    l.finish();
  }
  {
    app::ConfigNode f = root.section("filter");
    s.state_capacity = static_cast<int>(f.integer("state_capacity", 16, 4096));
    s.initial_position_sigma_m = f.number("initial_position_sigma_m", 1e-9, 1e3);
    s.initial_attitude_sigma = f.number("initial_attitude_sigma", 1e-9, 1.0);
    s.planar_hold_sigma = f.number("planar_hold_sigma", 1e-12, 1.0);
    s.estimate_turn_bias = f.boolean("estimate_turn_bias");
    f.finish();
  }
  for (const auto& [name, pf] : {std::pair{"fastslam", &s.fastslam}, std::pair{"rbpf", &s.rbpf}}) {
    app::ConfigNode f = root.section(name);
    pf->particles = static_cast<int>(f.integer("particles", 1, 1'000'000));
    pf->seed = static_cast<std::uint64_t>(f.integer("seed", 0, std::numeric_limits<std::int64_t>::max()));
    pf->resample_threshold = f.number("resample_threshold", 0.0, 1e3);
    pf->estimate_turn_bias = f.boolean("estimate_turn_bias");
    f.finish();
  }
  root.finish();
  check(file);
  return s;
}

RecordingCalibration read_recording_calibration(const std::filesystem::path& recording) {
  const std::filesystem::path yaml = recording / "recording.yaml";
  app::ConfigFile file(yaml.string());
  check(file);
  app::ConfigNode root = file.root();
  check(file);
  if (!root.has("calibration")) {
    throw std::runtime_error(yaml.string() +
                             ": no 'calibration' section (the range sensor's model and noise and the odometry's "
                             "calibration, docs/recording-format.md); this recording was written before they moved "
                             "into the recording: convert it again (cairn-convert mrclam SRC ROBOT DST, cairn-convert "
                             "victoria-park SRC DST)");
  }
  RecordingCalibration c;
  app::ConfigNode cal = root.section("calibration");
  {
    app::ConfigNode r = cal.section("range_sensor");
    RangeSensorCalibration& rs = c.range_sensor;
    rs.model = r.choice("model", {"euclidean", "depth"}) == 1 ? RangeModel::kDepth : RangeModel::kEuclidean;
    rs.offset_m = r.number("offset_m", -10.0, 10.0);
    rs.scale = r.number("scale", 0.5, 2.0);
    rs.sigma_m = r.number("sigma_m", 0.0, 100.0);
    rs.sigma_per_m = r.number("sigma_per_m", 0.0, 10.0);
    rs.bearing_sigma_rad = r.number("bearing_sigma_rad", 1e-6, 1.0);
    if (file.ok() && rs.sigma_m <= 0.0 && rs.sigma_per_m <= 0.0) r.error("sigma_m", "expected sigma_m or sigma_per_m > 0");
    rs.min_range_m = r.number("min_range_m", 0.0, 1e6);
    rs.max_range_m = r.number_or("max_range_m", rs.max_range_m, rs.min_range_m, 1e6);
    rs.provenance = r.text("provenance");
    r.finish();
  }
  {
    app::ConfigNode o = cal.section("odometry");
    OdometryCalibration& od = c.odometry;
    od.kind = o.choice("kind", {"differential", "ackermann"}) == 1 ? OdometryKind::kAckermann
                                                                   : OdometryKind::kDifferential;
    const bool differential = od.kind == OdometryKind::kDifferential;
    od.speed_scale = o.number("speed_scale", 0.5, 2.0);
    od.noise.speed_sigma = o.number("speed_sigma_mps", 0.0, 10.0);
    od.noise.speed_sigma_per_mps = o.number("speed_sigma_per_mps", 0.0, 10.0);
    od.noise.yaw_rate_sigma = o.number("yaw_rate_sigma_radps", 0.0, 10.0);
    od.noise.lateral_sigma = o.number("lateral_sigma_mps", 0.0, 10.0);
    od.noise.yaw_rate_sigma_per_radps = 0.0;
    od.noise.yaw_rate_sigma_per_mps = 0.0;
    od.noise.yaw_per_metre_random_walk = 0.0;
    if (differential) {
      od.yaw_rate_scale = o.number("yaw_rate_scale", 0.5, 2.0);
      od.noise.yaw_rate_sigma_per_radps = o.number("yaw_rate_sigma_per_radps", 0.0, 10.0);
      od.noise.yaw_rate_sigma_per_mps = o.number("yaw_rate_sigma_per_mps", 0.0, 10.0);
      od.turn_bias_mean = o.number("turn_bias_mean_rad_per_m", -10.0, 10.0);
      od.turn_bias_sigma = o.number("turn_bias_sigma_rad_per_m", 1e-6, 10.0);
      od.noise.yaw_per_metre_random_walk = o.number("turn_bias_random_walk", 0.0, 10.0);
    } else {
      od.steering_sigma = o.number("steering_sigma_rad", 1e-6, 1.0);
    }
    od.provenance = o.text("provenance");
    o.finish();
  }
  cal.finish();
  check(file);
  return c;
}

std::string calibration_yaml(const RecordingCalibration& c) {
  const RangeSensorCalibration& r = c.range_sensor;
  const OdometryCalibration& o = c.odometry;
  std::string y = "calibration:\n  range_sensor:\n";
  y += std::string("    model: ") + (r.model == RangeModel::kDepth ? "depth" : "euclidean") + "\n";
  y += "    offset_m: " + format(r.offset_m) + "\n";
  y += "    scale: " + format(r.scale) + "\n";
  y += "    sigma_m: " + format(r.sigma_m) + "\n";
  y += "    sigma_per_m: " + format(r.sigma_per_m) + "\n";
  y += "    bearing_sigma_rad: " + format(r.bearing_sigma_rad) + "\n";
  y += "    min_range_m: " + format(r.min_range_m) + "\n";
  if (std::isfinite(r.max_range_m)) y += "    max_range_m: " + format(r.max_range_m) + "\n";
  y += "    provenance: " + quoted(r.provenance) + "\n";
  y += "  odometry:\n";
  const bool differential = o.kind == OdometryKind::kDifferential;
  y += std::string("    kind: ") + (differential ? "differential" : "ackermann") + "\n";
  if (differential) y += "    yaw_rate_scale: " + format(o.yaw_rate_scale) + "\n";
  y += "    speed_scale: " + format(o.speed_scale) + "\n";
  y += "    speed_sigma_mps: " + format(o.noise.speed_sigma) + "\n";
  y += "    speed_sigma_per_mps: " + format(o.noise.speed_sigma_per_mps) + "\n";
  y += "    yaw_rate_sigma_radps: " + format(o.noise.yaw_rate_sigma) + "\n";
  if (differential) {
    y += "    yaw_rate_sigma_per_radps: " + format(o.noise.yaw_rate_sigma_per_radps) + "\n";
    y += "    yaw_rate_sigma_per_mps: " + format(o.noise.yaw_rate_sigma_per_mps) + "\n";
  }
  y += "    lateral_sigma_mps: " + format(o.noise.lateral_sigma) + "\n";
  if (differential) {
    y += "    turn_bias_mean_rad_per_m: " + format(o.turn_bias_mean) + "\n";
    y += "    turn_bias_sigma_rad_per_m: " + format(o.turn_bias_sigma) + "\n";
    y += "    turn_bias_random_walk: " + format(o.noise.yaw_per_metre_random_walk) + "\n";
  } else {
    y += "    steering_sigma_rad: " + format(o.steering_sigma) + "\n";
  }
  y += "    provenance: " + quoted(o.provenance) + "\n";
  return y;
}

}  // namespace cairn::mrclam
