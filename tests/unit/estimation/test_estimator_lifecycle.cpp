// Estimator lifecycle and health (spec §6.5, §6.7, §9.15; EST-09, EST-10, EST-12..14, EST-45).
#include "cairn/estimation/estimator.hpp"

#include <gtest/gtest.h>

#include <memory>

#include "cairn/estimation/constant_velocity_model.hpp"
#include "sim_scene.hpp"

namespace cairn::estimation {
namespace {

class EstimatorLifecycle : public ::testing::Test {
 protected:
  void SetUp() override {
    scene.reset(3, 30);
    cfg.capacity = 256;
    for (int i = 0; i < 13; ++i) cfg.p0_diag[static_cast<std::size_t>(i)] = i < 7 ? 1e-8 : 1e-2;
    for (int i = 0; i < 13; ++i) cfg.x0[static_cast<std::size_t>(i)] = scene.x_true[i];
    cfg.rho0 = 0.1;
    cfg.sigma_rho = 0.05;
    est = std::make_unique<Estimator>();
    ASSERT_EQ(est->init(cfg, CameraRig{&scene.projection, {}}), Status::kOk);
  }
  Descriptor descriptor_for(int point) {
    Descriptor d;
    d.feature_id = static_cast<std::uint32_t>(point + 1);
    return d;
  }
  test::SimScene scene;
  EstimatorConfig cfg;
  std::unique_ptr<Estimator> est;
};

// The linearity index takes σ_ρ conditional on the robot pose: uncertainty that ρ shares with the camera position
// (a monocular map's common scale) does not make the projection non-linear. The marginal σ_ρ below gives
// L_d = 40 σ_ρ = 0.4 (camera at the anchor, ρ = 0.1, so L_d = 4 σ_ρ / ρ), the conditional one 0.006.
TEST_F(EstimatorLifecycle, InverseDepthLinearityIgnoresUncertaintySharedWithTheCameraPosition) {
  for (const bool shared : {false, true}) {
    ASSERT_EQ(est->init(cfg, CameraRig{&scene.projection, {}}), Status::kOk);
    const auto id = est->add_inverse_depth_landmark(Eigen::Vector2d(160, 100), scene.pixel_r(), {});
    ASSERT_TRUE(id.ok());
    const LandmarkEntry* e = est->landmark(id.value());
    ASSERT_NE(e, nullptr);
    EkfState& st = est->mutable_state();
    const int ax = e->offset + inverse_depth::kAnchor, rho = e->offset + inverse_depth::kInverseDistance;
    // Camera x and the anchor x (the camera centre at creation) share a variance of 1; ρ has σ = 0.01.
    st.set_cov(robot::kPosition, robot::kPosition, 1.0);
    st.set_cov(ax, ax, 1.0);
    st.set_cov(ax, robot::kPosition, 1.0);
    st.set_cov(rho, rho, 1e-4);
    const double c = shared ? 0.9999e-2 : 0.0;  // correlation 0.9999 or none
    st.set_cov(rho, robot::kPosition, c);
    st.set_cov(rho, ax, c);
    ASSERT_EQ(est->end_frame(), Status::kOk);
    const LandmarkEntry* after = est->landmark(id.value());
    ASSERT_NE(after, nullptr);
    EXPECT_EQ(after->type, shared ? LandmarkType::kXyz : LandmarkType::kInverseDepth) << "shared " << shared;
  }
}

TEST_F(EstimatorLifecycle, InverseDepthLandmarkBecomesXyzOnceItsDepthIsConstrained) {
  // The point seen closest to the image centre stays in view while the camera moves.
  int pick = -1;
  double best = 1e300;
  for (int i = 0; i < scene.count; ++i) {
    Eigen::Vector2d zc;
    if (scene.project(i, zc) && (zc - Eigen::Vector2d(160, 100)).norm() < best) {
      best = (zc - Eigen::Vector2d(160, 100)).norm();
      pick = i;
    }
  }
  ASSERT_GE(pick, 0);
  Eigen::Vector2d z;
  ASSERT_TRUE(scene.observe(pick, z));
  const auto id = est->add_inverse_depth_landmark(z, scene.pixel_r(), descriptor_for(pick));
  ASSERT_TRUE(id.ok());
  // Known XYZ points fix the monocular scale, without which no depth ever becomes certain.
  std::array<int, 8> known{};
  std::array<LandmarkId, 8> known_ids{};
  int nk = 0;
  for (int i = 0; i < scene.count && nk < 8; ++i) {
    Eigen::Vector2d zc;
    if (i == pick || !scene.project(i, zc)) continue;
    known[static_cast<std::size_t>(nk)] = i;
    known_ids[static_cast<std::size_t>(nk)] =
        est->add_xyz_landmark(scene.points[static_cast<std::size_t>(i)], Eigen::Matrix3d::Identity() * 1e-4, {}).value();
    ++nk;
  }
  EXPECT_EQ(est->health().landmarks_by_type[0], 1);
  const ConstantVelocityModel model(ConstantVelocityConfig{0.05, 0.01});
  bool converted = false;
  for (int k = 0; k < 120 && !converted; ++k) {
    scene.step(1.0 / 30, 0.0, 0.0);
    ASSERT_EQ(est->predict(model, MotionInput{}, 1.0 / 30), Status::kOk);
    std::array<PointObservation, 9> obs{};
    ASSERT_TRUE(scene.observe(pick, obs[0].z));
    obs[0].id = id.value();
    obs[0].r = scene.pixel_r();
    int no = 1;
    for (int k2 = 0; k2 < nk; ++k2) {
      PointObservation& o = obs[static_cast<std::size_t>(no)];
      if (!scene.observe(known[static_cast<std::size_t>(k2)], o.z)) continue;
      o.id = known_ids[static_cast<std::size_t>(k2)];
      o.r = scene.pixel_r();
      ++no;
    }
    ASSERT_EQ(est->update(std::span<const PointObservation>(obs.data(), static_cast<std::size_t>(no)), {}), Status::kOk);
    ASSERT_EQ(est->end_frame(), Status::kOk);
    converted = est->landmark(id.value())->type == LandmarkType::kXyz;
  }
  ASSERT_TRUE(converted);
  EXPECT_EQ(est->health().id_to_xyz, 1u);
  EXPECT_LT((est->state().segment<3>(est->landmark(id.value())->offset) - scene.points[static_cast<std::size_t>(pick)]).norm(), 1.0);
}

// Health: the largest NIS/dof of the period is at least the mean, is the largest of the accepted blocks, and a new
// period starts it again (the health task reports it once a second).
TEST_F(EstimatorLifecycle, NisPeriodMaximumFollowsTheUpdatesAndRestartsWithTheHealthPeriod) {
  std::array<LandmarkId, 6> ids{};
  std::array<int, 6> points{};
  int n = 0;
  for (int i = 0; i < scene.count && n < 6; ++i) {
    Eigen::Vector2d z;
    if (!scene.project(i, z)) continue;
    points[static_cast<std::size_t>(n)] = i;
    ids[static_cast<std::size_t>(n)] =
        est->add_xyz_landmark(scene.points[static_cast<std::size_t>(i)], Eigen::Matrix3d::Identity() * 1e-4, {}).value();
    ++n;
  }
  ASSERT_GE(n, 4);
  EXPECT_EQ(est->health().nis_period_max, 0.0);
  double largest = 0.0;
  for (int frame = 0; frame < 10; ++frame) {
    std::array<PointObservation, 6> obs{};
    for (int k = 0; k < n; ++k) {
      ASSERT_TRUE(scene.observe(points[static_cast<std::size_t>(k)], obs[static_cast<std::size_t>(k)].z));
      obs[static_cast<std::size_t>(k)].id = ids[static_cast<std::size_t>(k)];
      obs[static_cast<std::size_t>(k)].r = scene.pixel_r();
    }
    UpdateResult result;
    ASSERT_EQ(est->update(std::span<const PointObservation>(obs.data(), static_cast<std::size_t>(n)), {}, &result),
              Status::kOk);
    largest = std::max(largest, est->health().nis_period_max);
  }
  EXPECT_GT(est->health().nis_period_max, 0.0);
  EXPECT_GE(est->health().nis_period_max, est->health().nis_mean);
  EXPECT_EQ(est->health().nis_period_max, largest) << "a maximum never goes down within a period";
  est->restart_nis_period();
  EXPECT_EQ(est->health().nis_period_max, 0.0);
  EXPECT_GT(est->health().nis_count, 0u) << "the running mean and count are not reset";
}

// The mirrored branch: an inverse-depth landmark whose ρ + 3σ_ρ < 0 lies behind its anchor with confidence and
// is removed at end_frame(), counted; one with ρ slightly below 0 but σ_ρ wide (a far point, at infinity within
// its uncertainty) is kept, and so is one in front. With removal off it is only counted.
TEST_F(EstimatorLifecycle, AnInverseDepthLandmarkConfidentlyBehindItsAnchorIsRemovedAndCounted) {
  for (const bool remove : {true, false}) {
    cfg.remove_mirrored = remove;
    ASSERT_EQ(est->init(cfg, CameraRig{&scene.projection, {}}), Status::kOk);
    Eigen::Vector2d z;
    ASSERT_TRUE(scene.project(0, z));
    std::array<LandmarkId, 3> ids{};
    for (auto& id : ids) {
      const auto r = est->add_inverse_depth_landmark(z, scene.pixel_r(), descriptor_for(0));
      ASSERT_TRUE(r.ok());
      id = r.value();
    }
    EkfState& s = est->mutable_state();
    auto set_rho = [&](LandmarkId id, double rho, double sigma) {
      const int i = est->landmark(id)->offset + inverse_depth::kInverseDistance;
      s.mean_data()[i] = rho;
      s.set_cov(i, i, sigma * sigma);
    };
    set_rho(ids[0], -0.2, 0.02);   // 10σ behind
    set_rho(ids[1], -0.01, 0.05);  // at infinity within its σ
    set_rho(ids[2], 0.1, 0.02);    // in front
    ASSERT_EQ(est->end_frame(), Status::kOk);
    EXPECT_EQ(est->health().mirrored_now, 1);
    EXPECT_EQ(est->health().mirrored_removed, remove ? 1u : 0u);
    EXPECT_EQ(est->landmark(ids[0]) == nullptr, remove);
    EXPECT_NE(est->landmark(ids[1]), nullptr);
    EXPECT_NE(est->landmark(ids[2]), nullptr);
    EXPECT_EQ(est->health().mirrored_frames, 1u);
  }
}

// Delayed use (EstimatorConfig::release_sigma_ratio): a new inverse-depth landmark stays in the state untouched
// (ρ at its prior, no correlation of ρ with the robot) while its sightings cannot fix the depth, each sighting
// counted as held; it is released once the two-view triangulation reaches the ratio, and its ρ is then near the
// truth (the motion is known here, so one update fixes it). With the ratio at 0 the first sighting already moves ρ.
TEST_F(EstimatorLifecycle, ADelayedInverseDepthLandmarkIsHeldUntilTwoViewsFixItsDepth) {
  const ConstantVelocityModel model(ConstantVelocityConfig{1e-3, 1e-4});
  for (int i = 7; i < 13; ++i) cfg.p0_diag[static_cast<std::size_t>(i)] = 1e-8;
  for (const double ratio : {0.0, 0.02}) {
    cfg.release_sigma_ratio = ratio;
    scene.reset(3, 30);
    ASSERT_EQ(est->init(cfg, CameraRig{&scene.projection, {}}), Status::kOk);
    // The nearest visible point: the most parallax for the sideways drift.
    int point = -1;
    Eigen::Vector2d z;
    for (int i = 0; i < scene.count; ++i) {
      if (scene.project(i, z) && (point < 0 || scene.points[static_cast<std::size_t>(i)].x() <
                                                   scene.points[static_cast<std::size_t>(point)].x())) {
        point = i;
      }
    }
    ASSERT_GE(point, 0);
    ASSERT_TRUE(scene.project(point, z));
    const auto made = est->add_inverse_depth_landmark(z, scene.pixel_r(), descriptor_for(point));
    ASSERT_TRUE(made.ok());
    const LandmarkId id = made.value();
    const int rho_index = est->landmark(id)->offset + inverse_depth::kInverseDistance;
    EXPECT_EQ(est->landmark(id)->held, ratio > 0.0);
    const Eigen::Vector3d anchor = scene.x_true.segment<3>(robot::kPosition);
    const double rho_true = 1.0 / (scene.points[static_cast<std::size_t>(point)] - anchor).norm();
    int released_at = -1;
    for (int k = 1; k <= 150 && released_at < 0; ++k) {
      scene.step(1.0 / 30.0, 1e-3, 1e-4);
      ASSERT_EQ(est->predict(model, MotionInput{}, 1.0 / 30.0), Status::kOk);
      if (!scene.observe(point, z)) break;
      const PointObservation ob{id, z, scene.pixel_r()};
      ASSERT_EQ(est->update(std::span<const PointObservation>(&ob, 1), {}), Status::kOk);
      const double rho = est->state().mean_data()[rho_index];
      if (est->landmark(id)->held) {
        EXPECT_EQ(rho, cfg.rho0) << "frame " << k;
        for (int j = 0; j < robot::kPoseDim; ++j) EXPECT_EQ(est->state().cov(rho_index, j), 0.0) << "frame " << k;
        EXPECT_EQ(est->health().held_sightings, static_cast<std::uint64_t>(k));
      } else {
        released_at = k;
        EXPECT_NE(rho, cfg.rho0);
      }
    }
    if (ratio == 0.0) {
      EXPECT_EQ(released_at, 1) << "undelayed: the first sighting is used";
      EXPECT_EQ(est->health().releases, 0u);
      EXPECT_EQ(est->health().held_sightings, 0u);
      continue;
    }
    ASSERT_GT(released_at, 5) << "held while the parallax is small";
    EXPECT_EQ(est->health().releases, 1u);
    EXPECT_EQ(est->health().held_sightings, static_cast<std::uint64_t>(released_at - 1));
    EXPECT_NEAR(est->state().mean_data()[rho_index], rho_true, 0.1 * rho_true);
    EXPECT_LT(std::abs(est->landmark(id)->held_rho - rho_true), 0.1 * rho_true);
    EXPECT_LE(est->landmark(id)->held_sigma, ratio * std::max(est->landmark(id)->held_rho, cfg.rho0) * (1 + 1e-12));
  }
}

TEST_F(EstimatorLifecycle, LandmarkIsDeletedAfterTheConfiguredConsecutiveMisses) {
  const auto a = est->add_xyz_landmark(scene.points[1], Eigen::Matrix3d::Identity() * 0.01, descriptor_for(1));
  const auto b = est->add_xyz_landmark(scene.points[2], Eigen::Matrix3d::Identity() * 0.01, descriptor_for(2));
  ASSERT_TRUE(a.ok() && b.ok());
  const std::array<LandmarkId, 1> missed{a.value()};
  for (std::uint32_t k = 0; k + 1 < cfg.delete_after_misses; ++k) {
    est->mark_missed(missed);
    ASSERT_EQ(est->end_frame(), Status::kOk);
  }
  EXPECT_NE(est->landmark(a.value()), nullptr);
  est->mark_missed(missed);
  ASSERT_EQ(est->end_frame(), Status::kOk);
  EXPECT_EQ(est->landmark(a.value()), nullptr);
  ASSERT_NE(est->landmark(b.value()), nullptr);
  EXPECT_EQ(est->landmark(b.value())->offset, 13);  // compacted into the freed place
  EXPECT_EQ(est->state().dim(), 16);
}

TEST_F(EstimatorLifecycle, LandmarkCapRefusesCreationBeyondTheLimit) {
  cfg.max_landmarks = 3;
  ASSERT_EQ(est->init(cfg, CameraRig{&scene.projection, {}}), Status::kOk);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(est->add_xyz_landmark(scene.points[static_cast<std::size_t>(i)], Eigen::Matrix3d::Identity(), {}).ok());
  }
  EXPECT_EQ(est->add_xyz_landmark(scene.points[3], Eigen::Matrix3d::Identity(), {}).status(), Status::kFull);
  EXPECT_EQ(est->landmarks().size(), 3);
}

TEST_F(EstimatorLifecycle, ConstrainKeepsTheKBestLandmarksAndStopsCreation) {
  for (int i = 0; i < 6; ++i) {
    ASSERT_TRUE(est->add_xyz_landmark(scene.points[static_cast<std::size_t>(i)],
                                      Eigen::Matrix3d::Identity() * 0.01 * (i + 1), descriptor_for(i)).ok());
  }
  ASSERT_EQ(est->constrain_landmarks(4, ConstrainPolicy::kAnyType), Status::kOk);
  ASSERT_EQ(est->landmarks().size(), 4);
  for (const LandmarkEntry& e : est->landmarks().entries()) EXPECT_LE(e.descriptor.feature_id, 4u);
  EXPECT_FALSE(est->creation_enabled());
  EXPECT_EQ(est->add_xyz_landmark(scene.points[7], Eigen::Matrix3d::Identity(), {}).status(), Status::kFull);
}

TEST_F(EstimatorLifecycle, FusingPointsIntoARigidBodyKeepsCrossCovariancesAsJpPpo) {
  std::array<LandmarkId, 4> ids{};
  for (int i = 0; i < 4; ++i) {
    ids[static_cast<std::size_t>(i)] =
        est->add_xyz_landmark(scene.points[static_cast<std::size_t>(i)], Eigen::Matrix3d::Identity() * 0.01, {}).value();
  }
  const auto other = est->add_xyz_landmark(scene.points[5], Eigen::Matrix3d::Identity() * 0.02, {});
  // Correlate everything through one update so that P_po is not zero.
  std::array<PointObservation, 5> obs{};
  for (int i = 0; i < 5; ++i) {
    const int pi = i < 4 ? i : 5;
    ASSERT_TRUE(scene.observe(pi, obs[static_cast<std::size_t>(i)].z));
    obs[static_cast<std::size_t>(i)].id = i < 4 ? ids[static_cast<std::size_t>(i)] : other.value();
    obs[static_cast<std::size_t>(i)].r = scene.pixel_r();
  }
  ASSERT_EQ(est->update(obs, {}), Status::kOk);
  const Eigen::MatrixXd p = est->state().covariance_dense();
  Eigen::Matrix<double, 7, 12> jp = Eigen::Matrix<double, 7, 12>::Random();
  Eigen::Matrix<double, 7, 7> p77 = Eigen::Matrix<double, 7, 7>::Identity() * 0.005;
  PointQuaternion eta;
  eta.t = (scene.points[0] + scene.points[1] + scene.points[2] + scene.points[3]) / 4.0;
  RigidBodyShape shape;
  shape.point_count = 4;
  const auto rb = est->fuse_points_into_rigid_body(ids, eta, p77, view(jp), shape);
  ASSERT_TRUE(rb.ok());
  const LandmarkEntry* e = est->landmark(rb.value());
  ASSERT_NE(e, nullptr);
  EXPECT_EQ(e->type, LandmarkType::kRigidBody);
  EXPECT_EQ(est->state().dim(), 13 + 3 + 7);
  EXPECT_EQ(est->landmarks().size(), 2);
  ASSERT_NE(est->rigid_body_shape(rb.value()), nullptr);
  EXPECT_EQ(est->rigid_body_shape(rb.value())->point_count, 4);
  // P_7o = J_p P_po for o = camera (0..12) and the other point (old 25..27, now 13..15).
  const Eigen::MatrixXd p_new = est->state().covariance_dense();
  const Eigen::MatrixXd p_po_cam = p.block(13, 0, 12, 13);
  const Eigen::MatrixXd p_po_other = p.block(13, 25, 12, 3);
  EXPECT_LT((p_new.block(16, 0, 7, 13) - jp * p_po_cam).norm(), 1e-12);
  EXPECT_LT((p_new.block(16, 13, 7, 3) - jp * p_po_other).norm(), 1e-12);
  EXPECT_LT((p_new.block(16, 16, 7, 7) - p77).norm(), 1e-15);
  EXPECT_EQ(est->health().landmarks_by_type[static_cast<int>(LandmarkType::kRigidBody)], 1);
}

TEST_F(EstimatorLifecycle, NonFiniteObservationsAreCountedAndNeverEnterTheState) {
  const auto a = est->add_xyz_landmark(scene.points[0], Eigen::Matrix3d::Identity() * 0.01, {});
  ASSERT_TRUE(a.ok());
  const Eigen::VectorXd x0 = est->state().mean();
  std::array<PointObservation, 1> obs{};
  obs[0].id = a.value();
  obs[0].z = Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 1.0);
  ASSERT_EQ(est->update(obs, {}), Status::kOk);
  EXPECT_EQ(est->health().rejected_inputs, 1u);
  EXPECT_EQ((est->state().mean() - x0).norm(), 0.0);
  EXPECT_EQ(est->add_inverse_depth_landmark(obs[0].z, scene.pixel_r(), {}).status(), Status::kInvalidInput);
  const ConstantVelocityModel model;
  EXPECT_EQ(est->predict(model, MotionInput{}, std::numeric_limits<double>::infinity()), Status::kInvalidInput);
  EXPECT_EQ(est->health().rejected_inputs, 3u);
}

TEST_F(EstimatorLifecycle, NonFiniteStateFaultsAndResetsToTheSafeState) {
  ASSERT_TRUE(est->add_xyz_landmark(scene.points[0], Eigen::Matrix3d::Identity() * 0.01, {}).ok());
  // Corrupt the state behind the filter's back, as a radiation upset or a bug would.
  est->mutable_state().set_cov(14, 2, std::numeric_limits<double>::quiet_NaN());
  est->mutable_state().mean_data()[5] = std::numeric_limits<double>::infinity();
  const ConstantVelocityModel model;
  EXPECT_FALSE(est->covariance_sane());
  (void)est->predict(model, MotionInput{}, 0.01);
  EXPECT_TRUE(est->health().fault_latched);
  EXPECT_EQ(est->health().faults, 1u);
  EXPECT_EQ(est->state().dim(), 13);
  EXPECT_EQ(est->landmarks().size(), 0);
  EXPECT_TRUE(est->covariance_sane());
}

}  // namespace
}  // namespace cairn::estimation
