#pragma once
// The rigid-body steps of the frame (spec §6.5) on top of the Estimator's published hooks:
// - step 6, point-like landmark collapsing: create_rigid_body_if_rigid() runs the generation criterion (§3) over
//   the confirmed XYZ points, fuses the best group (§2) and hands it to Estimator::fuse_points_into_rigid_body();
//   at most one body per call, so call it once per frame (§9.6); fuse_group_into_rigid_body() is its fusion half
//   for callers that choose the group themselves (RoverSlam's spatial clusters);
// - step 4, the rigid-body cases of the update: rigid_body_observation_blocks() turns the matched body points of
//   one rigid body into a virtual-observation block, or into body-point blocks (§4.6), for Estimator::update().
// No heap: the workspace is allocated by the caller at init (it is ~0.5 MB; keep it static or a member).
#include <array>
#include <cstdint>
#include <span>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/status.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/rigid_body_fusion.hpp"
#include "cairn/estimation/rigid_body_generation.hpp"
#include "cairn/estimation/rigid_body_measurement.hpp"

namespace cairn::estimation {

struct RigidBodyLifecycleConfig {
  RigidBodyGenerationConfig generation{};
  RigidBodyFusionConfig fusion{};
};

struct RigidBodyLifecycleWorkspace {
  RigidBodyFusionWorkspace fusion;
  RigidBodyFusion result;
  RigidBodyShape shape;
  RigidBodyGroup group;
  std::array<LandmarkId, kMaxLandmarks> candidates{};
  std::array<Eigen::Vector3d, kMaxLandmarks> positions{};
  std::array<int, kMaxLandmarks> offsets{};
  std::array<LandmarkId, kMaxBodyPoints> members{};
  std::array<Eigen::Vector3d, kMaxBodyPoints> member_positions{};
  std::array<int, kMaxBodyPoints> member_offsets{};
};

// Spec §6.5 step 6. Returns the new rigid body's id; kNotFound when no group qualifies (the usual case);
// kNumerical / kFull / kInvalidInput from the fusion or the estimator.
[[nodiscard]] Result<LandmarkId> create_rigid_body_if_rigid(Estimator& estimator, const RigidBodyLifecycleConfig& config,
                                                            RigidBodyLifecycleWorkspace& workspace) noexcept;

// The fusion half of step 6, for a group chosen by any criterion: workspace.group (indices into
// workspace.candidates / positions / offsets, the members' XYZ points) is fused (§2), the shape takes Δ_i, P_Δ and
// each member's descriptor from its landmark entry, and Estimator::fuse_points_into_rigid_body() replaces the
// members by the body. workspace.members[0, group.count) name the members afterwards (callers that keep their own
// per-landmark data, e.g. RoverSlam's binary descriptors, read them there). kNumerical / kInvalidInput from the
// fusion, kFull / kInvalidInput from the estimator.
[[nodiscard]] Result<LandmarkId> fuse_group_into_rigid_body(Estimator& estimator, const RigidBodyFusionConfig& config,
                                                            const CovarianceView& p,
                                                            RigidBodyLifecycleWorkspace& workspace) noexcept;

// Spec §6.5 step 4 for rigid body `id`: fills `blocks` (room for max(1, matches) blocks) from its matched body
// points and stores a successful virtual observation as the body's next "previous" candidate (§9.8).
// Each match's `uv` is a measurement z in the rig's projection space (e.g. pixels, as PointObservation::z), with
// noise `z_covariance`; it is mapped to normalised coordinates through rig.projection->unproject() (R_UV by its
// Jacobian), and the camera extrinsic is rig.eta_robot_cam. kNotFound: not a rigid body.
[[nodiscard]] Status rigid_body_observation_blocks(Estimator& estimator, LandmarkId id,
                                                   std::span<const BodyPointMatch> matches,
                                                   const Eigen::Matrix2d& z_covariance,
                                                   const VirtualObservationConfig& config, VirtualObservationForm form,
                                                   std::span<MeasurementBlock> blocks,
                                                   RigidBodyMeasurementResult& result) noexcept;

}  // namespace cairn::estimation
