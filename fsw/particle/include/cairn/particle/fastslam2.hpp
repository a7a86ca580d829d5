#pragma once
// FastSLAM 2.0 for range-bearing landmarks (seed 001, ../shared/spec/related-seed-systems.md §1.2, cited as
// "digest" below): M particles, each a planar pose with its own map of landmark EKFs (fixed arrays).
//
// Per scan and particle (fastslam2_scan.hpp holds the steps):
//   1. association at the motion prediction x̂ (prior N(x̂, Σ), Σ the motion covariance accumulated since the
//      particle's last draw): a detection with a key (> 0) is the landmark of that key (known association);
//      one without is matched by maximum likelihood (digest Alg. 2: the per-association proposal mean, then
//      p_ij = N(z; h(μ_j, μ_x,ij), Q_ij)) among the landmarks inside a χ² gate on z − h(μ_j, x̂) with
//      L = H_x Σ H_xᵀ + Q_ij; one detection per landmark (the likelier keeps it); a detection far from every
//      landmark (d² > new_landmark_chi2) goes to level 2, one between the gate and that is dropped;
//   2. the proposal (digest Alg. 3): the associated type-I landmarks fused into N(x̂, Σ) one after the other,
//      most certain first (smallest trace of Σ_j, ties by the older landmark), each linearised at the running
//      mean; (x, y, ψ) is drawn from the result (from N(x̂, Σ) when none is fused), an extra state (the
//      turn-per-metre bias) is kept as a Gaussian conditioned on the draw;
//   3. the weight: the product of the sequential predictive likelihoods N(ν_j; 0, H_x Σ_j-1 H_xᵀ + Q_j) of
//      step 2 (Montemerlo's FastSLAM 2.0 weight: the digest's L = H_x R_t H_xᵀ + Q_j, taken in order, so that
//      several landmarks give the joint marginal likelihood of the scan); type II does not weight (Alg. 4); a
//      keyed detection outside the gate weights by its likelihood at the gate's edge, an unkeyed leftover or
//      near-miss by p0 (below), so that no particle gains by failing to explain a detection;
//   4. the landmark EKFs updated at the drawn pose (digest Alg. 4), visibility counters (+1 seen, −p_d(range)
//      predicted in view but not seen, p_d from the detection profile or 1 inside the window; deleted below 0;
//      unkeyed landmarks only), and the optional negative information (1 − p_v · p_d);
//   5. keyed detections of unknown keys initialise a landmark at once; unkeyed leftovers (level 2) go to the
//      particle's candidate pool (digest §1.2.6): matched within the gate to a candidate (its own EKF) or a new
//      candidate (counter 1); a candidate without a measurement decays by its consecutive misses (1, 2, 3, …)
//      and is deleted at ≤ 0; it becomes a landmark with N_Z > nz_min measurements, at a scan that measured it,
//      every measurement having passed the gate. With ranges, a measurement fixes the point, so the candidate's
//      EKF takes the place of the bearing-only cross-points (conditions 2 and 3 of the digest). Each leftover
//      detection weights the particle by the likelihood at the gate's edge, p0 = N(gate; R).
// After all particles: log weights normalised by log-sum-exp; systematic resampling when N_eff < threshold · M.
//
// Between scans each particle keeps its mean motion prediction x̂ and Σ (predict), so the draw of step 2
// happens once per scan with the whole motion since the last one as its prior.
//
// Flight rules: storage sized in init() from M and the capacities (two copies, for resampling), no heap after,
// no exceptions, every loop bounded by M, the capacities and kMaxScanObservations.
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <span>

#include <Eigen/Core>

#include "cairn/core/status.hpp"
#include "cairn/estimation/motion_model.hpp"
#include "cairn/estimation/range_bearing_measurement.hpp"
#include "cairn/estimation/state_layout.hpp"
#include "cairn/particle/descriptor_model.hpp"
#include "cairn/particle/detection_profile.hpp"
#include "cairn/particle/particle_weights.hpp"
#include "cairn/particle/planar_pose.hpp"

#ifndef CAIRN_MAX_PARTICLES
#define CAIRN_MAX_PARTICLES 256
#endif

namespace cairn::particle {

inline constexpr int kMaxParticles = CAIRN_MAX_PARTICLES;
inline constexpr int kMaxParticleLandmarks = estimation::kMaxLandmarks;  // per particle
inline constexpr int kMaxCandidates = 64;                                // per particle
inline constexpr int kMaxScanObservations = 64;                          // detections used per scan

struct ParticleLandmark {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
  std::int64_t key = 0;         // the detections' key (known association), 0 for a landmark found by ML
  double visibility = 0.0;      // digest i_j: +1 seen, −p_d missed (−1 with the window)
  std::uint32_t hits = 0;
  double closest_range = 0.0;   // the nearest range it was measured from
  bool type_one = true;         // digest §1.2.6: measured from within d_min
};

struct Candidate {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Matrix3d cov = Eigen::Matrix3d::Identity();
  std::int32_t measurements = 0;  // N_Z
  std::int32_t counter = 0;       // f
  std::int32_t misses = 0;        // I_o, consecutive scans without a measurement
  double closest_range = 0.0;
};

struct Particle {
  PoseVector pose = PoseVector::Zero();        // x̂: the drawn pose moved on by the mean motion
  PoseMatrix motion_cov = PoseMatrix::Zero();  // Σ: the motion covariance since the last draw
  double log_weight = 0.0;                     // normalised
  double last_log_likelihood = 0.0;            // the last scan's log weight factor, before normalisation
  int landmarks = 0;
  int candidates = 0;
};

struct Observation {
  estimation::RangeBearing z{};
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();  // measurement noise; the leading rows × rows block is used
  std::int64_t key = 0;                             // > 0: known association
  // The detection's appearance (config.descriptors.dim values; empty: none), caller-owned for the update call.
  std::span<const float> descriptor{};
};

// How a particle's pose is drawn at a scan: FastSLAM 2.0's proposal with the scan fused in (step 2 above), or
// FastSLAM 1.0's motion model x ~ N(x̂, Σ) drawn before the association (seed 004 §4.2.2), the detections then
// only weighting the particle and updating its landmarks.
enum class Proposal : std::uint8_t { kOptimal, kMotionModel };

struct FastSlamConfig {
  Proposal proposal = Proposal::kOptimal;
  int particles = 30;           // M, 1..kMaxParticles
  int landmark_capacity = 64;   // per particle, ≤ kMaxParticleLandmarks
  int candidate_capacity = 32;  // per particle, ≤ kMaxCandidates
  estimation::RangeBearingSensor sensor{};
  std::uint64_t seed = 1;
  // Resample when N_eff < resample_threshold · M; ≥ 1 resamples after every scan (the digest's rule).
  double resample_threshold = 0.5;
  double gate_chi2 = 9.21;          // association and candidate gate (2 dof, 99 %)
  double new_landmark_chi2 = 30.0;  // unkeyed: farther than this from every landmark → level 2
  // Known association, as the EKF runner: NIS above huber_chi2 scales R to bring it there, above
  // huber_reject_chi2 drops the detection (0: off; then the χ² gate applies).
  double huber_chi2 = 0.0;
  double huber_reject_chi2 = 1e9;
  // A cheap pre-gate before the Mahalanobis test (unkeyed): |distance to the landmark − range| above
  // pregate_m + pregate_fraction · range skips the landmark.
  double pregate_m = 2.0;
  double pregate_fraction = 0.2;
  int nz_min = 3;                                          // digest NZ_min: promotion at N_Z > nz_min
  double d_min = std::numeric_limits<double>::infinity();  // digest D_min [m] (type I within it)
  // Perceptual range for the visibility counter and the negative information: a landmark inside the half angle
  // and not seen is missed by p_d(range) of `detection` when it has bins, else by 1 within visible_max_range.
  double visible_max_range = 30.0;
  double visible_half_angle = 0.5 * std::numbers::pi;
  DetectionProfile detection{};
  bool visibility_deletion = true;  // delete unkeyed landmarks whose counter goes negative
  double p_visible = 0.0;           // digest Alg. 4 line 21: w_j = 1 − p_v for a landmark not seen (0: off)
  // Appearance (seed 004, descriptor_model.hpp): with dim > 0, an unkeyed detection that carries a descriptor
  // is matched among the landmarks inside the geometric gate by the smallest descriptor distance that its
  // landmark's model accepts (not by likelihood), and candidates match on geometry and descriptor alike.
  DescriptorSettings descriptors{};
};

struct FastSlamHealth {
  std::uint64_t predictions = 0, scans = 0, resamples = 0;
  std::uint64_t observations = 0;  // detections offered (summed over scans, not particles)
  std::uint64_t rejected_inputs = 0;
  // Per particle and detection (sums over the particles):
  std::uint64_t associated = 0, gated = 0, ambiguous = 0, level_two = 0;
  std::uint64_t landmarks_created = 0, candidates_created = 0, promoted = 0;
  std::uint64_t landmarks_deleted = 0, candidates_deleted = 0, capacity_full = 0;
  std::uint64_t numerical_failures = 0;
  double last_effective_sample_size = 0.0;
};

class FastSlam2 {
 public:
  FastSlam2() = default;
  FastSlam2(const FastSlam2&) = delete;
  FastSlam2& operator=(const FastSlam2&) = delete;

  // Allocates every buffer (2 × M particles with their landmarks and candidates); the particles start at x0
  // with prior covariance p0 (drawn at the first scan). pose_dim 3 (x, y, ψ) or 4 (with the model's extra
  // state). kConfig for an invalid configuration.
  [[nodiscard]] Status init(const FastSlamConfig& config, const PoseVector& x0, const PoseMatrix& p0, int pose_dim);
  [[nodiscard]] bool initialized() const noexcept { return particles_ != nullptr; }

  // Every particle's mean and motion covariance moved on by the model (kInvalidInput: nothing changes).
  [[nodiscard]] Status predict(const estimation::MotionModel& model, const estimation::MotionInput& input,
                               double dt) noexcept;
  // One scan (detections of one time). At most kMaxScanObservations are used; non-finite ones are refused.
  [[nodiscard]] Status update(std::span<const Observation> scan) noexcept;

  // Weighted mean (circular in ψ) and covariance (the spread of the particles plus their mean Σ).
  [[nodiscard]] PoseVector mean_pose() const noexcept;
  [[nodiscard]] PoseMatrix pose_covariance() const noexcept;
  [[nodiscard]] int best_particle() const noexcept;
  [[nodiscard]] int particle_count() const noexcept { return config_.particles; }
  [[nodiscard]] int pose_dim() const noexcept { return pose_dim_; }
  [[nodiscard]] const Particle& particle(int i) const noexcept { return particles_[static_cast<std::size_t>(i)]; }
  [[nodiscard]] std::span<const ParticleLandmark> landmarks(int i) const noexcept;
  [[nodiscard]] std::span<const Candidate> candidates(int i) const noexcept;
  // The descriptor model of landmark j (candidate k) of particle i (descriptor_model.hpp); empty when
  // config.descriptors.dim is 0.
  [[nodiscard]] std::span<const float> landmark_descriptor(int i, int j) const noexcept;
  [[nodiscard]] std::span<const float> candidate_descriptor(int i, int k) const noexcept;
  [[nodiscard]] double effective_sample_size() const noexcept;
  [[nodiscard]] const FastSlamHealth& health() const noexcept { return health_; }
  [[nodiscard]] const FastSlamConfig& config() const noexcept { return config_; }

 private:
  void resample() noexcept;
  [[nodiscard]] ParticleLandmark* landmark_block(int i) noexcept;
  [[nodiscard]] Candidate* candidate_block(int i) noexcept;
  [[nodiscard]] float* landmark_descriptor_block(int i) noexcept;
  [[nodiscard]] float* candidate_descriptor_block(int i) noexcept;

  FastSlamConfig config_{};
  int pose_dim_ = kPlanarPoseDim;
  std::unique_ptr<Particle[]> particles_, spare_particles_;
  std::unique_ptr<ParticleLandmark[]> landmarks_, spare_landmarks_;
  std::unique_ptr<Candidate[]> candidates_, spare_candidates_;
  // Descriptor models, descriptor_stride(dim) floats per landmark (candidate) slot; null when dim is 0.
  std::unique_ptr<float[]> landmark_descriptors_, spare_landmark_descriptors_;
  std::unique_ptr<float[]> candidate_descriptors_, spare_candidate_descriptors_;
  std::unique_ptr<double[]> log_weights_;
  std::unique_ptr<int[]> ancestors_;
  NormalSource normal_{};
  FastSlamHealth health_{};
};

}  // namespace cairn::particle
