// Real robot odometry: the MRCLAM Dataset 6 odometry of Robots 1-5 encoded as rover.dbc
// WHEEL_ENCODERS frames, replayed through the rover decoder and the motion model without a gyro, and scored
// against the Vicon ground truth. The numbers printed here are the SLAM's dead-reckoning baseline.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "cairn/mrclam/mrclam.hpp"
#include "cairn/test/shared_data.hpp"

namespace {

TEST(MrclamDeadReckoning, Dataset6RobotsReplayCleanlyAndDriftAsPlainDeadReckoningDoes) {
  CAIRN_REQUIRE_SHARED_DATA(src, "mrclam-ds6");
  const std::filesystem::path tmp = std::filesystem::temp_directory_path() /
                                    ("cairn-mrclam-it-" + std::to_string(::getpid()));
  std::size_t rollovers = 0;
  std::size_t wrapped = 0;
  std::printf("robot  frames  path[m]  ATE_se3[m]  ATE_unaligned[m]  final_unaligned[m]  drift[%%]\n");
  for (int robot = 1; robot <= 5; ++robot) {
    SCOPED_TRACE("Robot" + std::to_string(robot));
    const std::filesystem::path rec = tmp / ("robot" + std::to_string(robot));
    const cairn::mrclam::EncodeResult enc = cairn::mrclam::encode_robot(src, robot, rec);
    ASSERT_GT(enc.frames, 10'000u);  // ~15 min at 100 Hz
    rollovers += enc.left_rollovers + enc.right_rollovers;

    const cairn::mrclam::DeadReckonResult dr = cairn::mrclam::dead_reckon(rec);
    // Every frame of the generated log decodes and validates.
    EXPECT_EQ(dr.lines_malformed, 0u);
    EXPECT_EQ(dr.frames, enc.frames);
    EXPECT_EQ(dr.wheel_samples, enc.frames);
    EXPECT_EQ(dr.rejected, 0u);
    EXPECT_EQ(dr.bad_checksum, 0u);
    EXPECT_EQ(dr.counter_errors, 0u);
    EXPECT_EQ(dr.frames_lost, 0u);
    EXPECT_EQ(dr.delta_mismatches, 0u);
    EXPECT_EQ(dr.prediction_failures, 0u);
    EXPECT_EQ(dr.predictions, enc.frames - 1);
    wrapped += dr.wrapped_deltas;
    // The decoded travel is the source's, to the tick (the robots only drive forwards, so |v| = v).
    const double m = cairn::mrclam::WheelParameters{}.metres_per_tick();
    EXPECT_NEAR(0.5 * static_cast<double>(dr.left_ticks + dr.right_ticks) * m, enc.exact_distance_m, 2 * m);

    ASSERT_TRUE(dr.aligned.ok()) << dr.aligned.error;
    ASSERT_TRUE(dr.unaligned.ok()) << dr.unaligned.error;
    std::printf("%5d  %6zu  %7.2f  %10.3f  %16.3f  %18.3f  %8.2f\n", robot, dr.wheel_samples,
                dr.unaligned.path_length_m, dr.aligned.ate_rmse_m, dr.unaligned.ate_rmse_m,
                dr.unaligned.final_error_m, dr.unaligned.final_error_pct);
    // Plain dead reckoning is off by 1.8-4.2 m RMS on these robots: a loose plausibility band.
    EXPECT_TRUE(std::isfinite(dr.aligned.ate_rmse_m));
    EXPECT_GT(dr.aligned.ate_rmse_m, 0.5);
    EXPECT_LT(dr.aligned.ate_rmse_m, 10.0);
    EXPECT_GT(dr.unaligned.ate_rmse_m, 0.5);
    EXPECT_LT(dr.unaligned.ate_rmse_m, 10.0);
    // Alignment can only lower the RMSE (the identity is one of the candidates).
    EXPECT_LE(dr.aligned.ate_rmse_m, dr.unaligned.ate_rmse_m + 1e-9);
    // Most of the estimate is matched to ground truth (Robot 1's Vicon record ends ~2 min early).
    EXPECT_GT(dr.unaligned.matched, dr.estimate.size() / 2);
    EXPECT_GT(dr.unaligned.path_length_m, 30.0);
  }
  // The counters start just below 2^24, so every robot's log wraps and the replay crossed the wraps.
  EXPECT_GE(rollovers, 10u);
  EXPECT_EQ(wrapped, rollovers);
  std::filesystem::remove_all(tmp);
}

}  // namespace
