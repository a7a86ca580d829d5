// Issue 10: MRCLAM Dataset 6 Robot 1 through cairn's real path — WHEEL_ENCODERS CAN frames through the rover
// decoder into the unicycle model, barcode sightings as range-bearing updates with known association — scored
// against Vicon. The bounds sit just above what this build measures (docs/real-data.md), so a regression of
// the models, the update or the tuning fails here; the replay loop must not touch the heap.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <unistd.h>

#include "cairn/mrclam/mrclam.hpp"
#include "cairn/mrclam/slam2d.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/shared_data.hpp"

namespace {

void arm() { cairn::test::alloc_guard_arm(); }
void disarm() { cairn::test::alloc_guard_disarm(); }

TEST(MrclamSlam, Robot1BeatsDeadReckoningAndMapsTheLandmarksWithoutHeap) {
  CAIRN_REQUIRE_SHARED_DATA(src, "mrclam-ds6");
  const std::filesystem::path rec =
      std::filesystem::temp_directory_path() / ("cairn-mrclam-slam-it-" + std::to_string(::getpid()));
  const cairn::mrclam::EncodeResult enc = cairn::mrclam::encode_robot(src, 1, rec);
  EXPECT_GT(enc.detections, 1500u);      // 1534 landmark sightings
  EXPECT_GT(enc.robot_sightings, 300u);  // the other robots' barcodes, left out
  const cairn::mrclam::DeadReckonResult dr = cairn::mrclam::dead_reckon(rec);
  cairn::mrclam::Slam2dOptions o = cairn::mrclam::mrclam_slam_options();
  o.heap_arm = arm;
  o.heap_disarm = disarm;
  const cairn::mrclam::Slam2dResult r = cairn::mrclam::run_slam2d(rec, o);
  const cairn::test::AllocCounts heap = cairn::test::alloc_guard_counts();
  ASSERT_TRUE(r.aligned.ok()) << r.aligned.error;
  std::printf("Robot1 SLAM: ATE %.3f m (SE(2)), %.3f m unaligned; DR %.3f m; landmark RMS %.3f m over %zu; "
              "NEES %.2f; %zu accepted, %zu gated; heap calls %llu\n",
              r.aligned.ate_rmse_m, r.unaligned.ate_rmse_m, dr.aligned.ate_rmse_m, r.landmark_rms_m,
              r.landmarks_compared, r.nees_mean, r.accepted, r.gated,
              static_cast<unsigned long long>(heap.total()));
  EXPECT_EQ(heap.total(), 0u);
  EXPECT_EQ(r.rejected_frames, 0u);
  EXPECT_EQ(r.prediction_failures, 0u);
  EXPECT_EQ(r.update_failures, 0u);
  EXPECT_EQ(r.faults, 0u);
  EXPECT_EQ(r.landmarks, 15);
  EXPECT_EQ(r.landmarks_compared, 15u);
  // Issue 10's targets (measured 0.173 m, 0.174 m, NEES 5.3).
  EXPECT_LT(r.aligned.ate_rmse_m, 0.20);
  EXPECT_LT(r.aligned.ate_rmse_m, 0.5 * dr.aligned.ate_rmse_m);
  EXPECT_LT(r.landmark_rms_m, 0.20);
  EXPECT_GT(r.nees_mean, 1.0);
  EXPECT_LT(r.nees_mean, 8.0);
  // Most sightings are used: the gate is for outliers, not for a diverged filter.
  EXPECT_GT(r.accepted, 9 * r.gated);
  std::filesystem::remove_all(rec);
}

}  // namespace
