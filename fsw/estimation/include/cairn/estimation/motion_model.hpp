#pragma once
// The motion-model interface: a model owns the robot block of the state only.
// Given the robot block x_r, a control input u with its covariance and a time step dt, it returns
//   x_r⁺ = f(x_r, u, dt),   F = ∂f/∂x_r,   Q = process noise (incl. the input covariance mapped through ∂f/∂u),
// and the EKF applies P_rr ← F P_rr Fᵀ + Q, P_rm ← F P_rm (O(n), landmarks are static; spec §6.2).
//
// Implementations: ConstantVelocityModel (paper §6.2, 13 states, empty input). The wheel-odometry + gyro model
// (13 + 3 gyro-bias states, robot::kOdometryDim) implements the same interface: it reads wheel speeds and gyro
// rates from MotionInput::u with their covariance in MotionInput::u_cov, and keeps the pose in robot::kPosition /
// robot::kQuaternion so that every measurement model works unchanged.
#include <Eigen/Core>
#include <array>

#include "cairn/core/status.hpp"
#include "cairn/estimation/state_layout.hpp"

namespace cairn::estimation {

inline constexpr int kMaxControlDim = 8;

// A control input: up to kMaxControlDim values and their covariance. A model may use none (constant velocity).
struct MotionInput {
  int dim = 0;
  std::array<double, kMaxControlDim> u{};
  std::array<double, kMaxControlDim * kMaxControlDim> u_cov{};  // column-major dim × dim
};

// Dynamic size with a fixed maximum: inline storage, never the heap.
using RobotVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxRobotDim, 1>;
using RobotMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxRobotDim, kMaxRobotDim>;

struct MotionPrediction {
  RobotVector x;  // f(x_r, u, dt)
  RobotMatrix f;  // ∂f/∂x_r
  RobotMatrix q;  // process noise
};

class MotionModel {
 public:
  virtual ~MotionModel() = default;
  [[nodiscard]] virtual int robot_dim() const noexcept = 0;
  // Fills `out` (sized robot_dim) or returns a failure for a bad input or dt (then nothing changes).
  [[nodiscard]] virtual Status predict(const Eigen::Ref<const Eigen::VectorXd>& x_robot, const MotionInput& input,
                                       double dt, MotionPrediction& out) const noexcept = 0;
};

}  // namespace cairn::estimation
