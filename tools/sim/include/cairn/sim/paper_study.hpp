#pragma once
// One run of the paper's simulation study (spec §7.1): a path, one of the six tests, a seed. The estimator is
// cairn's own (fsw/estimation) with the constant-velocity camera model, fed by the measurement-level scene.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cairn/sim/paper_scene.hpp"

namespace cairn::sim {

// The six tests of spec §7.1.
struct PaperTest {
  int number = 1;
  bool rigid_bodies = false;        // create rigid-body landmarks (Tests 2, 3, 5, 6)
  bool max_body_point_split = true; // criterion 2 (Tests 3, 6) or criterion 1 (Tests 2, 5)
  int constrain_to = 0;             // keep this many landmarks from constrain_frame on (0: never)
  bool constrain_rigid_only = false;  // Tests 5, 6: only rigid bodies survive the constraint
};
[[nodiscard]] PaperTest paper_test(int number);

struct PaperRunOptions {
  PaperSceneConfig scene{};
  PaperCamera camera{};
  int max_landmarks = 60;           // "starting with a maximum of 60 landmarks"
  int constrain_frame = 1800;
  int max_new_per_frame = 4;        // inverse-depth initialisations per frame
  double delete_behind_sigma = 0.0; // delete ID landmarks with ρ + kσ_ρ < 0 (0: keep them)
  bool remove_mirrored = true;      // the estimator's own removal of mirrored landmarks (EstimatorConfig)
  bool persistent_body_points = false;  // VirtualObservationConfig::persistent_body_points (a study option)
  int update_iterations = 1;        // EstimatorConfig::update_iterations (1: the plain EKF)
  double release_sigma_ratio = 0.0; // EstimatorConfig::release_sigma_ratio (0: undelayed inverse depth)
  // Experiment (off): after each frame, an ID landmark whose ρ fell below this fraction of ρ0 is projected back
  // onto ρ = fraction·ρ0 with the estimate projection of a constrained KF (x += P e (ρmin − ρ) / P_ρρ, P kept),
  // which moves the correlated camera and map with it, off the mirrored branch (ρ, t − a) → (−ρ, −(t − a)).
  double project_rho_fraction = 0.0;
  double min_separation_px = 20.0;   // a new landmark's feature is at least this far from every landmark in view
  bool descriptor_matching = false; // associate by descriptor distance instead of the true identity
  double descriptor_ratio = 0.8;    // Lowe ratio for descriptor matching
  // Constant-velocity process noise (σ per √s, scene units), tuned per path as spec §6.2 suggests; <= 0 takes
  // paper_process_noise(path). See tools/sim/README.md.
  double sigma_v = 0.0;
  double sigma_omega = 0.0;
  double initial_depth = 100.0;     // 1/ρ0 of new inverse-depth landmarks, scene units
  double sigma_rho_ratio = 1.0;     // σρ = ratio · ρ0
  bool initial_omega_from_truth = false;
  bool gate_oracle = true;          // χ² gate on even with true-identity association
  double known_map_sigma = 0.0;     // diagnostic: > 0 starts every landmark as XYZ at truth + noise of this σ
  double failure_error = 60.0;      // a run with mean error above this is a failure (spec §7.1)
  double min_alignment_scale = 0.01;  // a fitted scale below this means the estimate ran away: a failure
  // Rigid-body generation: varIndex threshold (normalised, scale-free) and points per body.
  double fusion_threshold = 0.3;
  int fusion_window = 10;
};

struct PaperRunResult {
  PaperPath path = PaperPath::kUShaped;
  int test = 1;
  std::uint64_t seed = 0;
  int frames = 0;                   // frames processed (fewer if the filter faulted)
  double mean_error = 0.0;          // after the least-squares similarity alignment
  bool failed = false;              // mean_error > failure_error, a collapsed alignment scale, or a fault
  double scale = 1.0;
  int rigid_bodies_created = 0;
  int max_landmarks_seen = 0;
  std::uint64_t updates_gated = 0;
  std::uint64_t faults = 0;
  double seconds = 0.0;             // wall time of the run
  // Diagnostics (means over frames): observations accepted by the filter, features in view, landmarks.
  double mean_matched = 0.0;
  double mean_visible = 0.0;
  double mean_landmarks = 0.0;
  std::uint64_t id_to_xyz = 0;
  std::uint64_t covariance_repairs = 0;   // the estimator's covariance audit (and instability) repairs
  int mirrored_max = 0;                   // the most inverse-depth landmarks confidently behind their anchor at once
  std::uint64_t mirrored_frames = 0;      // frames that had any
  std::uint64_t mirrored_removed = 0;     // removed by the estimator (remove_mirrored)
  double covariance_min_pivot = 1.0;      // the smallest LDLᵀ pivot the audit saw
  std::uint64_t deleted = 0;
  double nis_mean = 0.0;            // NIS per dof over accepted blocks (1 if consistent)
  int final_inverse_depth = 0;      // inverse-depth landmarks at the end, and how many of them have ρ ≤ 0
  int final_negative_rho = 0;
  int deleted_behind = 0;           // ID landmarks deleted for lying confidently beyond infinity
  int rho_projections = 0;          // ID landmarks projected back onto ρ ≥ ρmin (project_rho_fraction)
  std::vector<Eigen::Vector3d> estimate;  // camera position per frame
  std::vector<Eigen::Vector3d> truth;
};

// The per-path constant-velocity noise (σ_v units/s/√s, σ_ω rad/s/√s): the U path's spline accelerates at up to
// 200 units/s² (rms 100) and 2.3 rad/s² (rms 0.9): (30, 1). The other three paths share the slow S path for
// their first 80 s (rms 13 units/s², 0.06 rad/s²): (15, 0.5). Larger noise lets the monocular scale drift
// freely, and in some seeds the whole map then slides through infinity to ρ < 0 (tools/sim/README.md).
struct PaperProcessNoise {
  double sigma_v;
  double sigma_omega;
};
[[nodiscard]] PaperProcessNoise paper_process_noise(PaperPath path) noexcept;

[[nodiscard]] PaperRunResult run_paper(PaperPath path, int test, std::uint64_t seed, const PaperRunOptions& options);

}  // namespace cairn::sim
