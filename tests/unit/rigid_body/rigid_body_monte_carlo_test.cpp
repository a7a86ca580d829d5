// R_rb3D (Eq. 39) against the Monte-Carlo covariance of 1000 virtual observations (RB-08: within 20%).
// Each trial draws new pixel noise AND new body-point errors (the stored Δ_i are noisy copies of the true shape,
// with covariance P_Δ), so both terms of Eq. 39 are exercised. The comparison is the diagonal in the 6-D local
// parametrisation ξ = (δt, δθ): each sample variance must be within 20% of the mean predicted variance (the
// sampling error of a variance from 1000 draws is √(2/1000) ≈ 4.5%).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "cairn/estimation/virtual_observation.hpp"
#include "rigid_body_test_support.hpp"

namespace cairn::estimation {
namespace {

TEST(VirtualObservationMonteCarlo, CovarianceMatchesTheSpreadOfOneThousandTrialsWithinTwentyPercent) {
  std::mt19937_64 rng(101);
  const auto scene = test::make_body_scene(rng, 10, 0.5, 4.0);
  const double pixel = 3.0 / 300.0;  // 3 px at f = 300 px
  const double body_sigma = 0.004;   // 4 mm body-point error on a 1 m body
  std::normal_distribution<double> n(0.0, 1.0);
  constexpr int kTrials = 1000;
  std::vector<Vector6d> errors;
  Matrix6d mean_r = Matrix6d::Zero();
  double nees_sum = 0.0;
  const auto start = std::chrono::steady_clock::now();
  for (int trial = 0; trial < kTrials; ++trial) {
    auto obs = test::observe(scene, pixel, body_sigma);
    for (auto& o : obs) {
      o.uv += pixel * Eigen::Vector2d(n(rng), n(rng));
      o.body_point += body_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
    }
    VirtualObservation vo;
    ASSERT_EQ(compute_virtual_observation(obs, nullptr, nullptr, VirtualObservationConfig{},
                                          static_cast<std::uint64_t>(trial), vo),
              Status::kOk);
    const Vector6d e = test::local_error(vo.eta_cam_land, scene.eta_cam_land);
    errors.push_back(e);
    mean_r += vo.local_covariance / kTrials;
    nees_sum += e.dot(vo.local_covariance.ldlt().solve(e));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  Vector6d mean = Vector6d::Zero();
  for (const auto& e : errors) mean += e / kTrials;
  Matrix6d sample = Matrix6d::Zero();
  for (const auto& e : errors) sample += (e - mean) * (e - mean).transpose() / (kTrials - 1);
  const Vector6d ratio = sample.diagonal().cwiseQuotient(mean_r.diagonal());
  std::printf("Monte-Carlo/predicted variance ratios (tx ty tz rx ry rz): %.3f %.3f %.3f %.3f %.3f %.3f; "
              "mean NEES %.2f (6 expected); %.3f s\n",
              ratio[0], ratio[1], ratio[2], ratio[3], ratio[4], ratio[5], nees_sum / kTrials, seconds);
  for (int k = 0; k < 6; ++k) {
    EXPECT_GT(ratio[k], 0.8) << "component " << k;
    EXPECT_LT(ratio[k], 1.2) << "component " << k;
  }
  // The estimator is unbiased to first order: the mean error is small against the spread.
  for (int k = 0; k < 6; ++k) EXPECT_LT(std::fabs(mean[k]), 4.0 * std::sqrt(sample(k, k) / kTrials));
}

}  // namespace
}  // namespace cairn::estimation
