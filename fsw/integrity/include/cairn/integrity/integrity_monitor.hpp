#pragma once
// The estimator integrity monitor: watches the rover EKF for divergence and plans the configured reset policy's
// reset, which the pipeline applies (slam::FusionLoop). Checks, from cheapest to dearest:
//   - the estimator's own fault counter (it reset itself to the configured start pose: a rover far from its
//     start needs better than that), and its covariance repairs (the audit of estimation/covariance_audit.hpp
//     found a slice not positive semi-definite, or an update a correlation beyond ±1);
//   - the robot block: a finite mean, |q| within quaternion_norm_tolerance of 1, |t| ≤ max_position_m,
//     |v| ≤ max_speed_mps, the position σ ≤ max_position_sigma_m; its 16×16 covariance symmetric positive
//     semi-definite (the eigenvalues of the symmetric part ≥ −psd_tolerance · the largest; the quaternion
//     normalisation leaves one zero eigenvalue, so positive definiteness would be the wrong test);
//   - every psd_check_period_s, the whole covariance: every entry finite, every variance positive, every
//     correlation |P_ij| ≤ √(P_ii P_jj) (all 2×2 minors PSD; the O(n³) full test does not fit the frame);
//   - the NIS of the vision updates over a sliding window against its χ² bound (nis_window.hpp).
// A failed check is a divergence with a reason code (event 9). The policy:
//   kReportOnly     flag it (health fault bit 4, pose mode 5 while it lasts), change nothing;
//   kReinitialise   drop the map and restart the robot block from the last good pose, propagated by the odometry
//                   since (a shadow dead reckoning kept next to the filter), its covariance inflated;
//   kDeadReckoning  the same, and the caller keeps vision updates off for dead_reckoning_s (odometry only) so the
//                   filter does not diverge again on the same scene.
// "Good" is a snapshot of the robot block (mean, covariance) taken every snapshot_period_s when every check passes,
// and promoted only after the next period passed too: a divergence the window needs a while to see does not
// poison the pose it falls back to.
//
// Fixed memory, no heap, no exceptions, bounded loops (the O(n²) sweep at most once per psd period).
#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "cairn/core/status.hpp"
#include "cairn/core/time.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/rover_motion_model.hpp"
#include "cairn/integrity/nis_window.hpp"

namespace cairn::integrity {

enum class ResetPolicy : std::uint8_t { kReportOnly = 0, kReinitialise = 1, kDeadReckoning = 2 };

// Reason codes of event 9 "estimator reset" (docs/telemetry-icd.md).
enum class Divergence : std::uint8_t {
  kNone = 0,
  kNisWindow = 1,          // windowed NIS above its χ² bound
  kCovarianceNotPsd = 2,   // robot block not PSD, or a 2×2 minor of the covariance negative
  kNotFinite = 3,          // a NaN or infinity in the mean or the covariance, or a non-positive variance
  kPositionBound = 4,      // |t| or the position σ beyond its limit
  kSpeedBound = 5,         // |v| beyond its limit
  kQuaternionNorm = 6,     // |q| − 1 beyond its tolerance
  kEstimatorFault = 7,     // the estimator faulted and reset itself to its configured start
};

struct IntegrityConfig {
  bool enabled = true;
  ResetPolicy policy = ResetPolicy::kReinitialise;
  NisWindowConfig nis{};
  double max_position_m = 1.0e4;
  double max_speed_mps = 5.0;
  double quaternion_norm_tolerance = 1.0e-3;
  double max_position_sigma_m = 1.0e3;
  double psd_tolerance = 1.0e-9;
  double psd_check_period_s = 1.0;
  double snapshot_period_s = 1.0;
  double reset_inflation = 10.0;          // variance multiplier of the re-initialised robot block
  double reset_min_position_sigma_m = 0.1;
  double reset_min_attitude_sigma_rad = 0.02;
  double min_reset_interval_s = 2.0;      // a divergence within this of the previous reset is reported, not reset
  double dead_reckoning_s = 10.0;         // kDeadReckoning: vision off this long after a reset
};

struct IntegrityCounters {
  std::uint64_t checks = 0;
  std::uint64_t full_checks = 0;
  std::uint64_t divergences = 0;          // checks that failed (one per episode: see `diverged`)
  std::uint64_t resets = 0;
  std::uint64_t snapshots = 0;            // good snapshots promoted
  std::array<std::uint64_t, 8> by_reason{};
};

struct IntegrityStatus {
  Divergence last_reason = Divergence::kNone;
  bool diverged = false;        // the last check failed (and, under kReportOnly, nothing was done about it)
  NisVerdict nis{};             // the window at the last check
};

// A reset's restart point for the robot block (IntegrityMonitor::plan_reset).
struct ResetPlan {
  bool from_state = false;  // false: restart from the estimator's configured safe state
  estimation::RoverVector x = estimation::RoverVector::Zero();
  estimation::RoverMatrix p = estimation::RoverMatrix::Zero();
};

class IntegrityMonitor {
 public:
  // False (with nothing changed) for an invalid configuration.
  [[nodiscard]] bool configure(const IntegrityConfig& config, const estimation::RoverNoise& noise) noexcept;
  // Starts afresh (the timeline begins at `t`); the current state becomes the pending snapshot at the next check.
  // Only the rover's 16-state robot block (RoverMotionModel) is monitored: with another robot_dim it stays idle.
  void start(const estimation::Estimator& estimator, Timestamp t) noexcept;

  // The odometry input the filter was just propagated with over (previous end, end]: the shadow dead reckoning
  // of the snapshots follows it.
  void observe_input(Timestamp end, const estimation::RoverInput& u) noexcept;

  // Checks the estimator at time `now` (after its updates of this cycle). Returns the divergence found (kNone if
  // none). Does not change the estimator: see plan_reset().
  [[nodiscard]] Divergence check(const estimation::Estimator& estimator, Timestamp now) noexcept;
  // Whether the policy wants a reset now for the divergence check() just returned.
  [[nodiscard]] bool reset_due(Divergence d, Timestamp now) const noexcept;
  // Where a reset restarts the robot block: the last good snapshot propagated to now (or, without one, the robot
  // block as it is when only the NIS window failed) with the inflated covariance and the minimum σ's; with
  // neither, the estimator's configured safe state (from_state false). Changes nothing: the pipeline that owns
  // the estimator applies the plan (slam::RoverSlam::restart), then calls reset_applied().
  [[nodiscard]] ResetPlan plan_reset(const estimation::Estimator& estimator, Divergence reason) const noexcept;
  // The reset of plan_reset() was applied at `now`: counted; the window and the snapshots start again.
  void reset_applied(const estimation::Estimator& estimator, Timestamp now) noexcept;

  // kDeadReckoning: true while vision updates must stay off after a reset.
  [[nodiscard]] bool vision_suspended(Timestamp now) const noexcept;

  [[nodiscard]] const IntegrityConfig& config() const noexcept { return config_; }
  [[nodiscard]] const IntegrityCounters& counters() const noexcept { return counters_; }
  [[nodiscard]] const IntegrityStatus& status() const noexcept { return status_; }
  [[nodiscard]] bool has_good_snapshot() const noexcept { return good_.valid; }
  // The good snapshot propagated to the last observed input (tests).
  [[nodiscard]] const estimation::RoverVector& good_mean() const noexcept { return good_.x; }

 private:
  struct Shadow {
    bool valid = false;
    Timestamp time{};
    estimation::RoverVector x = estimation::RoverVector::Zero();
    estimation::RoverMatrix p = estimation::RoverMatrix::Zero();
  };
  [[nodiscard]] Divergence check_robot(const estimation::Estimator& estimator) const noexcept;
  [[nodiscard]] static Divergence check_full(const estimation::Estimator& estimator) noexcept;
  void propagate(Shadow& s, Timestamp end, const estimation::RoverInput& u) noexcept;
  void take_snapshot(const estimation::Estimator& estimator, Timestamp now) noexcept;

  IntegrityConfig config_{};
  estimation::RoverNoise noise_{};
  NisWindow window_;
  IntegrityCounters counters_{};
  IntegrityStatus status_{};
  Shadow pending_{};
  Shadow good_{};
  estimation::RoverStep step_{};
  Timestamp last_snapshot_ = Timestamp::invalid();
  Timestamp last_full_check_ = Timestamp::invalid();
  Timestamp last_reset_ = Timestamp::invalid();
  std::uint64_t nis_count_seen_ = 0;
  double nis_sum_seen_ = 0.0;
  std::uint64_t gated_seen_ = 0;
  std::uint64_t faults_seen_ = 0;
  std::uint64_t repairs_seen_ = 0;
  bool started_ = false;
};

}  // namespace cairn::integrity
