#pragma once
// Wheel-odometry + 3-axis gyro propagation of the rover's robot block (EST-18..20): 16 states
// [ t_map_body (3) | q_map_body (4) | v_map (3) | ω_map (3) | b_g (3) ], see state_layout.hpp, robot::kOdometryDim.
//
// Kinematics (body x forward, y left, z up):
//   ω_b = ω_gyro − b_g                      (gyro present)        or (0, 0, ω_wheels)   (no gyro: MRCLAM)
//   q' = q ⊗ quat(ω_b Δt)                   body-frame rate: RIGHT multiplication (the camera model's is left)
//   v_b = (v_wheels, 0, 0) + n_v            non-holonomic: lateral and vertical speeds are noise, not states
//   t' = t + R(q ⊗ quat(ω_b Δt/2)) v_b Δt   (wheels present; the mid-step attitude, second order on arcs)
//   t' = t + v_map Δt, v_map' = v_map       (wheels timed out: gyro-only propagation, inflated noise)
//   no wheel and no gyro sample (a silent bus), for the first silence_propagation_s of the silence: the rover
//   coasts on the state's last velocity and turn rate, q' = quat(ω_map Δt) ⊗ q, ω_map' = ω_map,
//   t' = t + v_map Δt, with the velocity random walk silence_speed_sigma; beyond it the pose holds
//   (v_map' = 0, t' = t) while the position covariance grows by silence_hold_sigma² per second: a rover whose
//   bus has been silent that long is more likely stopped than still driving, and nobody knows where it went.
//   v_map' = R(q') v_b,  ω_map' = R(q') ω_b    (kept in the state for telemetry and the camera extrinsic)
//   b_g' = b_g + n_b                        (random walk)
// Process noise comes from the sensor noise: encoder speed noise σ_v per axis, gyro white noise density
// (rad/s/√Hz → variance density²/Δt for a rate averaged over Δt) and the bias random walk (density² Δt).
#include <cstdint>

#include <Eigen/Core>

#include "cairn/core/point_quaternion.hpp"
#include "cairn/estimation/motion_model.hpp"

namespace cairn::estimation {

inline constexpr int kRoverDim = robot::kOdometryDim;
static_assert(robot::kGyroBias == 13 && robot::kVelocity == 7 && robot::kAngularVelocity == 10,
              "the rover model's layout follows state_layout.hpp");
using RoverVector = Eigen::Matrix<double, kRoverDim, 1>;
using RoverMatrix = Eigen::Matrix<double, kRoverDim, kRoverDim>;

struct RoverNoise {
  double speed_sigma = 0.02;            // m/s, forward speed from the encoders
  double lateral_sigma = 0.02;          // m/s, lateral and vertical speed allowed by the non-holonomic model
  double wheel_yaw_rate_sigma = 0.05;   // rad/s, the wheels' yaw rate when no gyro is used
  double gyro_noise_density = 1.7e-4;   // rad/s/√Hz
  double gyro_bias_random_walk = 2e-5;  // rad/s²/√Hz
  double fallback_speed_sigma = 0.3;    // m/s per √s, velocity random walk while the wheels are silent
  double slip_threshold = 0.15;         // rad/s, |yaw rate wheels − gyro| above which the wheels are slipping
  double slip_inflation = 5.0;          // speed and lateral σ are multiplied by this while slipping
  // Total silence (neither wheels nor gyro). The defaults keep the constant-velocity propagation of the gyro-only
  // fallback for callers that do not report the silence (RoverInput::silence_s = 0).
  double silence_propagation_s = 2.0;   // s: keep the last velocity this long into a silence, then hold the pose
  double silence_speed_sigma = 0.3;     // m/s per √s, velocity random walk while propagating through a silence
  double silence_hold_sigma = 0.3;      // m per √s, position random walk while the pose is held
  double silence_hold_speed_sigma = 0.5;  // m/s, the (zero-mean) velocity's σ while the pose is held
};

struct RoverInput {
  double forward_speed = 0.0;   // m/s, from the wheel encoders
  double wheel_yaw_rate = 0.0;  // rad/s, (v_right − v_left) / track
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();  // rad/s, body frame, already scaled and aligned
  bool wheels_valid = false;
  bool gyro_valid = false;
  // Seconds without any wheel or gyro input at the start of this interval (0 while either is valid). The caller
  // tracks it (cairn-fsw: FlightSoftware::advance_to); it selects propagation or hold in a total silence.
  double silence_s = 0.0;
};

struct RoverPropagation {
  bool slipping = false;       // wheel and gyro yaw rates disagree
  bool gyro_only = false;      // no wheel speed: constant map velocity
  bool dead = false;           // neither wheels nor gyro: constant velocity, then (hold) a held pose
  bool hold = false;           // dead for longer than silence_propagation_s: the pose is held
};

// Noise inputs of one step: body-frame speed noise (3), body-rate noise (3), gyro-bias random walk (3).
inline constexpr int kRoverNoiseDim = 9;
using RoverNoiseVector = Eigen::Matrix<double, kRoverNoiseDim, 1>;

struct RoverStep {
  RoverVector x_next;
  RoverMatrix F;                                         // ∂x'/∂x
  Eigen::Matrix<double, kRoverDim, kRoverNoiseDim> G;    // ∂x'/∂n
  RoverNoiseVector noise_variance;                       // Var(n) for this step
  RoverPropagation flags;
  [[nodiscard]] RoverMatrix process_noise() const { return G * noise_variance.asDiagonal() * G.transpose(); }
};

// The propagation with explicit noise inputs `n` (zero for the prediction; drawn for a simulation). While the pose
// is held (`hold`), n.head<3>() is one unit-variance draw that moves the position by silence_hold_sigma·√Δt and sets
// the velocity to silence_hold_speed_sigma times it (a rank-1 noise: the 9 noise inputs stay as they are).
[[nodiscard]] RoverVector rover_propagate(const RoverVector& x, const RoverInput& u, double dt,
                                          const RoverNoiseVector& n, const RoverNoise& noise = {}) noexcept;
// True when the model holds the pose for this input (no wheels, no gyro, silence beyond the limit).
[[nodiscard]] bool rover_holds(const RoverInput& u, const RoverNoise& noise) noexcept;

// Propagates x over dt (> 0) with analytic Jacobians and this step's noise variances.
void rover_predict(const RoverVector& x, const RoverInput& u, double dt, const RoverNoise& noise,
                   RoverStep& step) noexcept;

// The model behind the estimator's MotionModel interface. The input is packed by make_rover_input(); its
// u_cov is not used, because the process noise is derived from the configured sensor noise (RoverNoise).
class RoverMotionModel final : public MotionModel {
 public:
  struct Counters {
    std::uint64_t steps = 0;
    std::uint64_t slipping = 0;   // steps with wheel and gyro yaw rates in disagreement (noise inflated)
    std::uint64_t gyro_only = 0;  // steps without a wheel speed (encoder timeout)
    std::uint64_t dead = 0;       // steps with neither
    std::uint64_t hold = 0;       // of those, steps with the pose held (silence beyond silence_propagation_s)
  };

  explicit RoverMotionModel(const RoverNoise& noise = {}) noexcept : noise_(noise) {}
  [[nodiscard]] int robot_dim() const noexcept override { return kRoverDim; }
  [[nodiscard]] Status predict(const Eigen::Ref<const Eigen::VectorXd>& x_robot, const MotionInput& input, double dt,
                               MotionPrediction& out) const noexcept override;
  [[nodiscard]] const RoverNoise& noise() const noexcept { return noise_; }
  // What the last predictions did (slip, fallback): reported in health telemetry.
  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }
  [[nodiscard]] const RoverPropagation& last() const noexcept { return last_; }

 private:
  RoverNoise noise_;
  // predict() is const for the estimator; what it observed about the sensors is bookkeeping, not model state.
  mutable Counters counters_{};
  mutable RoverPropagation last_{};
};

[[nodiscard]] MotionInput make_rover_input(const RoverInput& u) noexcept;
[[nodiscard]] Status parse_rover_input(const MotionInput& input, RoverInput& u) noexcept;

}  // namespace cairn::estimation
