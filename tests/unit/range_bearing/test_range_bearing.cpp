// Range-bearing observation (EST-40..41): analytic Jacobians against central differences, the inverse model, the
// measurement block and the correlated landmark initialisation against a dense reference.
#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "../estimation/finite_difference.hpp"
#include "cairn/estimation/camera_projection.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/range_bearing_measurement.hpp"

namespace cairn::estimation {
namespace {

using Vector10d = Eigen::Matrix<double, 10, 1>;

PointQuaternion random_pose(std::mt19937& rng, bool level) {
  std::normal_distribution<double> n(0.0, 1.0);
  PointQuaternion e;
  e.t = Eigen::Vector3d(n(rng), n(rng), level ? 0.0 : n(rng));
  const double yaw = 3.0 * n(rng);
  e.q = Eigen::Vector4d(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw));
  if (!level) e.q += Eigen::Vector4d(0.0, 0.2 * n(rng), 0.2 * n(rng), 0.0);
  e.q *= 1.3;  // the models must be invariant to the quaternion's scale
  return e;
}

RangeBearingSensor make_sensor(bool planar) {
  RangeBearingSensor s;
  s.planar = planar;
  s.eta_body_sensor.t = Eigen::Vector3d(0.4, -0.2, planar ? 0.0 : 0.3);
  const double yaw = 0.3;
  s.eta_body_sensor.q = Eigen::Vector4d(std::cos(0.5 * yaw), 0.0, 0.0, std::sin(0.5 * yaw));
  if (!planar) s.eta_body_sensor.q = quat_normalized(s.eta_body_sensor.q + Eigen::Vector4d(0.0, 0.05, -0.04, 0.0));
  return s;
}

TEST(RangeBearing, WrapAngleAndYaw) {
  EXPECT_NEAR(wrap_angle(3.0 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(-3.0 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(2.5, Eigen::Vector3d::UnitZ()));
  EXPECT_NEAR(quat_yaw(Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()) * 0.7), 2.5, 1e-12);
  const Eigen::Vector4d q4(0.9, 0.1, -0.2, 0.35);
  const auto num = test::numeric_jacobian<4, 1>(q4, [](const Eigen::Vector4d& x) {
    return Eigen::Matrix<double, 1, 1>(quat_yaw(x));
  });
  EXPECT_LT(test::relative_error(d_quat_yaw(q4), num), 1e-7);
}

class RangeBearingJacobian : public ::testing::TestWithParam<bool> {};

TEST_P(RangeBearingJacobian, PredictionMatchesCentralDifferences) {
  const bool planar = GetParam();
  std::mt19937 rng(7);
  const RangeBearingSensor sensor = make_sensor(planar);
  const int rows = range_bearing_rows(sensor);
  for (int trial = 0; trial < 20; ++trial) {
    const PointQuaternion eta = random_pose(rng, false);
    std::normal_distribution<double> n(0.0, 4.0);
    const Eigen::Vector3d l(eta.t.x() + n(rng), eta.t.y() + n(rng), eta.t.z() + 0.3 * n(rng));
    Eigen::Vector3d z;
    Matrix3x7d h_pose;
    Eigen::Matrix3d h_point;
    ASSERT_TRUE(predict_range_bearing(sensor, eta, l, z, &h_pose, &h_point));
    Vector10d x;
    x << eta.t, eta.q, l;
    const Eigen::Vector3d z0 = z;
    const auto num = test::numeric_jacobian<10, 3>(x, [&](const Vector10d& v) {
      PointQuaternion e;
      e.t = v.head<3>();
      e.q = v.segment<4>(3);
      Eigen::Vector3d zz;
      EXPECT_TRUE(predict_range_bearing(sensor, e, v.tail<3>(), zz, nullptr, nullptr));
      zz(1) = z0(1) + wrap_angle(zz(1) - z0(1));
      return zz;
    });
    Eigen::Matrix<double, 3, 10> analytic;
    analytic << h_pose, h_point;
    EXPECT_LT(test::relative_error(analytic.topRows(rows), num.topRows(rows)), 1e-6) << "trial " << trial;
  }
}

TEST_P(RangeBearingJacobian, InverseModelRoundTripsAndMatchesCentralDifferences) {
  const bool planar = GetParam();
  std::mt19937 rng(11);
  const RangeBearingSensor sensor = make_sensor(planar);
  const int rows = range_bearing_rows(sensor);
  for (int trial = 0; trial < 20; ++trial) {
    const PointQuaternion eta = random_pose(rng, planar);
    RangeBearing z{2.0 + trial * 0.5, -2.5 + 0.25 * trial, planar ? 0.0 : 0.1 - 0.01 * trial};
    Eigen::Vector3d l;
    Matrix3x7d g_pose;
    Eigen::Matrix3d g_z;
    ASSERT_TRUE(range_bearing_to_map(sensor, eta, z, l, &g_pose, &g_z));
    Eigen::Vector3d back;
    ASSERT_TRUE(predict_range_bearing(sensor, eta, l, back, nullptr, nullptr));
    EXPECT_NEAR(back(0), z.range, 1e-9);
    EXPECT_NEAR(wrap_angle(back(1) - z.bearing), 0.0, 1e-9);
    if (!planar) {
      EXPECT_NEAR(back(2), z.elevation, 1e-9);
    }
    Vector10d x;
    x << eta.t, eta.q, z.range, z.bearing, z.elevation;
    const auto num = test::numeric_jacobian<10, 3>(x, [&](const Vector10d& v) {
      PointQuaternion e;
      e.t = v.head<3>();
      e.q = v.segment<4>(3);
      Eigen::Vector3d ll;
      EXPECT_TRUE(range_bearing_to_map(sensor, e, RangeBearing{v(7), v(8), v(9)}, ll, nullptr, nullptr));
      return ll;
    });
    EXPECT_LT(test::relative_error(g_pose, num.leftCols<7>()), 1e-6);
    EXPECT_LT(test::relative_error(g_z.leftCols(rows), num.block(0, 7, 3, rows)), 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(PlanarAnd3d, RangeBearingJacobian, ::testing::Values(true, false),
                         [](const auto& info) { return info.param ? "Planar" : "ThreeD"; });

TEST(RangeBearing, PlanarModelIgnoresHeightRollAndPitch) {
  // A level robot and a landmark at another height: the planar prediction is the 2-D geometry, exactly.
  const RangeBearingSensor sensor = make_sensor(true);
  PointQuaternion eta;
  eta.t = Eigen::Vector3d(1.0, 2.0, 0.0);
  eta.q = Eigen::Vector4d(std::cos(0.25), 0.0, 0.0, std::sin(0.25));  // yaw 0.5
  const Eigen::Vector3d l(4.0, 6.0, 2.5);
  Eigen::Vector3d z;
  Matrix3x7d h;
  Eigen::Matrix3d hp;
  ASSERT_TRUE(predict_range_bearing(sensor, eta, l, z, &h, &hp));
  const Eigen::Vector2d s = Eigen::Rotation2Dd(0.5) * Eigen::Vector2d(0.4, -0.2);
  const Eigen::Vector2d d = Eigen::Vector2d(4.0, 6.0) - Eigen::Vector2d(1.0, 2.0) - s;
  EXPECT_NEAR(z(0), d.norm(), 1e-12);
  EXPECT_NEAR(z(1), wrap_angle(std::atan2(d.y(), d.x()) - 0.5 - 0.3), 1e-12);
  EXPECT_EQ(h.col(2).head<2>().norm(), 0.0);    // t_z
  EXPECT_EQ(h.col(4).head<2>().norm(), 0.0);    // q_x at a level pose
  EXPECT_EQ(h.col(5).head<2>().norm(), 0.0);    // q_y
  EXPECT_EQ(hp.col(2).head<2>().norm(), 0.0);   // landmark height
}

TEST(RangeBearing, BlockWrapsTheBearingResidual) {
  EkfState state;
  ASSERT_EQ(state.init(32), Status::kOk);
  Eigen::Matrix<double, 10, 1> x0;
  x0 << 0, 0, 0, 1, 0, 0, 0, -5.0, 0.01, 0.0;  // landmark behind the robot, just left: bearing ≈ +π
  const Eigen::Matrix<double, 10, 10> p0 = Eigen::Matrix<double, 10, 10>::Identity() * 0.01;
  ASSERT_EQ(state.reset(x0.data(), view(p0)), Status::kOk);
  LandmarkEntry e;
  e.id = 5;
  e.type = LandmarkType::kXyz;
  e.offset = 7;
  RangeBearingSensor sensor;
  MeasurementBlock b;
  const RangeBearing z{5.0, -std::numbers::pi + 0.001, 0.0};  // measured just right of behind
  ASSERT_EQ(make_range_bearing_block(state, e, sensor, z, Eigen::Matrix3d::Identity() * 1e-4, b), Status::kOk);
  EXPECT_EQ(b.dim, 2);
  EXPECT_EQ(b.landmark, 5u);
  EXPECT_LT(std::abs(b.residual(1)), 0.01);  // not 2π
  EXPECT_EQ(b.segment_count, 2);
  EXPECT_EQ(b.segments[1].offset, 7);
}

// The landmark appended from a first observation has exactly the covariance of the dense linearised inverse
// model: P_new = J_full P J_fullᵀ + G_z R G_zᵀ with J_full = [I 0; G_x 0], over the whole state.
TEST(RangeBearing, InitialisationIsCorrelatedLikeTheDenseReference) {
  for (const bool planar : {true, false}) {
    SCOPED_TRACE(planar ? "planar" : "3-D");
    PinholeProjection projection;
    CameraRig rig;
    rig.projection = &projection;
    Estimator est;
    EstimatorConfig config;
    config.capacity = 64;
    config.robot_dim = robot::kPoseDim;
    config.x0.fill(0.0);
    config.x0[0] = 1.0;
    config.x0[1] = -2.0;
    config.x0[3] = std::cos(0.4);
    config.x0[6] = std::sin(0.4);
    config.p0_diag.fill(0.0);
    for (int i = 0; i < 7; ++i) config.p0_diag[static_cast<std::size_t>(i)] = 0.01 * (i + 1);
    ASSERT_EQ(est.init(config, rig), Status::kOk);
    const RangeBearingSensor sensor = make_sensor(planar);
    const Eigen::Matrix3d r = Eigen::Vector3d(0.04, 0.001, 0.002).asDiagonal();
    // A first landmark with uncorrelated prior, then correlate the robot with it by one update, so the
    // reference must carry robot-landmark cross terms through.
    ASSERT_TRUE(add_range_bearing_landmark(est, sensor, RangeBearing{3.0, 0.5, 0.05}, r, Descriptor{}).ok());
    const Eigen::MatrixXd p_before = est.state().covariance_dense();
    const Eigen::VectorXd x_before = est.state().mean();
    const RangeBearing z{4.0, -0.7, -0.03};
    const Result<LandmarkId> id = add_range_bearing_landmark(est, sensor, z, r, Descriptor{});
    ASSERT_TRUE(id.ok());
    const int n = static_cast<int>(x_before.size());
    ASSERT_EQ(est.state().dim(), n + 3);
    PointQuaternion eta = PointQuaternion::from_vector(x_before.head<7>());
    Eigen::Vector3d l;
    Matrix3x7d gx;
    Eigen::Matrix3d gz;
    ASSERT_TRUE(range_bearing_to_map(sensor, eta, z, l, &gx, &gz));
    Eigen::MatrixXd j = Eigen::MatrixXd::Zero(n + 3, n);
    j.topLeftCorner(n, n).setIdentity();
    j.block(n, 0, 3, 7) = gx;
    Eigen::Matrix3d rf = Eigen::Matrix3d::Zero();
    const int rows = range_bearing_rows(sensor);
    rf.topLeftCorner(rows, rows) = r.topLeftCorner(rows, rows);
    Eigen::MatrixXd ref = j * p_before * j.transpose();
    ref.bottomRightCorner<3, 3>() += gz * rf * gz.transpose();
    if (planar) ref(n + 2, n + 2) += sensor.height_sigma * sensor.height_sigma;
    const Eigen::MatrixXd got = est.state().covariance_dense();
    EXPECT_LT((got - ref).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((est.state().mean().tail<3>() - l).norm(), 1e-12);
    // And the cross terms are really there (not add_xyz_landmark's zeros).
    EXPECT_GT(got.block(n, 0, 3, 7).norm(), 1e-3);
  }
}

}  // namespace
}  // namespace cairn::estimation
