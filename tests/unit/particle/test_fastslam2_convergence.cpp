// FastSLAM 2.0 converges on the synthetic planar scene (PF-03): a full circle among 12 landmarks with the
// filter's own noise, known association and maximum-likelihood association with delayed initialisation.
#include <cstdio>

#include <gtest/gtest.h>

#include "fastslam_sim.hpp"

namespace cairn::particle {
namespace {

using test::scene_config;

TEST(FastSlam2Convergence, KnownAssociationFollowsALoopFarBetterThanDeadReckoningAndKeepsItsParticles) {
  constexpr int kSteps = 630;  // one circle: 2π / 0.1 rad/s at 0.1 s
  double sum = 0.0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    test::PlanarSim sim(100u + seed);
    // A sensor far more precise than the odometry: the regime FastSLAM 2.0's proposal is made for. Drawn from the
    // motion model alone (FastSLAM 1.0) few particles land where the measurements put the robot, the weights
    // degenerate and the filter resamples at most scans.
    sim.sigma_r = 0.01;
    sim.sigma_b = 0.002;
    FastSlam2 f;
    ASSERT_EQ(f.init(scene_config(sim, 20, seed), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    const test::FastSlamRunScore s = test::run_fastslam(sim, f, kSteps, true);
    ASSERT_EQ(s.steps, kSteps);
    std::printf("seed %u: FastSLAM 2.0 (M = 20) position RMS %.3f m, final %.3f m; dead reckoning %.3f m; "
                "mean N_eff/M %.2f, %llu resamples in %d scans\n",
                seed, s.position_rms, s.final_error, s.dead_reckoning_rms, s.mean_effective_fraction,
                static_cast<unsigned long long>(f.health().resamples), kSteps);
    EXPECT_LT(s.position_rms, 0.25);
    EXPECT_LT(s.position_rms, 0.25 * s.dead_reckoning_rms);
    EXPECT_GT(s.mean_effective_fraction, 0.5);
    EXPECT_LT(f.health().resamples, static_cast<std::uint64_t>(0.4 * kSteps));
    EXPECT_EQ(f.health().numerical_failures, 0u);
    sum += s.position_rms;
  }
  EXPECT_LT(sum / 3.0, 0.15);
}

TEST(FastSlam2Convergence, MaximumLikelihoodAssociationBuildsTheMapThroughCandidatesAndConverges) {
  constexpr int kSteps = 630;
  for (unsigned seed = 1; seed <= 2; ++seed) {
    test::PlanarSim sim(200u + seed);
    FastSlam2 f;
    ASSERT_EQ(f.init(scene_config(sim, 20, seed), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    const test::FastSlamRunScore s = test::run_fastslam(sim, f, kSteps, false);
    ASSERT_EQ(s.steps, kSteps);
    const int best = f.best_particle();
    std::printf("seed %u: unkeyed, position RMS %.3f m (dead reckoning %.3f m), %zu landmarks in the best particle, "
                "%llu promoted, %llu deleted\n",
                seed, s.position_rms, s.dead_reckoning_rms, f.landmarks(best).size(),
                static_cast<unsigned long long>(f.health().promoted),
                static_cast<unsigned long long>(f.health().landmarks_deleted));
    EXPECT_LT(s.position_rms, 0.15);
    EXPECT_LT(s.position_rms, 0.3 * s.dead_reckoning_rms);
    // Every true landmark once in the map, no duplicates.
    EXPECT_EQ(f.landmarks(best).size(), static_cast<std::size_t>(test::PlanarSim::kLandmarks));
  }
}

TEST(FastSlam2Convergence, ThreeDimensionalLandmarksWithElevationAreMappedInHeightToo) {
  // The 3-row sensor (range, bearing, elevation): the same particle code with R = 3 and 3-D landmark EKFs. The
  // landmarks stand 0.5-2 m above the sensor; their heights are learnt from the elevations.
  test::PlanarSim sim(401);
  sim.sensor.planar = false;
  FastSlamConfig c = scene_config(sim, 20, 3);
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  std::array<double, test::PlanarSim::kLandmarks> height{};
  for (int i = 0; i < test::PlanarSim::kLandmarks; ++i) height[static_cast<std::size_t>(i)] = 0.5 + 0.125 * i;
  const estimation::UnicycleMotionModel model(sim.noise);
  std::mt19937 rng(7);
  std::normal_distribution<double> n01(0.0, 1.0);
  double sum2 = 0.0;
  constexpr int kSteps = 630;
  for (int k = 0; k < kSteps; ++k) {
    const estimation::MotionInput u = sim.step();
    ASSERT_EQ(f.predict(model, u, sim.dt), Status::kOk);
    std::array<Observation, test::PlanarSim::kLandmarks> scan{};
    std::size_t n = 0;
    const PointQuaternion eta = PointQuaternion::from_vector(sim.truth);
    for (int i = 0; i < test::PlanarSim::kLandmarks; ++i) {
      const Eigen::Vector2d& l = sim.landmarks[static_cast<std::size_t>(i)];
      Eigen::Vector3d z;
      if (!estimation::predict_range_bearing(sim.sensor, eta, Eigen::Vector3d(l.x(), l.y(), height[static_cast<std::size_t>(i)]),
                                             z, nullptr, nullptr) ||
          z(0) > sim.max_range) {
        continue;
      }
      Observation& o = scan[n++];
      o.z = estimation::RangeBearing{z(0) + sim.sigma_r * n01(rng), estimation::wrap_angle(z(1) + sim.sigma_b * n01(rng)),
                                     z(2) + sim.sigma_b * n01(rng)};
      o.r = sim.r();
      o.key = i + 1;
    }
    ASSERT_EQ(f.update(std::span<const Observation>(scan.data(), n)), Status::kOk);
    sum2 += (f.mean_pose().head<2>() - sim.truth.head<2>()).squaredNorm();
  }
  const double rms = std::sqrt(sum2 / kSteps);
  double h2 = 0.0;
  const auto map = f.landmarks(f.best_particle());
  for (const ParticleLandmark& l : map) {
    const double e = l.mean.z() - height[static_cast<std::size_t>(l.key - 1)];
    h2 += e * e;
  }
  const double height_rms = std::sqrt(h2 / static_cast<double>(map.size()));
  std::printf("3-D: position RMS %.3f m, landmark height RMS %.3f m over %zu landmarks\n", rms, height_rms, map.size());
  EXPECT_EQ(map.size(), static_cast<std::size_t>(test::PlanarSim::kLandmarks));
  EXPECT_LT(rms, 0.2);
  EXPECT_LT(height_rms, 0.05);
  EXPECT_EQ(f.health().numerical_failures, 0u);
}

}  // namespace
}  // namespace cairn::particle
