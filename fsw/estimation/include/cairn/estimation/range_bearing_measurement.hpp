#pragma once
// Range-bearing observation of an XYZ point landmark (EST-40..41): MRCLAM's camera barcode detector and Victoria
// Park's laser tree detector. The sensor sits on the body at `eta_body_sensor` (from config); its x axis is
// bearing 0, bearings grow counter-clockwise about its z axis (up).
//
//   planar (2 rows):  d = l_xy − t_xy − R(ψ) s_xy,   z = ( |d|,  atan2(d_y, d_x) − ψ − ψ_s )
//       ψ = yaw of the robot quaternion, ψ_s = yaw of the sensor mount. Only (t_x, t_y, ψ(q), l_x, l_y) enter:
//       the robot's z, roll and pitch and the landmark's height are exactly outside the model, so a planar
//       robot's unobservable directions get zero Jacobian columns instead of a linearisation about a tilt.
//   3-D (3 rows):     p = R_sᵀ (R(q)ᵀ (l − t) − s),   z = ( |p|,  atan2(p_y, p_x),  atan2(p_z, √(p_x² + p_y²)) )
//
// The bearing residual is wrapped to (−π, π]. Blocks carry MeasurementKind::kXyzPoint (it is an XYZ point's
// observation; the gate counts it with the camera points) and segments robot pose (0, 7) + landmark (offset, 3).
//
// Initialisation from a first observation (the inverse model l = g(x_pose, z)) appends the landmark with the
// covariance propagated from the robot and the measurement, CORRELATED with the whole state:
//   P_ll = G_x P_pp G_xᵀ + G_z R G_zᵀ (+ σ_h² on the height in planar mode),  P_l• = G_x P_p•.
// All functions are allocation-free; add_range_bearing_landmark is O(n).
#include <Eigen/Core>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/status.hpp"
#include "cairn/estimation/ekf_state.hpp"
#include "cairn/estimation/landmark_table.hpp"
#include "cairn/estimation/measurement_block.hpp"

namespace cairn::estimation {

class Estimator;

struct RangeBearingSensor {
  PointQuaternion eta_body_sensor{};  // maps sensor coordinates into the body frame
  bool planar = true;                 // 2 rows (horizontal range, bearing), else 3 (range, bearing, elevation)
  // Planar mode: the landmark height is not observed; it is set to the robot's and given this σ [m] so that
  // the covariance stays positive definite.
  double height_sigma = 1.0;
};

struct RangeBearing {
  double range = 0.0;      // m (horizontal range in planar mode)
  double bearing = 0.0;    // rad, counter-clockwise from the sensor's x axis
  double elevation = 0.0;  // rad, 3-D mode only
};

using Matrix3x7d = Eigen::Matrix<double, 3, 7>;

[[nodiscard]] inline int range_bearing_rows(const RangeBearingSensor& s) noexcept { return s.planar ? 2 : 3; }

// Yaw of a quaternion (w, x, y, z), scale-invariant: atan2(2(wz + xy), w² + x² − y² − z²), and its gradient.
[[nodiscard]] double quat_yaw(const Eigen::Vector4d& q) noexcept;
[[nodiscard]] Eigen::Matrix<double, 1, 4> d_quat_yaw(const Eigen::Vector4d& q) noexcept;

[[nodiscard]] double wrap_angle(double a) noexcept;

// Predicted observation of map point l from the robot pose; optionally ∂z/∂(t, q) (rows × 7) and ∂z/∂l.
// False when the point is too close to the sensor (|d| or |p| below 1 mm).
[[nodiscard]] bool predict_range_bearing(const RangeBearingSensor& sensor, const PointQuaternion& eta_map_robot,
                                         const Eigen::Vector3d& l_map, Eigen::Vector3d& z, Matrix3x7d* h_pose,
                                         Eigen::Matrix3d* h_point) noexcept;

// The inverse model: the map point seen at z from the robot pose, with ∂l/∂(t, q) and ∂l/∂z (3 × rows; the
// unused column is zero in planar mode). False for a non-positive range.
[[nodiscard]] bool range_bearing_to_map(const RangeBearingSensor& sensor, const PointQuaternion& eta_map_robot,
                                        const RangeBearing& z, Eigen::Vector3d& l_map, Matrix3x7d* g_pose,
                                        Eigen::Matrix3d* g_z) noexcept;

// A measurement block for landmark `entry` (must be XYZ): residual z − h(x) (bearing wrapped), R, H.
[[nodiscard]] Status make_range_bearing_block(const EkfState& state, const LandmarkEntry& entry,
                                              const RangeBearingSensor& sensor, const RangeBearing& z,
                                              const Eigen::Matrix3d& r, MeasurementBlock& out) noexcept;

// The innovation covariance S = H P Hᵀ + R of a block on its own segments (rows × rows in the top-left).
void block_innovation(const EkfState& state, const MeasurementBlock& block, Eigen::Matrix3d& s) noexcept;

// Appends an XYZ landmark initialised from observation z (R = r) with the propagated covariance, correlated with
// the robot and through it with every landmark. O(n). Returns the new id.
[[nodiscard]] Result<LandmarkId> add_range_bearing_landmark(Estimator& estimator, const RangeBearingSensor& sensor,
                                                            const RangeBearing& z, const Eigen::Matrix3d& r,
                                                            const Descriptor& descriptor) noexcept;

}  // namespace cairn::estimation
