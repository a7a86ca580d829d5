#pragma once
// cairn's estimate as a MAVLink ODOMETRY message. cairn's world frame is z-up with its origin and heading where
// the estimator started (x forward, y left at the start); its body frame is x forward, y left, z up (FLU).
// MAVLink's are MAV_FRAME_LOCAL_FRD (earth-fixed origin, x forward, y right, z down) and MAV_FRAME_BODY_FRD.
// Each pair differs by a half turn about x, S = diag(1, -1, -1): p_L = S p_W, R_LF = S R_WB S, and the child
// frame's velocity and angular rate are S R_WBᵀ v_W and S R_WBᵀ ω_W. The covariances are carried through the
// same maps to first order (docs/mavlink.md, "Frames").
#include <cstdint>

#include <Eigen/Core>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/core/time.hpp"
#include "cairn/telemetry/mavlink.hpp"

namespace cairn::telemetry::mavlink {

// Indices of the 12-state motion block whose covariance `to_odometry` takes.
namespace motion {
inline constexpr int kPosition = 0;         // p_W
inline constexpr int kAttitude = 3;         // δθ_W, world-frame small angle: q_true = quat_exp(δθ) · q̂
inline constexpr int kVelocity = 6;         // v_W
inline constexpr int kAngularVelocity = 9;  // ω_W
inline constexpr int kDim = 12;
}  // namespace motion

// The estimate in cairn's frames.
struct CairnMotion {
  Timestamp time{};
  PointQuaternion eta_world_body{};
  Eigen::Vector3d velocity_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_world = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, motion::kDim, motion::kDim> covariance =
      Eigen::Matrix<double, motion::kDim, motion::kDim>::Zero();
};

// Frames, pose, twist and both covariances of ODOMETRY (time_usec = time / 1000, 0 before the epoch or when
// invalid). A covariance with a non-finite term is sent as unknown: NaN first, zeros after. The caller sets
// reset_counter, estimator_type and quality.
[[nodiscard]] Odometry to_odometry(const CairnMotion& m) noexcept;

}  // namespace cairn::telemetry::mavlink
