// Planar unicycle and Ackermann models (EST-42): F and the noise Jacobian against central differences,
// the planar hold, the Ackermann rear-wheel-encoder geometry, and refusal of bad input.
#include <cmath>

#include <gtest/gtest.h>

#include "../estimation/finite_difference.hpp"
#include "cairn/estimation/planar_motion_model.hpp"
#include "cairn/estimation/range_bearing_measurement.hpp"

namespace cairn::estimation {
namespace {

using Vector7 = Eigen::Matrix<double, 7, 1>;
using Matrix7 = Eigen::Matrix<double, 7, 7>;

Vector7 pose(double x, double y, double yaw) {
  Vector7 v;
  v << x, y, 0.0, std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw);
  return v;
}

TEST(PlanarMotion, StateJacobianMatchesCentralDifferences) {
  for (const double w : {0.0, 0.7, -1.9}) {
    Vector7 x = pose(1.0, -2.0, 2.2);
    x.segment<4>(3) *= 1.2;  // scale-invariant
    x(4) = 0.03;             // off-level too: F is the Jacobian everywhere
    const double v = 1.3, dt = 0.1;
    Vector7 xn;
    Matrix7 f, q;
    planar_predict(x, v, w, Eigen::Matrix2d::Identity() * 0.01, 0.1, 1e-5, dt, xn, f, q);
    const auto num = test::numeric_jacobian<7, 7>(x, [&](const Vector7& s) { return planar_propagate(s, v, w, 0.0, dt); });
    EXPECT_LT(test::relative_error(f, num), 1e-7) << "omega " << w;
    EXPECT_LT((xn - planar_propagate(x, v, w, 0.0, dt)).norm(), 1e-15);
  }
}

TEST(PlanarMotion, ProcessNoiseIsTheInputCovarianceMappedThroughTheNoiseJacobian) {
  const Vector7 x = pose(0.5, 0.5, -0.8);
  const double v = 2.0, w = 0.4, dt = 0.05;
  Eigen::Matrix2d vw;
  vw << 0.04, 0.001, 0.001, 0.0025;
  const double lat = 0.2, hold = 1e-4;
  Vector7 xn;
  Matrix7 f, q;
  planar_predict(x, v, w, vw, lat, hold, dt, xn, f, q);
  const Eigen::Vector3d n0 = Eigen::Vector3d::Zero();
  const auto g = test::numeric_jacobian<3, 7>(n0, [&](const Eigen::Vector3d& n) {
    return planar_propagate(x, v + n(0), w + n(1), n(2), dt);
  });
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  cov.topLeftCorner<2, 2>() = vw;
  cov(2, 2) = lat * lat;
  Matrix7 ref = g * cov * g.transpose();
  ref(2, 2) += hold * hold * dt;
  ref(4, 4) += hold * hold * dt;
  ref(5, 5) += hold * hold * dt;
  EXPECT_LT((q - ref).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(PlanarMotion, UnicycleDrivesAnExactCircleAndStaysLevel) {
  const UnicycleMotionModel model;
  Eigen::VectorXd x = pose(0.0, 0.0, 0.0);
  MotionPrediction out;
  const double v = 1.0, w = 0.5, dt = 0.01;  // radius 2 m
  for (int k = 0; k < 200; ++k) {
    ASSERT_EQ(model.predict(x, make_unicycle_input(v, w), dt, out), Status::kOk);
    x = out.x;
  }
  // After 2 s: heading 1 rad, on the circle of radius 2 centred at (0, 2). The mid-step heading gives each
  // chord the exact direction; its length v Δt instead of 2R sin(ωΔt/2) is off by v Δt (ωΔt)²/24 per step
  // (1.0e-8 here, 2.1e-6 m after 200 steps).
  EXPECT_NEAR(quat_yaw(x.segment<4>(3)), 1.0, 1e-12);
  EXPECT_NEAR(x(0), 2.0 * std::sin(1.0), 3e-6);
  EXPECT_NEAR(x(1), 2.0 * (1.0 - std::cos(1.0)), 3e-6);
  EXPECT_EQ(x(2), 0.0);
  EXPECT_EQ(x(4), 0.0);
  EXPECT_EQ(x(5), 0.0);
  EXPECT_GT(out.q(2, 2), 0.0);  // the planar hold keeps the variance positive
  EXPECT_LT(out.q(2, 2), 1e-9);
}

TEST(PlanarMotion, AckermannUsesTheRearAxleCentreSpeedAndItsJacobian) {
  AckermannGeometry g;  // L 2.83, H 0.76
  g.steering_sigma = 0.02;
  const AckermannMotionModel model(g, PlanarNoise{});
  double v = 0.0, w = 0.0;
  Eigen::Matrix2d j;
  const double ve = 5.0, alpha = 0.2;
  ASSERT_TRUE(model.body_rates(ve, alpha, v, w, &j));
  // Guivant & Nebot: v_c = v_e / (1 − tan(α) H / L), ω = v_c tan(α) / L.
  const double vc = ve / (1.0 - std::tan(alpha) * 0.76 / 2.83);
  EXPECT_NEAR(v, vc, 1e-12);
  EXPECT_NEAR(w, vc * std::tan(alpha) / 2.83, 1e-12);
  const Eigen::Vector2d in(ve, alpha);
  const auto num = test::numeric_jacobian<2, 2>(in, [&](const Eigen::Vector2d& u) {
    double a = 0.0, b = 0.0;
    EXPECT_TRUE(model.body_rates(u(0), u(1), a, b, nullptr));
    return Eigen::Vector2d(a, b);
  });
  EXPECT_LT(test::relative_error(j, num), 1e-7);
  // Straight ahead the car is a unicycle with ω = 0.
  Eigen::VectorXd x = pose(0.0, 0.0, 0.3);
  MotionPrediction out;
  ASSERT_EQ(model.predict(x, make_ackermann_input(3.0, 0.0), 1.0, out), Status::kOk);
  EXPECT_NEAR(out.x(0), 3.0 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(out.x(1), 3.0 * std::sin(0.3), 1e-12);
}

TEST(PlanarMotion, RejectsBadInputAndTimeSteps) {
  const UnicycleMotionModel model;
  const Eigen::VectorXd x = pose(0.0, 0.0, 0.0);
  MotionPrediction out;
  EXPECT_EQ(model.predict(x, make_unicycle_input(NAN, 0.0), 0.1, out), Status::kInvalidInput);
  EXPECT_EQ(model.predict(x, make_unicycle_input(1.0, 0.0), 0.0, out), Status::kInvalidInput);
  EXPECT_EQ(model.predict(x, make_unicycle_input(1.0, 0.0), -0.1, out), Status::kInvalidInput);
  MotionInput bad = make_unicycle_input(1.0, 0.0);
  bad.dim = 3;
  EXPECT_EQ(model.predict(x, bad, 0.1, out), Status::kInvalidInput);
  const Eigen::VectorXd wrong = Eigen::VectorXd::Zero(16);
  EXPECT_EQ(model.predict(wrong, make_unicycle_input(1.0, 0.0), 0.1, out), Status::kInvalidInput);
  const AckermannMotionModel car(AckermannGeometry{}, PlanarNoise{});
  // tan(α) H / L = 1: the encoder wheel would be the turn centre.
  EXPECT_EQ(car.predict(x, make_ackermann_input(1.0, std::atan(2.83 / 0.76)), 0.1, out), Status::kInvalidInput);
}

}  // namespace
}  // namespace cairn::estimation
