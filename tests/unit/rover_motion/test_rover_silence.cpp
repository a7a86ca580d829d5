// The rover model through a total odometry silence (no wheel and no gyro sample): it coasts on the state's last
// velocity and turn rate for silence_propagation_s, then holds the pose with a growing position covariance.
#include <cmath>

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "cairn/estimation/rover_motion_model.hpp"

namespace cairn::estimation {
namespace {

constexpr int kT = 0, kQ = 3, kV = 7, kW = 10;

RoverVector driving(double speed, double yaw_rate) {
  RoverVector x = RoverVector::Zero();
  x[kQ] = 1.0;
  x[kV] = speed;
  x[kW + 2] = yaw_rate;
  return x;
}

// Runs dt steps of silence from `start_silence` seconds on; returns the final state and covariance.
void silence(RoverVector& x, RoverMatrix& p, double start_silence, double seconds, const RoverNoise& noise) {
  const double dt = 0.01;
  RoverStep step;
  RoverInput u;  // neither wheels nor gyro
  const int n = static_cast<int>(std::lround(seconds / dt));
  for (int k = 0; k < n; ++k) {
    u.silence_s = start_silence + k * dt;
    rover_predict(x, u, dt, noise, step);
    x = step.x_next;
    p = step.F * p * step.F.transpose() + step.process_noise();
  }
}

TEST(RoverSilence, AShortSilenceCoastsOnTheLastVelocityAndTurnRate) {
  RoverNoise noise;
  noise.silence_propagation_s = 2.0;
  RoverVector x = driving(0.5, 0.1);
  RoverMatrix p = RoverMatrix::Identity() * 1e-6;
  silence(x, p, 0.0, 1.5, noise);
  // A 5 m radius arc of 0.15 rad: x = R sin θ, y = R (1 − cos θ); the heading and the velocity turned with it.
  EXPECT_NEAR(x[kT], 5.0 * std::sin(0.15), 5e-3);
  EXPECT_NEAR(x[kT + 1], 5.0 * (1.0 - std::cos(0.15)), 5e-3);
  EXPECT_NEAR(2.0 * std::atan2(x[kQ + 3], x[kQ]), 0.15, 1e-9);
  EXPECT_NEAR(std::atan2(x[kV + 1], x[kV]), 0.15, 1e-9);
  EXPECT_NEAR(x.segment<3>(kV).norm(), 0.5, 1e-9);
  // The position covariance grew (velocity random walk: ∝ t³) and stays symmetric positive definite.
  EXPECT_GT(p(kT, kT), 1e-6 + noise.silence_speed_sigma * noise.silence_speed_sigma * std::pow(1.5, 3) / 3 * 0.9);
  const Eigen::SelfAdjointEigenSolver<RoverMatrix> eig(0.5 * (p + p.transpose()));
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

TEST(RoverSilence, BeyondTheLimitThePoseHoldsAndItsCovarianceGrows) {
  RoverNoise noise;
  noise.silence_propagation_s = 0.5;
  noise.silence_hold_sigma = 0.3;
  RoverVector x = driving(0.5, 0.0);
  RoverMatrix p = RoverMatrix::Identity() * 1e-6;
  silence(x, p, 0.0, 0.5, noise);
  EXPECT_NEAR(x[kT], 0.25, 1e-9);  // coasted 0.5 s
  const double pxx = p(kT, kT);
  silence(x, p, 0.5, 2.0, noise);
  EXPECT_NEAR(x[kT], 0.25, 1e-12) << "held";
  EXPECT_NEAR(x.segment<3>(kV).norm(), 0.0, 1e-12);
  EXPECT_NEAR(x.segment<3>(kW).norm(), 0.0, 1e-12);
  EXPECT_NEAR(p(kT, kT) - pxx, 0.3 * 0.3 * 2.0, 1e-9);  // σ_hold² per second
  EXPECT_NEAR(p(kV, kV), noise.silence_hold_speed_sigma * noise.silence_hold_speed_sigma, 1e-12);
}

TEST(RoverSilence, TheCoastingJacobianIsTheDerivativeOfThePropagation) {
  RoverNoise noise;
  RoverVector x = driving(0.7, 0.3);
  x.segment<3>(kW) = Eigen::Vector3d(0.05, -0.02, 0.3);
  x.segment<4>(kQ) = Eigen::Vector4d(0.9, 0.1, -0.2, 0.3).normalized();
  x.segment<3>(kV) = Eigen::Vector3d(0.6, 0.2, -0.05);
  RoverInput u;
  u.silence_s = 0.3;
  const double dt = 0.02;
  RoverStep step;
  rover_predict(x, u, dt, noise, step);
  for (int j = 0; j < kRoverDim; ++j) {
    const double h = 1e-6;
    RoverVector xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    const RoverVector d = (rover_propagate(xp, u, dt, RoverNoiseVector::Zero(), noise) -
                           rover_propagate(xm, u, dt, RoverNoiseVector::Zero(), noise)) / (2 * h);
    for (int i = 0; i < kRoverDim; ++i) EXPECT_NEAR(step.F(i, j), d[i], 1e-7) << i << "," << j;
  }
  for (int j = 0; j < kRoverNoiseDim; ++j) {
    const double h = 1e-6;
    RoverNoiseVector np = RoverNoiseVector::Zero(), nm = RoverNoiseVector::Zero();
    np[j] = h;
    nm[j] = -h;
    const RoverVector d = (rover_propagate(x, u, dt, np, noise) - rover_propagate(x, u, dt, nm, noise)) / (2 * h);
    for (int i = 0; i < kRoverDim; ++i) EXPECT_NEAR(step.G(i, j), d[i], 1e-7) << i << "," << j;
  }
}

TEST(RoverSilence, AnInputWithoutASilenceTimeNeverHolds) {
  // silence_s = 0 (callers that do not track it): never a hold, whatever the length.
  RoverNoise noise;
  RoverVector x = driving(0.5, 0.0);
  RoverStep step;
  RoverInput u;
  for (int k = 0; k < 500; ++k) {
    rover_predict(x, u, 0.01, noise, step);
    x = step.x_next;
  }
  EXPECT_NEAR(x[kT], 2.5, 1e-9);
  EXPECT_FALSE(step.flags.hold);
  EXPECT_TRUE(step.flags.dead);
}

}  // namespace
}  // namespace cairn::estimation
