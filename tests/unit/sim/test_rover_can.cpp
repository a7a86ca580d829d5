// The rover recording's CAN traffic decoded by the flight software's own decoder (fsw/odometry): every frame
// passes the validator, wheel odometry with the true parameters and no slip tracks the ground truth within the
// slip budget, and the gyro integrates to the true attitude within the bias budget.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "cairn/candump/candump.hpp"
#include "cairn/odometry/dbc.hpp"
#include "cairn/odometry/rover_samples.hpp"
#include "cairn/sim/rover_recording.hpp"
#include "rover_test_util.hpp"

namespace cairn::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

class RoverCan : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::filesystem::path(test::temp_dir("can"));
    RoverOptions o;
    o.out = *dir_;
    o.seed = 7;
    o.camera = false;
    stats_ = generate_rover_recording(o);
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }
  static std::filesystem::path* dir_;
  static RoverStats stats_;
};
std::filesystem::path* RoverCan::dir_ = nullptr;
RoverStats RoverCan::stats_;

TEST_F(RoverCan, EveryFrameDecodesAndPassesTheValidatorAndOdometryAndGyroTrackGroundTruth) {
  auto tables = std::make_unique<odometry::DbcTables>();
  odometry::DbcParseError error;
  ASSERT_TRUE(ok(odometry::load_dbc(CAIRN_SOURCE_DIR "/config/rover.dbc", *tables, error)));
  odometry::RoverFrameDecoder decoder;
  ASSERT_TRUE(ok(decoder.init(*tables)));

  const auto gt = test::read_tum(*dir_ / "groundtruth.tum");
  ASSERT_GT(gt.size(), 11000u);  // the 112.7-s default drive at 100 Hz
  EXPECT_NEAR(gt.front().t, 1000.0, 1e-9);  // the recording's timeline starts at 1000 s

  // Wheel odometry, zero slip assumed, true wheel radius and track.
  const double r = 0.15, W = 0.60, ticks = 4096.0;
  const double m_per_tick = 2.0 * kPi * r / ticks;
  double x = 0.0, y = 0.0, yaw = 0.0, wheel_distance = 0.0;
  // Gyro: attitude from the ground truth's first pose, integrated with the nominal 5 ms period.
  Eigen::Quaterniond q(gt.front().q[0], gt.front().q[1], gt.front().q[2], gt.front().q[3]);
  double gyro_yaw = gt.front().yaw();
  std::size_t lines = 0, wheel = 0, gyro = 0, accel = 0;
  std::int64_t last_ns = 0;
  Eigen::Vector3d accel_sum = Eigen::Vector3d::Zero();
  std::size_t accel_at_rest = 0;
  std::ifstream in(*dir_ / "can.log");
  std::string line;
  while (std::getline(in, line)) {
    hal::CanFrame f;
    candump::IfaceName iface;
    ASSERT_TRUE(ok(candump::parse_line(line, f, iface))) << line;
    ++lines;
    EXPECT_GE(f.time.ns, last_ns) << "log not in time order at line " << lines;
    last_ns = f.time.ns;
    odometry::RoverSample s;
    ASSERT_TRUE(ok(decoder.decode(f, s))) << line;
    if (s.kind == odometry::SampleKind::kWheel) {
      ++wheel;
      if (s.wheel.first) continue;
      const double dl = s.wheel.left_delta * m_per_tick, dr = s.wheel.right_delta * m_per_tick;
      const double ds = 0.5 * (dl + dr), dyaw = (dr - dl) / W;
      x += ds * std::cos(yaw + 0.5 * dyaw);
      y += ds * std::sin(yaw + 0.5 * dyaw);
      yaw += dyaw;
      wheel_distance += std::abs(ds);
    } else if (s.kind == odometry::SampleKind::kGyro) {
      ++gyro;
      const Eigen::Vector3d w(s.gyro.rate[0], s.gyro.rate[1], s.gyro.rate[2]);
      EXPECT_FALSE(s.gyro.saturated);
      const double dt = 0.005;
      const Eigen::Quaterniond dq(Eigen::AngleAxisd(w.norm() * dt, w.norm() > 0 ? Eigen::Vector3d(w.normalized()) : Eigen::Vector3d::UnitZ()));
      auto heading = [](const Eigen::Quaterniond& qq) {
        const Eigen::Matrix3d R = qq.toRotationMatrix();
        return std::atan2(R(1, 0), R(0, 0));
      };
      const double before = heading(q);
      q = (q * dq).normalized();
      const double after = heading(q);
      gyro_yaw += wrap(after - before);
    } else if (s.kind == odometry::SampleKind::kAccel) {
      ++accel;
      if ((f.time.ns - 1'000'000'000'000LL) < 900'000'000LL) {  // the first 0.9 s: at rest
        accel_sum += Eigen::Vector3d(s.accel.specific_force[0], s.accel.specific_force[1], s.accel.specific_force[2]);
        ++accel_at_rest;
      }
    }
  }
  const auto& c = decoder.validator().counters();
  EXPECT_EQ(c.accepted, lines);
  EXPECT_EQ(c.bad_checksum + c.repeated_counter + c.counter_jumps + c.wrong_length + c.unknown_id, 0u);
  EXPECT_EQ(c.frames_lost, 0u);
  EXPECT_EQ(lines, stats_.can_frames);
  // Rates: 200 Hz gyro and accelerometer, 100 Hz wheels, over the whole drive.
  EXPECT_NEAR(static_cast<double>(gyro), stats_.duration_s * 200.0, 2.0);
  EXPECT_EQ(gyro, accel);
  EXPECT_NEAR(static_cast<double>(wheel), stats_.duration_s * 100.0, 2.0);

  // At rest the accelerometer reads gravity along the body's z (the terrain tilts it by a few degrees).
  const Eigen::Vector3d g = accel_sum / static_cast<double>(accel_at_rest);
  EXPECT_NEAR(g.norm(), 9.80665, 0.01);
  EXPECT_GT(g.z(), 9.7);

  // Ground-truth path length and heading (planar).
  double gt_distance = 0.0, gt_rotation = 0.0;
  for (std::size_t i = 1; i < gt.size(); ++i) {
    gt_distance += std::hypot(gt[i].p[0] - gt[i - 1].p[0], gt[i].p[1] - gt[i - 1].p[1]);
    gt_rotation += std::abs(wrap(gt[i].yaw() - gt[i - 1].yaw()));
  }
  double gt_yaw = 0.0;
  for (std::size_t i = 1; i < gt.size(); ++i) gt_yaw += wrap(gt[i].yaw() - gt[i - 1].yaw());
  EXPECT_NEAR(gt_distance, stats_.distance_m, 0.05 * stats_.distance_m);
  // Slip budget: the wheels turn (1 + s) x the travel, s = 0.01 +- 0.006, up to +0.015 more in turns.
  const double distance_ratio = wheel_distance / gt_distance;
  std::printf("wheel distance / true: %.4f; wheel yaw %.3f rad vs true %.3f (rotation %.3f)\n", distance_ratio, yaw,
              gt_yaw, gt_rotation);
  EXPECT_GT(distance_ratio, 1.003);
  EXPECT_LT(distance_ratio, 1.03);
  // Differential slip makes a skid-steer over-read its turns by a few percent, never by more than 12%.
  EXPECT_GT(yaw - gt_yaw, 0.0);
  EXPECT_LT(std::abs(yaw - gt_yaw), 0.12 * gt_rotation);
  const double end_error = std::hypot(x - gt.back().p[0], y - gt.back().p[1]);
  std::printf("wheel-only dead reckoning: end error %.2f m over %.1f m (%.1f%%)\n", end_error, gt_distance,
              100.0 * end_error / gt_distance);

  // Gyro: the true yaw plus the integrated bias. The initial bias is in recording.yaml.
  const std::string yaml = test::slurp(*dir_ / "recording.yaml");
  const auto at = yaml.find("initial_bias: [");
  ASSERT_NE(at, std::string::npos);
  double bx = 0, by = 0, bz = 0;
  ASSERT_EQ(std::sscanf(yaml.c_str() + at, "initial_bias: [%lf, %lf, %lf]", &bx, &by, &bz), 3);
  EXPECT_LT(std::abs(bz), 0.01);
  const double T = stats_.duration_s;
  const double gyro_error = gyro_yaw - (gt.front().yaw() + gt_yaw);
  std::printf("gyro yaw error %.4f rad; initial bias z %.5f rad/s x %.0f s = %.4f rad\n", gyro_error, bz, T, bz * T);
  // Residual after the initial bias: the random walk (2e-5 rad/s^2/sqrt(Hz): ~0.02 rad 1-sigma over 150 s),
  // white noise (~0.002 rad) and the terrain tilt between body z and world z.
  EXPECT_NEAR(gyro_error, bz * T, 0.08);
}

}  // namespace
}  // namespace cairn::sim
