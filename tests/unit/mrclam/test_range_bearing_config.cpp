// The range-bearing SLAM's two inputs besides the data (tools/mrclam range_bearing_config.hpp): the one settings
// file (config/range-bearing.yaml) and a recording's calibration section. Both are read like cairn-fsw's
// configuration: a bad or unknown key stops the run with its file and line, and a recording written before the
// calibration moved into it says to convert it again.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "cairn/mrclam/range_bearing_config.hpp"
#include "cairn/mrclam/slam2d.hpp"

namespace {

namespace fs = std::filesystem;
using cairn::mrclam::RangeBearingSettings;

class RangeBearingConfig : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("cairn-rb-config-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  // The shipped file's text, to edit one line of it.
  static std::string shipped() {
    std::ifstream in(cairn::mrclam::default_range_bearing_config());
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }
  // The message of what `f` throws (empty when it does not).
  template <class F>
  static std::string error_of(F f) {
    try {
      f();
    } catch (const std::exception& e) {
      return e.what();
    }
    return {};
  }

  fs::path dir_;
};

TEST_F(RangeBearingConfig, ChiSquareQuantilesAreExact) {
  // Reference values: the χ² table (e.g. NIST/SEMATECH e-Handbook, 1.3.6.7.4), to its 3 decimals.
  EXPECT_NEAR(cairn::mrclam::chi2_quantile(1, 0.95), 3.841, 5e-4);
  EXPECT_NEAR(cairn::mrclam::chi2_quantile(2, 0.99), 9.210, 5e-4);
  EXPECT_NEAR(cairn::mrclam::chi2_quantile(3, 0.99), 11.345, 5e-4);
  EXPECT_NEAR(cairn::mrclam::chi2_quantile(6, 0.99), 16.812, 5e-4);
  // χ²(2) has the closed form −2 ln(1 − p).
  EXPECT_NEAR(cairn::mrclam::chi2_quantile(2, 0.999999), -2.0 * std::log(1e-6), 1e-6);
  EXPECT_THROW((void)cairn::mrclam::chi2_quantile(2, 1.0), std::invalid_argument);
}

TEST_F(RangeBearingConfig, TheShippedFileReadsAndItsGatesAreTheirQuantiles) {
  const RangeBearingSettings s = cairn::mrclam::read_range_bearing_settings(cairn::mrclam::default_range_bearing_config());
  EXPECT_NEAR(s.gate_chi2(2), 9.21, 0.005);
  EXPECT_NEAR(s.gate_chi2(3), 11.34, 0.01);
  EXPECT_GT(s.new_landmark_chi2(), s.gate_chi2(2));
  EXPECT_GE(s.reject_chi2(), s.huber_k * s.huber_k);
  EXPECT_GT(s.state_capacity, 8 + 3 * 300);
}

TEST_F(RangeBearingConfig, AnUnknownKeyStopsTheRunWithItsFileAndLine) {
  std::string text = shipped();
  const std::string anchor = "  huber_k:";
  const std::size_t at = text.find(anchor);
  ASSERT_NE(at, std::string::npos);
  text.insert(at, "  huber_c: 1.5\n");
  const std::size_t line = static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n')) + 1;
  const fs::path p = write("range-bearing.yaml", text);
  const std::string e = error_of([&] { (void)cairn::mrclam::read_range_bearing_settings(p); });
  EXPECT_NE(e.find(p.string() + ":" + std::to_string(line) + ":"), std::string::npos) << e;
  EXPECT_NE(e.find("robust.huber_c: unknown key"), std::string::npos) << e;
}

TEST_F(RangeBearingConfig, AProbabilityOutsideItsRangeNamesTheKeyAndTheRange) {
  std::string text = shipped();
  const std::string from = "gate_probability: 0.99";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "gate_probability: 9.21");  // a quantile where a probability goes
  const fs::path p = write("range-bearing.yaml", text);
  const std::string e = error_of([&] { (void)cairn::mrclam::read_range_bearing_settings(p); });
  EXPECT_NE(e.find("association.gate_probability: expected a number in [0.5, "), std::string::npos) << e;
  EXPECT_NE(e.find("got 9.21"), std::string::npos) << e;
}

TEST_F(RangeBearingConfig, ARecordingWithoutCalibrationSaysToConvertItAgain) {
  write("recording.yaml", "format: cairn-recording\nversion: 1\ndetections:\n  file: detections.csv\n");
  const std::string e = error_of([&] { (void)cairn::mrclam::read_recording_calibration(dir_); });
  EXPECT_NE(e.find((dir_ / "recording.yaml").string() + ": no 'calibration' section"), std::string::npos) << e;
  EXPECT_NE(e.find("convert it again"), std::string::npos) << e;
  // The runner's entry point says the same before it reads anything else.
  const std::string run = error_of([&] { (void)cairn::mrclam::load_slam_options(dir_); });
  EXPECT_EQ(run, e);
}

TEST_F(RangeBearingConfig, CalibrationRoundTripsThroughItsYaml) {
  cairn::mrclam::RecordingCalibration c;
  c.range_sensor.model = cairn::mrclam::RangeModel::kDepth;
  c.range_sensor.offset_m = 0.1234;
  c.range_sensor.scale = 1.0056;
  c.range_sensor.sigma_m = 0.04;
  c.range_sensor.sigma_per_m = 0.03;
  c.range_sensor.bearing_sigma_rad = 0.015;
  c.range_sensor.min_range_m = 0.2;
  c.range_sensor.provenance = "fitted on \"robots\" 2-5";
  c.odometry.yaw_rate_scale = 0.95;
  c.odometry.speed_scale = 0.94;
  c.odometry.noise.speed_sigma = 0.031;
  c.odometry.noise.yaw_rate_sigma = 0.021;
  c.odometry.noise.lateral_sigma = 0.004;
  c.odometry.turn_bias_mean = -0.04;
  c.odometry.turn_bias_sigma = 0.15;
  c.odometry.noise.yaw_per_metre_random_walk = 0.011;
  c.odometry.provenance = "odometry";
  write("recording.yaml", "format: cairn-recording\nversion: 1\n" + cairn::mrclam::calibration_yaml(c));
  const cairn::mrclam::RecordingCalibration r = cairn::mrclam::read_recording_calibration(dir_);
  EXPECT_EQ(r.range_sensor.model, cairn::mrclam::RangeModel::kDepth);
  EXPECT_DOUBLE_EQ(r.range_sensor.offset_m, 0.1234);
  EXPECT_DOUBLE_EQ(r.range_sensor.scale, 1.0056);
  EXPECT_DOUBLE_EQ(r.range_sensor.sigma_per_m, 0.03);
  EXPECT_DOUBLE_EQ(r.range_sensor.bearing_sigma_rad, 0.015);
  EXPECT_DOUBLE_EQ(r.range_sensor.min_range_m, 0.2);
  EXPECT_TRUE(std::isinf(r.range_sensor.max_range_m));  // absent: no limit
  EXPECT_EQ(r.range_sensor.provenance, c.range_sensor.provenance);
  EXPECT_EQ(r.odometry.kind, cairn::mrclam::OdometryKind::kDifferential);
  EXPECT_DOUBLE_EQ(r.odometry.yaw_rate_scale, 0.95);
  EXPECT_DOUBLE_EQ(r.odometry.speed_scale, 0.94);
  EXPECT_DOUBLE_EQ(r.odometry.noise.yaw_rate_sigma, 0.021);
  EXPECT_DOUBLE_EQ(r.odometry.turn_bias_mean, -0.04);
  EXPECT_DOUBLE_EQ(r.odometry.turn_bias_sigma, 0.15);
  EXPECT_DOUBLE_EQ(r.odometry.noise.yaw_per_metre_random_walk, 0.011);
}

TEST_F(RangeBearingConfig, ACalibrationKeyOfTheOtherOdometryKindIsAnError) {
  cairn::mrclam::RecordingCalibration c;
  c.odometry.kind = cairn::mrclam::OdometryKind::kAckermann;
  c.odometry.steering_sigma = 0.02;
  std::string text = "format: cairn-recording\nversion: 1\n" + cairn::mrclam::calibration_yaml(c);
  ASSERT_EQ(text.find("yaw_rate_scale"), std::string::npos);  // not an Ackermann key
  text.insert(text.find("    provenance: ", text.find("odometry:")), "    yaw_rate_scale: 0.95\n");
  write("recording.yaml", text);
  const std::string e = error_of([&] { (void)cairn::mrclam::read_recording_calibration(dir_); });
  EXPECT_NE(e.find("calibration.odometry.yaw_rate_scale: unknown key"), std::string::npos) << e;
}

TEST_F(RangeBearingConfig, SetOverridesOneSettingOrCalibrationValueAndRefusesUnknownKeys) {
  cairn::mrclam::Slam2dOptions o;
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "gate_probability=0.95"));
  EXPECT_DOUBLE_EQ(o.settings.gate_probability, 0.95);
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "range_offset_m=0.1"));
  EXPECT_DOUBLE_EQ(o.calibration.range_sensor.offset_m, 0.1);
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "gate_probability=9.21"));  // not a probability
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "gate_chi2=9.21"));         // the old key
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "huber_k=1.3x"));
  // FastSLAM's own settings (the fastslam section): M and the seed are whole numbers, M at least 1.
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "fastslam_particles=12"));
  EXPECT_EQ(o.settings.fastslam.particles, 12);
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "fastslam_seed=7"));
  EXPECT_EQ(o.settings.fastslam.seed, 7u);
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "fastslam_resample_threshold=1"));
  EXPECT_DOUBLE_EQ(o.settings.fastslam.resample_threshold, 1.0);
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "fastslam_particles=0"));
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "fastslam_particles=2.5"));
  EXPECT_EQ(o.settings.fastslam.particles, 12);
  // The RBPF's (the rbpf section): the same keys, its own values.
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "rbpf_particles=40"));
  EXPECT_TRUE(cairn::mrclam::set_slam_option(o, "rbpf_seed=3"));
  EXPECT_EQ(o.settings.rbpf.particles, 40);
  EXPECT_EQ(o.settings.rbpf.seed, 3u);
  EXPECT_EQ(o.settings.fastslam.particles, 12);
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "rbpf_particles=0"));
  EXPECT_FALSE(cairn::mrclam::set_slam_option(o, "rbpf_bogus=1"));
}

TEST_F(RangeBearingConfig, TheFastSlamSectionReadsAndABadParticleCountNamesItsKey) {
  const RangeBearingSettings s = cairn::mrclam::read_range_bearing_settings(cairn::mrclam::default_range_bearing_config());
  EXPECT_EQ(s.rbpf.particles, 100);  // seed 004's M, its own section
  EXPECT_EQ(s.rbpf.seed, 1u);
  EXPECT_EQ(s.fastslam.particles, 30);
  EXPECT_EQ(s.fastslam.seed, 1u);
  EXPECT_DOUBLE_EQ(s.fastslam.resample_threshold, 0.5);
  EXPECT_FALSE(s.fastslam.estimate_turn_bias);
  std::string text = shipped();
  const std::string key = "  particles: 30\n";
  const std::size_t at = text.find(key);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, key.size(), "  particles: 0\n");
  const std::string e = error_of([&] { (void)cairn::mrclam::read_range_bearing_settings(write("zero.yaml", text)); });
  EXPECT_NE(e.find("zero.yaml:"), std::string::npos) << e;
  EXPECT_NE(e.find("particles"), std::string::npos) << e;
}

}  // namespace
