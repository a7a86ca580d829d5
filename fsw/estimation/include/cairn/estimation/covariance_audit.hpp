#pragma once
// Covariance health at bounded cost: a check that the covariance is positive semi-definite, in slices, with a
// repair that only ever adds uncertainty.
//
// A slice is the robot block together with a run of consecutive landmarks, taken in the error state (minimal
// coordinates): every quaternion's four entries become its three attitude errors, δθ = 2 Ξ(q)ᵀ δq, since the
// quaternion normalisation leaves P singular along q and positive definiteness of the stored block would be the
// wrong test. The slice's correlation matrix C = D^-½ M D^-½ (scale-free across metres, radians and 1/m) is
// factored as LDLᵀ with diagonal pivoting; by Sylvester's law of inertia D has as many negative entries as C has
// negative eigenvalues, so the slice passes when every pivot is at least −tolerance. Semi-definite, not definite:
// a new inverse-depth landmark's anchor is a copy of the camera position, an exact dependency until the robot
// moves on, and a filter that is right has such zero directions.
//
// A slice that fails is repaired by the smallest isotropic inflation of its correlation matrix that lifts every
// eigenvalue to `tolerance`: δ = tolerance − λ_min(C), added as δ·M_ii to every variance of the slice (a
// quaternion gets (σ²/4)(I − q qᵀ), which adds at least that to each attitude variance). The addition is
// positive semi-definite, so the repaired P is never more confident than before, and the repaired slice passes.
//
// Each run() checks up to `slices_per_frame` slices starting at a cursor that walks the landmark table, so the
// robot block is checked on every call and every landmark jointly with it once per sweep. What a slice never
// holds together (two landmarks far apart in the table) is not checked jointly; the O(n³) factorisation of the
// whole matrix does not fit a frame. Fixed-size storage, no heap, no exceptions, bounded loops.
#include <cstdint>

#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/landmark_table.hpp"

namespace cairn::estimation {

inline constexpr int kAuditMaxSliceDim = 48;  // minimal coordinates of one slice (the robot's and its landmarks')

struct CovarianceAuditConfig {
  int slices_per_frame = 4;  // slices checked per run(); 0 turns the audit off
  double tolerance = 1e-9;   // a pivot of a slice's correlation matrix below −tolerance fails
};

struct CovarianceAuditReport {
  int slices = 0;            // slices checked by this run
  int repairs = 0;           // of them, found not positive definite and repaired
  int not_finite = 0;        // slices with a NaN or an infinity (not repairable here: the estimator faults)
  bool sweep_done = false;   // the cursor went round: every landmark was checked since the previous sweep
  double min_pivot = 1.0;    // smallest LDLᵀ pivot of the correlation matrices checked (< 0: not PSD)
};

class CovarianceAudit {
 public:
  void restart() noexcept { cursor_ = 0; }
  // Checks (and repairs) the slices of this frame. `robot_dim` is the estimator's robot block; its quaternion
  // is at robot::kQuaternion.
  [[nodiscard]] CovarianceAuditReport run(EkfState& state, const LandmarkTable& table, int robot_dim,
                                          const CovarianceAuditConfig& config) noexcept;

 private:
  int cursor_ = 0;  // the table index of the next landmark to check
};

}  // namespace cairn::estimation
