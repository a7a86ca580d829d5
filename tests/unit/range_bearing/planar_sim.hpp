#pragma once
// A simulated planar robot driving a circle among point landmarks, observed by a range-bearing sensor with
// an offset, with noise drawn from the filter's own models: the shared scene of the planar-SLAM tests.
#include <array>
#include <cmath>
#include <random>

#include "cairn/estimation/camera_projection.hpp"
#include "cairn/estimation/estimator.hpp"
#include "cairn/estimation/planar_motion_model.hpp"
#include "cairn/estimation/range_bearing_measurement.hpp"

namespace cairn::test {

struct PlanarSim {
  static constexpr int kLandmarks = 12;
  estimation::PlanarNoise noise{};
  estimation::RangeBearingSensor sensor{};
  double sigma_r = 0.05, sigma_b = 0.01, max_range = 8.0;
  double dt = 0.1, v = 0.5, w = 0.1;
  std::array<Eigen::Vector2d, kLandmarks> landmarks{};
  Eigen::Matrix<double, 7, 1> truth = Eigen::Matrix<double, 7, 1>::Zero();
  std::mt19937 rng;

  explicit PlanarSim(unsigned seed) : rng(seed) {
    noise.hold_sigma = 1e-6;
    sensor.eta_body_sensor.t = Eigen::Vector3d(0.2, 0.05, 0.0);
    for (int i = 0; i < kLandmarks; ++i) {
      const double a = 2.0 * 3.141592653589793 * i / kLandmarks;
      const double rad = (i % 2 == 0) ? 3.0 : 7.0;
      landmarks[static_cast<std::size_t>(i)] = Eigen::Vector2d(rad * std::cos(a), 5.0 + rad * std::sin(a));
    }
    truth << 0, 0, 0, 1, 0, 0, 0;
  }
  [[nodiscard]] estimation::EstimatorConfig config(int capacity) const {
    estimation::EstimatorConfig c;
    c.capacity = capacity;
    c.robot_dim = estimation::robot::kPoseDim;
    c.x0.fill(0.0);
    c.x0[3] = 1.0;
    c.p0_diag.fill(1e-10);
    c.delete_after_misses = 0xFFFFFFFFu;
    return c;
  }
  [[nodiscard]] Eigen::Matrix3d r() const {
    return Eigen::Vector3d(sigma_r * sigma_r, sigma_b * sigma_b, sigma_b * sigma_b).asDiagonal();
  }
  // One true step with the filter's own noise (v, ω), returning the noisy odometry the filter sees.
  estimation::MotionInput step() {
    std::normal_distribution<double> n(0.0, 1.0);
    const double sv = noise.speed_sigma + noise.speed_sigma_per_mps * std::abs(v);
    const double sw = noise.yaw_rate_sigma + noise.yaw_rate_sigma_per_radps * std::abs(w) +
                      noise.yaw_rate_sigma_per_mps * std::abs(v);
    // The model's σ are densities: the rate averaged over Δt has σ/√Δt.
    const double k = 1.0 / std::sqrt(dt);
    const double nv = k * sv * n(rng), nw = k * sw * n(rng), nl = k * noise.lateral_sigma * n(rng);
    truth = estimation::planar_propagate(truth, v + nv, w + nw, nl, dt);
    return estimation::make_unicycle_input(v, w);
  }
  // Noisy observations of the landmarks in range: (index, z).
  int observe(std::array<std::pair<int, estimation::RangeBearing>, kLandmarks>& out) {
    std::normal_distribution<double> n(0.0, 1.0);
    PointQuaternion eta = PointQuaternion::from_vector(truth);
    int k = 0;
    for (int i = 0; i < kLandmarks; ++i) {
      const auto& l = landmarks[static_cast<std::size_t>(i)];
      Eigen::Vector3d z;
      if (!estimation::predict_range_bearing(sensor, eta, Eigen::Vector3d(l.x(), l.y(), 0.0), z, nullptr, nullptr)) {
        continue;
      }
      if (z(0) > max_range) continue;
      out[static_cast<std::size_t>(k++)] = {
          i, estimation::RangeBearing{z(0) + sigma_r * n(rng), estimation::wrap_angle(z(1) + sigma_b * n(rng)), 0.0}};
    }
    return k;
  }
};

// One run of `steps` steps of known-association planar SLAM; returns the mean pose NEES (x, y, ψ) over steps.
inline double run_planar_slam(PlanarSim& sim, estimation::Estimator& est, int steps,
                              std::array<estimation::LandmarkId, PlanarSim::kLandmarks>& ids) {
  using namespace cairn::estimation;
  const UnicycleMotionModel model(sim.noise);
  std::array<MeasurementBlock, PlanarSim::kLandmarks> blocks{};
  std::array<std::pair<int, RangeBearing>, PlanarSim::kLandmarks> obs{};
  double nees_sum = 0.0;
  for (int s = 0; s < steps; ++s) {
    const MotionInput u = sim.step();
    if (!ok(est.predict(model, u, sim.dt))) return -1.0;
    const int no = sim.observe(obs);
    int nb = 0;
    for (int k = 0; k < no; ++k) {
      const auto& [i, z] = obs[static_cast<std::size_t>(k)];
      if (ids[static_cast<std::size_t>(i)] == kInvalidLandmarkId) continue;
      const LandmarkEntry* e = est.landmark(ids[static_cast<std::size_t>(i)]);
      if (ok(make_range_bearing_block(est.state(), *e, sim.sensor, z, sim.r(), blocks[static_cast<std::size_t>(nb)]))) ++nb;
    }
    if (!ok(est.update({}, std::span<const MeasurementBlock>(blocks.data(), static_cast<std::size_t>(nb))))) return -1.0;
    for (int k = 0; k < no; ++k) {
      const auto& [i, z] = obs[static_cast<std::size_t>(k)];
      if (ids[static_cast<std::size_t>(i)] != kInvalidLandmarkId) continue;
      const Result<LandmarkId> id = add_range_bearing_landmark(est, sim.sensor, z, sim.r(), Descriptor{});
      if (id.ok()) ids[static_cast<std::size_t>(i)] = id.value();
    }
    const PointQuaternion pose = est.robot_pose();
    Eigen::Matrix<double, 3, 7> j = Eigen::Matrix<double, 3, 7>::Zero();
    j(0, 0) = j(1, 1) = 1.0;
    j.block<1, 4>(2, 3) = d_quat_yaw(pose.q);
    const Eigen::Matrix3d p = j * est.state().cov_block<7, 7>(0, 0) * j.transpose();
    const Eigen::Vector3d e(pose.t.x() - sim.truth(0), pose.t.y() - sim.truth(1),
                            wrap_angle(quat_yaw(pose.q) - quat_yaw(sim.truth.segment<4>(3))));
    nees_sum += e.dot(p.ldlt().solve(e));
  }
  return nees_sum / steps;
}

}  // namespace cairn::test
