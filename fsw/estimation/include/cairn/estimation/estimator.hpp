#pragma once
// cairn's EKF-SLAM estimator: the state, the landmark table, the rigid-body shape pool, the batched update and
// the landmark lifecycle (spec §6.5), with health counters. Allocation happens in init() only.
//
// ---- Note to RB (rigid-body engineer): the hooks you asked for ------------------------------------------------
//  * confirmed_xyz_points(out ids)           enumerate fusion candidates (confirmed XYZ points, state order);
//    state().segment<3>(landmark.offset), state().cov_block<3,3>(oi, oj) give p_i and every P^(i,j).
//  * fuse_points_into_rigid_body(ids, eta_map_land, p77, j_p, shape)
//    replaces the N XYZ points by one 7-D block (spec §2.5–§2.7): x_7 = eta_map_land, P_77 = p77 (your criterion
//    1 or 2 result), P_7o = J_p P_po for every other state o (Eq. 17; J_p is 7×3N, columns in the order of ids),
//    copies `shape` (Δ_i, P_Δ^(i), descriptors) into the pool, removes the N points. Returns the new id.
//  * rigid_body_shape(id)                    the pool entry of a rigid body (Δ_i, P_Δ, last virtual observation).
//  * update(points, extra_blocks)            your virtual-observation rows (MeasurementKind::kRigidBodyPose,
//    chi2_dof 6, s_regularization ≈ 1e-9, segments: robot pose (0, 7) + the body (offset, 7)) and body-point
//    rows (kBodyPoint, 2 dof) go in extra_blocks; they are gated and stacked with the point rows.
//    predict_map_point() in point_measurement.hpp gives z and ∂z/∂(robot pose, map point) for body points.
//  * quaternions of rigid bodies are normalised after every update (their offset + rigid_body::kQuaternion).
// --------------------------------------------------------------------------------------------------------------
// Note to the odometry engineer: implement MotionModel (motion_model.hpp) with robot_dim() = robot::kOdometryDim,
// set EstimatorConfig::robot_dim and the initial robot state accordingly, and call predict(model, input, dt).
#include <array>
#include <span>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/status.hpp"
#include "cairn/estimation/camera_projection.hpp"
#include "cairn/estimation/covariance_audit.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/ekf_update.hpp"
#include "cairn/estimation/landmark_table.hpp"
#include "cairn/estimation/measurement_block.hpp"
#include "cairn/estimation/motion_model.hpp"
#include "cairn/estimation/point_measurement.hpp"
#include "cairn/estimation/rigid_body_pool.hpp"

namespace cairn::estimation {

struct EstimatorConfig {
  int capacity = kDefaultStateCapacity;  // state capacity, ≤ kStateCeiling
  int robot_dim = robot::kCameraDim;
  // Initial (and safe-reset) robot state and its covariance diagonal.
  std::array<double, kMaxRobotDim> x0{0, 0, 0, 1, 0, 0, 0};
  std::array<double, kMaxRobotDim> p0_diag{};
  UpdateConfig update{};
  // Landmark lifecycle (spec §9.12, Civera's defaults scaled to the scene).
  double rho0 = 0.1;                   // initial inverse distance, 1/m
  double sigma_rho = 0.5;              // its standard deviation, 1/m
  double linearity_threshold = 0.1;    // ID → XYZ when L_d < this
  std::uint32_t confirm_hits = 3;      // observations before a landmark counts as confirmed
  std::uint32_t delete_after_misses = 10;  // consecutive expected-but-missed frames before deletion
  bool delete_rigid_bodies = false;    // the paper keeps rigid bodies forever (spec §6.7)
  int max_landmarks = kMaxLandmarks;   // every landmark counts one, a rigid body too (spec §9.15)
  double min_variance = 1e-12;         // floor used by the covariance repair
  // The mirrored branch: the inverse-depth projection is unchanged by (ρ, t − a) → (−ρ, −(t − a)), so nothing in
  // a measurement stops ρ from sliding through 0. A landmark with ρ + mirrored_sigmas·σ_ρ < 0 lies behind its
  // anchor at that confidence: end_frame() counts it (mirrored_now) and, with remove_mirrored, removes it, so that
  // the feature is initialised afresh from its next ray. 0 turns the check off. Removal is the default: in the
  // paper's simulation it turned every S/6 failure into a run (12 seeds) and changed no run that had no such
  // landmark (fsw/estimation README "The mirrored branch").
  double mirrored_sigmas = 3.0;
  // The point update as an iterated EKF (Gauss–Newton on the stacked measurements): 1 is the plain EKF; k > 1
  // relinearises the camera points k − 1 times at the updated mean, x_{i+1} = x⁻ + K_i (z − h(x_i) − H_i (x⁻ − x_i)),
  // gated once at the prior, and updates P once with the last H. A fixed number of passes (at most
  // kMaxUpdateIterations), so the cost is bounded and the same every frame. Blocks given as `extra` keep their
  // linearisation.
  int update_iterations = 1;
  // Inverse-depth point blocks with the second-order moments of their bilinear term ρ(a − t)
  // (make_point_block's `second_order`; docs/consistency.md).
  bool second_order_inverse_depth = false;
  bool remove_mirrored = true;
  // Delayed use of inverse-depth landmarks (docs/consistency.md, "Delayed use"): > 0 holds a new ID landmark in the
  // state, with its anchor, bearing, prior ρ0 ± σ_ρ and their correlation with the pose, but uses none of its
  // sightings until the two-view triangulation of its first ray with the current sighting gives σ_ρ ≤ this ×
  // max(ρ_tri, ρ0), i.e. until one update fixes its depth; that update is then linearised at ρ_tri
  // (z − h(x_lin) − H(x̂ − x_lin)), and the landmark is an ordinary one from then on. A held landmark is never
  // updated, so its ρ stays at the prior, its cross-covariance with the map stays zero and nothing of the anchor is
  // lost; the sightings before the release are not used. 0 uses every sighting (the undelayed filter).
  double release_sigma_ratio = 0.0;
  // Positive-definiteness audit of the covariance at every end_frame() (covariance_audit.hpp).
  CovarianceAuditConfig audit{};
};

struct PointObservation {
  LandmarkId id = kInvalidLandmarkId;
  Eigen::Vector2d z = Eigen::Vector2d::Zero();
  Eigen::Matrix2d r = Eigen::Matrix2d::Identity();  // Eq. 40: diag(σ_px²/f²)
};

struct EstimatorHealth {
  std::uint64_t predictions = 0;
  std::uint64_t updates = 0;
  std::uint64_t rejected_inputs = 0;   // non-finite or malformed inputs refused before the state
  std::uint64_t unknown_landmarks = 0; // observations of ids not in the table
  std::uint64_t accepted = 0;          // measurement blocks applied
  std::uint64_t gated = 0;             // blocks rejected by χ²
  std::uint64_t overflow = 0;          // blocks dropped for lack of rows
  std::uint64_t numerical_failures = 0;
  std::uint64_t instability_events = 0;  // updates where P_ij² > P_ii P_jj or P_ii ≤ 0 was seen
  std::uint64_t repaired_entries = 0;
  // Covariance health (covariance_audit.hpp): slices checked, slices found not positive definite and inflated,
  // sweeps of the whole landmark table completed, and the smallest Cholesky pivot seen since the last restart.
  std::uint64_t covariance_slices_checked = 0;
  std::uint64_t covariance_repairs = 0;  // audit repairs + instability events that changed entries
  std::uint64_t covariance_sweeps = 0;
  // The mirrored branch (EstimatorConfig::mirrored_sigmas): landmarks seen behind their anchor at the last
  // end_frame(), the most seen at once, frames that had any, and those removed (remove_mirrored).
  int mirrored_now = 0;
  int mirrored_max = 0;
  std::uint64_t mirrored_frames = 0;
  std::uint64_t mirrored_removed = 0;
  // Delayed use (EstimatorConfig::release_sigma_ratio): sightings of held landmarks not yet used, and releases.
  std::uint64_t held_sightings = 0;
  std::uint64_t releases = 0;
  double covariance_min_pivot = 1.0;
  std::uint64_t faults = 0;            // non-finite / non-PSD state → safe reset
  std::uint64_t id_to_xyz = 0;
  std::uint64_t deleted = 0;
  std::uint64_t rigid_bodies_created = 0;
  double nis_mean = 0.0;               // running mean of NIS/dof over accepted blocks
  double nis_period_max = 0.0;         // largest NIS/dof of an accepted block since restart_nis_period()
  std::uint64_t nis_count = 0;
  std::array<int, kLandmarkTypeCount> landmarks_by_type{};
  bool fault_latched = false;          // set by a fault; cleared by clear_fault()
};

enum class ConstrainPolicy : std::uint8_t {
  kAnyType,          // keep the K landmarks with the smallest position covariance trace (Test 4)
  kRigidBodiesOnly,  // delete every point and ID landmark, keep the K best rigid bodies (Tests 5, 6)
};

class Estimator {
 public:
  // Allocates. `rig.projection` must outlive the estimator.
  [[nodiscard]] Status init(const EstimatorConfig& config, const CameraRig& rig);

  // Prediction (spec §6.2): P_rr ← F P_rr Fᵀ + Q, P_rm ← F P_rm; O(n).
  [[nodiscard]] Status predict(const MotionModel& model, const MotionInput& input, double dt) noexcept;

  // One batched update of a frame with point observations (XYZ and ID landmarks) and extra rows (RB's).
  // Accepted observations count as hits of their landmarks.
  [[nodiscard]] Status update(std::span<const PointObservation> points, std::span<const MeasurementBlock> extra,
                              UpdateResult* result = nullptr) noexcept;
  // Landmarks that were expected in the image but not observed this frame.
  void mark_missed(std::span<const LandmarkId> ids) noexcept;
  // End of frame (spec §6.5 steps 5 and 8): ID → XYZ by the linearity index, deletion of lost landmarks, then
  // audit_covariance().
  [[nodiscard]] Status end_frame() noexcept;
  // The covariance audit's slices of this frame (covariance_audit.hpp, config().audit): repairs and the smallest
  // pivot counted in health(); a slice that is not finite faults the estimator.
  void audit_covariance() noexcept;

  // Predicted measurement of a point landmark (for association): z and S = H P Hᵀ + r.
  [[nodiscard]] Status predict_point(LandmarkId id, const Eigen::Matrix2d& r, Eigen::Vector2d& z,
                                     Eigen::Matrix2d& s) const noexcept;

  // ---- landmark lifecycle ----
  // Undelayed inverse-depth initialisation from an unmatched feature (spec §6.3, §6.5 step 7).
  [[nodiscard]] Result<LandmarkId> add_inverse_depth_landmark(const Eigen::Vector2d& z, const Eigen::Matrix2d& r,
                                                              const Descriptor& descriptor) noexcept;
  // The same with this point's own prior ρ0 ± σ_ρ instead of the configured one (a prior from the map in view).
  [[nodiscard]] Result<LandmarkId> add_inverse_depth_landmark(const Eigen::Vector2d& z, const Eigen::Matrix2d& r,
                                                              const Descriptor& descriptor, double rho0,
                                                              double sigma_rho) noexcept;
  // An XYZ landmark with a given mean and covariance, uncorrelated with the state (tests, known maps).
  [[nodiscard]] Result<LandmarkId> add_xyz_landmark(const Eigen::Vector3d& p, const Eigen::Matrix3d& cov,
                                                    const Descriptor& descriptor) noexcept;
  [[nodiscard]] Status remove_landmark(LandmarkId id) noexcept;
  // ID → XYZ for one landmark (p = l(q_i), P ← J P Jᵀ, spec §6.3).
  [[nodiscard]] Status convert_to_xyz(LandmarkId id) noexcept;
  // The paper's "constrain to K landmarks at frame F" (spec §9.15): deletes all but K and stops creation.
  [[nodiscard]] Status constrain_landmarks(int k, ConstrainPolicy policy) noexcept;
  void set_creation_enabled(bool enabled) noexcept { creation_enabled_ = enabled; }
  [[nodiscard]] bool creation_enabled() const noexcept { return creation_enabled_; }
  // The mirrored branch: an inverse-depth landmark with ρ + mirrored_sigmas·σ_ρ < 0 (marginal σ_ρ); false for the
  // other types and when the check is off.
  [[nodiscard]] bool behind_anchor(const LandmarkEntry& e) const noexcept;
  // A held landmark's sighting `ob` (EstimatorConfig::release_sigma_ratio): kOk with the block linearised at the
  // two-view triangulated ρ once that fixes the depth, kNotFound while it does not (the sighting is held).
  [[nodiscard]] Status held_sighting(LandmarkEntry& e, const PointObservation& ob, MeasurementBlock& out) noexcept;

  // ---- rigid-body hooks (RB) ----
  [[nodiscard]] int confirmed_xyz_points(std::span<LandmarkId> out) const noexcept;
  [[nodiscard]] Result<LandmarkId> fuse_points_into_rigid_body(std::span<const LandmarkId> points,
                                                               const PointQuaternion& eta_map_land,
                                                               const Eigen::Matrix<double, 7, 7>& p77,
                                                               const ConstMatrixView& j_p,
                                                               const RigidBodyShape& shape) noexcept;
  [[nodiscard]] const RigidBodyShape* rigid_body_shape(LandmarkId id) const noexcept;
  [[nodiscard]] RigidBodyShape* rigid_body_shape(LandmarkId id) noexcept;

  // ---- access ----
  [[nodiscard]] const EkfState& state() const noexcept { return state_; }
  [[nodiscard]] EkfState& mutable_state() noexcept { return state_; }  // tests and RB's math only
  [[nodiscard]] const LandmarkTable& landmarks() const noexcept { return landmarks_; }
  [[nodiscard]] const LandmarkEntry* landmark(LandmarkId id) const noexcept;
  [[nodiscard]] PointQuaternion robot_pose() const noexcept;
  [[nodiscard]] const CameraRig& rig() const noexcept { return rig_; }
  [[nodiscard]] const EstimatorConfig& config() const noexcept { return config_; }
  [[nodiscard]] const EstimatorHealth& health() const noexcept { return health_; }
  [[nodiscard]] std::uint32_t frame() const noexcept { return frame_; }
  void clear_fault() noexcept { health_.fault_latched = false; }
  // Starts a new health period for nis_period_max (the health task calls it after each report).
  void restart_nis_period() noexcept { health_.nis_period_max = 0.0; }

  // Covariance sanity check (symmetric by construction; diagonal positive; everything finite). O(n²).
  [[nodiscard]] bool covariance_sane() const noexcept { return state_.sane(); }
  // Resets to the configured safe state: robot x0/P0, no landmarks.
  void reset_to_safe_state() noexcept;
  // A supervisor's restart: the map goes, the robot block restarts at (robot_x, robot_p) (robot_dim values and a
  // robot_dim² covariance; the safe state when robot_x is null), and a latched fault clears. kInvalidInput for a
  // covariance of the wrong size (the safe state is kept then).
  [[nodiscard]] Status restart(const double* robot_x, const ConstMatrixView& robot_p) noexcept;

 private:
  [[nodiscard]] bool room_for(int w) const noexcept;
  [[nodiscard]] Status remove_at(int index) noexcept;
  void after_state_change(int instability) noexcept;
  [[nodiscard]] bool state_finite() const noexcept;
  void enter_fault() noexcept;
  void refresh_counts() noexcept;
  [[nodiscard]] Status iterated_update(std::span<const PointObservation> points, int nb, std::span<const int> quats,
                                       UpdateResult& result) noexcept;
  void record_outcomes(int nb) noexcept;
  [[nodiscard]] double position_trace(const LandmarkEntry& e) const noexcept;

  EstimatorConfig config_{};
  CameraRig rig_{};
  EkfState state_;
  LandmarkTable landmarks_;
  RigidBodyPool pool_;
  EstimatorHealth health_{};
  std::uint32_t frame_ = 0;
  bool creation_enabled_ = true;
  std::array<MeasurementBlock, kMaxMeasurementBlocks> blocks_{};
  std::array<BlockOutcome, kMaxMeasurementBlocks> outcomes_{};
  std::array<int, kMaxMeasurementBlocks> block_source_{};  // index into update()'s points, or -1 (an extra block)
  MotionPrediction prediction_{};
  CovarianceAudit audit_{};
};

}  // namespace cairn::estimation
