// The simulated rover equals config/rover.yaml, the configuration cairn-fsw flies with (rover geometry, camera,
// gyro noise): a recording of the default preset is estimated with the right model.
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "cairn/sim/rover_recording.hpp"

namespace cairn::sim {
namespace {

TEST(RoverConfig, SimulatedRoverEqualsConfigRoverYaml) {
  const YAML::Node root = YAML::LoadFile(CAIRN_SOURCE_DIR "/config/rover.yaml");
  const RoverOptions o;
  EXPECT_DOUBLE_EQ(root["rover"]["wheel_radius_m"].as<double>(), o.rover.wheel_radius);
  EXPECT_DOUBLE_EQ(root["rover"]["track_width_m"].as<double>(), o.rover.track_width);
  EXPECT_EQ(root["rover"]["ticks_per_revolution"].as<int>(), o.rover.ticks_per_revolution);
  EXPECT_DOUBLE_EQ(root["gyro"]["noise_density"].as<double>(), o.noise.gyro_noise_density);
  EXPECT_DOUBLE_EQ(root["gyro"]["bias_random_walk"].as<double>(), o.noise.gyro_bias_walk);
  const YAML::Node cam = root["camera"];
  EXPECT_EQ(cam["width"].as<int>(), o.width);
  EXPECT_EQ(cam["height"].as<int>(), o.height);
  EXPECT_DOUBLE_EQ(cam["rate_hz"].as<double>(), o.fps);
  const vision::LensParams lens = rover_lens(o);
  const auto k = cam["lens"]["intrinsics"].as<std::vector<double>>();
  ASSERT_EQ(k.size(), 4u);
  EXPECT_DOUBLE_EQ(k[0], lens.fx);
  EXPECT_DOUBLE_EQ(k[1], lens.fy);
  EXPECT_DOUBLE_EQ(k[2], lens.cx);
  EXPECT_DOUBLE_EQ(k[3], lens.cy);
  EXPECT_EQ(cam["lens"]["model"].as<std::string>(), "pinhole");
  const auto T = cam["T_body_camera"].as<std::vector<double>>();
  ASSERT_EQ(T.size(), 16u);
  const Eigen::Matrix3d R = o.rover.R_body_camera();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(T[static_cast<std::size_t>(4 * i + j)], R(i, j), 1e-7) << i << j;
    EXPECT_DOUBLE_EQ(T[static_cast<std::size_t>(4 * i + 3)], o.rover.t_body_camera[i]);
  }
}

}  // namespace
}  // namespace cairn::sim
