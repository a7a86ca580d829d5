// The wheel-odometry + gyro motion model (EST-18..20): analytic Jacobians, consistency of dead reckoning with the
// configured noise, slip detection and the encoder-timeout fallback.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/rover_motion_model.hpp"

namespace cairn::estimation {
namespace {

RoverVector sample_state(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  RoverVector x;
  for (int i = 0; i < kRoverDim; ++i) x[i] = n(rng);
  x.segment<4>(3).normalize();
  x.segment<3>(13) *= 0.01;
  return x;
}

RoverInput sample_input(std::mt19937_64& rng, bool wheels, bool gyro) {
  std::normal_distribution<double> n(0, 1);
  RoverInput u;
  u.forward_speed = 1.0 + 0.3 * n(rng);
  u.wheel_yaw_rate = 0.2 * n(rng);
  u.gyro = Eigen::Vector3d(0.05 * n(rng), 0.05 * n(rng), 0.3 * n(rng));
  u.wheels_valid = wheels;
  u.gyro_valid = gyro;
  return u;
}

double rel_err(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(1.0, b.norm());
}

class RoverJacobians : public ::testing::TestWithParam<std::pair<bool, bool>> {};

TEST_P(RoverJacobians, MatchCentralFiniteDifferences) {
  std::mt19937_64 rng(42);
  const auto [wheels, gyro] = GetParam();
  for (int trial = 0; trial < 20; ++trial) {
    const RoverVector x = sample_state(rng);
    const RoverInput u = sample_input(rng, wheels, gyro);
    const double dt = 0.02 + 0.05 * trial / 20.0;
    RoverStep step;
    rover_predict(x, u, dt, RoverNoise{}, step);
    Eigen::Matrix<double, kRoverDim, kRoverDim> F_num;
    const double h = 1e-6;
    for (int j = 0; j < kRoverDim; ++j) {
      RoverVector xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      F_num.col(j) = (rover_propagate(xp, u, dt, RoverNoiseVector::Zero()) - rover_propagate(xm, u, dt, RoverNoiseVector::Zero())) / (2 * h);
    }
    EXPECT_LT(rel_err(step.F, F_num), 1e-6) << "trial " << trial;
    Eigen::Matrix<double, kRoverDim, kRoverNoiseDim> G_num;
    for (int j = 0; j < kRoverNoiseDim; ++j) {
      RoverNoiseVector np = RoverNoiseVector::Zero(), nm = RoverNoiseVector::Zero();
      np[j] = h;
      nm[j] = -h;
      G_num.col(j) = (rover_propagate(x, u, dt, np) - rover_propagate(x, u, dt, nm)) / (2 * h);
    }
    EXPECT_LT(rel_err(step.G, G_num), 1e-6) << "trial " << trial << "\n" << step.G << "\n\n" << G_num;
  }
}

// Draws the step noise the model assumes, so that the truth is a sample of the model.
RoverNoiseVector draw(const RoverNoiseVector& var, std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  RoverNoiseVector out;
  for (int i = 0; i < kRoverNoiseDim; ++i) out[i] = std::sqrt(var[i]) * n(rng);
  return out;
}

// Pose error (position, small-angle attitude) of the truth x relative to the estimate x̂, and its Jacobian
// with respect to the state, evaluated at x̂.
Eigen::Matrix<double, 6, 1> pose_error(const RoverVector& est, const RoverVector& truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = truth.head<3>() - est.head<3>();
  const Eigen::Vector4d dq = quat_multiply(quat_conjugate(est.segment<4>(3)), truth.segment<4>(3));
  e.tail<3>() = 2.0 * (dq[0] < 0 ? -1.0 : 1.0) * dq.tail<3>();
  return e;
}
Eigen::Matrix<double, 6, kRoverDim> pose_error_jacobian(const RoverVector& est) {
  Eigen::Matrix<double, 6, kRoverDim> j = Eigen::Matrix<double, 6, kRoverDim>::Zero();
  j.block<3, 3>(0, 0).setIdentity();
  j.block<3, 4>(3, 3) = 2.0 * quat_left_matrix(quat_conjugate(est.segment<4>(3))).bottomRows<3>();
  return j;
}

TEST(RoverDeadReckoning, PoseErrorIsConsistentWithThePropagatedCovariance) {
  // 50 Monte-Carlo drives of 10 s at 50 Hz: arcs and straights; the mean NEES over the runs must lie inside
  // the two-sided 95% band of chi2(6 * runs) / runs at every checked time.
  constexpr int kRuns = 50, kSteps = 500;
  const double dt = 0.02;
  RoverNoise noise;
  std::mt19937_64 rng(7);
  std::vector<double> nees_sum(kSteps / 100, 0.0);
  for (int run = 0; run < kRuns; ++run) {
    RoverVector truth = RoverVector::Zero();
    truth.segment<4>(3) = quat_identity();
    truth.segment<3>(13) = Eigen::Vector3d(0.002, -0.001, 0.003);
    RoverVector est = truth;
    est.segment<3>(13).setZero();
    RoverMatrix P = RoverMatrix::Zero();
    P.block<3, 3>(13, 13) = Eigen::Matrix3d::Identity() * 5e-4 * 5e-4;
    std::normal_distribution<double> n(0, 1);
    truth.segment<3>(13) = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 5e-4;
    RoverStep step;
    for (int k = 0; k < kSteps; ++k) {
      RoverInput u;
      u.forward_speed = 1.0;
      const double yaw_rate = 0.3 * std::sin(0.5 * k * dt);
      u.wheels_valid = true;
      u.gyro_valid = true;
      // The true step, with the model's noise; the gyro reads the true body rate plus bias.
      RoverInput ut = u;
      ut.gyro = Eigen::Vector3d(0, 0, yaw_rate) + truth.segment<3>(13);
      ut.wheel_yaw_rate = yaw_rate;
      rover_predict(truth, ut, dt, noise, step);
      const RoverNoiseVector nk = draw(step.noise_variance, rng);
      // The gyro's measured rate carries the white noise: the truth moves with the rate the gyro did not see.
      truth = rover_propagate(truth, ut, dt, nk);
      rover_predict(est, ut, dt, noise, step);
      est = step.x_next;
      P = step.F * P * step.F.transpose() + step.process_noise();
      if ((k + 1) % 100 == 0) {
        const auto e = pose_error(est, truth);
        const auto J = pose_error_jacobian(est);
        const Eigen::Matrix<double, 6, 6> S = J * P * J.transpose();
        nees_sum[static_cast<std::size_t>(k / 100)] += e.dot(S.ldlt().solve(e));
      }
    }
  }
  // chi2(300) 95% two-sided: [253.9, 349.9]; divided by 50 runs.
  for (std::size_t i = 0; i < nees_sum.size(); ++i) {
    const double mean = nees_sum[i] / kRuns;
    EXPECT_GT(mean, 253.9 / kRuns) << "t = " << (i + 1) * 2 << " s";
    EXPECT_LT(mean, 349.9 / kRuns) << "t = " << (i + 1) * 2 << " s";
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, RoverJacobians,
                         ::testing::Values(std::pair{true, true}, std::pair{true, false}, std::pair{false, true},
                                           std::pair{false, false}));

TEST(RoverMotionModel, DrivesACircleOfTheExpectedRadius) {
  // 1 m/s with a 0.5 rad/s gyro rate: a circle of radius 2 m; after one period the rover is back at the start.
  RoverMotionModel model;
  RoverInput u;
  u.forward_speed = 1.0;
  u.wheel_yaw_rate = 0.5;
  u.gyro = Eigen::Vector3d(0, 0, 0.5);
  u.wheels_valid = u.gyro_valid = true;
  RobotVector x = RoverVector::Zero();
  x[3] = 1.0;
  MotionPrediction out;
  const double period = 2.0 * 3.14159265358979323846 / 0.5;
  const int steps = 2000;
  double max_radius_error = 0.0;
  for (int k = 0; k < steps; ++k) {
    ASSERT_EQ(model.predict(x, make_rover_input(u), period / steps, out), Status::kOk);
    x = out.x;
    max_radius_error = std::max(max_radius_error, std::abs((x.head<2>() - Eigen::Vector2d(0, 2)).norm() - 2.0));
  }
  EXPECT_LT(x.head<3>().norm(), 1e-3);
  EXPECT_LT(max_radius_error, 1e-3);
  EXPECT_NEAR(x.segment<3>(7).norm(), 1.0, 1e-9);  // the map velocity is the wheel speed, rotated
  EXPECT_EQ(model.counters().slipping, 0u);
}

TEST(RoverMotionModel, AYawRateDisagreementIsReportedAsSlipAndInflatesTheNoise) {
  RoverMotionModel model;
  RoverInput u;
  u.forward_speed = 1.0;
  u.wheels_valid = u.gyro_valid = true;
  RobotVector x = RoverVector::Zero();
  x[3] = 1.0;
  MotionPrediction grip, slip;
  u.wheel_yaw_rate = 0.0;
  ASSERT_EQ(model.predict(x, make_rover_input(u), 0.02, grip), Status::kOk);
  EXPECT_FALSE(model.last().slipping);
  u.wheel_yaw_rate = 0.8;  // the wheels claim a turn the gyro does not see: they are slipping
  ASSERT_EQ(model.predict(x, make_rover_input(u), 0.02, slip), Status::kOk);
  EXPECT_TRUE(model.last().slipping);
  EXPECT_EQ(model.counters().slipping, 1u);
  const double inflation = model.noise().slip_inflation;
  EXPECT_NEAR(slip.q(0, 0), grip.q(0, 0) * inflation * inflation, 1e-12 * grip.q(0, 0) + 1e-18);
}

TEST(RoverMotionModel, WithoutWheelsItKeepsTheMapVelocityAndFlagsGyroOnly) {
  RoverMotionModel model;
  RoverInput u;
  u.gyro = Eigen::Vector3d(0, 0, 0.1);
  u.gyro_valid = true;
  RobotVector x = RoverVector::Zero();
  x[3] = 1.0;
  x.segment<3>(7) = Eigen::Vector3d(0.5, 0.2, 0.0);
  MotionPrediction out;
  ASSERT_EQ(model.predict(x, make_rover_input(u), 0.1, out), Status::kOk);
  EXPECT_TRUE(model.last().gyro_only);
  EXPECT_NEAR(out.x[0], 0.05, 1e-12);
  EXPECT_NEAR(out.x[1], 0.02, 1e-12);
  EXPECT_NEAR((out.x.segment<3>(7) - x.segment<3>(7)).norm(), 0.0, 1e-12);
  // The position uncertainty grows faster than with wheels (the velocity random walk).
  EXPECT_GT(out.q(0, 0), 0.0);
}

TEST(RoverMotionModel, RejectsNonFiniteInputsAndBadTimeSteps) {
  RoverMotionModel model;
  RobotVector x = RoverVector::Zero();
  x[3] = 1.0;
  MotionPrediction out;
  RoverInput u;
  u.wheels_valid = true;
  u.forward_speed = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(model.predict(x, make_rover_input(u), 0.02, out), Status::kInvalidInput);
  u.forward_speed = 1.0;
  EXPECT_EQ(model.predict(x, make_rover_input(u), 0.0, out), Status::kInvalidInput);
  EXPECT_EQ(model.predict(x, make_rover_input(u), -0.1, out), Status::kInvalidInput);
  EXPECT_EQ(model.predict(x, MotionInput{}, 0.02, out), Status::kInvalidInput);
  EXPECT_EQ(model.counters().steps, 0u);
}

}  // namespace
}  // namespace cairn::estimation
