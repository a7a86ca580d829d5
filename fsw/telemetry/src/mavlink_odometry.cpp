// cairn's frames to MAVLink's LOCAL_FRD / BODY_FRD (mavlink_odometry.hpp).
#include "cairn/telemetry/mavlink_odometry.hpp"

#include <cmath>
#include <limits>

#include "cairn/telemetry/packets.hpp"

namespace cairn::telemetry::mavlink {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// The half turn about x between FLU and FRD (either way: it is its own inverse).
const Eigen::Matrix3d kFluToFrd = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();

// The row-major upper triangle of a 6x6; NaN first when any term is not finite (the spec's "unknown").
std::array<float, 21> upper_triangle(const Matrix6d& c) noexcept {
  std::array<float, 21> out{};
  if (!c.allFinite()) {
    out[0] = std::numeric_limits<float>::quiet_NaN();
    return out;
  }
  for (int r = 0; r < 6; ++r) {
    for (int col = r; col < 6; ++col) {
      out[upper_triangle_index(static_cast<std::size_t>(r), static_cast<std::size_t>(col))] =
          static_cast<float>(c(r, col));
    }
  }
  return out;
}

std::array<float, 3> to_floats(const Eigen::Vector3d& v) noexcept {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}

}  // namespace

Odometry to_odometry(const CairnMotion& m) noexcept {
  Odometry o;
  o.time_usec = m.time.valid() && m.time.ns > 0 ? static_cast<std::uint64_t>(m.time.ns / 1000) : 0;
  o.frame_id = kMavFrameLocalFrd;
  o.child_frame_id = kMavFrameBodyFrd;
  const Eigen::Matrix3d& s = kFluToFrd;
  o.position = to_floats(s * m.eta_world_body.t);
  const Eigen::Vector4d& q = m.eta_world_body.q;
  const double n = q.norm() > 0.0 ? q.norm() : 1.0;
  // S R S is the rotation about the axis S a by the same angle: (w, x, -y, -z).
  o.q = {static_cast<float>(q[0] / n), static_cast<float>(q[1] / n), static_cast<float>(-q[2] / n),
         static_cast<float>(-q[3] / n)};
  const Eigen::Matrix3d world_to_child = s * m.eta_world_body.rotation().transpose();
  o.velocity = to_floats(world_to_child * m.velocity_world);
  o.angular_rate = to_floats(world_to_child * m.angular_velocity_world);

  // Each covariance from the block it depends on, so that an unknown (non-finite) term elsewhere stays there.
  using namespace motion;
  Matrix6d pose = Matrix6d::Zero();
  pose.topLeftCorner<3, 3>() = s;
  pose.bottomRightCorner<3, 3>() = s;
  o.pose_covariance = upper_triangle(pose * m.covariance.block<6, 6>(kPosition, kPosition) * pose.transpose());
  // With q_true = exp(δθ) q̂: R_trueᵀ v ≈ R̂ᵀ (v + [v]× δθ), so the child-frame twist depends on δθ too.
  constexpr int kTwistStates = kDim - kAttitude;  // δθ, v, ω
  Eigen::Matrix<double, 6, kTwistStates> twist = Eigen::Matrix<double, 6, kTwistStates>::Zero();
  twist.block<3, 3>(0, 0) = world_to_child * skew(m.velocity_world);
  twist.block<3, 3>(0, kVelocity - kAttitude) = world_to_child;
  twist.block<3, 3>(3, 0) = world_to_child * skew(m.angular_velocity_world);
  twist.block<3, 3>(3, kAngularVelocity - kAttitude) = world_to_child;
  o.velocity_covariance = upper_triangle(
      twist * m.covariance.block<kTwistStates, kTwistStates>(kAttitude, kAttitude) * twist.transpose());
  return o;
}

}  // namespace cairn::telemetry::mavlink
