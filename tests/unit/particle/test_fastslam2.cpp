// FastSLAM 2.0 (fsw/particle, PF-02, PF-03, PF-05, PF-06): one step against a hand computation, the weights that
// select the particles whose past draws were right, resampling by N_eff, and the association with the candidate
// pool and its delayed initialisation.
#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "cairn/estimation/planar_motion_model.hpp"
#include "cairn/particle/fastslam2.hpp"
#include "particle_test_util.hpp"

namespace cairn::particle {
namespace {

namespace est = cairn::estimation;

using test_util::kSigmaB;
using test_util::kSigmaR;
using test_util::obs;
using test_util::still_model;

FastSlamConfig config(int particles) { return test_util::small_config(particles); }

TEST(FastSlam2, OneStepMatchesAHandComputationOfProposalWeightDrawAndLandmarkUpdate) {
  FastSlam2 f;
  ASSERT_EQ(f.init(config(1), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  // Scan 1 from the exact start: the landmark of key 7 at (5, 0) with Σ_l = G_z R G_zᵀ = diag(0.01, 25·0.0004).
  const Observation first = obs(5.0, 0.0, 7);
  ASSERT_EQ(f.update(std::span<const Observation>(&first, 1)), Status::kOk);
  ASSERT_EQ(f.landmarks(0).size(), 1u);
  EXPECT_NEAR(f.landmarks(0)[0].cov(0, 0), 0.01, 1e-15);
  EXPECT_NEAR(f.landmarks(0)[0].cov(1, 1), 0.01, 1e-15);
  EXPECT_EQ(f.particle(0).pose, PoseVector::Zero());  // Σ = 0: the draw is the mean
  // One second standing still: Σ = diag(0.04, 0.01, 0.0025).
  ASSERT_EQ(f.predict(still_model(0.2, 0.1, 0.05), est::make_unicycle_input(0.0, 0.0), 1.0), Status::kOk);
  EXPECT_NEAR(f.particle(0).motion_cov(0, 0), 0.04, 1e-15);
  EXPECT_NEAR(f.particle(0).motion_cov(1, 1), 0.01, 1e-15);
  EXPECT_NEAR(f.particle(0).motion_cov(2, 2), 0.0025, 1e-15);
  // Scan 2: z = (5.1, 0.02). By hand at x̂ = 0: ẑ = (5, 0), ν = (0.1, 0.02),
  // H_x = [[-1, 0, 0], [0, -1/5, -1]], H_m = [[1, 0], [0, 1/5]], Q = R + H_m Σ_l H_mᵀ = diag(0.02, 0.0008),
  // S = H_x Σ H_xᵀ + Q = diag(0.06, 0.04·0.01 + 0.0025 + 0.0008 = 0.0037).
  const Observation second = obs(5.1, 0.02, 7);
  ASSERT_EQ(f.update(std::span<const Observation>(&second, 1)), Status::kOk);
  const double s11 = 0.06, s22 = 0.0037;
  const double log_w = -0.5 * (0.1 * 0.1 / s11 + 0.02 * 0.02 / s22 + std::log(s11 * s22) +
                               2.0 * std::log(2.0 * std::numbers::pi));
  EXPECT_NEAR(f.particle(0).last_log_likelihood, log_w, 1e-12);
  // Proposal: μ = Σ H_xᵀ S⁻¹ ν, Σ' = Σ − Σ H_xᵀ S⁻¹ H_x Σ.
  const Eigen::Vector3d mu(-0.04 / s11 * 0.1, -0.002 / s22 * 0.02, -0.0025 / s22 * 0.02);
  Eigen::Matrix3d sig;
  sig << 0.04 - 0.04 * 0.04 / s11, 0.0, 0.0,  //
      0.0, 0.01 - 0.002 * 0.002 / s22, -0.002 * 0.0025 / s22,  //
      0.0, -0.002 * 0.0025 / s22, 0.0025 - 0.0025 * 0.0025 / s22;
  // The draw: μ + L n with n the 4th-6th normals of the seed (scan 1 drew the first three).
  NormalSource normal(11);
  for (int k = 0; k < 3; ++k) (void)normal.normal();
  Eigen::Vector3d n;
  for (int k = 0; k < 3; ++k) n(k) = normal.normal();
  const Eigen::Vector3d x = mu + sig.llt().matrixL() * n;
  EXPECT_LT((f.particle(0).pose.head<3>() - x).norm(), 1e-12);
  // The landmark EKF at the drawn pose: Σ_l equals R in Cartesian terms, so the mean moves half-way to the
  // point measured from x (to first order in the small pose offset).
  const Eigen::Vector2d seen = x.head<2>() + 5.1 * Eigen::Vector2d(std::cos(x(2) + 0.02), std::sin(x(2) + 0.02));
  const ParticleLandmark& l = f.landmarks(0)[0];
  EXPECT_LT((l.mean.head<2>() - 0.5 * (Eigen::Vector2d(5.0, 0.0) + seen)).norm(), 2e-3);
  EXPECT_NEAR(l.cov(0, 0), 0.005, 5e-4);
  EXPECT_EQ(l.hits, 2u);
  EXPECT_EQ(f.particle(0).motion_cov, PoseMatrix::Zero());
}

TEST(FastSlam2, AKeyedDetectionOutsideTheGateWeightsByTheLikelihoodAtTheGatesEdge) {
  // A particle far from a known landmark's detection must not be favoured over one that explains it: the
  // detection weights by N at the gate's edge, −½ χ²_gate − ½ log|2π S|, S = H_m Σ_l H_mᵀ + R (Σ = 0 here).
  FastSlam2 f;
  ASSERT_EQ(f.init(config(1), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation first = obs(5.0, 0.0, 7);
  ASSERT_EQ(f.update(std::span<const Observation>(&first, 1)), Status::kOk);
  const Observation wild = obs(5.0, 0.5, 7);  // 0.5 rad off: d² ≈ 312
  ASSERT_EQ(f.update(std::span<const Observation>(&wild, 1)), Status::kOk);
  EXPECT_EQ(f.health().gated, 1u);
  EXPECT_EQ(f.landmarks(0)[0].hits, 1u);
  const double floor = -0.5 * 9.21 - 0.5 * std::log(4.0 * std::numbers::pi * std::numbers::pi * 0.02 * 0.0008);
  EXPECT_NEAR(f.particle(0).last_log_likelihood, floor, 1e-9);
  // Inside the gate the likelihood is higher than the floor: the robust likelihood is monotone.
  const Observation near = obs(5.0, 0.02, 7);
  ASSERT_EQ(f.update(std::span<const Observation>(&near, 1)), Status::kOk);
  EXPECT_GT(f.particle(0).last_log_likelihood, floor);
}

TEST(FastSlam2, ATurnBiasStateIsNotDrawnButConditionedOnTheDrawnPose) {
  // pose_dim 4 (the unicycle's turn-per-metre state k): after a metre forward, ψ and k are correlated in Σ
  // (ψ' = ψ + k v Δt). The draw gives each particle (x, y, ψ) and keeps k as a Gaussian conditioned on it:
  // only Σ_kk is left, below its prior, and k follows the drawn ψ.
  FastSlamConfig c = config(200);
  c.resample_threshold = 0.0;
  FastSlam2 f;
  PoseMatrix p0 = PoseMatrix::Zero();
  p0(kExtra, kExtra) = 0.04;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), p0, 4), Status::kOk);
  const Observation first = obs(5.0, 0.0, 7, 0.02, 0.005);
  ASSERT_EQ(f.update(std::span<const Observation>(&first, 1)), Status::kOk);
  est::PlanarNoise n;
  n.yaw_per_metre_random_walk = 0.0;
  const est::UnicycleMotionModel model(n, true);
  for (int k = 0; k < 10; ++k) ASSERT_EQ(f.predict(model, est::make_unicycle_input(1.0, 0.0), 0.1), Status::kOk);
  const double prior_kk = f.particle(0).motion_cov(kExtra, kExtra);
  EXPECT_NEAR(prior_kk, 0.04, 1e-12);
  EXPECT_GT(f.particle(0).motion_cov(kYaw, kExtra), 0.0);
  const Observation second = obs(4.0, 0.01, 7, 0.02, 0.005);
  ASSERT_EQ(f.update(std::span<const Observation>(&second, 1)), Status::kOk);
  double mean_psi = 0.0, mean_k = 0.0;
  for (int i = 0; i < c.particles; ++i) {
    const Particle& p = f.particle(i);
    PoseMatrix off = p.motion_cov;
    off(kExtra, kExtra) = 0.0;
    EXPECT_EQ(off.norm(), 0.0);
    EXPECT_LT(p.motion_cov(kExtra, kExtra), prior_kk);
    EXPECT_GT(p.motion_cov(kExtra, kExtra), 0.0);  // still a Gaussian, not a draw
    mean_psi += p.pose(kYaw) / c.particles;
    mean_k += p.pose(kExtra) / c.particles;
  }
  double cov_psi_k = 0.0;
  for (int i = 0; i < c.particles; ++i) {
    cov_psi_k += (f.particle(i).pose(kYaw) - mean_psi) * (f.particle(i).pose(kExtra) - mean_k);
  }
  EXPECT_GT(cov_psi_k, 0.0);
}

TEST(FastSlam2, WeightsFavourTheParticlesWhosePastDrawWasRight) {
  // A map of two landmarks built from the exact start; then a large motion uncertainty, a scan of one landmark
  // (range and bearing leave the pose's rotation about it free, so the draws spread along that arc), and a scan
  // of the other: its weights must concentrate on the draws close to the truth (the robot never moved).
  FastSlamConfig c = config(200);
  c.resample_threshold = 0.0;  // keep the weights visible
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation a = obs(5.0, 0.0, 1, 0.02, 0.005), b = obs(5.0, 0.5 * std::numbers::pi, 2, 0.02, 0.005);
  const Observation both[2] = {a, b};
  for (int k = 0; k < 3; ++k) ASSERT_EQ(f.update(both), Status::kOk);
  ASSERT_EQ(f.predict(still_model(0.3, 0.3, 0.1), est::make_unicycle_input(0.0, 0.0), 1.0), Status::kOk);
  ASSERT_EQ(f.update(std::span<const Observation>(&a, 1)), Status::kOk);
  std::vector<double> err(static_cast<std::size_t>(c.particles));
  double mean_err = 0.0;
  for (int i = 0; i < c.particles; ++i) {
    err[static_cast<std::size_t>(i)] = f.particle(i).pose.head<3>().squaredNorm();
    mean_err += err[static_cast<std::size_t>(i)] / c.particles;
  }
  ASSERT_GT(mean_err, 0.01);  // the draws did spread
  ASSERT_EQ(f.predict(still_model(0.01, 0.01, 0.001), est::make_unicycle_input(0.0, 0.0), 1.0), Status::kOk);
  ASSERT_EQ(f.update(std::span<const Observation>(&b, 1)), Status::kOk);
  double weighted_err = 0.0;
  for (int i = 0; i < c.particles; ++i) weighted_err += std::exp(f.particle(i).log_weight) * err[static_cast<std::size_t>(i)];
  std::printf("squared pose error of the first draws: equal weights %.4f, FastSLAM weights %.4f\n", mean_err,
              weighted_err);
  EXPECT_LT(weighted_err, 0.25 * mean_err);
  EXPECT_LT(f.effective_sample_size(), 0.5 * c.particles);
}

TEST(FastSlam2, ResamplesExactlyWhenTheEffectiveSampleSizeFallsBelowTheThreshold) {
  for (const double threshold : {0.0, 0.5, 1.01}) {
    FastSlamConfig c = config(50);
    c.resample_threshold = threshold;
    FastSlam2 f;
    ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    const Observation a = obs(4.0, 0.3, 1), b = obs(6.0, -1.0, 2);
    const Observation both[2] = {a, b};
    ASSERT_EQ(f.update(both), Status::kOk);
    std::uint64_t expected = f.health().resamples;
    for (int step = 0; step < 20; ++step) {
      ASSERT_EQ(f.predict(still_model(0.1, 0.1, 0.05), est::make_unicycle_input(0.0, 0.0), 0.5), Status::kOk);
      ASSERT_EQ(f.update(both), Status::kOk);
      const bool below = f.effective_sample_size() < threshold * c.particles;
      if (below) ++expected;
      ASSERT_EQ(f.health().resamples, expected) << "threshold " << threshold << " step " << step;
      if (below) {
        for (int i = 0; i < c.particles; ++i) EXPECT_NEAR(f.particle(i).log_weight, -std::log(50.0), 1e-12);
      }
    }
    if (threshold == 0.0) {
      EXPECT_EQ(f.health().resamples, 0u);
    } else if (threshold > 1.0) {
      EXPECT_EQ(f.health().resamples, 21u);
    } else {
      EXPECT_GT(f.health().resamples, 0u);
    }
  }
}

TEST(FastSlam2, ResamplingCopiesWholeParticlesWithTheirMaps) {
  // Resampling after every scan (threshold above 1): each particle stays a whole copy of one former particle,
  // its landmarks in their order with their counters.
  FastSlamConfig c = config(20);
  c.resample_threshold = 1.01;
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation a = obs(4.0, 0.3, 1), b = obs(6.0, -1.0, 2);
  const Observation both[2] = {a, b};
  ASSERT_EQ(f.update(both), Status::kOk);
  for (int step = 0; step < 5; ++step) {
    ASSERT_EQ(f.predict(still_model(0.1, 0.1, 0.05), est::make_unicycle_input(0.0, 0.0), 0.5), Status::kOk);
    std::vector<Eigen::Vector3d> before;
    for (int i = 0; i < c.particles; ++i) before.push_back(f.landmarks(i)[1].mean);
    ASSERT_EQ(f.update(std::span<const Observation>(&a, 1)), Status::kOk);  // landmark 2 is not updated
    for (int i = 0; i < c.particles; ++i) {
      ASSERT_EQ(f.landmarks(i).size(), 2u);
      EXPECT_EQ(f.landmarks(i)[0].key, 1);
      EXPECT_EQ(f.landmarks(i)[1].key, 2);
      EXPECT_EQ(f.landmarks(i)[0].hits, static_cast<std::uint32_t>(step + 2));
      bool is_a_copy = false;
      for (const Eigen::Vector3d& m : before) is_a_copy = is_a_copy || m == f.landmarks(i)[1].mean;
      EXPECT_TRUE(is_a_copy) << "particle " << i;
    }
  }
  EXPECT_EQ(f.health().resamples, 6u);
}

// Unkeyed detections: a landmark comes only from a candidate with more than NZ_min measurements.
TEST(FastSlam2, UnkeyedDetectionsBecomeLandmarksOnlyAfterTheDelayedInitialisationRule) {
  FastSlamConfig c = config(1);
  ASSERT_EQ(c.nz_min, 3);
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation a = obs(5.0, 0.0, 0), b = obs(4.0, 1.0, 0);
  const Observation both[2] = {a, b};
  for (int scan = 1; scan <= 3; ++scan) {
    ASSERT_EQ(f.update(both), Status::kOk);
    EXPECT_EQ(f.landmarks(0).size(), 0u) << "scan " << scan;
    ASSERT_EQ(f.candidates(0).size(), 2u) << "scan " << scan;
    EXPECT_EQ(f.candidates(0)[0].measurements, scan);
  }
  ASSERT_EQ(f.update(both), Status::kOk);  // the 4th measurement: N_Z = 4 > 3
  EXPECT_EQ(f.landmarks(0).size(), 2u);
  EXPECT_EQ(f.candidates(0).size(), 0u);
  EXPECT_EQ(f.health().promoted, 2u);
  EXPECT_NEAR(f.landmarks(0)[0].mean.x(), 5.0, 1e-12);
  EXPECT_NEAR(f.landmarks(0)[1].mean.x(), 4.0 * std::cos(1.0), 1e-12);
}

TEST(FastSlam2, MaximumLikelihoodPicksTheRightLandmarkAndNearMissesStartNoCandidate) {
  FastSlamConfig c = config(1);
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation a = obs(5.0, 0.0, 0), b = obs(5.0, 0.3, 0);  // 1.5 m apart
  const Observation both[2] = {a, b};
  for (int scan = 0; scan < 4; ++scan) ASSERT_EQ(f.update(both), Status::kOk);
  ASSERT_EQ(f.landmarks(0).size(), 2u);
  // A detection near b only: b is updated, a is missed (its counter goes down, it is in the perceptual range).
  const Observation near_b = obs(5.02, 0.29, 0);
  const Eigen::Vector3d a_before = f.landmarks(0)[0].mean;
  ASSERT_EQ(f.update(std::span<const Observation>(&near_b, 1)), Status::kOk);
  EXPECT_EQ(f.landmarks(0)[1].hits, 5u);
  EXPECT_EQ(f.landmarks(0)[0].hits, 4u);
  EXPECT_EQ(f.landmarks(0)[0].visibility, 3.0);
  EXPECT_EQ(f.landmarks(0)[0].mean, a_before);
  // Between the gate and new_landmark_chi2 of a (d² ≈ 16 > 9.21, < 30): dropped, no candidate.
  // After four exact sightings Σ_l ≈ R/4 in Cartesian terms, so Q ≈ diag(0.0125, 0.0005) and a bearing
  // offset of √(16 · 0.0005) gives d² ≈ 16.
  const Observation near_miss = obs(5.0, -std::sqrt(16.0 * 0.0005), 0);
  const std::uint64_t ambiguous = f.health().ambiguous;
  ASSERT_EQ(f.update(std::span<const Observation>(&near_miss, 1)), Status::kOk);
  EXPECT_EQ(f.candidates(0).size(), 0u);
  EXPECT_EQ(f.health().ambiguous, ambiguous + 1);
  // Far from both: a candidate.
  const Observation far = obs(3.0, -1.0, 0);
  ASSERT_EQ(f.update(std::span<const Observation>(&far, 1)), Status::kOk);
  EXPECT_EQ(f.candidates(0).size(), 1u);
  EXPECT_EQ(f.landmarks(0).size(), 2u);
}

TEST(DetectionProfile, ACountProportionalToRangeIsACertainDetectionAndFewerCountsAProbability) {
  // Uniform landmarks: counts ∝ r where every landmark is detected (0-10 m), half that from 10 m to 16 m.
  std::array<double, 20> counts{};
  for (int k = 0; k < 16; ++k) counts[static_cast<std::size_t>(k)] = (k + 0.5) * (k < 10 ? 100.0 : 50.0);
  DetectionProfile d;
  ASSERT_TRUE(detection_profile_from_counts(counts, 1.0, d));
  EXPECT_EQ(d.bins, 20);
  EXPECT_NEAR(detection_probability(d, 0.2), 1.0, 1e-12);
  EXPECT_NEAR(detection_probability(d, 9.9), 1.0, 1e-12);
  EXPECT_NEAR(detection_probability(d, 12.0), 0.5, 1e-12);
  EXPECT_EQ(detection_probability(d, 17.0), 0.0);
  EXPECT_EQ(detection_probability(d, 25.0), 0.0);  // beyond the bins
  const std::array<double, 3> none{};
  EXPECT_FALSE(detection_profile_from_counts(none, 1.0, d));
  EXPECT_EQ(d.bins, 0);
}

TEST(FastSlam2, AMissedLandmarkLosesItsDetectionProbabilityNotAWholeCount) {
  for (const bool profile : {false, true}) {
    FastSlamConfig c = config(1);
    if (profile) {
      std::array<double, 10> counts{};
      for (int k = 0; k < 10; ++k) counts[static_cast<std::size_t>(k)] = (k + 0.5) * (k < 4 ? 4.0 : 1.0);
      ASSERT_TRUE(detection_profile_from_counts(counts, 1.0, c.detection));  // p_d = 0.25 from 4 m
    }
    FastSlam2 f;
    ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    const Observation a = obs(5.0, 0.0, 0);
    for (int scan = 0; scan <= c.nz_min; ++scan) ASSERT_EQ(f.update(std::span<const Observation>(&a, 1)), Status::kOk);
    ASSERT_EQ(f.landmarks(0).size(), 1u);
    EXPECT_EQ(f.landmarks(0)[0].visibility, c.nz_min + 1.0);
    const Observation elsewhere = obs(9.0, -1.2, 0);  // beyond the range pre-gate of the landmark: not near it
    ASSERT_EQ(f.update(std::span<const Observation>(&elsewhere, 1)), Status::kOk);
    EXPECT_DOUBLE_EQ(f.landmarks(0)[0].visibility, c.nz_min + 1.0 - (profile ? 0.25 : 1.0)) << profile;
  }
}

TEST(FastSlam2, CandidatesDecayByTheirConsecutiveMissesAndVanish) {
  FastSlamConfig c = config(1);
  c.visibility_deletion = false;
  FastSlam2 f;
  ASSERT_EQ(f.init(c, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation once = obs(5.0, 0.0, 0), twice = obs(4.0, 1.2, 0), other = obs(6.0, -1.2, 0);
  const Observation first[2] = {once, twice};
  ASSERT_EQ(f.update(first), Status::kOk);
  ASSERT_EQ(f.update(std::span<const Observation>(&twice, 1)), Status::kOk);
  // `once`: counter 1, one miss → 0: gone. `twice`: counter 2.
  ASSERT_EQ(f.candidates(0).size(), 1u);
  EXPECT_EQ(f.candidates(0)[0].counter, 2);
  ASSERT_EQ(f.update(std::span<const Observation>(&other, 1)), Status::kOk);  // twice: 2 − 1 = 1
  ASSERT_EQ(f.candidates(0).size(), 2u);
  EXPECT_EQ(f.candidates(0)[0].counter, 1);
  ASSERT_EQ(f.update(std::span<const Observation>(&other, 1)), Status::kOk);  // twice: 1 − 2 < 0: gone
  ASSERT_EQ(f.candidates(0).size(), 1u);
  EXPECT_EQ(f.candidates(0)[0].measurements, 2);  // `other`
  EXPECT_EQ(f.health().candidates_deleted, 2u);
}

TEST(FastSlam2, BadConfigurationAndInputsAreRefusedWithoutChangingTheParticles) {
  FastSlam2 f;
  FastSlamConfig bad = config(0);
  EXPECT_EQ(f.init(bad, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kConfig);
  bad = config(kMaxParticles + 1);
  EXPECT_EQ(f.init(bad, PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kConfig);
  EXPECT_EQ(f.init(config(4), PoseVector::Zero(), PoseMatrix::Zero(), 5), Status::kConfig);
  ASSERT_EQ(f.init(config(4), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const est::UnicycleMotionModel with_bias(est::PlanarNoise{}, true);  // robot_dim 8 → pose_dim 4
  EXPECT_EQ(f.predict(with_bias, est::make_unicycle_input(1.0, 0.0), 0.1), Status::kInvalidInput);
  EXPECT_EQ(f.predict(est::UnicycleMotionModel{}, est::make_unicycle_input(1.0, 0.0), -0.1), Status::kInvalidInput);
  const Observation nan_obs = obs(NAN, 0.0, 1);
  ASSERT_EQ(f.update(std::span<const Observation>(&nan_obs, 1)), Status::kOk);
  EXPECT_EQ(f.landmarks(0).size(), 0u);
  EXPECT_EQ(f.health().rejected_inputs, 3u);
  EXPECT_EQ(f.particle(0).pose, PoseVector::Zero());
}

}  // namespace
}  // namespace cairn::particle
