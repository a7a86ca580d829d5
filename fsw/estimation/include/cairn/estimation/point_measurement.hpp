#pragma once
// Point measurement models (spec §6.3, §6.4; Eqs. 55–58) and the inverse-depth landmark's lifecycle math.
//
// Camera placement: the robot block holds eta_map_robot; the camera sits at eta_robot_cam (config; identity
// for the paper's camera-only filter). A map point l is seen at p_cam = inv_transop(eta_robot_cam,
// inv_transop(eta_map_robot, l)) and measured at z = π(p_cam) (Eqs. 56, 57).
//
// Inverse-depth direction: θ (azimuth) and φ (elevation) use the paper's m(θ, φ) = (cos φ sin θ, −sin φ,
// cos φ cos θ), whose singularity is its ±y axis. The paper's world is y-down; cairn's world is z-up, so m is
// expressed in a fixed "level camera" frame (x = −y_map, y = −z_map, z = x_map): its singular axis is the map
// vertical, never a horizontal viewing direction. m_map = kIdFrame · m(θ, φ).
#include <Eigen/Core>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/status.hpp"
#include "cairn/estimation/camera_projection.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/landmark_table.hpp"
#include "cairn/estimation/measurement_block.hpp"

namespace cairn::estimation {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix23d = Eigen::Matrix<double, 2, 3>;
using Matrix26d = Eigen::Matrix<double, 2, 6>;
using Matrix27d = Eigen::Matrix<double, 2, 7>;
using Matrix36d = Eigen::Matrix<double, 3, 6>;

struct CameraRig {
  const CameraProjection* projection = nullptr;
  PointQuaternion eta_robot_cam{};  // camera frame → robot frame
};

// Columns of kIdFrame are the level-camera axes in the map frame (see above).
[[nodiscard]] Eigen::Matrix3d inverse_depth_frame() noexcept;

// Unit ray m_map(θ, φ) and its derivatives (Eq. 58).
[[nodiscard]] Eigen::Vector3d inverse_depth_ray(double theta, double phi) noexcept;
// l = anchor + m_map/ρ (Eq. 58) and ∂l/∂(anchor, θ, φ, ρ) (spec §6.3, "Conversion to XYZ").
[[nodiscard]] Eigen::Vector3d inverse_depth_point(const Vector6d& id) noexcept;
[[nodiscard]] Matrix36d d_inverse_depth_point(const Vector6d& id) noexcept;

// z = π(p_cam) of a map point with ∂z/∂eta_map_robot (2×7) and ∂z/∂l (2×3). False if not in front.
[[nodiscard]] bool predict_map_point(const CameraRig& rig, const PointQuaternion& eta_map_robot,
                                     const Eigen::Vector3d& l_map, Eigen::Vector2d& z, Matrix27d* h_pose,
                                     Matrix23d* h_point) noexcept;

// Inverse-depth point, evaluated as π(R_cᵀ(R_rᵀ(ρ(anchor − t) + m) − ρ t_rc)), which equals Eq. 56 with l from
// Eq. 58 for ρ > 0 and stays finite at ρ → 0 (Civera). Jacobians ∂z/∂eta_map_robot (2×7) and ∂z/∂id (2×6).
// `dz_du`, if given, receives ∂z/∂u for u = ρ(anchor − t) + m.
[[nodiscard]] bool predict_inverse_depth_point(const CameraRig& rig, const PointQuaternion& eta_map_robot,
                                               const Vector6d& id, Eigen::Vector2d& z, Matrix27d* h_pose,
                                               Matrix26d* h_id, Matrix23d* dz_du = nullptr) noexcept;

// A 2-row MeasurementBlock (residual z − h, R, H on the robot pose and the landmark) for an XYZ or ID landmark.
// `second_order` (inverse depth only): the product δρ·(δa − δt) of the projection's bilinear term ρ(a − t), which
// the first-order H leaves out, is taken into the block with its Gaussian moments from the state covariance
// (mean c = cov(ρ, a − t) into the prediction, covariance σ_ρ² Σ_{a−t} + c cᵀ into R, both through ∂z/∂u): the
// Gaussian second-order filter for that one term (docs/consistency.md).
[[nodiscard]] Status make_point_block(const EkfState& state, const LandmarkEntry& landmark, const CameraRig& rig,
                                      const Eigen::Vector2d& z, const Eigen::Matrix2d& r, MeasurementBlock& out,
                                      bool second_order = false) noexcept;

// The inverse-depth block of sighting z linearised at the landmark value `id_lin` (robot at its estimate): H at
// (robot, id_lin) and the residual z − h(x_lin) − H (x̂ − x_lin), the first step of an iterated update started at
// x_lin (a delayed landmark's release, EstimatorConfig::release_sigma_ratio).
[[nodiscard]] Status make_inverse_depth_block_at(const EkfState& state, const LandmarkEntry& landmark,
                                                 const CameraRig& rig, const Eigen::Vector2d& z,
                                                 const Eigen::Matrix2d& r, const Vector6d& id_lin,
                                                 MeasurementBlock& out) noexcept;

// Undelayed inverse-depth initialisation (spec §6.3; Civera): from measurement z with noise R, the new block
// (anchor = camera centre, θ, φ, ρ0) and its linearisation J_pose (6×7, on eta_map_robot) and the noise
// N = J_z R J_zᵀ + J_ρ σ_ρ² J_ρᵀ (6×6), ready for EkfState::append_linear.
struct InverseDepthInit {
  Vector6d id;
  Eigen::Matrix<double, 6, 7> j_pose;
  Eigen::Matrix<double, 6, 6> noise;
};
[[nodiscard]] bool inverse_depth_init(const CameraRig& rig, const PointQuaternion& eta_map_robot,
                                      const Eigen::Vector2d& z, const Eigen::Matrix2d& r, double rho0,
                                      double sigma_rho, InverseDepthInit& out) noexcept;

// Linearity index L_d = 4 σ_d / d₁ · |cos α| of Civera et al. (spec §6.3): σ_d = σ_ρ/ρ², d₁ the distance from the
// current camera centre to the point, α the angle between the first ray and the current ray.
[[nodiscard]] double inverse_depth_linearity_index(const Vector6d& id, double sigma_rho,
                                                   const Eigen::Vector3d& camera_centre) noexcept;

}  // namespace cairn::estimation
