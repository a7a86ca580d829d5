// The drives beyond the default one: a cruise speed, the ripples terrain, the omnidirectional camera and
// wheel-slip episodes (cairn-sim rover --speed, --terrain, --lens omni, --slip-episodes).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/rover_samples.hpp"
#include "cairn/sim/rover_recording.hpp"
#include "cairn/sim/rover_scene.hpp"
#include "cairn/vision/lens_models.hpp"
#include "rover_test_util.hpp"

namespace cairn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct MotionPeaks {
  double speed = 0.0, acceleration = 0.0;
};

MotionPeaks peaks(const Trajectory& traj) {
  MotionPeaks m;
  const double dt = 0.01;
  for (double t = dt; t < traj.duration(); t += dt) {
    m.speed = std::max(m.speed, traj.speed(t));
    m.acceleration = std::max(m.acceleration, std::abs(traj.speed(t) - traj.speed(t - dt)) / dt);
  }
  return m;
}

TEST(RoverVariants, SpeedSetsTheCruiseSpeedAndThePeakAccelerationStaysTheDefaults) {
  const Terrain flat(1, 0.0);
  const MotionPeaks base = peaks(Trajectory(mars_yard_route(), flat, 0.15));
  for (const double v : {0.3, 1.0, 3.0}) {
    RoverOptions o;
    o.speed = v;
    const Route route = rover_route(o);
    const Trajectory traj(route, flat, 0.15);
    const MotionPeaks m = peaks(traj);
    EXPECT_NEAR(m.speed, v, 0.02 * v) << v;
    EXPECT_LT(m.acceleration, 1.01 * base.acceleration) << v;
    // The route's geometry is the default's: the same distance.
    EXPECT_NEAR(traj.distance(traj.duration()), Trajectory(mars_yard_route(), flat, 0.15).distance(1e9), 0.05) << v;
  }
  RoverOptions fast;
  fast.speed = 3.0;
  EXPECT_NEAR(rover_route(fast).ramp_time, 3.5 * 3.0 / 1.1, 1e-9);  // faster: a longer ramp
  RoverOptions slow;
  slow.speed = 0.3;
  EXPECT_EQ(rover_route(slow).ramp_time, 3.5);                      // slower: the default ramp
}

TEST(RoverVariants, TheOmniCameraSeesMoreThan180DegreesAcrossAndTheRecordingCarriesIt) {
  RoverOptions o;
  o.lens = "omni";
  const vision::LensParams p = rover_lens(o);
  ASSERT_EQ(p.kind, vision::LensKind::kUnifiedOmni);
  EXPECT_GT(p.xi, 1.0);  // the unified model passes 180 degrees only with xi > 1
  vision::LensStorage lens;
  ASSERT_TRUE(ok(vision::make_lens(p, lens)));
  Eigen::Vector3d left, right;
  ASSERT_TRUE(ok(lens.get()->unproject(Eigen::Vector2d(0.0, p.cy), left)));
  ASSERT_TRUE(ok(lens.get()->unproject(Eigen::Vector2d(p.width - 1.0, p.cy), right)));
  const double across_deg = std::acos(std::clamp(left.normalized().dot(right.normalized()), -1.0, 1.0)) * 180.0 / kPi;
  // The angle between the edge rays is below 180 once they pass behind the camera; their angles from the axis add.
  const double from_axis_deg = (std::acos(left.normalized().z()) + std::acos(right.normalized().z())) * 180.0 / kPi;
  EXPECT_LT(left.z(), 0.0);
  EXPECT_LT(right.z(), 0.0);
  EXPECT_GT(from_axis_deg, 195.0) << "edge rays " << across_deg << " deg apart";

  // The first frame of the drive: the edge columns beyond 90 degrees are rendered (an invalid pixel is 0).
  const RoverWorld world(o);
  const Renderer renderer(world.scene(), *lens.get(), o.render);
  std::vector<std::uint8_t> image(static_cast<std::size_t>(p.width * p.height));
  Eigen::Matrix3d R_wc;
  Eigen::Vector3d p_wc;
  world.camera_pose(0.0, R_wc, p_wc);
  renderer.render(R_wc, p_wc, 1, image.data());
  const int row = static_cast<int>(p.cy) + 40;  // below the horizon: ground beside the rover
  EXPECT_GT(image[static_cast<std::size_t>(row * p.width)], 0);
  EXPECT_GT(image[static_cast<std::size_t>(row * p.width + p.width - 1)], 0);
  const auto zeros = std::count(image.begin(), image.end(), std::uint8_t{0});
  EXPECT_EQ(zeros, 0) << "every pixel has a ray (the model folds beyond the corners)";

  const auto dir = test::temp_dir("omni");
  o.out = dir;
  o.duration = 0.1;
  (void)generate_rover_recording(o);
  const std::string yaml = test::slurp(dir / "recording.yaml");
  EXPECT_NE(yaml.find("model: omni"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("xi: 1.2"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("intrinsics: [330, 330, 319.5, 239.5]"), std::string::npos) << yaml;
  std::filesystem::remove_all(dir);
}

TEST(RoverVariants, TheRipplesTerrainHasATenthOfTheRocksAndItsProvenance) {
  RoverOptions yard;
  RoverOptions sand;
  apply_terrain(sand, "ripples");
  EXPECT_EQ(sand.terrain, "ripples");
  const RoverWorld a(yard), b(sand);
  EXPECT_LT(b.scene().rocks().size() * 5, a.scene().rocks().size());
  EXPECT_GT(b.scene().rocks().size(), 0u);
  EXPECT_THROW(apply_terrain(sand, "moon"), std::invalid_argument);
  apply_terrain(sand, "ripples");
  const auto dir = test::temp_dir("ripples");
  sand.out = dir;
  sand.duration = 0.1;
  sand.camera = false;
  (void)generate_rover_recording(sand);
  EXPECT_NE(test::slurp(dir / "recording.yaml").find("terrain: {name: ripples, rock_density: 0.02"), std::string::npos);
  std::filesystem::remove_all(dir);
}

// Wheel ticks (left + right) summed over [t0, t1] of the recording's timeline (s from its start).
double wheel_ticks(const std::filesystem::path& can_log, double t0, double t1) {
  auto tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError error;
  EXPECT_TRUE(ok(odometry::load_dbc(CAIRN_SOURCE_DIR "/config/rover.dbc", *tables, error)));
  odometry::RoverFrameDecoder decoder;
  EXPECT_TRUE(ok(decoder.init(*tables)));
  std::ifstream in(can_log);
  std::string line;
  double sum = 0.0;
  while (std::getline(in, line)) {
    hal::CanFrame f;
    candump::IfaceName iface;
    if (!ok(candump::parse_line(line, f, iface))) continue;
    odometry::RoverSample s;
    if (!ok(decoder.decode(f, s)) || s.kind != odometry::SampleKind::kWheel || s.wheel.first) continue;
    const double t = static_cast<double>(f.time.ns - kRoverTimelineStartNs) * 1e-9;
    if (t > t0 && t <= t1) sum += static_cast<double>(s.wheel.left_delta + s.wheel.right_delta);
  }
  return sum;
}

TEST(RoverVariants, ASlipEpisodeOverReadsTheWheelTicksByItsAmountAndIsInTheProvenance) {
  RoverOptions o;
  o.seed = 3;
  o.duration = 24.0;
  o.camera = false;
  const auto plain = test::temp_dir("noslip"), slip = test::temp_dir("slip");
  o.out = plain;
  (void)generate_rover_recording(o);
  o.out = slip;
  o.slip_episode_count = 1;
  (void)generate_rover_recording(o);
  const std::vector<SlipEpisode> episodes = rover_slip_episodes(o, o.duration);
  ASSERT_EQ(episodes.size(), 1u);
  const SlipEpisode& e = episodes[0];
  EXPECT_GE(e.end_s - e.start_s, 3.0);
  EXPECT_LE(e.end_s - e.start_s, 6.0);
  EXPECT_GE(e.over_read, 0.2);
  EXPECT_LE(e.over_read, 0.5);
  // Inside the episode's plateau the encoders count (1 + s + a)/(1 + s) times more, s ~ 1 %; outside the same.
  const double inside = wheel_ticks(slip / "can.log", e.start_s + 0.6, e.end_s - 0.6) /
                        wheel_ticks(plain / "can.log", e.start_s + 0.6, e.end_s - 0.6);
  EXPECT_NEAR(inside, 1.0 + e.over_read / 1.01, 0.02);
  EXPECT_NEAR(wheel_ticks(slip / "can.log", 1.0, e.start_s) / wheel_ticks(plain / "can.log", 1.0, e.start_s), 1.0, 1e-3);
  const std::string yaml = test::slurp(slip / "recording.yaml");
  EXPECT_NE(yaml.find("slip_episodes:"), std::string::npos) << yaml;
  EXPECT_EQ(test::slurp(plain / "recording.yaml").find("slip_episodes"), std::string::npos);
  std::filesystem::remove_all(plain);
  std::filesystem::remove_all(slip);
}

}  // namespace
}  // namespace cairn::sim
