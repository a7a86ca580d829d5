// No heap after init (ARCHITECTURE.md) in FastSLAM 2.0 (PF-07) and the RBPF (PF-13): thousands of predictions
// and scans with maximum-likelihood or descriptor association, candidates, promotions, deletions and
// resampling, and with known association.
#include <gtest/gtest.h>

#include "cairn/particle/rbpf.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "fastslam_sim.hpp"

namespace cairn::particle {
namespace {

// M = 30 with small capacities, so that long runs fill them; the scene's sensor sees all round.
FastSlamConfig long_run_config(const test::PlanarSim& sim) {
  FastSlamConfig c;
  c.particles = 30;
  c.landmark_capacity = 24;
  c.candidate_capacity = 8;
  c.sensor = sim.sensor;
  c.visible_max_range = sim.max_range;
  c.visible_half_angle = 3.2;
  return c;
}

TEST(FastSlam2ZeroHeap, LongRunsWithCandidatesPromotionsDeletionsAndResamplingTouchNoHeap) {
  ASSERT_TRUE(test::alloc_guard_active());
  for (const bool keyed : {false, true}) {
    test::PlanarSim sim(77);
    sim.max_range = 5.0;  // landmarks leave and re-enter the view: misses, deletions, new candidates
    FastSlam2 f;
    ASSERT_EQ(f.init(long_run_config(sim), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    test::FastSlamRunScore s;
    EXPECT_NO_HEAP({ s = test::run_fastslam(sim, f, 3000, keyed); });
    EXPECT_EQ(s.steps, 3000);
    EXPECT_GT(f.health().resamples, 10u);
    if (!keyed) {
      EXPECT_GT(f.health().promoted, 12u);
      EXPECT_GT(f.health().candidates_deleted, 0u);
    }
    // Reading the estimate allocates nothing either.
    EXPECT_NO_HEAP({
      (void)f.mean_pose();
      (void)f.pose_covariance();
      (void)f.landmarks(f.best_particle());
    });
  }
}

TEST(RbpfZeroHeap, LongRunsWithDescriptorsTrackedCandidatesDeletionsAndResamplingTouchNoHeap) {
  ASSERT_TRUE(test::alloc_guard_active());
  test::PlanarSim sim(78);
  sim.max_range = 5.0;
  test::SceneDescriptors descriptors(5);
  FastSlam2 f;
  ASSERT_EQ(f.init(rbpf_config(long_run_config(sim), test::SceneDescriptors::kDim), PoseVector::Zero(),
                   PoseMatrix::Zero(), 3),
            Status::kOk);
  test::FastSlamRunScore s;
  EXPECT_NO_HEAP({ s = test::run_fastslam(sim, f, 3000, false, &descriptors); });
  EXPECT_EQ(s.steps, 3000);
  EXPECT_GT(f.health().resamples, 10u);
  EXPECT_GT(f.health().promoted, 12u);
  EXPECT_GT(f.health().candidates_deleted, 0u);
  EXPECT_NO_HEAP({
    (void)f.mean_pose();
    (void)f.landmarks(f.best_particle());
    (void)f.landmark_descriptor(f.best_particle(), 0);
  });
}

}  // namespace
}  // namespace cairn::particle
