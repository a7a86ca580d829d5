// The RBPF of seed 004 (fsw/particle rbpf.hpp, PF-10..PF-13): FastSLAM 1.0's motion-model proposal against a
// hand computation, the class-based descriptor association inside the geometric gate, tracking before
// integration, and convergence on the synthetic loop with descriptors.
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "cairn/estimation/planar_motion_model.hpp"
#include "cairn/particle/rbpf.hpp"
#include "fastslam_sim.hpp"
#include "particle_test_util.hpp"

namespace cairn::particle {
namespace {

namespace est = cairn::estimation;

using test_util::kSigmaB;
using test_util::kSigmaR;

constexpr int kDim = 8;
using Descriptor = std::array<float, kDim>;

Observation obs(double range, double bearing, std::int64_t key = 0) { return test_util::obs(range, bearing, key); }

FastSlamConfig config(int particles, int dim) { return rbpf_config(test_util::small_config(particles), dim); }

// The unit vector along axis a, tilted by t along axis a + 1 (a small change of view).
Descriptor unit(int a, double t = 0.0) {
  Descriptor d{};
  d[static_cast<std::size_t>(a)] = static_cast<float>(std::cos(t));
  d[static_cast<std::size_t>((a + 1) % kDim)] = static_cast<float>(std::sin(t));
  return d;
}

// The view of frame k: tilts alternating ±0.1 rad around the base, so the model gets a spread.
Descriptor view(int a, int k) { return unit(a, (k % 2 == 0 ? 0.1 : -0.1) * (1.0 + 0.1 * k)); }

void update(FastSlam2& f, std::span<const Observation> scan) { ASSERT_EQ(f.update(scan), Status::kOk); }

// Two landmarks 0.3 m apart at 5 m (bearings 0 and 0.06), each tracked into the map with its descriptor.
void build_two_near_landmarks(FastSlam2& f, std::array<Descriptor, 2>& views) {
  for (int k = 0; k <= kRbpfTrackFrames; ++k) {
    std::array<Observation, 2> scan{obs(5.0, 0.0), obs(5.0, 0.06)};
    views[0] = view(0, k);
    views[1] = view(3, k);
    scan[0].descriptor = views[0];
    scan[1].descriptor = views[1];
    update(f, scan);
  }
}

int landmark_at_bearing(const FastSlam2& f, double bearing) {
  const auto l = f.landmarks(0);
  for (std::size_t j = 0; j < l.size(); ++j) {
    if (std::abs(std::atan2(l[j].mean.y(), l[j].mean.x()) - bearing) < 0.015) return static_cast<int>(j);
  }
  return -1;
}


// One particle that has tracked the two near landmarks into its map; a is the one at bearing 0.
class RbpfNearLandmarks : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_EQ(f.init(config(1, kDim), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
    build_two_near_landmarks(f, views);
    a = landmark_at_bearing(f, 0.0);
    ASSERT_GE(a, 0);
    hits_a = f.landmarks(0)[a].hits;
  }
  FastSlam2 f;
  std::array<Descriptor, 2> views{};
  int a = -1;
  std::uint32_t hits_a = 0;
};

TEST(Rbpf, TheMotionModelProposalDrawsFirstAndWeightsByTheInnovationLikelihoodAtTheDraw) {
  FastSlam2 f;
  ASSERT_EQ(f.init(config(1, 0), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  const Observation first = obs(5.0, 0.0, 7);
  update(f, std::span<const Observation>(&first, 1));
  ASSERT_EQ(f.landmarks(0).size(), 1u);  // keyed: into the map at once, as with FastSLAM 2.0
  ASSERT_EQ(f.predict(test_util::still_model(0.2, 0.1, 0.05), est::make_unicycle_input(0.0, 0.0), 1.0), Status::kOk);
  const Observation second = obs(5.1, 0.02, 7);
  update(f, std::span<const Observation>(&second, 1));
  // The draw is x ~ N(0, diag(0.04, 0.01, 0.0025)) with the 4th-6th normals of the seed (scan 1 drew three),
  // untouched by the detection (FastSLAM 2.0 would have pulled it towards the detection).
  NormalSource normal(11);
  for (int k = 0; k < 3; ++k) (void)normal.normal();
  Eigen::Vector3d x;
  x(0) = 0.2 * normal.normal();
  x(1) = 0.1 * normal.normal();
  x(2) = 0.05 * normal.normal();
  EXPECT_LT((f.particle(0).pose.head<3>() - x).norm(), 1e-12);
  // Weight, Eq. 3.2 in log form at the draw: ν = z − h(l, x), Z = H_m Σ_l H_mᵀ + R, Σ_l = diag(0.01, 0.01).
  PoseVector xp = PoseVector::Zero();
  xp.head<3>() = x;
  Eigen::Vector3d zhat;
  Eigen::Matrix3d hl;
  ASSERT_TRUE(observe_minimal(est::RangeBearingSensor{}, xp, Eigen::Vector3d(5.0, 0.0, 0.0), zhat, nullptr, &hl));
  const Eigen::Matrix2d hm = hl.topLeftCorner<2, 2>();
  const Eigen::Matrix2d z_cov = hm * (0.01 * Eigen::Matrix2d::Identity()) * hm.transpose() +
                                Eigen::Vector2d(kSigmaR * kSigmaR, kSigmaB * kSigmaB).asDiagonal().toDenseMatrix();
  const Eigen::Vector2d nu(5.1 - zhat(0), est::wrap_angle(0.02 - zhat(1)));
  const double log_w = -0.5 * (nu.dot(z_cov.inverse() * nu) + std::log((2.0 * std::numbers::pi) *
                                                                        (2.0 * std::numbers::pi) *
                                                                        z_cov.determinant()));
  EXPECT_NEAR(f.particle(0).last_log_likelihood, log_w, 1e-9);
  EXPECT_EQ(f.landmarks(0)[0].hits, 2u);
}

TEST_F(RbpfNearLandmarks, AssociationPicksTheLandmarkWhoseDescriptorMatchesAmongNearOnes) {
  ASSERT_EQ(f.landmarks(0).size(), 2u);
  const int b = landmark_at_bearing(f, 0.06);
  ASSERT_GE(b, 0);
  EXPECT_EQ(descriptor_examples(f.landmark_descriptor(0, a)), kRbpfTrackFrames + 1);
  // A detection at bearing 0.02, inside the gate of both and geometrically nearer a, that looks like b.
  Observation o = obs(5.0, 0.02);
  const Descriptor looks_like_b = view(3, 9);
  o.descriptor = looks_like_b;
  const std::uint32_t hits_b = f.landmarks(0)[b].hits;
  update(f, std::span<const Observation>(&o, 1));
  EXPECT_EQ(f.landmarks(0)[b].hits, hits_b + 1);
  EXPECT_EQ(f.landmarks(0)[a].hits, hits_a);
  EXPECT_EQ(descriptor_examples(f.landmark_descriptor(0, b)), kRbpfTrackFrames + 2);
  // The control: without its descriptor the same detection goes to a, the likelier by geometry.
  Observation plain = obs(5.0, 0.02);
  update(f, std::span<const Observation>(&plain, 1));
  EXPECT_EQ(f.landmarks(0)[a].hits, hits_a + 1);
  EXPECT_EQ(f.landmarks(0)[b].hits, hits_b + 1);
}

TEST_F(RbpfNearLandmarks, ALookalikeOutsideTheGateIsRejectedAndStartsACandidate) {
  // The same appearance as a, 0.5 rad away (d² ≈ 600): another feature that looks alike.
  Observation far = obs(5.0, -0.5);
  const Descriptor looks_like_a = view(0, 8);
  far.descriptor = looks_like_a;
  update(f, std::span<const Observation>(&far, 1));
  EXPECT_EQ(f.landmarks(0)[a].hits, hits_a);
  EXPECT_EQ(f.landmarks(0).size(), 2u);
  ASSERT_EQ(f.candidates(0).size(), 1u);
  EXPECT_EQ(f.candidates(0)[0].measurements, 1);
  // Inside the gate the same descriptor associates.
  Observation near = obs(5.0, 0.005);
  near.descriptor = looks_like_a;
  update(f, std::span<const Observation>(&near, 1));
  EXPECT_EQ(f.landmarks(0)[a].hits, hits_a + 1);
}

TEST_F(RbpfNearLandmarks, ADetectionInsideTheGateWithAnotherDescriptorIsAnotherFeature) {
  Observation o = obs(5.0, 0.0);
  const Descriptor other = unit(6);  // far from both classes
  o.descriptor = other;
  update(f, std::span<const Observation>(&o, 1));
  EXPECT_EQ(f.landmarks(0)[a].hits, hits_a);
  EXPECT_EQ(f.candidates(0).size(), 1u);
}

TEST(Rbpf, ACandidateEntersTheFilterOnlyAfterBeingTrackedForMoreThanFiveFrames) {
  FastSlam2 f;
  ASSERT_EQ(f.init(config(1, kDim), PoseVector::Zero(), PoseMatrix::Zero(), 3), Status::kOk);
  for (int k = 0; k < kRbpfTrackFrames; ++k) {
    Observation o = obs(4.0, 0.3);
    const Descriptor d = view(2, k);
    o.descriptor = d;
    update(f, std::span<const Observation>(&o, 1));
    EXPECT_EQ(f.landmarks(0).size(), 0u) << "frame " << k + 1;
    ASSERT_EQ(f.candidates(0).size(), 1u);
    EXPECT_EQ(f.candidates(0)[0].measurements, k + 1);
    EXPECT_EQ(descriptor_examples(f.candidate_descriptor(0, 0)), k + 1);
  }
  // A detection there with a different appearance does not continue the track: it starts its own.
  Observation stranger = obs(4.0, 0.3);
  const Descriptor s = unit(5);
  stranger.descriptor = s;
  update(f, std::span<const Observation>(&stranger, 1));
  EXPECT_EQ(f.landmarks(0).size(), 0u);
  EXPECT_EQ(f.candidates(0).size(), 2u);
  // The sixth frame of the track integrates it, with the statistics of its six examples.
  Observation o = obs(4.0, 0.3);
  const Descriptor d = view(2, kRbpfTrackFrames);
  o.descriptor = d;
  update(f, std::span<const Observation>(&o, 1));
  ASSERT_EQ(f.landmarks(0).size(), 1u);
  const std::span<const float> model = f.landmark_descriptor(0, 0);
  EXPECT_EQ(descriptor_examples(model), kRbpfTrackFrames + 1);
  double mean_of_axis = 0.0;
  for (int k = 0; k <= kRbpfTrackFrames; ++k) mean_of_axis += view(2, k)[2];
  EXPECT_NEAR(model[1 + 2], mean_of_axis / (kRbpfTrackFrames + 1), 1e-6);
  EXPECT_GT(descriptor_variance(model, 3), 0.0);  // the tilts spread element 3
}

TEST(Rbpf, DescriptorDistanceIsEuclideanUntilEnoughExamplesThenMahalanobisWithTheFloor) {
  DescriptorSettings s;
  s.dim = 2;
  s.variance_floor = 0.01;
  s.mahalanobis_min_examples = 3;
  s.euclidean_max = 0.5;
  s.mahalanobis_max = 10.0;
  std::array<float, descriptor_stride(2)> model{};
  const std::array<float, 2> e1{1.0F, 0.0F}, e2{0.8F, 0.0F}, e3{0.9F, 0.0F}, probe{0.9F, 0.3F};
  descriptor_start(model, e1);
  descriptor_add(model, e2);
  bool accepted = false;
  // Two examples: mean (0.9, 0), E = 0.09.
  EXPECT_NEAR(descriptor_distance(s, model, probe, accepted), 0.09, 1e-6);
  EXPECT_TRUE(accepted);
  descriptor_add(model, e3);
  // Three: variance (0.01, 0); element 2 takes the floor: L = 0 / 0.01 + 0.09 / 0.01 = 9.
  EXPECT_NEAR(descriptor_variance(model, 0), 0.01, 1e-6);
  EXPECT_NEAR(descriptor_distance(s, model, probe, accepted), 9.0, 1e-4);
  EXPECT_TRUE(accepted);
  const std::array<float, 2> off{0.9F, 0.4F};
  (void)descriptor_distance(s, model, off, accepted);  // L = 16 > 10
  EXPECT_FALSE(accepted);
  EXPECT_NEAR(chi2_quantile_wilson_hilferty(128, 3.090), 183.0, 1.0);  // digest §4.4
}

TEST(RbpfConvergence, DescriptorAssociationBuildsTheMapThroughTrackedCandidatesAndBeatsDeadReckoning) {
  constexpr int kSteps = 630;  // one circle of the scene
  for (unsigned seed = 1; seed <= 2; ++seed) {
    test::PlanarSim sim(300u + seed);
    test::SceneDescriptors descriptors(seed);
    FastSlam2 f;
    ASSERT_EQ(f.init(rbpf_config(test::scene_config(sim, 30, seed), test::SceneDescriptors::kDim), PoseVector::Zero(),
                     PoseMatrix::Zero(), 3),
              Status::kOk);
    const test::FastSlamRunScore s = test::run_fastslam(sim, f, kSteps, false, &descriptors);
    ASSERT_EQ(s.steps, kSteps);
    const int best = f.best_particle();
    std::printf("seed %u: RBPF (M = 30, descriptors) position RMS %.3f m (dead reckoning %.3f m), %zu landmarks, "
                "%llu resamples\n",
                seed, s.position_rms, s.dead_reckoning_rms, f.landmarks(best).size(),
                static_cast<unsigned long long>(f.health().resamples));
    EXPECT_LT(s.position_rms, 0.5 * s.dead_reckoning_rms);
    EXPECT_EQ(f.landmarks(best).size(), static_cast<std::size_t>(test::PlanarSim::kLandmarks));
    for (std::size_t j = 0; j < f.landmarks(best).size(); ++j) {
      EXPECT_GE(descriptor_examples(f.landmark_descriptor(best, static_cast<int>(j))), kRbpfTrackFrames + 1);
    }
    EXPECT_EQ(f.health().numerical_failures, 0u);
  }
}

}  // namespace
}  // namespace cairn::particle
