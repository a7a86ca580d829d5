// No heap after init (ARCHITECTURE.md) on the planar range-bearing path: 5000 predict + update cycles with
// landmark creation from first observations, range-bearing blocks, the batched update and removal.
#include <gtest/gtest.h>

#include "cairn/test/alloc_guard.hpp"
#include "planar_sim.hpp"

namespace cairn::estimation {
namespace {

TEST(PlanarSlamZeroHeap, LongRunWithCreationUpdatesAndRemovalTouchesNoHeap) {
  ASSERT_TRUE(test::alloc_guard_active());
  test::PlanarSim sim(42);
  PinholeProjection projection;
  CameraRig rig;
  rig.projection = &projection;
  Estimator est;
  ASSERT_EQ(est.init(sim.config(7 + 3 * test::PlanarSim::kLandmarks), rig), Status::kOk);
  std::array<LandmarkId, test::PlanarSim::kLandmarks> ids{};
  double nees = 0.0;
  EXPECT_NO_HEAP({
    for (int round = 0; round < 10; ++round) {
      nees += test::run_planar_slam(sim, est, 500, ids);
      // Remove two landmarks each round so that creation runs again.
      for (int i = round % 3; i < test::PlanarSim::kLandmarks; i += 6) {
        if (ids[static_cast<std::size_t>(i)] != kInvalidLandmarkId) {
          (void)est.remove_landmark(ids[static_cast<std::size_t>(i)]);
          ids[static_cast<std::size_t>(i)] = kInvalidLandmarkId;
        }
      }
    }
  });
  EXPECT_GT(est.health().updates, 4900u);
  EXPECT_GT(est.health().deleted, 5u);
  EXPECT_EQ(est.health().faults, 0u);
  EXPECT_GT(nees, 0.0);
}

}  // namespace
}  // namespace cairn::estimation
