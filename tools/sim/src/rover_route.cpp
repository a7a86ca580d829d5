#include "cairn/sim/rover_route.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "cairn/sim/rover_random.hpp"

#ifdef CAIRN_SIM_HAVE_YAML
#include <yaml-cpp/yaml.h>
#endif

namespace cairn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kGravity = 9.80665;

// Raised-cosine kernel of width T: its integral S (a smooth step from 0 at -T/2 to 1 at +T/2) and the integral
// of S (I(tau) = tau for tau >= T/2, because S - H is odd about 0).
double smooth_step(double tau, double T) noexcept {
  if (tau <= -0.5 * T) return 0.0;
  if (tau >= 0.5 * T) return 1.0;
  const double u = tau / T + 0.5;
  return u - std::sin(2.0 * kPi * u) / (2.0 * kPi);
}
double smooth_step_integral(double tau, double T) noexcept {
  if (tau <= -0.5 * T) return 0.0;
  if (tau >= 0.5 * T) return tau;
  const double u = tau / T + 0.5;
  return T * (0.5 * u * u + (std::cos(2.0 * kPi * u) - 1.0) / (4.0 * kPi * kPi));
}

}  // namespace

double RouteSegment::command_speed() const noexcept {
  return (kind == Kind::kStraight || kind == Kind::kArc) ? speed : 0.0;
}
double RouteSegment::command_yaw_rate() const noexcept {
  switch (kind) {
    case Kind::kArc: return (angle >= 0 ? 1.0 : -1.0) * speed / radius;
    case Kind::kPointTurn: return (angle >= 0 ? 1.0 : -1.0) * rate;
    default: return 0.0;
  }
}
double RouteSegment::command_duration() const noexcept {
  switch (kind) {
    case Kind::kStraight: return length / speed;
    case Kind::kArc: return std::abs(angle) * radius / speed;
    case Kind::kPointTurn: return std::abs(angle) / rate;
    case Kind::kStop: return duration;
  }
  return 0.0;
}

const char* name(RouteSegment::Kind k) noexcept {
  switch (k) {
    case RouteSegment::Kind::kStraight: return "straight";
    case RouteSegment::Kind::kArc: return "arc";
    case RouteSegment::Kind::kPointTurn: return "point_turn";
    case RouteSegment::Kind::kStop: return "stop";
  }
  return "?";
}

double Route::length() const noexcept {
  double s = 0.0;
  for (const RouteSegment& g : segments) s += g.command_speed() * g.command_duration();
  return s;
}

Route mars_yard_route() {
  using K = RouteSegment::Kind;
  const double deg = kPi / 180.0;
  Route r;
  r.name = "mars-yard";
  r.ramp_time = 3.5;
  auto straight = [](double length, double speed) { RouteSegment s; s.kind = K::kStraight; s.length = length; s.speed = speed; return s; };
  auto arc = [](double radius, double angle, double speed) { RouteSegment s; s.kind = K::kArc; s.radius = radius; s.angle = angle; s.speed = speed; return s; };
  RouteSegment turn; turn.kind = K::kPointTurn; turn.angle = 90 * deg; turn.rate = 20 * deg;
  RouteSegment stop; stop.kind = K::kStop; stop.duration = 3.0;
  // A loop of 105 m: out along +x, a 180-degree arc back, a stop and a point turn, a quarter arc onto the
  // outbound track, which the last straight re-drives (the early landmarks come back into view). 1.1 m/s on the
  // straights keeps the drive near 110 s: the demo's real-time replay is the longest step of a first run.
  r.segments = {straight(28, 1.1), arc(9, 180 * deg, 1.0), straight(18, 1.1), stop, turn,
                straight(9, 1.1),  arc(9, 90 * deg, 1.0),  straight(8, 1.1)};
  return r;
}

void validate(const Route& route) {
  if (!(route.ramp_time > 0.0)) throw std::runtime_error("route: ramp_time must be > 0");
  if (route.segments.empty()) throw std::runtime_error("route: no segments");
  for (std::size_t i = 0; i < route.segments.size(); ++i) {
    const RouteSegment& s = route.segments[i];
    const std::string where = "route segment " + std::to_string(i + 1) + " (" + name(s.kind) + "): ";
    auto positive = [&](double v, const char* what) {
      if (!(v > 0.0) || !std::isfinite(v)) throw std::runtime_error(where + what + " must be > 0");
    };
    switch (s.kind) {
      case RouteSegment::Kind::kStraight: positive(s.length, "length"); positive(s.speed, "speed"); break;
      case RouteSegment::Kind::kArc: positive(s.radius, "radius"); positive(std::abs(s.angle), "angle"); positive(s.speed, "speed"); break;
      case RouteSegment::Kind::kPointTurn: positive(std::abs(s.angle), "angle"); positive(s.rate, "rate"); break;
      case RouteSegment::Kind::kStop: positive(s.duration, "duration"); break;
    }
    if (s.speed > 3.0 || s.rate > 2.0) throw std::runtime_error(where + "speed or rate beyond the rover's (3 m/s, 2 rad/s)");
  }
}

#ifdef CAIRN_SIM_HAVE_YAML
Route load_route(const std::filesystem::path& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
  Route r;
  r.name = root["name"] ? root["name"].as<std::string>() : path.stem().string();
  if (root["ramp_time"]) r.ramp_time = root["ramp_time"].as<double>();
  const YAML::Node segs = root["segments"];
  if (!segs || !segs.IsSequence()) throw std::runtime_error(path.string() + ": expected a 'segments' list");
  const double deg = kPi / 180.0;
  for (const YAML::Node& n : segs) {
    const std::string type = n["type"] ? n["type"].as<std::string>() : "";
    auto get = [&](const char* key) {
      if (!n[key]) throw std::runtime_error(path.string() + ": segment '" + type + "' needs '" + key + "'");
      return n[key].as<double>();
    };
    RouteSegment s;
    if (type == "straight") {
      s.kind = RouteSegment::Kind::kStraight; s.length = get("length"); s.speed = get("speed");
    } else if (type == "arc") {
      s.kind = RouteSegment::Kind::kArc; s.radius = get("radius"); s.angle = get("angle_deg") * deg; s.speed = get("speed");
    } else if (type == "point_turn") {
      s.kind = RouteSegment::Kind::kPointTurn; s.angle = get("angle_deg") * deg; s.rate = get("rate_deg_s") * deg;
    } else if (type == "stop") {
      s.kind = RouteSegment::Kind::kStop; s.duration = get("duration");
    } else {
      throw std::runtime_error(path.string() + ": unknown segment type '" + type + "' (straight, arc, point_turn, stop)");
    }
    r.segments.push_back(s);
  }
  validate(r);
  return r;
}
#else
Route load_route(const std::filesystem::path& path) {
  throw std::runtime_error(path.string() + ": cairn-sim was built without yaml-cpp; only built-in routes");
}
#endif

std::string route_yaml(const Route& route) {
  const double deg = 180.0 / kPi;
  std::ostringstream o;
  o.precision(17);
  o << "name: " << route.name << "\nramp_time: " << route.ramp_time << "\nsegments:\n";
  for (const RouteSegment& s : route.segments) {
    o << "  - {type: " << name(s.kind);
    switch (s.kind) {
      case RouteSegment::Kind::kStraight: o << ", length: " << s.length << ", speed: " << s.speed; break;
      case RouteSegment::Kind::kArc: o << ", radius: " << s.radius << ", angle_deg: " << s.angle * deg << ", speed: " << s.speed; break;
      case RouteSegment::Kind::kPointTurn: o << ", angle_deg: " << s.angle * deg << ", rate_deg_s: " << s.rate * deg; break;
      case RouteSegment::Kind::kStop: o << ", duration: " << s.duration; break;
    }
    o << "}\n";
  }
  return o.str();
}

Trajectory::Trajectory(const Route& route, const Terrain& terrain, double body_height, double rest)
    : terrain_(&terrain), body_height_(body_height), ramp_(route.ramp_time) {
  validate(route);
  double t = rest + 0.5 * ramp_;
  for (const RouteSegment& s : route.segments) {
    starts_.push_back(t);
    v_.push_back(s.command_speed());
    w_.push_back(s.command_yaw_rate());
    t += s.command_duration();
  }
  starts_.push_back(t);
  duration_ = t + 0.5 * ramp_ + rest;
  const std::size_t n = static_cast<std::size_t>(std::ceil(duration_ / kStep)) + 2;
  x_.resize(n);
  y_.resize(n);
  x_[0] = 0.0;
  y_[0] = 0.0;
  for (std::size_t k = 1; k < n; ++k) {
    const double t0 = (k - 1) * kStep, t1 = k * kStep, tm = 0.5 * (t0 + t1);
    auto fx = [&](double tt) { return speed(tt) * std::cos(yaw(tt)); };
    auto fy = [&](double tt) { return speed(tt) * std::sin(yaw(tt)); };
    x_[k] = x_[k - 1] + kStep / 6.0 * (fx(t0) + 4.0 * fx(tm) + fx(t1));
    y_[k] = y_[k - 1] + kStep / 6.0 * (fy(t0) + 4.0 * fy(tm) + fy(t1));
  }
}

double Trajectory::smoothed(double t, bool yaw) const noexcept {
  const std::vector<double>& c = yaw ? w_ : v_;
  double s = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] != 0.0) s += c[i] * (smooth_step(t - starts_[i], ramp_) - smooth_step(t - starts_[i + 1], ramp_));
  }
  return s;
}

double Trajectory::integrated(double t, bool yaw) const noexcept {
  const std::vector<double>& c = yaw ? w_ : v_;
  double s = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] != 0.0) {
      s += c[i] * (smooth_step_integral(t - starts_[i], ramp_) - smooth_step_integral(t - starts_[i + 1], ramp_));
    }
  }
  return s;
}

double Trajectory::speed(double t) const noexcept { return smoothed(t, false); }
double Trajectory::yaw_rate(double t) const noexcept { return smoothed(t, true); }
double Trajectory::yaw(double t) const noexcept { return integrated(t, true); }
double Trajectory::distance(double t) const noexcept { return integrated(t, false); }

Eigen::Vector2d Trajectory::planar(double t) const noexcept {
  t = std::clamp(t, 0.0, duration_);
  std::size_t k = static_cast<std::size_t>(t / kStep);
  if (k + 1 >= x_.size()) k = x_.size() - 2;
  const double t0 = k * kStep;
  const double h = t - t0;
  if (h <= 0.0) return {x_[k], y_[k]};
  const double tm = t0 + 0.5 * h;
  auto fx = [&](double tt) { return speed(tt) * std::cos(yaw(tt)); };
  auto fy = [&](double tt) { return speed(tt) * std::sin(yaw(tt)); };
  return {x_[k] + h / 6.0 * (fx(t0) + 4.0 * fx(tm) + fx(t)), y_[k] + h / 6.0 * (fy(t0) + 4.0 * fy(tm) + fy(t))};
}

BodyPose Trajectory::pose(double t) const noexcept {
  const Eigen::Vector2d xy = planar(t);
  const double psi = yaw(std::clamp(t, 0.0, duration_));
  const Eigen::Vector3d n = terrain_->normal(xy.x(), xy.y());
  const Eigen::Vector3d heading(std::cos(psi), std::sin(psi), 0.0);
  const Eigen::Vector3d x_axis = (heading - heading.dot(n) * n).normalized();
  BodyPose p;
  p.R.col(0) = x_axis;
  p.R.col(1) = n.cross(x_axis);
  p.R.col(2) = n;
  p.p = Eigen::Vector3d(xy.x(), xy.y(), terrain_->height(xy.x(), xy.y())) + body_height_ * n;
  return p;
}

Eigen::Vector3d Trajectory::position(double t) const noexcept { return pose(t).p; }

Eigen::Vector3d Trajectory::mean_body_rate(double t, double dt) const noexcept {
  const Eigen::Matrix3d R0 = pose(t - dt).R;
  const Eigen::Matrix3d R1 = pose(t).R;
  const Eigen::AngleAxisd aa(R0.transpose() * R1);
  return aa.axis() * (aa.angle() / dt);
}

Eigen::Vector3d Trajectory::mean_specific_force(double t, double dt) const noexcept {
  constexpr double h = 1e-3;
  auto velocity = [&](double tt) { return Eigen::Vector3d((position(tt + h) - position(tt - h)) / (2.0 * h)); };
  const Eigen::Vector3d a = (velocity(t) - velocity(t - dt)) / dt;
  const Eigen::Matrix3d R = pose(t - 0.5 * dt).R;
  return R.transpose() * (a + Eigen::Vector3d(0.0, 0.0, kGravity));
}

Terrain::Terrain(std::uint64_t seed, double amplitude) : amplitude_(amplitude) {
  Rng rng(hash_combine(seed, 0x7e77a1e));
  constexpr std::array<double, kWaves> wavelength{23.0, 13.0, 8.5, 5.5};
  constexpr std::array<double, kWaves> share{0.35, 0.30, 0.20, 0.15};
  for (int i = 0; i < kWaves; ++i) {
    const double dir = rng.uniform(0.0, 2.0 * kPi);
    const double k = 2.0 * kPi / wavelength[static_cast<std::size_t>(i)];
    Wave& w = waves_[static_cast<std::size_t>(i)];
    w.a = amplitude * share[static_cast<std::size_t>(i)];
    w.kx = k * std::cos(dir);
    w.ky = k * std::sin(dir);
    w.phase = rng.uniform(0.0, 2.0 * kPi);
  }
}

}  // namespace cairn::sim
