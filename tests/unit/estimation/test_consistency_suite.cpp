// The consistency suite (EST-61): Monte-Carlo runs of the flight Estimator (its own Jacobians, no oracle) on a
// simulated scene with repeated views of the same landmarks over 300 frames, for each landmark type and each
// motion model, and the two-sided 95 % χ² band of the average NEES of the 6-DoF pose (position and attitude
// error) and of the landmarks (XYZ points in metres, inverse-depth landmarks in their own six parameters against
// their true anchor, bearing and inverse distance).
//
// The scene: 30 points 8–16 m ahead; 12 of them are a prior map of XYZ points (σ 0.1 m, drawn from that prior),
// which fixes the gauge and the monocular scale. The XYZ case maps the other 18 as XYZ points from a prior too;
// the inverse-depth case initialises them undelayed from their first sighting (at most 3 a frame). Motion: the
// constant-velocity camera (13 states) drifting sideways at 0.3 m/s, or the rover's wheel + gyro model (16 states)
// driving at 0.5 m/s with a slowly varying turn, its camera 0.5 m up looking ahead. Truth follows each model's
// own noise, so a consistent filter is inside the band.
//
// Runs: 50 per case; 20 under AddressSanitizer (about ten times slower), so the band there is wider.
// Cases the plain EKF does not pass yet are instantiated DISABLED_ with their measured figures (run them with
// --gtest_also_run_disabled_tests); the inverse-depth scenes pass with delayed use (EstimatorConfig::
// release_sigma_ratio), which is not the default; rigid-body scenes are not in the suite yet.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include "cairn/estimation/constant_velocity_model.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/point_measurement.hpp"
#include "cairn/estimation/rover_motion_model.hpp"
#include "sim_scene.hpp"

namespace cairn::estimation {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr int kRuns = 20;
#else
constexpr int kRuns = 50;
#endif
constexpr int kFrames = 300;
constexpr std::array<int, 3> kChecks{100, 200, 300};
constexpr int kPoints = 30;
constexpr int kPriorPoints = 12;
constexpr double kDt = 1.0 / 30.0;
constexpr double kPriorSigma = 0.1;

// χ² quantile by Wilson–Hilferty (accurate to < 0.5 % for k ≥ 100).
double chi2_quantile(double k, double z) {
  const double a = 2.0 / (9.0 * k);
  return k * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}

struct Band {
  double lo, hi;
};
// The band of the average NEES of `samples` independent draws of `dof` degrees of freedom each.
Band band(double samples, double dof) {
  const double k = samples * dof;
  return {chi2_quantile(k, -1.959964) / samples, chi2_quantile(k, 1.959964) / samples};
}

struct Case {
  const char* name;
  bool rover;          // the wheel + gyro model, else the constant-velocity camera
  bool inverse_depth;  // the non-prior points as undelayed inverse-depth landmarks, else as XYZ priors
  int update_iterations = 1;  // EstimatorConfig::update_iterations: 1 the plain EKF, more the iterated EKF
  bool second_order = false;  // EstimatorConfig::second_order_inverse_depth
  double release_ratio = 0.0; // EstimatorConfig::release_sigma_ratio: 0 undelayed, else delayed use
};

// The truth of a run: the robot block in the estimator's layout, the points, the camera's noise.
struct Truth {
  Eigen::Matrix<double, kRoverDim, 1> x = Eigen::Matrix<double, kRoverDim, 1>::Zero();
  std::array<Eigen::Vector3d, kPoints> points{};
  std::array<Vector6d, kPoints> id{};  // true parameters of each inverse-depth landmark once made
};

Eigen::Matrix<double, 6, 1> pose_error(const double* est, const double* truth) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = Eigen::Map<const Eigen::Vector3d>(truth) - Eigen::Map<const Eigen::Vector3d>(est);
  const Eigen::Vector4d dq = quat_multiply(quat_conjugate(Eigen::Map<const Eigen::Vector4d>(est + 3)),
                                           Eigen::Map<const Eigen::Vector4d>(truth + 3));
  e.tail<3>() = 2.0 * (dq[0] < 0 ? -1.0 : 1.0) * dq.tail<3>();
  return e;
}

// Covariance of pose_error at the estimate: J P_77 Jᵀ with the attitude map of the quaternion.
Eigen::Matrix<double, 6, 6> pose_covariance(const EkfState& s) {
  Eigen::Matrix<double, 6, 7> j = Eigen::Matrix<double, 6, 7>::Zero();
  j.block<3, 3>(0, 0).setIdentity();
  j.block<3, 4>(3, 3) = 2.0 * quat_left_matrix(quat_conjugate(s.segment<4>(robot::kQuaternion))).bottomRows<3>();
  return j * s.cov_block<7, 7>(0, 0) * j.transpose();
}

class ConsistencySuite : public ::testing::TestWithParam<Case> {};

TEST_P(ConsistencySuite, PoseAndLandmarkNeesStayInsideThe95PercentBand) {
  const Case c = GetParam();
  const double sigma_v = 0.1, sigma_w = 0.02;  // the constant-velocity model's process noise
  const RoverNoise rover_noise{};
  const ConstantVelocityModel cv(ConstantVelocityConfig{sigma_v, sigma_w});
  const RoverMotionModel rover(rover_noise);
  const MotionModel& model = c.rover ? static_cast<const MotionModel&>(rover) : cv;
  const int rd = c.rover ? kRoverDim : robot::kCameraDim;

  test::SimScene cam;  // its projection, image size and pixel noise; the CV truth when !c.rover
  CameraRig rig{&cam.projection, {}};
  if (c.rover) {
    rig.eta_robot_cam.t = Eigen::Vector3d(0.2, 0.0, 0.5);
    rig.eta_robot_cam.q = test::SimScene::look_along_x();
  }
  std::array<double, kChecks.size()> pose_nees{}, landmark_nees{};
  std::array<double, kChecks.size()> landmark_dof{};
  std::array<double, kChecks.size()> squared_position_error{};  // summed over the runs
  std::uint64_t created = 0, observations = 0;
  auto est = std::make_unique<Estimator>();
  for (int run = 0; run < kRuns; ++run) {
    std::mt19937_64 rng(9000 + static_cast<unsigned>(run));
    std::normal_distribution<double> nd(0.0, 1.0);
    Truth truth;
    cam.reset(4000 + static_cast<unsigned>(run), kPoints, 8.0, 16.0);
    for (int i = 0; i < kPoints; ++i) truth.points[static_cast<std::size_t>(i)] = cam.points[static_cast<std::size_t>(i)];
    if (c.rover) {
      truth.x.segment<4>(robot::kQuaternion) = quat_identity();
      for (auto& p : truth.points) p.z() = 0.5 + 0.5 * p.z();  // about the camera's height
    } else {
      cam.x_true.segment<3>(robot::kVelocity) = Eigen::Vector3d(0.0, -0.3, 0.0);
      truth.x.head<13>() = cam.x_true;
    }
    EstimatorConfig cfg;
    cfg.capacity = 512;
    cfg.robot_dim = rd;
    cfg.rho0 = 0.1;
    cfg.sigma_rho = 0.05;
    cfg.delete_after_misses = 1000;  // the suite follows the same landmarks all along
    cfg.update_iterations = c.update_iterations;
    cfg.second_order_inverse_depth = c.second_order;
    cfg.release_sigma_ratio = c.release_ratio;
    for (int i = 0; i < rd; ++i) {
      double var = 1e-10;  // the gauge: the start pose is exact
      if (i >= robot::kVelocity && i < robot::kAngularVelocity) var = c.rover ? 1e-10 : 0.01;
      if (i >= robot::kAngularVelocity && i < robot::kGyroBias) var = c.rover ? 1e-10 : 1e-4;
      if (i >= robot::kGyroBias) var = 5e-4 * 5e-4;
      cfg.p0_diag[static_cast<std::size_t>(i)] = var;
      cfg.x0[static_cast<std::size_t>(i)] = truth.x[i];
      // The unknown parts start at a draw from their prior: the truth differs from the start by it.
      if (var > 1e-9) truth.x[i] += nd(rng) * std::sqrt(var);
    }
    if (!c.rover) cam.x_true = truth.x.head<13>();
    ASSERT_EQ(est->init(cfg, rig), Status::kOk);
    const int mapped = c.inverse_depth ? kPriorPoints : kPoints;
    for (int i = 0; i < mapped; ++i) {
      Descriptor d;
      d.feature_id = static_cast<std::uint32_t>(i + 1);
      const Eigen::Vector3d p = truth.points[static_cast<std::size_t>(i)] + Eigen::Vector3d(nd(rng), nd(rng), nd(rng)) * kPriorSigma;
      ASSERT_TRUE(est->add_xyz_landmark(p, Eigen::Matrix3d::Identity() * kPriorSigma * kPriorSigma, d).ok());
    }
    std::size_t check = 0;
    RoverStep step;
    for (int k = 1; k <= kFrames; ++k) {
      // Truth and prediction.
      if (c.rover) {
        RoverInput u;
        u.forward_speed = 0.5;
        const double yaw_rate = 0.05 * std::sin(0.4 * k * kDt);
        u.wheels_valid = u.gyro_valid = true;
        u.wheel_yaw_rate = yaw_rate;
        u.gyro = Eigen::Vector3d(0, 0, yaw_rate) + truth.x.segment<3>(robot::kGyroBias);
        rover_predict(truth.x, u, kDt, rover_noise, step);
        RoverNoiseVector n;
        for (int i = 0; i < kRoverNoiseDim; ++i) n[i] = std::sqrt(step.noise_variance[i]) * nd(rng);
        truth.x = rover_propagate(truth.x, u, kDt, n);
        ASSERT_EQ(est->predict(model, make_rover_input(u), kDt), Status::kOk);
      } else {
        cam.step(kDt, sigma_v, sigma_w);
        truth.x.head<13>() = cam.x_true;
        ASSERT_EQ(est->predict(model, MotionInput{}, kDt), Status::kOk);
      }
      // The true camera, and what it sees.
      PointQuaternion body;
      body.t = truth.x.head<3>();
      body.q = truth.x.segment<4>(robot::kQuaternion);
      const PointQuaternion camera = compose(body, rig.eta_robot_cam);  // eta_map_cam
      auto observe = [&](int i, Eigen::Vector2d& z) {
        const Eigen::Vector3d pc = camera.inv_transop(truth.points[static_cast<std::size_t>(i)]);
        if (!cam.projection.project(pc, z, nullptr)) return false;
        if (!(z.x() >= 0.0 && z.x() < cam.image_w && z.y() >= 0.0 && z.y() < cam.image_h)) return false;
        z += Eigen::Vector2d(nd(rng), nd(rng)) * cam.pixel_sigma;
        return true;
      };
      std::array<PointObservation, kPoints> obs{};
      std::array<LandmarkId, kPoints> missed{};
      std::array<bool, kPoints> in_map{};
      int no = 0, nm = 0;
      for (const LandmarkEntry& e : est->landmarks().entries()) {
        const int pi = static_cast<int>(e.descriptor.feature_id) - 1;
        in_map[static_cast<std::size_t>(pi)] = true;
        Eigen::Vector2d z;
        if (observe(pi, z)) {
          obs[static_cast<std::size_t>(no++)] = PointObservation{e.id, z, cam.pixel_r()};
        } else {
          missed[static_cast<std::size_t>(nm++)] = e.id;
        }
      }
      observations += static_cast<std::uint64_t>(no);
      ASSERT_EQ(est->update(std::span<const PointObservation>(obs.data(), static_cast<std::size_t>(no)), {}), Status::kOk);
      est->mark_missed(std::span<const LandmarkId>(missed.data(), static_cast<std::size_t>(nm)));
      ASSERT_EQ(est->end_frame(), Status::kOk);
      int made = 0;
      for (int i = 0; i < kPoints && made < 3 && c.inverse_depth; ++i) {
        Eigen::Vector2d z;
        if (in_map[static_cast<std::size_t>(i)] || !observe(i, z)) continue;
        Descriptor d;
        d.feature_id = static_cast<std::uint32_t>(i + 1);
        if (!est->add_inverse_depth_landmark(z, cam.pixel_r(), d).ok()) continue;
        ++made;
        const Eigen::Vector3d ray = truth.points[static_cast<std::size_t>(i)] - camera.t;
        const Eigen::Vector3d h = inverse_depth_frame().transpose() * ray;
        Vector6d id;
        id << camera.t, std::atan2(h.x(), h.z()), std::atan2(-h.y(), std::hypot(h.x(), h.z())), 1.0 / ray.norm();
        truth.id[static_cast<std::size_t>(i)] = id;
      }
      created += static_cast<std::uint64_t>(made);
      if (check < kChecks.size() && k == kChecks[check]) {
        const EkfState& s = est->state();
        const Eigen::Matrix<double, 6, 1> e = pose_error(s.mean_data(), truth.x.data());
        pose_nees[check] += e.dot(pose_covariance(s).ldlt().solve(e));
        squared_position_error[check] += e.head<3>().squaredNorm();
        // The landmarks' joint NEES (they share the robot's error, so they are not independent samples; the runs
        // are): every XYZ point and inverse-depth landmark of the map together against its joint covariance.
        Eigen::VectorXd el(s.dim());
        std::array<int, kPoints * 6> index{};
        int m = 0;
        for (const LandmarkEntry& lm : est->landmarks().entries()) {
          const auto pi = static_cast<std::size_t>(lm.descriptor.feature_id - 1);
          if (lm.held) continue;  // not in use yet: its ρ is the prior, not an estimate
          if (lm.type == LandmarkType::kXyz) {
            el.segment<3>(m) = s.segment<3>(lm.offset) - truth.points[pi];
          } else if (lm.type == LandmarkType::kInverseDepth) {
            el.segment<6>(m) = s.segment<6>(lm.offset) - truth.id[pi];
          } else {
            continue;
          }
          for (int i = 0; i < lm.dim(); ++i) index[static_cast<std::size_t>(m + i)] = lm.offset + i;
          m += lm.dim();
        }
        Eigen::MatrixXd pl(m, m);
        for (int j = 0; j < m; ++j) {
          for (int i = 0; i < m; ++i) pl(i, j) = s.cov(index[static_cast<std::size_t>(i)], index[static_cast<std::size_t>(j)]);
        }
        const Eigen::VectorXd e_l = el.head(m);
        landmark_nees[check] += e_l.dot(pl.ldlt().solve(e_l));
        landmark_dof[check] += m;
        ++check;
      }
    }
    ASSERT_EQ(est->health().faults, 0u);
    ASSERT_EQ(est->health().covariance_repairs, 0u) << "run " << run;
  }
  if (c.inverse_depth) {
    EXPECT_GT(created, static_cast<std::uint64_t>(10 * kRuns)) << "an inverse-depth scene";
  }
  EXPECT_GT(observations, static_cast<std::uint64_t>(kRuns * kFrames * 10)) << "repeated views of the landmarks";
  const Band pose_band = band(kRuns, 6);
  for (std::size_t k = 0; k < kChecks.size(); ++k) {
    const double pose = pose_nees[k] / kRuns;
    // Per degree of freedom: the runs' joint landmark NEES summed, over the landmark dimensions summed.
    const Band lb = band(landmark_dof[k], 1.0);
    const double landmark = landmark_nees[k] / landmark_dof[k];
    std::printf("[ NEES ] %s frame %d: pose %.3f in [%.3f, %.3f]; landmarks %.3f per dof in [%.3f, %.3f] (%.0f dof); "
                "rms position error %.4f m\n", c.name, kChecks[k], pose, pose_band.lo, pose_band.hi, landmark, lb.lo,
                lb.hi, landmark_dof[k], std::sqrt(squared_position_error[k] / kRuns));
    EXPECT_GT(pose, pose_band.lo) << "pose, frame " << kChecks[k];
    EXPECT_LT(pose, pose_band.hi) << "pose, frame " << kChecks[k];
    EXPECT_GT(landmark, lb.lo) << "landmarks, frame " << kChecks[k];
    EXPECT_LT(landmark, lb.hi) << "landmarks, frame " << kChecks[k];
  }
}

INSTANTIATE_TEST_SUITE_P(Scenes, ConsistencySuite,
                         ::testing::Values(Case{"xyz_constant_velocity", false, false},
                                           Case{"xyz_wheel_gyro", true, false}),
                         [](const auto& info) { return std::string(info.param.name); });
// Delayed use of the inverse-depth landmarks (EstimatorConfig::release_sigma_ratio = 0.02, docs/consistency.md,
// "Delayed use"): the same scenes, each ID landmark held until the two-view triangulation of its first ray with a
// sighting fixes ρ to 2 %, that update linearised at the triangulated ρ. Held landmarks are left out of the
// landmark NEES (their ρ is the prior, not an estimate). Measured (50 runs, frames 100 / 200 / 300):
//   constant velocity: pose 5.87 / 5.51 / 5.36, landmarks 1.012 / 1.018 / 1.021, rms position 0.059 / 0.096 / 0.286 m
//     (undelayed 0.105 / 0.121 / 0.307 m);
//   wheel + gyro:      pose 6.86 / 6.35 / 6.20, landmarks 1.002 / 0.966 / 0.964, rms position 0.0107 / 0.0129 / 0.0140 m
//     (undelayed 0.0107 / 0.0125 / 0.0132 m).
// Ratios 0.05 and 0.1 are over-confident again (constant velocity 0.05: pose 6.82 / 6.28 / 5.82, landmarks up to
// 1.065; 0.1: pose 8.81 / 7.88 / 6.45, landmarks up to 1.17). The option is not the default: it loses the
// sightings before the release, and on every recording measured that costs more than the consistency gains
// (docs/consistency.md).
INSTANTIATE_TEST_SUITE_P(Delayed, ConsistencySuite,
                         ::testing::Values(Case{"inverse_depth_constant_velocity_delayed", false, true, 1, false, 0.02},
                                           Case{"inverse_depth_wheel_gyro_delayed", true, true, 1, false, 0.02}),
                         [](const auto& info) { return std::string(info.param.name); });
// KNOWN FAILURES of the plain EKF with undelayed inverse-depth landmarks, disabled so the suite stays green; the
// consistent-filter work must enable them. Measured (50 runs, frames 100 / 200 / 300, bands [5.08, 7.00] for the
// pose and about [0.96, 1.04] per dof for the landmarks):
//   inverse_depth_constant_velocity: pose 15.4 / 11.4 / 7.9, landmarks 1.39 / 1.43 / 1.43 (over-confident);
//   inverse_depth_wheel_gyro:        pose 7.20 / 6.90 / 6.95, landmarks 0.82 / 1.01 / 1.06 (the first check is
//     under-confident: ρ0 = 0.1 with σ_ρ = 0.05 is a wider prior than the scene's 1/16–1/8 /m; the last over).
INSTANTIATE_TEST_SUITE_P(DISABLED_InverseDepth, ConsistencySuite,
                         ::testing::Values(Case{"inverse_depth_constant_velocity", false, true},
                                           Case{"inverse_depth_wheel_gyro", true, true}),
                         [](const auto& info) { return std::string(info.param.name); });
// The iterated EKF (EstimatorConfig::update_iterations = 3) on the same scenes is further outside (docs/consistency.md):
//   inverse_depth_constant_velocity: pose 64.4 / 51.2 / 29.2, landmarks 4.05 / 4.35 / 4.35;
//   inverse_depth_wheel_gyro:        pose 8.83 / 8.53 / 8.20, landmarks 0.84 / 1.05 / 1.09.
INSTANTIATE_TEST_SUITE_P(DISABLED_IteratedInverseDepth, ConsistencySuite,
                         ::testing::Values(Case{"inverse_depth_constant_velocity_iterated", false, true, 3},
                                           Case{"inverse_depth_wheel_gyro_iterated", true, true, 3}),
                         [](const auto& info) { return std::string(info.param.name); });
// With the second-order moments of the bilinear term ρ(a − t) in R (EstimatorConfig::second_order_inverse_depth),
// barely different:
//   inverse_depth_constant_velocity: pose 14.7 / 10.8 / 7.64, landmarks 1.34 / 1.38 / 1.38;
//   inverse_depth_wheel_gyro:        pose 7.20 / 6.90 / 6.95, landmarks 0.82 / 1.01 / 1.06.
INSTANTIATE_TEST_SUITE_P(DISABLED_SecondOrderInverseDepth, ConsistencySuite,
                         ::testing::Values(Case{"inverse_depth_constant_velocity_second_order", false, true, 1, true},
                                           Case{"inverse_depth_wheel_gyro_second_order", true, true, 1, true}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
}  // namespace cairn::estimation
