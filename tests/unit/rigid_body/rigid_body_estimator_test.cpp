// Rigid bodies inside EST's Estimator, through its public API only (1000 predict+update cycles with every
// landmark type, including a rigid-body creation, inside an armed allocation guard): points start as
// inverse-depth landmarks from one uncertain camera, become XYZ, are fused into one rigid body by the generation
// criterion, and the body is then observed by virtual observations (and body points when few match).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <random>

#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/rigid_body_lifecycle.hpp"
#include "cairn/test/alloc_guard.hpp"
#include "cairn/test/covariance_checks.hpp"

namespace cairn::estimation {
namespace {

constexpr int kPoints = 10;

// Camera z along map +x, camera x = −map y, camera y = −map z.
Eigen::Vector4d look_along_x() {
  Eigen::Matrix3d r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return from_eigen_quaternion(Eigen::Quaterniond(r));
}

struct Rig {
  PinholeProjection projection{PinholeParameters{300.0, 300.0, 160.0, 100.0}};
  std::unique_ptr<Estimator> est = std::make_unique<Estimator>();
  PointQuaternion camera_truth;
  std::mt19937 rng{5};
  std::normal_distribution<double> normal{0.0, 1.0};
  std::array<BodyPointMatch, kPoints> matches{};
  std::array<MeasurementBlock, kPoints> blocks{};
  LandmarkId body = kInvalidLandmarkId;
  // Map positions of the body points at creation (the filter's estimate, used as the truth afterwards).
  std::array<Eigen::Vector3d, kPoints> body_points_map{};

  Status init() {
    EstimatorConfig cfg;
    cfg.capacity = 128;
    camera_truth.q = look_along_x();
    for (int i = 0; i < 7; ++i) cfg.x0[static_cast<std::size_t>(i)] = camera_truth.vector()[i];
    for (int i = 0; i < 13; ++i) cfg.p0_diag[static_cast<std::size_t>(i)] = i < 3 ? 0.04 : (i < 7 ? 1e-4 : 1e-4);
    cfg.rho0 = 0.2;         // 5 m
    cfg.sigma_rho = 0.002;  // ±5 cm in depth: the common-mode camera error dominates
    cfg.confirm_hits = 0;
    return est->init(cfg, CameraRig{&projection, {}});
  }

  // Ten features spread over the image, initialised undelayed and converted to XYZ: they share the camera error.
  Status make_points() {
    for (int i = 0; i < kPoints; ++i) {
      const Eigen::Vector2d z(40.0 + 26.0 * i, 30.0 + 140.0 * ((i * 7) % 10) / 10.0);
      Result<LandmarkId> id = est->add_inverse_depth_landmark(z, Eigen::Matrix2d::Identity(), Descriptor{});
      if (!id.ok()) return id.status();
      if (const Status s = est->convert_to_xyz(id.value()); !ok(s)) return s;
    }
    return Status::kOk;
  }

  // Noisy pixel measurements of the first `count` body points from the true camera.
  int observe(int count) {
    const RigidBodyShape* shape = est->rigid_body_shape(body);
    int n = 0;
    if (shape == nullptr) return 0;  // the body is gone (a fault reset): nothing to see
    for (int i = 0; i < count && i < shape->point_count; ++i) {
      Eigen::Vector2d z;
      if (!projection.project(camera_truth.inv_transop(body_points_map[static_cast<std::size_t>(i)]), z, nullptr)) {
        continue;
      }
      matches[static_cast<std::size_t>(n++)] = BodyPointMatch{i, z + Eigen::Vector2d(normal(rng), normal(rng))};
    }
    return n;
  }

  Status rigid_body_update(int count, VirtualObservationForm form, UpdateResult& ur, RigidBodyMeasurementResult& rr) {
    const int n = observe(count);
    if (const Status s = rigid_body_observation_blocks(*est, body, std::span(matches.data(), static_cast<std::size_t>(n)),
                                                       Eigen::Matrix2d::Identity(), VirtualObservationConfig{}, form,
                                                       blocks, rr);
        !ok(s)) {
      return s;
    }
    return est->update({}, std::span(blocks.data(), static_cast<std::size_t>(rr.blocks)), &ur);
  }

  Status create_body(RigidBodyLifecycleWorkspace& ws) {
    RigidBodyLifecycleConfig config;
    config.generation.window = kPoints;
    config.generation.normalised = true;
    config.generation.threshold = 0.05;
    Result<LandmarkId> id = create_rigid_body_if_rigid(*est, config, ws);
    if (!id.ok()) return id.status();
    body = id.value();
    const LandmarkEntry* e = est->landmark(body);
    PointQuaternion land;
    land.t = est->state().segment<3>(e->offset);
    land.q = est->state().segment<4>(e->offset + 3);
    for (int i = 0; i < kPoints; ++i) {
      body_points_map[static_cast<std::size_t>(i)] =
          land.transop(est->rigid_body_shape(body)->body_points[static_cast<std::size_t>(i)]);
    }
    return Status::kOk;
  }
};

RigidBodyLifecycleWorkspace& workspace() {
  static RigidBodyLifecycleWorkspace ws;
  return ws;
}

TEST(RigidBodyInEstimator, CommonModePointsAreFusedIntoOneBodyThatVirtualObservationsUpdate) {
  Rig rig;
  ASSERT_EQ(rig.init(), Status::kOk);
  ASSERT_EQ(rig.make_points(), Status::kOk);
  ASSERT_EQ(rig.est->landmarks().count(LandmarkType::kXyz), kPoints);
  ASSERT_EQ(rig.create_body(workspace()), Status::kOk);
  EXPECT_EQ(rig.est->landmarks().count(LandmarkType::kXyz), 0);
  EXPECT_EQ(rig.est->landmarks().count(LandmarkType::kRigidBody), 1);
  EXPECT_EQ(rig.est->state().dim(), 13 + 7);  // 13 + 3·10 → 13 + 7 (Eq. 12)
  EXPECT_TRUE(rig.est->covariance_sane());
  EXPECT_EQ(rig.est->rigid_body_shape(rig.body)->point_count, kPoints);

  const ConstantVelocityModel model(ConstantVelocityConfig{0.05, 0.02});
  int accepted = 0;
  for (int k = 0; k < 30; ++k) {
    ASSERT_EQ(rig.est->predict(model, MotionInput{}, 1.0 / 30), Status::kOk);
    UpdateResult ur;
    RigidBodyMeasurementResult rr;
    ASSERT_EQ(rig.rigid_body_update(kPoints, VirtualObservationForm::kLocal6, ur, rr), Status::kOk);
    EXPECT_TRUE(rr.virtual_observation);
    accepted += ur.accepted;
  }
  EXPECT_GE(accepted, 27);  // χ² at 99%: at most a few gated
  // A seven-row virtual observation (the paper's form) and the body-point fallback also go through the update.
  UpdateResult ur;
  RigidBodyMeasurementResult rr;
  ASSERT_EQ(rig.rigid_body_update(kPoints, VirtualObservationForm::kPointQuaternion7, ur, rr), Status::kOk);
  EXPECT_EQ(rr.blocks, 1);
  EXPECT_EQ(ur.rows, 7);
  ASSERT_EQ(rig.rigid_body_update(5, VirtualObservationForm::kLocal6, ur, rr), Status::kOk);
  EXPECT_FALSE(rr.virtual_observation);
  EXPECT_EQ(rr.blocks, 5);
  EXPECT_EQ(ur.rows, 10);
  EXPECT_EQ(rig.est->health().faults, 0u);
  EXPECT_TRUE(rig.est->covariance_sane());
  // The camera stays where it is (it does not move): the body pins it down.
  EXPECT_LT((rig.est->robot_pose().t - rig.camera_truth.t).norm(), 0.05);
}

// The smallest eigenvalue of the whole covariance's correlation matrix in minimal coordinates.
double smallest_relative_eigenvalue(const Estimator& est) {
  return test::smallest_correlation_eigenvalue(
      test::minimal_covariance(est.state(), est.landmarks(), est.config().robot_dim));
}

// Both covariance-split criteria, over random point layouts and camera uncertainties: the joint covariance right
// after the fusion (the body's P_77, its cross-covariance J_p P_po and the rest) is positive semi-definite, the
// covariance audit finds nothing to repair, and it stays so over 100 virtual-observation updates.
TEST(RigidBodyInEstimator, TheJointCovarianceAfterFusionIsPositiveSemiDefiniteForBothCriteria) {
  const ConstantVelocityModel model(ConstantVelocityConfig{0.05, 0.02});
  for (const CovarianceSplit split : {CovarianceSplit::kMaxPoseCovariance, CovarianceSplit::kMaxBodyPointCovariance}) {
    int fused = 0;
    double worst = 1.0;
    for (int trial = 0; trial < 20; ++trial) {
      Rig rig;
      rig.rng.seed(100 + static_cast<unsigned>(trial));
      ASSERT_EQ(rig.init(), Status::kOk);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (int i = 0; i < kPoints; ++i) {
        const Eigen::Vector2d z(10.0 + 300.0 * u(rig.rng), 10.0 + 180.0 * u(rig.rng));
        Result<LandmarkId> id = rig.est->add_inverse_depth_landmark(z, Eigen::Matrix2d::Identity(), Descriptor{});
        ASSERT_TRUE(id.ok());
        ASSERT_EQ(rig.est->convert_to_xyz(id.value()), Status::kOk);
      }
      RigidBodyLifecycleConfig config;
      config.generation.window = kPoints;
      config.generation.normalised = true;
      config.generation.threshold = 1.0;  // fuse whatever the layout: the test is of the covariance, not the criterion
      config.fusion.split = split;
      Result<LandmarkId> id = create_rigid_body_if_rigid(*rig.est, config, workspace());
      if (!id.ok()) continue;  // a near-collinear layout is refused (min_inertia_ratio)
      ++fused;
      rig.body = id.value();
      const LandmarkEntry* e = rig.est->landmark(rig.body);
      PointQuaternion land;
      land.t = rig.est->state().segment<3>(e->offset);
      land.q = rig.est->state().segment<4>(e->offset + 3);
      for (int i = 0; i < kPoints; ++i) {
        rig.body_points_map[static_cast<std::size_t>(i)] =
            land.transop(rig.est->rigid_body_shape(rig.body)->body_points[static_cast<std::size_t>(i)]);
      }
      const double after_fusion = smallest_relative_eigenvalue(*rig.est);
      EXPECT_GT(after_fusion, -1e-9) << "trial " << trial << ", criterion " << static_cast<int>(split);
      rig.est->audit_covariance();
      EXPECT_EQ(rig.est->health().covariance_repairs, 0u) << "trial " << trial;
      for (int k = 0; k < 100; ++k) {
        ASSERT_EQ(rig.est->predict(model, MotionInput{}, 1.0 / 30), Status::kOk);
        UpdateResult ur;
        RigidBodyMeasurementResult rr;
        ASSERT_EQ(rig.rigid_body_update(kPoints, VirtualObservationForm::kLocal6, ur, rr), Status::kOk);
      }
      rig.est->audit_covariance();
      EXPECT_EQ(rig.est->health().covariance_repairs, 0u) << "trial " << trial;
      worst = std::min({worst, after_fusion, smallest_relative_eigenvalue(*rig.est)});
    }
    EXPECT_GE(fused, 15) << "criterion " << static_cast<int>(split);
    std::printf("[ RB ] criterion %d: %d fusions, smallest relative eigenvalue %.3g\n", static_cast<int>(split), fused,
                worst);
  }
}

TEST(RigidBodyInEstimator, CreationAndThousandVirtualObservationCyclesDoNotTouchTheHeap) {
  ASSERT_TRUE(test::alloc_guard_active());
  Rig rig;
  ASSERT_EQ(rig.init(), Status::kOk);
  (void)workspace();  // the static workspace is constructed before the guard
  const ConstantVelocityModel model(ConstantVelocityConfig{0.05, 0.02});
  int accepted = 0;
  int virtual_observations = 0;
  int fallbacks = 0;
  Status created = Status::kEmpty;
  {
    test::AllocGuardScope guard;
    if (ok(rig.make_points())) created = rig.create_body(workspace());
    for (int k = 0; k < 1000 && ok(created); ++k) {
      (void)rig.est->predict(model, MotionInput{}, 1.0 / 30);
      UpdateResult ur;
      RigidBodyMeasurementResult rr;
      const bool few = k % 10 == 9;
      if (ok(rig.rigid_body_update(few ? 5 : kPoints, VirtualObservationForm::kLocal6, ur, rr))) {
        accepted += ur.accepted;
        virtual_observations += rr.virtual_observation ? 1 : 0;
        fallbacks += rr.virtual_observation ? 0 : 1;
      }
    }
    EXPECT_EQ(guard.counts().total(), 0u) << guard.counts().allocations << " allocations";
  }
  ASSERT_EQ(created, Status::kOk);
  EXPECT_EQ(virtual_observations, 900);
  EXPECT_EQ(fallbacks, 100);
  EXPECT_GT(accepted, 900 + 400);
  EXPECT_EQ(rig.est->health().faults, 0u);
}

}  // namespace
}  // namespace cairn::estimation
