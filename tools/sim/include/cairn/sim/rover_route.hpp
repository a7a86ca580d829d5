#pragma once
// The rover's route and its motion: segments (straight, arc, point turn, stop) give a piecewise-constant
// command (forward speed v, yaw rate w), smoothed by a raised-cosine kernel so that speed, yaw rate and their
// derivatives are continuous (no velocity steps) while each segment's distance and turn angle are kept exactly
// (convolution preserves integrals). The planar path is integrated from the smoothed command; the 3-D pose puts
// the body on the terrain with its z axis along the terrain normal.
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "cairn/sim/rover_terrain.hpp"

namespace cairn::sim {

struct RouteSegment {
  enum class Kind { kStraight, kArc, kPointTurn, kStop };
  Kind kind = Kind::kStop;
  double length = 0.0;    // straight: metres
  double radius = 0.0;    // arc: metres
  double angle = 0.0;     // arc, point turn: radians, positive = left (counter-clockwise seen from above)
  double speed = 0.0;     // straight, arc: m/s
  double rate = 0.0;      // point turn: rad/s (magnitude)
  double duration = 0.0;  // stop: seconds

  // The command this segment holds (before smoothing) and how long.
  [[nodiscard]] double command_speed() const noexcept;
  [[nodiscard]] double command_yaw_rate() const noexcept;
  [[nodiscard]] double command_duration() const noexcept;
};

[[nodiscard]] const char* name(RouteSegment::Kind k) noexcept;

struct Route {
  std::string name = "custom";
  double ramp_time = 3.0;  // width of the smoothing kernel: speed changes take this long (s)
  std::vector<RouteSegment> segments;

  [[nodiscard]] double length() const noexcept;  // sum of the path lengths of the segments
};

// The default Mars-yard loop (config/sim/default-route.yaml holds the same route).
[[nodiscard]] Route mars_yard_route();
// Reads a route YAML file (format: config/sim/default-route.yaml). Throws std::runtime_error on errors.
[[nodiscard]] Route load_route(const std::filesystem::path& path);
// The route as YAML that load_route reads back.
[[nodiscard]] std::string route_yaml(const Route& route);
// Throws std::runtime_error when a segment's parameters are missing or not positive.
void validate(const Route& route);

struct BodyPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // R_world_body
  Eigen::Vector3d p = Eigen::Vector3d::Zero();      // body origin in the world
};

class Trajectory {
 public:
  // `rest` seconds of standstill before the first and after the last segment's ramp; `body_height` is the
  // body origin's height above the ground along the normal.
  Trajectory(const Route& route, const Terrain& terrain, double body_height, double rest = 1.0);

  [[nodiscard]] double duration() const noexcept { return duration_; }
  [[nodiscard]] double speed(double t) const noexcept;     // smoothed v (m/s)
  [[nodiscard]] double yaw_rate(double t) const noexcept;  // smoothed planar yaw rate (rad/s)
  [[nodiscard]] double yaw(double t) const noexcept;       // planar heading (rad), analytic
  [[nodiscard]] Eigen::Vector2d planar(double t) const noexcept;  // ground contact point (x, y)
  [[nodiscard]] BodyPose pose(double t) const noexcept;
  // Distance travelled along the planar path up to t (analytic integral of v; routes never reverse).
  [[nodiscard]] double distance(double t) const noexcept;
  // Mean body angular rate over [t - dt, t] (rad/s, body frame): what a gyro reports over its sample period.
  [[nodiscard]] Eigen::Vector3d mean_body_rate(double t, double dt) const noexcept;
  // Mean specific force over [t - dt, t] (m/s^2, body frame), gravity 9.80665 m/s^2 along -z of the world.
  [[nodiscard]] Eigen::Vector3d mean_specific_force(double t, double dt) const noexcept;
  // Start times of the segments (and the end of the last), on the trajectory's time axis.
  [[nodiscard]] const std::vector<double>& segment_times() const noexcept { return starts_; }

 private:
  [[nodiscard]] double smoothed(double t, bool yaw) const noexcept;
  [[nodiscard]] double integrated(double t, bool yaw) const noexcept;
  [[nodiscard]] Eigen::Vector3d position(double t) const noexcept;

  const Terrain* terrain_;
  double body_height_;
  double ramp_;
  std::vector<double> starts_;    // segment i holds its command on [starts_[i], starts_[i+1])
  std::vector<double> v_, w_;     // commands
  double duration_ = 0.0;
  static constexpr double kStep = 1e-3;  // planar path samples, integrated with Simpson's rule
  std::vector<double> x_, y_;
};

}  // namespace cairn::sim
