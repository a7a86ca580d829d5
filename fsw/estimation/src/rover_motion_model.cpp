#include "cairn/estimation/rover_motion_model.hpp"

#include <cmath>

namespace cairn::estimation {
namespace {
constexpr int kT = 0, kQ = 3, kV = 7, kW = 10, kB = 13;

// The body rate, and how it depends on the bias: ω_gyro − b_g with a gyro, the wheels' yaw rate without.
Eigen::Vector3d body_rate(const RoverInput& u, const Eigen::Vector3d& bias) {
  if (u.gyro_valid) return u.gyro - bias;
  if (u.wheels_valid) return {0.0, 0.0, u.wheel_yaw_rate};
  return Eigen::Vector3d::Zero();
}
}  // namespace

bool rover_holds(const RoverInput& u, const RoverNoise& noise) noexcept {
  return !u.wheels_valid && !u.gyro_valid && u.silence_s >= noise.silence_propagation_s;
}

namespace {
// A short total silence: the rover coasts on the state's last map-frame velocity and turn rate,
//   q' = quat((ω_map + n_ω) Δt) ⊗ q,  ω_map' = ω_map,  t' = t + v_map Δt + n_v Δt,
//   v_map' = R(quat(ω_map Δt)) v_map + n_v   (the velocity turns with the rover: a constant-turn model).
bool coasting(const RoverInput& u, const RoverNoise& noise) noexcept {
  return !u.wheels_valid && !u.gyro_valid && !rover_holds(u, noise);
}
}  // namespace

RoverVector rover_propagate(const RoverVector& x, const RoverInput& u, double dt, const RoverNoiseVector& n,
                            const RoverNoise& noise) noexcept {
  if (coasting(u, noise)) {
    RoverVector out = x;
    const Eigen::Vector3d w = x.segment<3>(kW) + n.segment<3>(3);
    out.segment<4>(kQ) = quat_multiply(quat_exp(w * dt), x.segment<4>(kQ));
    out.segment<3>(kT) = x.segment<3>(kT) + x.segment<3>(kV) * dt + n.head<3>() * dt;
    out.segment<3>(kV) = rotation_matrix(quat_exp(x.segment<3>(kW) * dt)) * x.segment<3>(kV) + n.head<3>();
    out.segment<3>(kB) = x.segment<3>(kB) + n.tail<3>();
    return out;
  }
  const Eigen::Vector4d q = x.segment<4>(kQ);
  const Eigen::Vector3d omega_b = body_rate(u, x.segment<3>(kB)) + n.segment<3>(3);
  const Eigen::Vector4d q_next = quat_multiply(q, quat_exp(omega_b * dt));
  const Eigen::Matrix3d r_next = rotation_matrix(q_next);
  RoverVector out = x;
  out.segment<4>(kQ) = q_next;
  if (u.wheels_valid) {
    const Eigen::Vector3d v_b = Eigen::Vector3d(u.forward_speed, 0.0, 0.0) + n.head<3>();
    const Eigen::Vector4d q_mid = quat_multiply(q, quat_exp(omega_b * (0.5 * dt)));
    out.segment<3>(kT) = x.segment<3>(kT) + rotation_matrix(q_mid) * v_b * dt;
    out.segment<3>(kV) = r_next * v_b;
  } else if (rover_holds(u, noise)) {
    out.segment<3>(kT) = x.segment<3>(kT) + n.head<3>() * (noise.silence_hold_sigma * std::sqrt(dt));
    out.segment<3>(kV) = n.head<3>() * noise.silence_hold_speed_sigma;
  } else {
    out.segment<3>(kT) = x.segment<3>(kT) + x.segment<3>(kV) * dt + n.head<3>() * dt;
    out.segment<3>(kV) = x.segment<3>(kV) + n.head<3>();
  }
  out.segment<3>(kW) = r_next * omega_b;
  out.segment<3>(kB) = x.segment<3>(kB) + n.tail<3>();
  return out;
}

void rover_predict(const RoverVector& x, const RoverInput& u, double dt, const RoverNoise& noise,
                   RoverStep& step) noexcept {
  RoverPropagation& flags = step.flags;
  flags = {};
  const Eigen::Vector4d q = x.segment<4>(kQ);
  const Eigen::Vector3d omega_b = body_rate(u, x.segment<3>(kB));
  const double bias_gain = u.gyro_valid ? -1.0 : 0.0;  // ∂ω_b/∂b_g = bias_gain · I
  flags.slipping = u.gyro_valid && u.wheels_valid && std::abs(u.wheel_yaw_rate - omega_b.z()) > noise.slip_threshold;
  flags.gyro_only = !u.wheels_valid && u.gyro_valid;
  flags.dead = !u.wheels_valid && !u.gyro_valid;
  flags.hold = rover_holds(u, noise);
  if (!flags.hold && flags.dead) {
    const Eigen::Vector4d q0 = x.segment<4>(kQ);
    const Eigen::Vector3d w = x.segment<3>(kW);
    const Eigen::Vector4d dqw = quat_exp(w * dt);
    const Matrix43d dq_dw = quat_right_matrix(q0) * d_quat_exp(w * dt) * dt;
    step.x_next = rover_propagate(x, u, dt, RoverNoiseVector::Zero(), noise);
    step.F.setIdentity();
    step.G.setZero();
    step.F.block<4, 4>(kQ, kQ) = quat_left_matrix(dqw);
    step.F.block<4, 3>(kQ, kW) = dq_dw;
    step.G.block<4, 3>(kQ, 3) = dq_dw;
    step.F.block<3, 3>(kT, kV) = Eigen::Matrix3d::Identity() * dt;
    step.F.block<3, 3>(kV, kV) = rotation_matrix(dqw);
    step.F.block<3, 3>(kV, kW) = d_rotate_d_quat(dqw, x.segment<3>(kV)) * d_quat_exp(w * dt) * dt;
    step.G.block<3, 3>(kT, 0) = Eigen::Matrix3d::Identity() * dt;
    step.G.block<3, 3>(kV, 0) = Eigen::Matrix3d::Identity();
    step.G.block<3, 3>(kB, 6) = Eigen::Matrix3d::Identity();
    step.noise_variance.head<3>().setConstant(noise.silence_speed_sigma * noise.silence_speed_sigma * dt);
    step.noise_variance.segment<3>(3).setConstant(noise.wheel_yaw_rate_sigma * noise.wheel_yaw_rate_sigma);
    step.noise_variance.tail<3>().setConstant(noise.gyro_bias_random_walk * noise.gyro_bias_random_walk * dt);
    return;
  }

  const Eigen::Vector4d dq = quat_exp(omega_b * dt);
  const Eigen::Vector4d q_next = quat_multiply(q, dq);
  const Eigen::Matrix3d r_next = rotation_matrix(q_next);
  // q' = q ⊗ δq: ∂q'/∂q = R̃(δq); ∂q'/∂ω_b = L(q) ∂quat(ω_b Δt)/∂ω_b.
  const Eigen::Matrix4d dqn_dq = quat_right_matrix(dq);
  const Matrix43d dqn_domega = quat_left_matrix(q) * d_quat_exp(omega_b * dt) * dt;

  auto& F = step.F;
  auto& G = step.G;
  F.setIdentity();
  G.setZero();
  step.x_next = rover_propagate(x, u, dt, RoverNoiseVector::Zero(), noise);
  F.block<4, 4>(kQ, kQ) = dqn_dq;
  F.block<4, 3>(kQ, kB) = bias_gain * dqn_domega;
  G.block<4, 3>(kQ, 3) = dqn_domega;

  if (u.wheels_valid) {
    // Position with the mid-step attitude q ⊗ quat(ω_b Δt/2): second order in Δt on arcs.
    const Eigen::Vector3d v_b(u.forward_speed, 0.0, 0.0);
    const Eigen::Vector4d dq_half = quat_exp(omega_b * (0.5 * dt));
    const Eigen::Vector4d q_mid = quat_multiply(q, dq_half);
    const Matrix34d dp_dqmid = d_rotate_d_quat(q_mid, v_b) * dt;
    const Matrix43d dqmid_domega = quat_left_matrix(q) * d_quat_exp(omega_b * (0.5 * dt)) * (0.5 * dt);
    F.block<3, 4>(kT, kQ) = dp_dqmid * quat_right_matrix(dq_half);
    F.block<3, 3>(kT, kB) = bias_gain * dp_dqmid * dqmid_domega;
    G.block<3, 3>(kT, 0) = rotation_matrix(q_mid) * dt;
    G.block<3, 3>(kT, 3) = dp_dqmid * dqmid_domega;
    // v_map' = R(q') v_b depends on q and b_g through q'.
    const Matrix34d dv_dqn = d_rotate_d_quat(q_next, v_b);
    F.block<3, 3>(kV, kV).setZero();
    F.block<3, 4>(kV, kQ) = dv_dqn * dqn_dq;
    F.block<3, 3>(kV, kB) = bias_gain * dv_dqn * dqn_domega;
    G.block<3, 3>(kV, 0) = r_next;
    G.block<3, 3>(kV, 3) = dv_dqn * dqn_domega;
  } else if (flags.hold) {
    // The pose holds: t' = t, v' = 0 (F_vv = 0); the rank-1 noise keeps both covariances positive.
    F.block<3, 3>(kV, kV).setZero();
    G.block<3, 3>(kT, 0) = Eigen::Matrix3d::Identity() * (noise.silence_hold_sigma * std::sqrt(dt));
    G.block<3, 3>(kV, 0) = Eigen::Matrix3d::Identity() * noise.silence_hold_speed_sigma;
  } else {
    F.block<3, 3>(kT, kV) = Eigen::Matrix3d::Identity() * dt;
    G.block<3, 3>(kT, 0) = Eigen::Matrix3d::Identity() * dt;
    G.block<3, 3>(kV, 0) = Eigen::Matrix3d::Identity();
  }
  // ω_map' = R(q') ω_b.
  const Matrix34d dw_dqn = d_rotate_d_quat(q_next, omega_b);
  F.block<3, 3>(kW, kW).setZero();
  F.block<3, 4>(kW, kQ) = dw_dqn * dqn_dq;
  F.block<3, 3>(kW, kB) = bias_gain * (dw_dqn * dqn_domega + r_next);
  G.block<3, 3>(kW, 3) = dw_dqn * dqn_domega + r_next;
  G.block<3, 3>(kB, 6) = Eigen::Matrix3d::Identity();

  auto& var = step.noise_variance;
  if (u.wheels_valid) {
    const double inflate = flags.slipping ? noise.slip_inflation : 1.0;
    const double s_fwd = noise.speed_sigma * inflate;
    const double s_lat = noise.lateral_sigma * inflate;
    var.head<3>() << s_fwd * s_fwd, s_lat * s_lat, s_lat * s_lat;
  } else if (flags.hold) {
    var.head<3>().setOnes();  // unit draws, scaled in G
  } else {
    // A velocity random walk while the wheels are silent (the gyro-only fallback, or a short total silence).
    const double s = flags.dead ? noise.silence_speed_sigma : noise.fallback_speed_sigma;
    var.head<3>().setConstant(s * s * dt);
  }
  // The gyro's white noise averaged over Δt; without a gyro the wheels' yaw-rate noise, on every axis so that a
  // vision update can still correct roll and pitch.
  var.segment<3>(3).setConstant(u.gyro_valid ? noise.gyro_noise_density * noise.gyro_noise_density / dt
                                             : noise.wheel_yaw_rate_sigma * noise.wheel_yaw_rate_sigma);
  var.tail<3>().setConstant(noise.gyro_bias_random_walk * noise.gyro_bias_random_walk * dt);
}

namespace {
constexpr int kInputDim = 8;  // forward speed, wheel yaw rate, gyro (3), wheels valid, gyro valid, silence
}  // namespace

MotionInput make_rover_input(const RoverInput& u) noexcept {
  MotionInput in;
  in.dim = kInputDim;
  in.u[0] = u.forward_speed;
  in.u[1] = u.wheel_yaw_rate;
  in.u[2] = u.gyro.x();
  in.u[3] = u.gyro.y();
  in.u[4] = u.gyro.z();
  in.u[5] = u.wheels_valid ? 1.0 : 0.0;
  in.u[6] = u.gyro_valid ? 1.0 : 0.0;
  in.u[7] = u.silence_s;
  return in;
}

Status parse_rover_input(const MotionInput& input, RoverInput& u) noexcept {
  if (input.dim != kInputDim) return Status::kInvalidInput;
  for (int i = 0; i < kInputDim; ++i) {
    if (!std::isfinite(input.u[static_cast<std::size_t>(i)])) return Status::kInvalidInput;
  }
  u.forward_speed = input.u[0];
  u.wheel_yaw_rate = input.u[1];
  u.gyro = Eigen::Vector3d(input.u[2], input.u[3], input.u[4]);
  u.wheels_valid = input.u[5] != 0.0;
  u.gyro_valid = input.u[6] != 0.0;
  u.silence_s = input.u[7];
  return Status::kOk;
}

Status RoverMotionModel::predict(const Eigen::Ref<const Eigen::VectorXd>& x_robot, const MotionInput& input,
                                 double dt, MotionPrediction& out) const noexcept {
  RoverInput u;
  if (x_robot.size() != kRoverDim || !(dt > 0.0) || !std::isfinite(dt) || !x_robot.allFinite() ||
      !ok(parse_rover_input(input, u))) {
    return Status::kInvalidInput;
  }
  RoverStep step;
  rover_predict(x_robot, u, dt, noise_, step);
  out.x.resize(kRoverDim);
  out.x = step.x_next;
  out.f.resize(kRoverDim, kRoverDim);
  out.f = step.F;
  out.q.resize(kRoverDim, kRoverDim);
  out.q = step.process_noise();
  last_ = step.flags;
  ++counters_.steps;
  counters_.slipping += step.flags.slipping ? 1U : 0U;
  counters_.gyro_only += step.flags.gyro_only ? 1U : 0U;
  counters_.dead += step.flags.dead ? 1U : 0U;
  counters_.hold += step.flags.hold ? 1U : 0U;
  return Status::kOk;
}

}  // namespace cairn::estimation
