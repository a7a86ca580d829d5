// The rover's route and motion (tools/sim rover_route): segment integrals, smoothness, the default loop.
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "cairn/sim/rover_route.hpp"
#include "rover_test_util.hpp"

namespace cairn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(RoverRoute, DefaultLoopIsLongEnoughAndEndsOnItsOwnOutboundTrack) {
  const Route r = mars_yard_route();
  const Terrain flat(1, 0.0);
  const Trajectory traj(r, flat, 0.15);
  EXPECT_GE(r.length(), 100.0);  // SIM-01: a drive of at least 100 m
  EXPECT_NEAR(traj.distance(traj.duration()), r.length(), 1e-9);  // smoothing keeps each segment's distance
  EXPECT_GT(traj.duration(), 95.0);
  EXPECT_LT(traj.duration(), 120.0);  // the demo's real-time replay lasts this long
  int arcs = 0, turns = 0, stops = 0;
  for (const RouteSegment& s : r.segments) {
    arcs += s.kind == RouteSegment::Kind::kArc;
    turns += s.kind == RouteSegment::Kind::kPointTurn;
    stops += s.kind == RouteSegment::Kind::kStop;
    EXPECT_LE(s.command_speed(), 1.1 + 1e-12);
  }
  EXPECT_GE(arcs, 2);
  EXPECT_GE(turns, 1);
  EXPECT_GE(stops, 1);
  // A full loop: 360 degrees of heading, back on the first straight (y = 0, heading +x), within 20 m of the start.
  const double T = traj.duration();
  EXPECT_NEAR(traj.yaw(T), 2.0 * kPi, 1e-9);
  const Eigen::Vector2d end = traj.planar(T);
  EXPECT_LT(end.norm(), 30.0);
  EXPECT_GT(end.x(), 0.0);
  EXPECT_LT(end.x(), 35.0);
  EXPECT_NEAR(end.y(), 0.0, 0.5);
}

TEST(RoverRoute, MotionIsSmoothWithBoundedAcceleration) {
  const Terrain flat(1, 0.0);
  const Trajectory traj(mars_yard_route(), flat, 0.15);
  const double dt = 0.01;
  double max_acc = 0.0, max_jump = 0.0, max_yaw_acc = 0.0;
  for (double t = dt; t < traj.duration(); t += dt) {
    const double a = (traj.speed(t) - traj.speed(t - dt)) / dt;
    const double a_prev = (traj.speed(t - dt) - traj.speed(t - 2 * dt)) / dt;
    max_acc = std::max(max_acc, std::abs(a));
    max_jump = std::max(max_jump, std::abs(a - a_prev));  // acceleration is continuous too
    max_yaw_acc = std::max(max_yaw_acc, std::abs((traj.yaw_rate(t) - traj.yaw_rate(t - dt)) / dt));
  }
  EXPECT_LT(max_acc, 0.7);       // 1.1 m/s over a 3.5 s raised cosine: 0.63 m/s^2 peak
  EXPECT_LT(max_jump, 0.01);     // per 10 ms step
  EXPECT_LT(max_yaw_acc, 0.25);  // rad/s^2
  EXPECT_EQ(traj.speed(0.0), 0.0);
  EXPECT_EQ(traj.speed(traj.duration()), 0.0);
}

TEST(RoverRoute, ArcRadiusAndPointTurnAngleAreKept) {
  Route r;
  r.ramp_time = 2.0;
  RouteSegment arc;
  arc.kind = RouteSegment::Kind::kArc;
  arc.radius = 5.0;
  arc.angle = kPi / 2;
  arc.speed = 0.5;
  RouteSegment turn;
  turn.kind = RouteSegment::Kind::kPointTurn;
  turn.angle = -kPi / 3;
  turn.rate = 0.4;
  RouteSegment stop;
  stop.kind = RouteSegment::Kind::kStop;
  stop.duration = 3.0;
  r.segments = {arc, stop, turn};
  const Terrain flat(1, 0.0);
  const Trajectory traj(r, flat, 0.15);
  // Mid-arc, the command is steady: v / w = radius.
  const double mid = 0.5 * (traj.segment_times()[0] + traj.segment_times()[1]);
  EXPECT_NEAR(traj.speed(mid) / traj.yaw_rate(mid), 5.0, 1e-9);
  // After the stop the rover stands still while turning.
  const double turn_mid = 0.5 * (traj.segment_times()[2] + traj.segment_times()[3]);
  EXPECT_NEAR(traj.speed(turn_mid), 0.0, 1e-12);
  EXPECT_NEAR(traj.yaw_rate(turn_mid), -0.4, 1e-12);
  EXPECT_NEAR(traj.yaw(traj.duration()), kPi / 2 - kPi / 3, 1e-9);
  // A quarter arc of radius 5 m, smoothed: it ends near (5, 5).
  const Eigen::Vector2d end = traj.planar(traj.duration());
  EXPECT_NEAR(end.x(), 5.0, 0.5);
  EXPECT_NEAR(end.y(), 5.0, 0.5);
}

TEST(RoverRoute, AttitudeFollowsTheTerrainNormalAndTheBodyRidesAboveTheGround) {
  const Terrain terrain(3, 0.08);
  const Trajectory traj(mars_yard_route(), terrain, 0.15);
  double max_tilt = 0.0, min_tilt = 1.0;
  for (double t = 0.0; t < traj.duration(); t += 0.5) {
    const BodyPose p = traj.pose(t);
    const Eigen::Vector2d xy = traj.planar(t);
    EXPECT_NEAR((p.R.transpose() * p.R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(p.R.col(2).dot(terrain.normal(xy.x(), xy.y())), 1.0, 1e-12);
    const double ground = terrain.height(xy.x(), xy.y());
    EXPECT_NEAR(p.p.z() - ground, 0.15, 0.001);
    EXPECT_LE(std::abs(ground), 0.08 + 1e-12);
    const double tilt = std::acos(p.R(2, 2));
    max_tilt = std::max(max_tilt, tilt);
    min_tilt = std::min(min_tilt, tilt);
  }
  EXPECT_GT(max_tilt, 0.01);  // pitch and roll do vary ...
  EXPECT_LT(max_tilt, 0.06);  // ... a little
}

TEST(RoverRoute, YamlRoundTripAndTheConfigFileMatchesTheBuiltInRoute) {
  const Route builtin = mars_yard_route();
  const auto dir = test::temp_dir("route");
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir / "r.yaml");
    f << route_yaml(builtin);
  }
  const Route back = load_route(dir / "r.yaml");
  const Route config = load_route(std::filesystem::path(CAIRN_SOURCE_DIR) / "config/sim/default-route.yaml");
  for (const Route* r : {&back, &config}) {
    ASSERT_EQ(r->segments.size(), builtin.segments.size());
    EXPECT_DOUBLE_EQ(r->ramp_time, builtin.ramp_time);
    for (std::size_t i = 0; i < builtin.segments.size(); ++i) {
      EXPECT_EQ(r->segments[i].kind, builtin.segments[i].kind);
      EXPECT_NEAR(r->segments[i].command_duration(), builtin.segments[i].command_duration(), 1e-9);
      EXPECT_NEAR(r->segments[i].command_yaw_rate(), builtin.segments[i].command_yaw_rate(), 1e-12);
      EXPECT_NEAR(r->segments[i].command_speed(), builtin.segments[i].command_speed(), 1e-12);
    }
  }
  {
    std::ofstream f(dir / "bad.yaml");
    f << "segments:\n  - {type: arc, radius: 0, angle_deg: 90, speed: 1}\n";
  }
  EXPECT_THROW((void)load_route(dir / "bad.yaml"), std::runtime_error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace cairn::sim
