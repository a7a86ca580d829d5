// RoverSlam's input checks, its dead-reckoning mode and the LensProjection adapter (fast unit tests).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "rover_slam_support.hpp"

namespace cairn::slam {
using namespace estimation;
namespace {

using test::run_world;
using test::World;
using test::WorldConfig;

TEST(RoverSlam, BadInputsAreCountedAndRejectedWithoutTouchingTheState) {
  WorldConfig wc;
  wc.duration_s = 6.0;
  auto world = std::make_unique<World>(wc);
  auto slam = std::make_unique<RoverSlam>();
  auto frame = std::make_unique<vision::FeatureFrame>();
  // Calls before init are refused.
  EXPECT_EQ(slam->predict_to(Timestamp::from_seconds(1.0), RoverInput{}), Status::kInvalidInput);
  EXPECT_EQ(slam->process_frame(Timestamp::from_seconds(1.0), *frame), Status::kInvalidInput);
  // Bad configuration.
  RoverSlamConfig bad = test::rover_slam_test_config();
  bad.pixel_sigma = 0.0;
  EXPECT_EQ(slam->init(bad, world->lens(), world->extrinsic()), Status::kConfig);
  bad = test::rover_slam_test_config();
  bad.grid_cols = 100;
  EXPECT_EQ(slam->init(bad, world->lens(), world->extrinsic()), Status::kConfig);
  PointQuaternion nan_extrinsic = world->extrinsic();
  nan_extrinsic.t.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(slam->init(test::rover_slam_test_config(), world->lens(), nan_extrinsic), Status::kConfig);

  ASSERT_EQ(slam->init(test::rover_slam_test_config(), world->lens(), world->extrinsic()), Status::kOk);
  (void)run_world(*world, *slam, *frame, 200);  // 4 s: a map exists
  const Eigen::VectorXd x_before = slam->estimator().state().mean();
  const RoverSlamHealth h0 = slam->health();
  const Timestamp now = slam->time();

  RoverInput nan_input = world->input(200);
  nan_input.forward_speed = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(slam->predict_to(now + Duration::milliseconds(20), nan_input), Status::kInvalidInput);
  RoverInput inf_gyro = world->input(200);
  inf_gyro.gyro.z() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(slam->predict_to(now + Duration::milliseconds(20), inf_gyro), Status::kInvalidInput);
  EXPECT_EQ(slam->predict_to(now - Duration::milliseconds(20), world->input(200)), Status::kInvalidInput);
  EXPECT_EQ(slam->predict_to(Timestamp::invalid(), world->input(200)), Status::kInvalidInput);
  EXPECT_EQ(slam->process_frame(now - Duration::milliseconds(1), *frame), Status::kInvalidInput);
  vision::FeatureFrame& f = *frame;
  const std::int32_t count = f.count;
  f.count = -1;
  EXPECT_EQ(slam->process_frame(now, f), Status::kInvalidInput);
  f.count = vision::kMaxFeatures + 1;
  EXPECT_EQ(slam->process_frame(now, f), Status::kInvalidInput);
  f.count = count;
  EXPECT_EQ(slam->health().rejected_inputs, h0.rejected_inputs + 7);
  EXPECT_EQ(slam->health().frames_dropped, h0.frames_dropped + 3);
  EXPECT_EQ(slam->time(), now);
  EXPECT_TRUE(slam->estimator().state().mean() == x_before) << "a refused input changed the state";
  // t == last time is a no-op for the prediction.
  EXPECT_EQ(slam->predict_to(now, world->input(200)), Status::kOk);
  EXPECT_TRUE(slam->estimator().state().mean() == x_before);

  // Non-finite feature positions are counted and never become landmarks or measurements.
  world->observe(200, f);
  for (int i = 0; i < f.count; i += 2) f.features[static_cast<std::size_t>(i)].x = std::numeric_limits<float>::quiet_NaN();
  const std::uint64_t nan_features = static_cast<std::uint64_t>((f.count + 1) / 2);
  EXPECT_EQ(slam->process_frame(now + Duration::milliseconds(1), f), Status::kOk);
  EXPECT_EQ(slam->health().rejected_features, h0.rejected_features + nan_features);
  EXPECT_TRUE(slam->estimator().state().mean().allFinite());
  EXPECT_EQ(slam->estimator().health().faults, 0u);
}

TEST(RoverSlam, DeadReckoningModeDropsFramesAndMatchesThePlainMotionModel) {
  WorldConfig wc;
  wc.duration_s = 10.0;
  auto world = std::make_unique<World>(wc);
  auto frame = std::make_unique<vision::FeatureFrame>();
  RoverSlamConfig cfg = test::rover_slam_test_config();
  cfg.vision_enabled = false;
  auto slam = std::make_unique<RoverSlam>();
  ASSERT_EQ(slam->init(cfg, world->lens(), world->extrinsic()), Status::kOk);
  (void)run_world(*world, *slam, *frame);
  EXPECT_EQ(slam->health().frames_dropped, slam->health().frames);
  EXPECT_GT(slam->health().frames, 90u);
  EXPECT_EQ(slam->estimator().landmarks().size(), 0);
  EXPECT_FALSE(slam->estimate().tracking);
  // The same inputs through rover_propagate step by step (no noise) give the same pose.
  RoverVector x = RoverVector::Zero();
  x[3] = 1.0;
  for (int k = 1; k <= world->steps(); ++k) {
    x = rover_propagate(x, world->input(k), (world->time(k) - world->time(k - 1)).seconds_f(), RoverNoiseVector::Zero());
  }
  EXPECT_LT((slam->estimate().eta_map_body.t - x.head<3>()).norm(), 1e-9);
}

TEST(LensProjection, RayJacobianIsARightInverseOfTheProjectionJacobianForEveryLens) {
  std::array<vision::LensParams, 2> params{test::rover_lens_params(), test::rover_lens_params()};
  params[1].kind = vision::LensKind::kKannalaBrandt;
  params[1].fx = params[1].fy = 250.0;
  params[1].distortion = {0.02, -0.01, 0.003, -0.001, 0.0};
  for (const vision::LensParams& p : params) {
    vision::LensStorage storage;
    ASSERT_EQ(vision::make_lens(p, storage), Status::kOk);
    const LensProjection projection(storage.get());
    for (double u = 20; u < 640; u += 100) {
      for (double v = 20; v < 480; v += 90) {
        const Eigen::Vector2d z(u, v);
        Eigen::Vector3d ray;
        Eigen::Matrix<double, 3, 2> dray;
        ASSERT_TRUE(projection.unproject(z, ray, &dray));
        Eigen::Vector2d back;
        Eigen::Matrix<double, 2, 3> j;
        ASSERT_TRUE(projection.project(ray, back, &j));
        EXPECT_LT((back - z).norm(), 1e-9);
        EXPECT_LT((j * dray - Eigen::Matrix2d::Identity()).norm(), 1e-9);
        EXPECT_LT(std::abs(ray.normalized().dot(dray.col(0))) + std::abs(ray.normalized().dot(dray.col(1))), 1e-9)
            << "the ray Jacobian has no component along the ray";
        // Central differences of the unit bearing: with a unit ray and a Jacobian orthogonal to it, d(bearing)/dz
        // equals the ray Jacobian to first order.
        for (int c = 0; c < 2; ++c) {
          const double h = 1e-4;
          Eigen::Vector3d rp, rm;
          ASSERT_TRUE(projection.unproject(z + h * Eigen::Vector2d::Unit(c), rp, nullptr));
          ASSERT_TRUE(projection.unproject(z - h * Eigen::Vector2d::Unit(c), rm, nullptr));
          EXPECT_LT(((rp - rm) / (2 * h) - dray.col(c)).norm(), 1e-6 * std::max(1.0, dray.col(c).norm()));
        }
      }
    }
    Eigen::Vector3d ray;
    EXPECT_FALSE(projection.unproject(Eigen::Vector2d(std::nan(""), 1.0), ray, nullptr));
    Eigen::Vector2d z;
    EXPECT_FALSE(projection.project(Eigen::Vector3d(0, 0, -1), z, nullptr) && p.kind == vision::LensKind::kPinholeRadTan);
  }
  const LensProjection none;
  Eigen::Vector2d z;
  EXPECT_FALSE(none.project(Eigen::Vector3d(0, 0, 1), z, nullptr));
}

}  // namespace
}  // namespace cairn::slam
