// RoverSlam's constant-velocity mode (no odometry: only frames) and lost mode (frames without features), on the
// synthetic world of tests/unit/rover_slam, every frame under the allocation guard.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "cairn/test/alloc_guard.hpp"
#include "rover_slam_support.hpp"

namespace cairn::estimation {
namespace {

using test::World;
using test::WorldConfig;

struct ModeRun {
  double ate = 0.0;          // position RMSE against the truth, no alignment
  double final_error = 0.0;
  double path = 0.0;
  int frames = 0;
  bool lost_seen = false;
  int first_lost_frame = -1;
  int first_recovered_frame = -1;
  double max_error_after_recovery = 0.0;
};

// Frames in [blank_from, blank_to) arrive with no feature (a black image gives none). With `odometry` false the
// CAN inputs never reach the SLAM (a camera alone).
ModeRun run(World& world, RoverSlam& slam, vision::FeatureFrame& frame, bool odometry, int blank_from = -1,
            int blank_to = -1) {
  ModeRun r;
  double se = 0.0;
  Eigen::Vector3d last = world.pose(0).t;
  for (int k = 0; k <= world.steps(); ++k) {
    if (odometry) (void)slam.predict_to(world.time(k), world.input(k));
    if (!world.is_frame(k)) continue;
    world.observe(k, frame);
    if (r.frames >= blank_from && r.frames < blank_to) frame.count = 0;
    bool heap = false;
    {
      test::AllocGuardScope guard;
      (void)slam.process_frame(world.time(k), frame);
      heap = guard.counts().total() != 0;
    }
    EXPECT_FALSE(heap) << "frame " << r.frames << " touched the heap";
    const Eigen::Vector3d e = slam.estimate().eta_map_body.t - world.pose(k).t;
    se += e.squaredNorm();
    r.final_error = e.norm();
    r.path += (world.pose(k).t - last).norm();
    last = world.pose(k).t;
    const RoverSlamHealth& h = slam.health();
    if (h.lost && r.first_lost_frame < 0) r.first_lost_frame = r.frames;
    if (!h.lost && r.first_lost_frame >= 0 && r.first_recovered_frame < 0) r.first_recovered_frame = r.frames;
    if (r.first_recovered_frame >= 0) r.max_error_after_recovery = std::max(r.max_error_after_recovery, e.norm());
    r.lost_seen = r.lost_seen || h.lost;
    ++r.frames;
  }
  r.ate = std::sqrt(se / std::max(1, r.frames));
  return r;
}

RoverSlamConfig constant_velocity_config() {
  RoverSlamConfig c = test::rover_slam_test_config();
  c.motion = RoverMotion::kConstantVelocity;
  c.constant_velocity.sigma_v = 0.2;      // the world drives at 0.5 m/s after a 2 s ramp
  c.constant_velocity.sigma_omega = 0.05;
  return c;
}

TEST(RoverSlamConstantVelocity, CameraAloneFollowsTheDriveWithTheThirteenStateModel) {
  ASSERT_TRUE(test::alloc_guard_active());
  WorldConfig wc;
  wc.duration_s = 40.0;
  auto world = std::make_unique<World>(wc);
  auto slam = std::make_unique<RoverSlam>();
  auto frame = std::make_unique<vision::FeatureFrame>();
  RoverSlamConfig c = constant_velocity_config();
  c.constant_velocity.sigma_v = 0.0;
  EXPECT_EQ(slam->init(c, world->lens(), world->extrinsic()), Status::kConfig);
  ASSERT_EQ(slam->init(constant_velocity_config(), world->lens(), world->extrinsic()), Status::kOk);
  EXPECT_EQ(slam->estimator().config().robot_dim, robot::kCameraDim);
  const ModeRun r = run(*world, *slam, *frame, /*odometry=*/false);
  std::printf("constant velocity: %d frames, path %.1f m, ATE %.3f m, final %.3f m, lost %d\n", r.frames, r.path, r.ate,
              r.final_error, r.lost_seen ? 1 : 0);
  // Without the images the model would stay at the start (the world starts at rest): an error of the whole path.
  EXPECT_GT(r.path, 15.0);
  EXPECT_LT(r.final_error, 0.07 * r.path);  // measured 0.78 m of 19.5 m (4.0 %)
  EXPECT_LT(r.ate, 0.04 * r.path);          // measured 0.50 m (2.6 %)
  EXPECT_FALSE(r.lost_seen);
  EXPECT_EQ(slam->estimator().health().faults, 0u);
}

TEST(RoverSlamLostMode, BlankFramesDeclareLostKeepPredictingAndTheMapIsRebuilt) {
  ASSERT_TRUE(test::alloc_guard_active());
  WorldConfig wc;
  wc.duration_s = 30.0;  // 300 frames at 10 Hz
  auto world = std::make_unique<World>(wc);
  auto frame = std::make_unique<vision::FeatureFrame>();
  for (const bool reinit : {false, true}) {
    auto slam = std::make_unique<RoverSlam>();
    RoverSlamConfig c = test::rover_slam_test_config();
    c.lost_reinitialise = reinit;
    ASSERT_EQ(slam->init(c, world->lens(), world->extrinsic()), Status::kOk);
    const ModeRun r = run(*world, *slam, *frame, /*odometry=*/true, 100, 130);
    const RoverSlamHealth& h = slam->health();
    std::printf("reinit %d: lost at frame %d, back at %d, lost frames %llu, reinitialisations %llu, ATE %.3f m, "
                "max error after recovery %.3f m\n",
                reinit ? 1 : 0, r.first_lost_frame, r.first_recovered_frame, (unsigned long long)h.frames_lost,
                (unsigned long long)h.map_reinitialisations, r.ate, r.max_error_after_recovery);
    // Lost after lost_after_frames blank frames; the flag is reported whether or not the map is rebuilt.
    EXPECT_EQ(r.first_lost_frame, 100 + c.lost_after_frames - 1);
    EXPECT_EQ(h.lost_events, 1u);
    EXPECT_EQ(h.recoveries, 1u);
    EXPECT_FALSE(h.lost);
    EXPECT_GE(r.first_recovered_frame, 130);
    EXPECT_LE(r.first_recovered_frame, 132);
    EXPECT_EQ(h.map_reinitialisations, reinit ? 1u : 0u);
    // The odometry carried the pose through the 3 s without images: tracking resumes near the truth.
    EXPECT_LT(r.max_error_after_recovery, 0.5);
    EXPECT_EQ(slam->estimator().health().faults, 0u);
  }
}

TEST(RoverSlamLostMode, ABlackoutShorterThanTheTriggerIsNotLost) {
  WorldConfig wc;
  wc.duration_s = 15.0;
  auto world = std::make_unique<World>(wc);
  auto frame = std::make_unique<vision::FeatureFrame>();
  auto slam = std::make_unique<RoverSlam>();
  RoverSlamConfig c = test::rover_slam_test_config();
  c.lost_reinitialise = true;
  ASSERT_EQ(slam->init(c, world->lens(), world->extrinsic()), Status::kOk);
  const ModeRun r = run(*world, *slam, *frame, true, 60, 60 + c.lost_after_frames - 1);
  EXPECT_FALSE(r.lost_seen);
  EXPECT_EQ(slam->health().lost_events, 0u);
  EXPECT_EQ(slam->health().map_reinitialisations, 0u);
}

TEST(RoverSlamLostMode, AShortBlackoutRecoversOnTheOldMapWithoutRebuildingIt) {
  WorldConfig wc;
  wc.duration_s = 15.0;
  auto world = std::make_unique<World>(wc);
  auto frame = std::make_unique<vision::FeatureFrame>();
  auto slam = std::make_unique<RoverSlam>();
  RoverSlamConfig c = test::rover_slam_test_config();
  c.lost_reinitialise = true;
  ASSERT_EQ(slam->init(c, world->lens(), world->extrinsic()), Status::kOk);
  // 8 blank frames: lost (5) but shorter than delete_after_misses (10), so the map is still there to match.
  const ModeRun r = run(*world, *slam, *frame, true, 60, 68);
  EXPECT_TRUE(r.lost_seen);
  EXPECT_EQ(r.first_recovered_frame, 68);
  EXPECT_EQ(slam->health().recoveries, 1u);
  EXPECT_EQ(slam->health().map_reinitialisations, 0u);
}

TEST(RoverSlamTrackBeforeIntegrate, ClutterStaysOutOfTheStateAndTheTrackStillHolds) {
  ASSERT_TRUE(test::alloc_guard_active());
  WorldConfig wc;
  wc.duration_s = 40.0;
  wc.clutter = 150;  // features that never repeat: a new random descriptor anywhere in the image, every frame
  auto world = std::make_unique<World>(wc);
  auto frame = std::make_unique<vision::FeatureFrame>();
  double ate[2] = {0, 0};
  std::uint64_t created[2] = {0, 0};
  std::uint64_t deleted[2] = {0, 0};
  for (const int delay : {0, 2}) {
    auto slam = std::make_unique<RoverSlam>();
    RoverSlamConfig c = test::rover_slam_test_config();
    c.tbi_frames = delay;
    ASSERT_EQ(slam->init(c, world->lens(), world->extrinsic()), Status::kOk);
    const ModeRun r = run(*world, *slam, *frame, true);
    const RoverSlamHealth& h = slam->health();
    const int i = delay > 0 ? 1 : 0;
    ate[i] = r.ate;
    created[i] = h.landmarks_created;
    deleted[i] = slam->estimator().health().deleted;
    std::printf("tbi %d: ATE %.3f m, landmarks created %llu, deleted %llu; candidates started %llu, promoted %llu, "
                "dropped %llu\n",
                delay, r.ate, (unsigned long long)h.landmarks_created, (unsigned long long)deleted[i],
                (unsigned long long)h.candidates_started, (unsigned long long)h.candidates_promoted,
                (unsigned long long)h.candidates_dropped);
    if (delay > 0) {
      EXPECT_EQ(h.candidates_promoted, h.landmarks_created);
      EXPECT_GT(h.candidates_dropped, 0u);
    } else {
      EXPECT_EQ(h.candidates_started, 0u);
    }
  }
  // Far fewer landmarks that die unmatched (the clutter never gets past candidate). The track holds, but it is
  // not better: measured ATE 0.33 m against 0.16 m without the delay (landmarks enter two frames later and fewer
  // of them), so the mode stays off by default (fsw/vision/README.md).
  EXPECT_LT(deleted[1], deleted[0] / 3);   // measured 203 against 945
  EXPECT_LT(created[1], created[0] / 2);   // 336 against 1058
  EXPECT_LT(ate[1], 0.5);
}

}  // namespace
}  // namespace cairn::estimation
