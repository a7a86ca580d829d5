// Planar EKF-SLAM with range-bearing observations and correlated initialisation on a simulated scene whose
// noise is drawn from the filter's own models: the pose NEES averaged over Monte-Carlo runs lies in the 95 %
// band of its χ² distribution, the landmark map converges, and the planar hold keeps z, roll and pitch at 0.
#include <cmath>

#include <gtest/gtest.h>

#include "planar_sim.hpp"

namespace cairn::estimation {
namespace {

TEST(PlanarSlam, PoseNeesOverMonteCarloRunsIsInsideTheChiSquareBand) {
  constexpr int kRuns = 30, kSteps = 300;
  double sum = 0.0;
  double map_err = 0.0;
  int map_n = 0;
  for (int run = 0; run < kRuns; ++run) {
    test::PlanarSim sim(1000u + static_cast<unsigned>(run));
    PinholeProjection projection;
    CameraRig rig;
    rig.projection = &projection;
    Estimator est;
    ASSERT_EQ(est.init(sim.config(7 + 3 * test::PlanarSim::kLandmarks), rig), Status::kOk);
    std::array<LandmarkId, test::PlanarSim::kLandmarks> ids{};
    const double nees = test::run_planar_slam(sim, est, kSteps, ids);
    ASSERT_GE(nees, 0.0);
    sum += nees;
    EXPECT_EQ(est.health().faults, 0u);
    // The planar hold: the robot's height, roll and pitch never leave 0.
    EXPECT_EQ(est.state().mean()(2), 0.0);
    EXPECT_EQ(est.state().mean()(4), 0.0);
    EXPECT_EQ(est.state().mean()(5), 0.0);
    for (int i = 0; i < test::PlanarSim::kLandmarks; ++i) {
      if (ids[static_cast<std::size_t>(i)] == kInvalidLandmarkId) continue;
      const LandmarkEntry* e = est.landmark(ids[static_cast<std::size_t>(i)]);
      // Relative to the robot (the map's absolute frame drifts with the robot: SLAM's gauge).
      const Eigen::Vector2d rel_est = est.state().segment<3>(e->offset).head<2>() - est.robot_pose().t.head<2>();
      const Eigen::Vector2d rel_true = sim.landmarks[static_cast<std::size_t>(i)] - sim.truth.head<2>();
      map_err += (rel_est - rel_true).squaredNorm();
      ++map_n;
    }
  }
  // Mean of kRuns·kSteps (correlated) 3-dof NEES values: the 95 % band of the mean of kRuns independent
  // χ²₃ per step is 3 ± 1.96·√(6/kRuns) ≈ [2.12, 3.88]; averaging over steps only narrows it.
  const double mean = sum / kRuns;
  std::printf("planar SLAM: mean pose NEES %.3f over %d runs x %d steps; landmark-relative RMS %.4f m\n", mean, kRuns,
              kSteps, std::sqrt(map_err / map_n));
  EXPECT_GT(mean, 3.0 - 1.96 * std::sqrt(6.0 / kRuns));
  EXPECT_LT(mean, 3.0 + 1.96 * std::sqrt(6.0 / kRuns));
  EXPECT_LT(std::sqrt(map_err / map_n), 0.15);
}

}  // namespace
}  // namespace cairn::estimation
